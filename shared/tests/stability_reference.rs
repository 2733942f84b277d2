//! The stability analysis against StableLego's reference data in `assets/reference/`.

use brickplan_shared::brick::Library;
use brickplan_shared::format::library::read_library;
use brickplan_shared::format::parse;
use brickplan_shared::format::plan::Plan;
use brickplan_shared::format::plan::{read_plan, structure_assembly};
use brickplan_shared::rng::Rng;
use brickplan_shared::stability::{Analyzer, ForceModel};
use serde_json::Value;

/// The orders a structure is analysed in: as listed, reversed, shuffled.
fn orders(rng: &mut Rng, n: usize) -> [(&'static str, Vec<usize>); 3] {
    let mut shuffled: Vec<usize> = (0..n).collect();
    rng.shuffle(&mut shuffled);
    [
        ("as listed", (0..n).collect()),
        ("reversed", (0..n).rev().collect()),
        ("shuffled", shuffled),
    ]
}

/// `plan`'s bricks in `order` (`order[i]` is the step listed `i`-th).
fn relisted(plan: &Plan, order: &[usize]) -> Plan {
    let mut p = plan.clone();
    p.steps = order.iter().map(|&i| plan.steps[i]).collect();
    if !plan.colours.is_empty() {
        p.colours = order.iter().map(|&i| plan.colours[i]).collect();
    }
    p
}

fn asset(path: &str) -> Value {
    let full = format!("{}/../assets/{path}", env!("CARGO_MANIFEST_DIR"));
    parse(&std::fs::read_to_string(&full).unwrap_or_else(|e| panic!("{full}: {e}"))).unwrap()
}

fn stablelego_library() -> Library {
    read_library(&asset("reference/stablelego_lego_library.json"))
        .unwrap()
        .library
}

#[test]
fn golden_micro_cases_within_1e4() {
    let lib = stablelego_library();
    let doc = asset("reference/stablelego_golden_micro_cases.json");
    let cases = doc["cases"].as_object().unwrap();
    assert_eq!(cases.len(), 16);
    let analyzer = Analyzer::new();
    let mut failures = Vec::new();
    let mut worst: f64 = 0.0;
    for (name, case) in cases {
        let plan = read_plan(&case["structure"], &lib).unwrap();
        let asm = structure_assembly(&plan, &lib).unwrap();
        let a = analyzer.analyse(&asm);
        assert!(a.converged, "{name}: not converged");
        let want = case["per_brick_score"].as_object().unwrap();
        let mut keys: Vec<u32> = want.keys().map(|k| k.parse().unwrap()).collect();
        keys.sort();
        for (i, k) in keys.iter().enumerate() {
            let w = want[&k.to_string()].as_f64().unwrap();
            let got = a.scores[i];
            worst = worst.max((got - w).abs());
            if (got - w).abs() > 1e-4 {
                failures.push(format!("{name} brick {k}: got {got:.6}, want {w:.6}"));
            }
        }
    }
    eprintln!("golden: largest difference {worst:.2e}");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn conformance_suite_scores_in_range_and_verdicts_agree() {
    let lib = read_library(&asset("reference/paper_lego_library.json"))
        .unwrap()
        .library;
    let doc = asset("reference/stability_conformance.json");
    let cases = doc["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 120);
    let analyzer = Analyzer::new();
    let mut failures = Vec::new();
    let mut worst: f64 = 0.0;
    let mut rng = Rng::new(32);
    for case in cases {
        let plan = read_plan(case, &lib).unwrap();
        // The listing order must not matter: the suite's own order (grown
        // bottom-up), reversed (top-down) and shuffled.
        for (order_name, order) in orders(&mut rng, plan.steps.len()) {
            let name = format!("{} ({order_name})", case["name"].as_str().unwrap());
            let asm = structure_assembly(&relisted(&plan, &order), &lib).unwrap();
            let a = analyzer.analyse(&asm);
            assert!(a.converged, "{name}: not converged");
            let verdict = case["verdict"].as_str().unwrap();
            // brickplan's ties rule: stable when some optimal distribution passes.
            // The suite's one "depends on the optimum" case (random_101) has two
            // bricks whose ranges reach 0 one at a time, but no optimum, nor any
            // distribution within 0.1% of the optimum, balances both at once: the
            // ties rule's second LP keeps a torque residual of about 1e-4 N·m. It
            // collapses under every optimum.
            let want_pass = verdict == "stable";
            if a.passes() != want_pass {
                failures.push(format!(
                    "{name}: verdict {verdict}, got passes={} (max {:.6})",
                    a.passes(),
                    a.max_score()
                ));
            }
            for (i, r) in case["score_range_over_optima"]
                .as_array()
                .unwrap()
                .iter()
                .enumerate()
            {
                let (lo, hi) = (r[0].as_f64().unwrap(), r[1].as_f64().unwrap());
                // Brick i of the suite is listed at `at` in this order.
                let at = order.iter().position(|&b| b == i).unwrap();
                let s = a.scores[at];
                let off = (lo - s).max(s - hi).max(0.0);
                worst = worst.max(off);
                if off > 1e-4 {
                    failures.push(format!("{name} brick {i}: {s:.6} outside [{lo}, {hi}]"));
                }
            }
        }
    }
    eprintln!("conformance: largest distance outside a range {worst:.2e}");
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// The dataset's reference scores put 0 on bricks that sit on the base plate
/// (a convention of its files); every other brick is compared.
fn object_agreement(n: u32) -> (usize, usize, f64, Vec<String>) {
    let lib = stablelego_library();
    let layout = read_plan(
        &asset(&format!("reference/stablelego_object_{n}.layout.json")),
        &lib,
    )
    .unwrap();
    let scores = asset(&format!("reference/stablelego_object_{n}.scores.json"));
    let want: Vec<f64> = scores["per_brick_score"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let asm = structure_assembly(&layout, &lib).unwrap();
    let a = Analyzer::new().analyse(&asm);
    assert!(a.converged);
    let (mut compared, mut agree, mut worst, mut off) = (0, 0, 0.0f64, Vec::new());
    for (i, p) in layout.steps.iter().enumerate() {
        if p.z == 0 {
            continue;
        }
        compared += 1;
        let d = (a.scores[i] - want[i]).abs();
        worst = worst.max(d);
        if d <= 1e-4 {
            agree += 1;
        } else {
            off.push(format!("brick {i}: {:.6} vs {:.6}", a.scores[i], want[i]));
        }
    }
    (compared, agree, worst, off)
}

#[test]
fn object_3_agrees_with_the_dataset() {
    let (compared, agree, worst, off) = object_agreement(3);
    eprintln!("object 3: {agree}/{compared} above-plate bricks within 1e-4 (largest difference {worst:.2e}); {off:?}");
    assert_eq!(agree, compared, "{off:?}");
}

#[test]
fn object_4_agrees_with_the_dataset() {
    let (compared, agree, worst, off) = object_agreement(4);
    eprintln!("object 4: {agree}/{compared} above-plate bricks within 1e-4 (largest difference {worst:.2e}); {off:?}");
    // Bricks 6 and 7 share a drag that any split between them balances
    // equally (one of the dataset's tied scores): each may differ, their sum may not.
    assert!(
        off.iter()
            .all(|o| o.starts_with("brick 6:") || o.starts_with("brick 7:")),
        "{off:?}"
    );
    let lib = stablelego_library();
    let layout = read_plan(&asset("reference/stablelego_object_4.layout.json"), &lib).unwrap();
    let a = Analyzer::new().analyse(&structure_assembly(&layout, &lib).unwrap());
    let want = asset("reference/stablelego_object_4.scores.json");
    let w = |i: usize| want["per_brick_score"][i].as_f64().unwrap();
    assert!((a.scores[6] + a.scores[7] - w(6) - w(7)).abs() < 1e-4);
}

#[test]
fn cantilever_suite_verdicts_agree() {
    let lib = read_library(&asset("reference/paper_lego_library.json"))
        .unwrap()
        .library;
    let doc = asset("reference/cantilever_suite.json");
    let cases = doc["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 400);
    let analyzer = Analyzer::new();
    let mut failures = Vec::new();
    let mut rng = Rng::new(400);
    for case in cases {
        let plan = read_plan(case, &lib).unwrap();
        for (order_name, order) in orders(&mut rng, plan.steps.len()) {
            let name = format!("{} ({order_name})", case["name"].as_str().unwrap());
            let asm = structure_assembly(&relisted(&plan, &order), &lib).unwrap();
            let a = analyzer.analyse(&asm);
            let want_pass = case["verdict"].as_str().unwrap() == "stable";
            if a.passes() != want_pass {
                failures.push(format!(
                    "{name}: want {}, got max {:.6} ties {}",
                    case["verdict"],
                    a.max_score(),
                    a.ties_broken
                ));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// The structure a ties rule must not pass: StableLego's exact optimum keeps
/// a torque residual about x of 8.26e-5 N·m on the 2×4 held by one corner
/// stud, and the best balanced distribution costs about 1% more, so it is
/// not a tie. (The previous analysis's second LP left the optimal face by
/// Clarabel's tolerance and reported it stable.)
#[test]
fn a_costlier_balanced_distribution_is_not_a_tie() {
    let lib = read_library(&asset("reference/paper_lego_library.json"))
        .unwrap()
        .library;
    let doc = asset("reference/ties_not_a_tie.json");
    let plan = read_plan(&doc, &lib).unwrap();
    let asm = structure_assembly(&plan, &lib).unwrap();
    let a = Analyzer::new().analyse(&asm);
    assert!(a.converged);
    assert!(!a.passes() && !a.stable(), "scores {:?}", a.scores);
    assert!(!a.ties_broken);
    let failing = doc["failing_brick"].as_u64().unwrap() as usize - 1;
    assert_eq!(a.weakest().map(|w| w.0), Some(failing));
    match a.failure_of(failing) {
        Some(brickplan_shared::stability::Failure::Unbalanced { residual, equation }) => {
            let want = doc["residual"]["value_Nm"].as_f64().unwrap().abs();
            assert_eq!(equation, doc["residual"]["equation"].as_str().unwrap());
            assert!(
                (residual - want).abs() < 1e-8,
                "residual {residual:e}, want {want:e}"
            );
        }
        other => panic!("expected a torque residual, got {other:?}"),
    }
}

/// The top ten layers of a public LDraw pyramid (204 bricks), listed
/// bottom-up and top-down: the physical start of a cold analysis is built
/// from every brick's own supports whichever brick of a connection is listed
/// first, so both orders start from the same basis (before, the top-down
/// listing began from residuals and took 176,914 pivots where bottom-up took
/// none). Pivots, not time, are compared: they are deterministic.
#[test]
fn a_structure_listed_top_down_costs_what_it_costs_bottom_up() {
    let lib = Library::standard();
    let mut pivots = Vec::new();
    let mut scores = Vec::new();
    for file in ["top8_fwd", "top8_rev"] {
        let plan = read_plan(&asset(&format!("reference/orders/{file}.plan.json")), &lib).unwrap();
        assert_eq!(plan.steps.len(), 204);
        let asm = structure_assembly(&plan, &lib).unwrap();
        let mut m = ForceModel::new(Analyzer::new().constants, false);
        for b in 0..asm.len() {
            m.push(b);
        }
        let a = m.analyse_all(&asm);
        assert!(a.converged && a.passes(), "{file}: max {}", a.max_score());
        let mut by_place: Vec<_> = plan.steps.iter().zip(&a.scores).collect();
        by_place.sort_by_key(|(p, _)| **p);
        scores.push(by_place.iter().map(|(_, &s)| s).collect::<Vec<f64>>());
        pivots.push(m.pivots());
    }
    assert_eq!(scores[0], scores[1]);
    assert!(
        pivots[1] <= 3 * pivots[0] + 50,
        "top-down {} pivots, bottom-up {}",
        pivots[1],
        pivots[0]
    );
}
