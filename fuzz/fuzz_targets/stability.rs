//! The stability analysis on small structures: the bytes place up to 24
//! bricks (kind, position, orientation) in a 6×6×6 workspace, one at a
//! time; after each, the build state's warm model and a cold analysis of
//! the new brick's component give every brick a score in [0, 1] and the
//! same verdict; and the finished structure, listed reversed and in an
//! order the bytes pick, gets the same verdict as listed.
#![no_main]
use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::BuildState;
use brickplan_shared::grid::{Dims, Shape};
use brickplan_shared::placement::Placement;
use brickplan_shared::stability::Analyzer;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let library = Library::standard();
    let Ok(dims) = Dims::new(6, 6, 6) else { return };
    let mut placed: Vec<Placement> = Vec::new();
    let mut cells = Vec::new();
    for chunk in data.chunks_exact(3).take(24) {
        let kind = usize::from(chunk[0] % library.len() as u8);
        let p = Placement {
            kind,
            x: u32::from(chunk[1] % 6),
            y: u32::from(chunk[1] / 6 % 6),
            z: u32::from(chunk[2] % 6),
            ori: chunk[2] / 6 % 2,
        };
        let f = p.footprint(&library);
        if f.x1 > 6 || f.y1 > 6 {
            continue;
        }
        let new: Vec<_> = f.cells().collect();
        if new.iter().any(|c| cells.contains(c)) {
            continue;
        }
        cells.extend(new);
        placed.push(p);
    }
    if placed.is_empty() {
        return;
    }
    let Ok(shape) = Shape::new("fuzz", dims, &cells) else {
        return;
    };
    let mut state = BuildState::new(library.clone(), shape, Inventory::unlimited(&library), 64);
    let analyzer = Analyzer::new();
    for p in &placed {
        state.apply(*p);
        let b = state.assembly.len() - 1;
        let warm = state.analyse_around(b, &analyzer);
        let cold = analyzer.analyse_around(&state.assembly, b);
        for s in warm.scores.iter().chain(&cold.scores) {
            assert!((0.0..=1.0).contains(s), "score {s}");
        }
        assert_eq!(
            warm.stable(),
            cold.stable(),
            "brick {b}: warm {:?} cold {:?} ({placed:?})",
            warm.scores,
            cold.scores
        );
    }
    // The same bricks in other listing orders: reversed, and rotated by an
    // amount the bytes choose with every other brick swapped.
    let asm = &state.assembly;
    let n = asm.len();
    let as_listed = analyzer.analyse(asm);
    let turn = usize::from(data[0]) % n;
    let mut picked: Vec<usize> = (0..n).map(|i| (i + turn) % n).collect();
    for pair in picked.chunks_exact_mut(2) {
        pair.swap(0, 1);
    }
    for order in [(0..n).rev().collect::<Vec<_>>(), picked] {
        let a = analyzer.analyse(&asm.relisted(&order));
        assert_eq!(
            (a.converged, a.passes()),
            (as_listed.converged, as_listed.passes()),
            "order {order:?}: {:?} vs as listed {:?} ({placed:?})",
            a.scores,
            as_listed.scores
        );
    }
});
