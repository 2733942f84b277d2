//! Property tests (proptest) of the stability analysis and the mask on
//! random small structures: invariants the physics and the rules imply,
//! checked on shrunk counterexamples when they fail.

use brickplan_shared::assembly::Assembly;
use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::BuildState;
use brickplan_shared::grid::{Dims, Shape};
use brickplan_shared::mask::{self, Mask};
use brickplan_shared::placement::Placement;
use brickplan_shared::stability::Analyzer;
use proptest::prelude::*;

const SIDE: u32 = 6;
const LAYERS: u32 = 4;

/// Up to 14 bricks at random (kind, x, y, z, ori); those that leave the
/// workspace or overlap an earlier one are dropped.
fn structure() -> impl Strategy<Value = Vec<Placement>> {
    let lib = Library::standard();
    let kinds = lib.len();
    proptest::collection::vec((0..kinds, 0..SIDE, 0..SIDE, 0..LAYERS, 0u8..2), 1..14).prop_map(
        move |raw| {
            let mut asm = Assembly::new(dims());
            let mut out = Vec::new();
            for (kind, x, y, z, ori) in raw {
                let p = Placement { kind, x, y, z, ori };
                if asm.place(&lib, p).is_ok() {
                    out.push(p);
                }
            }
            out
        },
    )
}

fn dims() -> Dims {
    Dims::new(SIDE, SIDE, LAYERS).unwrap()
}

fn assembly(ps: &[Placement]) -> Assembly {
    let lib = Library::standard();
    let mut asm = Assembly::new(dims());
    for p in ps {
        asm.place(&lib, *p).unwrap();
    }
    asm
}

/// `p` mirrored in x across the workspace.
fn mirror_x(p: &Placement, lib: &Library) -> Placement {
    let f = p.footprint(lib);
    Placement {
        x: SIDE - f.x1,
        ..*p
    }
}

proptest! {
    // A fixed seed: the gate sees the same 256 cases each run (a longer
    // search: `PROPTEST_CASES=100000`).
    #![proptest_config(ProptestConfig {
        rng_seed: proptest::test_runner::RngSeed::Fixed(20261215),
        failure_persistence: None,
        max_global_rejects: 1_000_000,
        ..ProptestConfig::with_cases(256)
    })]

    /// A brick set on the plate with nothing over it carries nothing and
    /// touches nothing that it could load or relieve: every other brick
    /// scores as before.
    #[test]
    fn a_free_brick_on_the_plate_changes_no_other_score(
        ps in structure(),
        (kind, x, y, ori) in (0usize..8, 0..SIDE, 0..SIDE, 0u8..2),
    ) {
        let lib = Library::standard();
        let p = Placement { kind: kind % lib.len(), x, y, z: 0, ori };
        let mut asm = assembly(&ps);
        let f = p.footprint(&lib);
        let covered = ps.iter().any(|q| {
            let g = q.footprint(&lib);
            q.z <= 1 && g.x0 < f.x1 && f.x0 < g.x1 && g.y0 < f.y1 && f.y0 < g.y1
        });
        prop_assume!(!covered && asm.place(&lib, p).is_ok());
        let analyzer = Analyzer::new();
        let before = analyzer.analyse(&assembly(&ps));
        let after = analyzer.analyse(&asm);
        for (i, b) in before.bricks.iter().enumerate() {
            let j = after.bricks.iter().position(|a| a == b).unwrap();
            prop_assert!(
                (before.scores[i] - after.scores[j]).abs() < 1e-9,
                "brick {b}: {} before, {} after", before.scores[i], after.scores[j]
            );
        }
    }

    /// The force model has no preferred side: a structure and its mirror
    /// image stand or fall together. (Only the verdict: the scores are the
    /// drags of the optimal vertex the simplex reaches, and where the
    /// optimum is not unique a mirror image may reach another one; a 2×4
    /// on one corner stud of a 1×1 scores 0.108 one way and 0.137 the
    /// other, and even the largest score differs: 0.0115 and 0.0268 for a
    /// 2×2 on a 1×1 at the workspace's edge. StableLego's reference scores
    /// are the reached vertex's too, so a canonical score, say the smallest
    /// largest drag on the optimal face, would part from them. The verdict
    /// is decided on the whole optimal face.)
    #[test]
    fn a_mirrored_structure_gets_the_same_verdict(ps in structure()) {
        let lib = Library::standard();
        let mirrored: Vec<Placement> = ps.iter().map(|p| mirror_x(p, &lib)).collect();
        let analyzer = Analyzer::new();
        let a = analyzer.analyse(&assembly(&ps));
        let b = analyzer.analyse(&assembly(&mirrored));
        prop_assert_eq!(a.stable(), b.stable(), "{:?} vs {:?}", a.scores, b.scores);
        prop_assert_eq!(a.passes(), b.passes(), "{:?} vs {:?}", a.scores, b.scores);
    }

    /// Every action the mask enumerates passes `check_step`, and taking any
    /// of them keeps the build inside the target (T) without overlap (C).
    #[test]
    fn every_valid_action_passes_the_step_check(ps in structure(), pick in 0usize..64) {
        let lib = Library::standard();
        let cells: Vec<_> = assembly(&ps).placements().iter()
            .flat_map(|p| p.footprint(&lib).cells().collect::<Vec<_>>())
            .collect();
        prop_assume!(!cells.is_empty());
        let shape = Shape::new("prop", dims(), &cells).unwrap();
        let mut state = BuildState::new(lib.clone(), shape, Inventory::unlimited(&lib), 64);
        let analyzer = Analyzer::new();
        let valid = mask::valid_actions(&mut state, Mask::Full, &analyzer);
        if valid.is_empty() {
            return Ok(());
        }
        let p = valid[pick % valid.len()];
        prop_assert!(mask::check_step(&mut state, &p, Mask::Full, &analyzer).is_ok());
        state.apply(p);
        for c in p.footprint(&lib).cells() {
            prop_assert!(state.target.voxels.contains(c));
        }
    }
}
