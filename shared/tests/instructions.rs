//! Instruction steps of the shipped witness plans: every step has 1 to 7
//! bricks (1 to 3 for young builders), the steps are the plan in its order,
//! and every step passes the plan's mask in every order a person may place
//! its bricks (`instructions::order_safe`, checked again step by step).

use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::BuildState;
use brickplan_shared::format::{parse, plan::read_plan, shape::read_shape};
use brickplan_shared::instructions::{group_steps, order_safe, StepSize};
use brickplan_shared::mask::Mask;
use brickplan_shared::stability::Analyzer;

#[test]
fn every_step_of_every_handmade_plan_is_safe_in_any_order() {
    let root = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../assets/benchmarks/handmade/"
    );
    let lib = Library::standard();
    let analyzer = Analyzer::new();
    let mut names: Vec<String> = std::fs::read_dir(root)
        .unwrap()
        .filter_map(|e| {
            let n = e.unwrap().file_name().into_string().unwrap();
            n.strip_suffix(".plan.json").map(str::to_string)
        })
        .collect();
    names.sort();
    assert!(names.len() >= 10, "{names:?}");
    let (mut bricks, mut grouped) = (0, 0);
    for name in &names {
        let read =
            |f: String| parse(&std::fs::read_to_string(format!("{root}{f}")).unwrap()).unwrap();
        let shape = read_shape(&read(format!("{name}.json")), &lib).unwrap();
        let plan = read_plan(&read(format!("{name}.plan.json")), &lib).unwrap();
        let start = BuildState::new(
            lib.clone(),
            shape,
            Inventory::unlimited(&lib),
            plan.steps.len(),
        );
        for size in [StepSize::DEFAULT, StepSize { min: 1, max: 3 }] {
            let steps = group_steps(&start, &plan.steps, Mask::Full, size, &analyzer).unwrap();
            // The plan, in order, cut into runs.
            assert_eq!(steps.first().map(|s| s.start), Some(0), "{name}");
            assert_eq!(
                steps.last().map(|s| s.end),
                Some(plan.steps.len()),
                "{name}"
            );
            assert!(steps.windows(2).all(|w| w[0].end == w[1].start), "{name}");
            let mut state = start.clone();
            for s in &steps {
                assert!((1..=size.max).contains(&s.len()), "{name}: {s:?}");
                assert!(
                    order_safe(&mut state, &plan.steps[s.clone()], Mask::Full, &analyzer),
                    "{name}: step {s:?}"
                );
                for p in &plan.steps[s.clone()] {
                    state.apply(*p);
                }
            }
            if size == StepSize::DEFAULT {
                bricks += plan.steps.len();
                grouped += steps.len();
            }
        }
    }
    // Grouping does group: fewer steps than bricks overall.
    assert!(grouped < bricks, "{grouped} steps for {bricks} bricks");
    eprintln!("{} plans: {bricks} bricks in {grouped} steps", names.len());
}
