//! The exact analysis against second solutions of the same LP, on fresh
//! random structures: the cold path (every brick at once, one physical
//! basis) against the incremental path (brick by brick, warm-started), both
//! against Clarabel's interior-point optimum, and the simplex's own
//! optimality certificate (primal and dual feasibility recomputed from the
//! basis).

use super::reference;
use super::{Analyzer, Constants, ForceModel, Interrupt};
use crate::assembly::Assembly;
use crate::brick::Library;
use crate::grid::Dims;
use crate::placement::Placement;
use crate::rng::Rng;

/// A random structure of `n` bricks in a 10×10×12 workspace: each brick
/// dropped at a random spot onto whatever is below it (so most rest on
/// something, and overhangs, cantilevers and collapses arise by chance).
pub(crate) fn random_structure(lib: &Library, rng: &mut Rng, n: usize) -> Assembly {
    let dims = Dims::new(10, 10, 12).expect("valid dims");
    let mut asm = Assembly::new(dims);
    let mut height = [[0u32; 10]; 10];
    let mut tries = 0;
    while asm.len() < n && tries < 20 * n {
        tries += 1;
        let k = rng.below(lib.bricks.len());
        let kind = lib.kind(k);
        let ori = if kind.is_square() {
            0
        } else {
            rng.below(2) as u8
        };
        let (dx, dy) = kind.extent(ori);
        if dx > 10 || dy > 10 {
            continue;
        }
        let x = rng.below((10 - dx + 1) as usize) as u32;
        let y = rng.below((10 - dy + 1) as usize) as u32;
        let mut z = 0;
        for i in x..x + dx {
            for j in y..y + dy {
                z = z.max(height[i as usize][j as usize]);
            }
        }
        if z >= dims.z {
            continue;
        }
        if asm.place(lib, Placement::new(lib, k, x, y, z, ori)).is_ok() {
            for i in x..x + dx {
                for j in y..y + dy {
                    height[i as usize][j as usize] = z + 1;
                }
            }
        }
    }
    asm
}

/// Two other listing orders of `n` bricks: reversed (top-down for a
/// structure grown bottom-up) and shuffled.
pub(crate) fn orders(rng: &mut Rng, n: usize) -> [(&'static str, Vec<usize>); 2] {
    let mut shuffled: Vec<usize> = (0..n).collect();
    rng.shuffle(&mut shuffled);
    [("reversed", (0..n).rev().collect()), ("shuffled", shuffled)]
}

#[test]
fn random_structures_agree_with_second_solutions() {
    let lib = Library::standard();
    let k = Constants::default();
    let analyzer = Analyzer::new();
    let mut rng = Rng::new(20261214);
    let count = std::env::var("BRICKPLAN_CROSS_CHECK")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2000);
    // The previous (interior-point) analysis's verdicts, counted only on
    // request: a measurement for the record, not a property to hold.
    let previous = std::env::var_os("BRICKPLAN_CROSS_CHECK_PREVIOUS").is_some();
    let (mut collapsing, mut score_differences, mut before) = (0, 0, 0);
    let mut order_score_differences = 0;
    let mut failures = Vec::new();
    for case in 0..count {
        let n = 3 + rng.below(58);
        let asm = random_structure(&lib, &mut rng, n);
        // Cold: every brick at once.
        let mut cold_model = ForceModel::new(k, false);
        for b in 0..asm.len() {
            cold_model.push(b);
        }
        let cold = cold_model.analyse_all(&asm);
        // Incremental: brick by brick in placement order, each step warm.
        let mut inc_model = ForceModel::new(k, true);
        for b in 0..asm.len() {
            inc_model.push(b);
            inc_model.analyse_around(&asm, b);
        }
        let inc = inc_model.analyse_all(&asm);
        if case % 10 == 0 {
            assert_eq!(
                analyzer.analyse(&asm),
                cold,
                "case {case}: Analyzer::analyse is the cold path"
            );
        }
        // The same structure listed top-down (reversed) and shuffled: the
        // same verdict and the same optimum, whatever the order.
        for (name, order) in orders(&mut rng, asm.len()) {
            let other = asm.relisted(&order);
            let mut m = ForceModel::new(k, false);
            for b in 0..other.len() {
                m.push(b);
            }
            let a = m.analyse_all(&other);
            if a.passes() != cold.passes() || a.converged != cold.converged {
                failures.push(format!(
                    "case {case} ({} bricks) {name}: passes={} (max {:.6}), in placement order passes={} (max {:.6})",
                    asm.len(),
                    a.passes(),
                    a.max_score(),
                    cold.passes(),
                    cold.max_score()
                ));
            }
            let (oc, oo) = (cold_model.objective(), m.objective());
            if (oc - oo).abs() > 1e-9 * (1.0 + oc.abs()) {
                failures.push(format!(
                    "case {case} {name}: objective {oo:.12}, in placement order {oc:.12}"
                ));
            }
            if order
                .iter()
                .enumerate()
                .any(|(i, &b)| (a.scores[i] - cold.scores[b]).abs() > 1e-6)
            {
                order_score_differences += 1;
            }
        }
        if !(cold.converged && inc.converged) {
            failures.push(format!("case {case}: did not converge"));
            continue;
        }
        if cold.passes() != inc.passes() {
            failures.push(format!(
                "case {case} ({} bricks): cold passes={} (max {:.6}) incremental passes={} (max {:.6})",
                asm.len(),
                cold.passes(),
                cold.max_score(),
                inc.passes(),
                inc.max_score()
            ));
        }
        let (oc, oi) = (cold_model.objective(), inc_model.objective());
        if (oc - oi).abs() > 1e-9 * (1.0 + oc.abs()) {
            failures.push(format!(
                "case {case}: objective cold {oc:.12} incremental {oi:.12}"
            ));
        }
        match reference::optimum(&asm, &k) {
            Some(oref) if (oc - oref).abs() > 1e-6 * (1.0 + oref.abs()) => failures.push(format!(
                "case {case}: objective {oc:.12}, Clarabel's {oref:.12}"
            )),
            _ => {}
        }
        let (px, dd) = cold_model.certificate();
        if px > 1e-8 || dd < -1e-8 {
            failures.push(format!(
                "case {case}: certificate primal {px:.2e} dual {dd:.2e}"
            ));
        }
        if !cold.passes() {
            collapsing += 1;
        }
        if cold
            .scores
            .iter()
            .zip(&inc.scores)
            .any(|(a, b)| (a - b).abs() > 1e-6)
        {
            score_differences += 1;
        }
        if previous && reference::previous_analysis(&asm, &k).passes() != cold.passes() {
            before += 1;
        }
    }
    eprintln!(
        "cross-check: {count} structures, {collapsing} collapse; cold vs incremental: {} verdict \
         differences, scores differ (ties: another optimal vertex) in {score_differences}",
        failures.iter().filter(|f| f.contains("passes")).count()
    );
    eprintln!(
        "cross-check: reversed and shuffled orders whose scores differ (ties): {order_score_differences} of {}",
        2 * count
    );
    if previous {
        eprintln!("cross-check: verdicts of the previous analysis that differ: {before}");
    }
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
    assert!(
        collapsing > count / 20,
        "the generator should make some structures collapse"
    );
}

/// Random walks of pushes and pops on one undoable model — the search's
/// pattern: try a brick, take it back, try another, push the same one again
/// (the kept, already solved brick comes back), backtrack several steps —
/// agree at every step with a cold analysis of the same assembly.
#[test]
fn push_and_pop_walks_agree_with_cold_analyses() {
    let lib = Library::standard();
    let k = Constants::default();
    let analyzer = Analyzer::new();
    let mut rng = Rng::new(7);
    let (mut checked, mut interrupted) = (0, 0);
    for walk in 0..30 {
        // The bricks a walk may use, in an order that places each on
        // something (a random structure's own order).
        let pool = random_structure(&lib, &mut rng, 40);
        let mut asm = Assembly::new(pool.dims());
        let mut model = ForceModel::new(k, true);
        for _ in 0..120 {
            let r = rng.below(10);
            if r < 2 && !asm.is_empty() {
                // Backtrack one or several steps.
                for _ in 0..1 + rng.below(3) {
                    if asm.pop().is_some() {
                        model.pop();
                    }
                }
            } else if r < 4 && !asm.is_empty() {
                // A check: take the last brick back and push it again.
                let b = asm.pop().expect("not empty");
                model.pop();
                asm.place(&lib, b.placement).expect("its place is free");
                model.push(asm.len() - 1);
            } else if asm.len() < pool.len() {
                let p = pool.bricks()[asm.len()].placement;
                asm.place(&lib, p).expect("the pool's order fits");
                model.push(asm.len() - 1);
            }
            if asm.is_empty() {
                continue;
            }
            let b = asm.len() - 1;
            if rng.below(5) == 0 {
                // A time limit somewhere inside the simplex: no verdict, and
                // the walk goes on from wherever it stopped (sometimes with
                // a pop first, in the next step).
                let asks = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
                let limit = rng.below(4);
                let counter = asks.clone();
                model.set_interrupt(Interrupt::when(move || {
                    counter.fetch_add(1, std::sync::atomic::Ordering::Relaxed) >= limit
                }));
                let cut = model.analyse_around(&asm, b);
                model.set_interrupt(Interrupt::never());
                if cut.interrupted() {
                    interrupted += 1;
                    assert!(!cut.passes(), "walk {walk}: a cut analysis passes");
                    if rng.below(2) == 0 {
                        continue;
                    }
                }
            }
            let warm = model.analyse_around(&asm, b);
            let cold = analyzer.analyse_around(&asm, b);
            assert_eq!(warm.bricks, cold.bricks, "walk {walk}: components");
            assert_eq!(
                warm.passes(),
                cold.passes(),
                "walk {walk}, {} bricks: warm max {:.6}, cold max {:.6}",
                asm.len(),
                warm.max_score(),
                cold.max_score()
            );
            checked += 1;
        }
        let (px, dd) = model.certificate();
        assert!(
            px < 1e-8 && dd > -1e-8,
            "walk {walk}: certificate {px:.2e} {dd:.2e}"
        );
    }
    assert!(checked > 2000, "{checked} checked");
    assert!(interrupted > 100, "{interrupted} interrupted");
}
