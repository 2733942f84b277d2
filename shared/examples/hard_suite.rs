//! A hardness benchmark for the planner: the voxels of the 120 random
//! structures of the stability conformance suite (grown with collision,
//! connection and operability only; 3–60 bricks, about half the voxels
//! overhanging) as targets, planned with the full mask, the paper's inventory
//! and 60 steps.
//!
//! `cargo run --release -p brickplan-shared --example hard_suite -- [SECONDS] [SEED] [POLICY.json]`
//! prints how many plan within SECONDS each (default 2), split by the suite's
//! verdict on the original structure, the median time of the successes and
//! the search nodes spent. With a generalist policy file, the suite runs a
//! second time with the policy ordering the search's candidates (the prior).

use std::time::{Duration, Instant};

use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::{BuildState, DEFAULT_MAX_STEPS};
use brickplan_shared::format::library::read_library;
use brickplan_shared::format::parse;
use brickplan_shared::format::plan::{read_plan, structure_assembly};
use brickplan_shared::format::policy::read_policy;
use brickplan_shared::grid::{Dims, Shape};
use brickplan_shared::learn::network::Policy;
use brickplan_shared::mask::{check_plan, Mask};
use brickplan_shared::plan::{search::SearchPlanner, Budget, Planner};
use brickplan_shared::stability::Analyzer;

struct Deadline(Instant);

impl Budget for Deadline {
    fn exhausted(&mut self) -> bool {
        Instant::now() >= self.0
    }

    fn interrupt(&self) -> brickplan_shared::stability::Interrupt {
        let deadline = self.0;
        brickplan_shared::stability::Interrupt::when(move || Instant::now() >= deadline)
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let secs: f64 = args.next().and_then(|v| v.parse().ok()).unwrap_or(2.0);
    let seed: u64 = args.next().and_then(|v| v.parse().ok()).unwrap_or(0);
    let prior = args.next().map(|path| {
        let text = std::fs::read_to_string(&path).expect("the policy file");
        match read_policy(&parse(&text).expect("policy JSON")).expect("a policy file") {
            (Policy::Generalist(net), _) => {
                std::sync::Arc::new(net) as std::sync::Arc<dyn brickplan_shared::plan::Prior>
            }
            _ => panic!("{path}: a generalist policy is needed as the prior"),
        }
    });
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/reference/");
    let read = |f: &str| parse(&std::fs::read_to_string(format!("{root}{f}")).unwrap()).unwrap();
    let suite_lib = read_library(&read("paper_lego_library.json"))
        .unwrap()
        .library;
    let lib = Library::standard();
    let doc = read("stability_conformance.json");
    let mut targets = Vec::new();
    for case in doc["cases"].as_array().unwrap() {
        let plan = read_plan(case, &suite_lib).unwrap();
        let asm = structure_assembly(&plan, &suite_lib).unwrap();
        let cells: Vec<_> = asm
            .bricks()
            .iter()
            .flat_map(|b| b.footprint.cells())
            .collect();
        let d = asm.dims();
        let dims = Dims::new(d.x, d.y, d.z).unwrap();
        let shape = Shape::new(case["name"].as_str().unwrap(), dims, &cells).unwrap();
        let state = BuildState::new(
            lib.clone(),
            shape,
            Inventory::paper(&lib),
            DEFAULT_MAX_STEPS,
        );
        targets.push((case["verdict"].as_str().unwrap().to_string(), state));
    }
    let mut runs = vec![("search", None)];
    if let Some(p) = prior {
        runs.push(("search + prior", Some(p)));
    }
    for (name, prior) in runs {
        println!("{name}:");
        let mut rows = Vec::new();
        let mut nodes = 0u64;
        for (verdict, state) in &targets {
            let mut planner = SearchPlanner::new(Mask::Full, seed);
            planner.prior = prior.clone();
            let t = Instant::now();
            let result = planner.plan(
                state.clone(),
                &mut Deadline(t + Duration::from_secs_f64(secs)),
            );
            let dt = t.elapsed().as_secs_f64();
            let ok = match &result {
                Ok(o) => {
                    nodes += o.nodes;
                    check_plan(state.clone(), &o.steps, Mask::Full, &Analyzer::new())
                        .fault
                        .is_none()
                }
                Err(_) => false,
            };
            rows.push((verdict.clone(), ok, dt));
        }
        for verdict in ["stable", "collapses", "depends on the optimum"] {
            let of: Vec<_> = rows.iter().filter(|r| r.0 == verdict).collect();
            let ok = of.iter().filter(|r| r.1).count();
            println!("{verdict:>24}: {ok}/{} planned", of.len());
        }
        let mut times: Vec<f64> = rows.iter().filter(|r| r.1).map(|r| r.2).collect();
        times.sort_by(f64::total_cmp);
        let ok = times.len();
        println!(
            "{:>24}: {ok}/{} planned within {secs} s each; median time of the successes {:.3} s; {nodes} nodes in the successes",
            "all",
            rows.len(),
            times.get(ok / 2).copied().unwrap_or(0.0)
        );
    }
}
