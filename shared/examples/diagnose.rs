//! Why a plan fails: runs the search planner on a shape for SECONDS and prints
//! the deepest partial build's uncovered voxels with the rejection of every
//! placement covering each.
//!
//! `cargo run --release -p brickplan-shared --example diagnose -- SHAPE.json [SECONDS] [MASK]`

use std::time::{Duration, Instant};

use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::{State, DEFAULT_MAX_STEPS};
use brickplan_shared::format::parse;
use brickplan_shared::format::shape::read_shape;
use brickplan_shared::mask::{self, Mask};
use brickplan_shared::plan::{search::SearchPlanner, Budget, PlanError, Planner};
use brickplan_shared::stability::Analyzer;

struct Deadline(Instant);

impl Budget for Deadline {
    fn exhausted(&mut self) -> bool {
        Instant::now() >= self.0
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .expect("usage: diagnose SHAPE.json [SECONDS] [MASK]");
    let secs: f64 = args.next().and_then(|v| v.parse().ok()).unwrap_or(5.0);
    let mask: Mask = args
        .next()
        .map_or(Ok(Mask::Full), |m| m.parse())
        .expect("a mask name");
    let lib = Library::standard();
    let text = std::fs::read_to_string(&path).expect("readable shape");
    let shape = read_shape(&parse(&text).expect("json"), &lib).expect("shape");
    let state = State::new(
        lib.clone(),
        shape,
        Inventory::paper(&lib),
        DEFAULT_MAX_STEPS,
    );
    let mut planner = SearchPlanner::new(mask, 0);
    let deadline = Deadline(Instant::now() + Duration::from_secs_f64(secs));
    match planner.plan(state.clone(), &mut { deadline }) {
        Ok(o) => println!("planned: {} steps, {} nodes", o.steps.len(), o.nodes),
        Err(PlanError::TimeLimit {
            best_partial,
            nodes,
            ..
        }) => {
            println!("time limit after {nodes} nodes; deepest partial build:");
            let mut s = state;
            for p in &best_partial {
                println!(
                    "  {} at ({}, {}, {}) ori {}",
                    lib.kind(p.kind).name,
                    p.x,
                    p.y,
                    p.z,
                    p.ori
                );
                s.apply(*p);
            }
            let an = Analyzer::new();
            let cells: Vec<_> = s
                .target
                .voxels
                .iter()
                .filter(|c| !s.built.contains(*c))
                .collect();
            for c in cells {
                println!("uncovered {c:?}:");
                for p in mask::placements_covering(&s, c) {
                    let r = mask::check(&mut s, &p, mask, &an);
                    if let Err(r) = r {
                        if r.constraint() != "task" {
                            println!(
                                "    {} at ({}, {}, {}) ori {}: {r}",
                                lib.kind(p.kind).name,
                                p.x,
                                p.y,
                                p.z,
                                p.ori
                            );
                        }
                    } else {
                        println!(
                            "    {} at ({}, {}, {}) ori {}: valid",
                            lib.kind(p.kind).name,
                            p.x,
                            p.y,
                            p.z,
                            p.ori
                        );
                    }
                }
            }
        }
        Err(e) => println!("{e}"),
    }
}
