//! Criterion benchmark of the search planner (full mask) on every benchmark
//! shape of `assets/shapes/` and both StableLego reference objects
//! (`plan_full_mask`, the paper's inventory and step limit), and on the nine
//! models of `assets/benchmarks/large` (`plan_large`, the limits a plan of
//! that shape gets by default: an unlimited supply and enough steps). One
//! large model alone: `cargo bench -p brickplan-shared --bench planner -- plan_large/house`.

use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::{BuildState, DEFAULT_MAX_STEPS};
use brickplan_shared::format::{parse, shape::read_shape};
use brickplan_shared::limits;
use brickplan_shared::mask::Mask;
use brickplan_shared::plan::search::SearchPlanner;
use brickplan_shared::plan::{NodeBudget, Planner};
use criterion::{criterion_group, criterion_main, Criterion};

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/");

/// The shapes (not plans) of a folder, by name.
fn shapes_in(dir: &str) -> Vec<std::path::PathBuf> {
    let mut paths: Vec<std::path::PathBuf> = std::fs::read_dir(format!("{ROOT}{dir}"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy();
            n.ends_with(".json") && !n.ends_with(".plan.json")
        })
        .collect();
    paths.sort();
    paths
}

fn read_shapes(paths: Vec<std::path::PathBuf>) -> Vec<(String, brickplan_shared::grid::Shape)> {
    let lib = Library::standard();
    paths
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            let name = p.file_stem().unwrap().to_string_lossy().into_owned();
            (name, read_shape(&parse(&text).unwrap(), &lib).unwrap())
        })
        .collect()
}

fn shapes() -> Vec<(String, brickplan_shared::grid::Shape)> {
    let mut paths = shapes_in("shapes");
    paths.push(format!("{ROOT}reference/stablelego_object_3.shape.json").into());
    paths.push(format!("{ROOT}reference/stablelego_object_4.shape.json").into());
    read_shapes(paths)
}

fn bench(c: &mut Criterion) {
    let lib = Library::standard();
    let mut g = c.benchmark_group("plan_full_mask");
    for (name, shape) in shapes() {
        g.bench_function(&name, |b| {
            b.iter(|| {
                let state = BuildState::new(
                    lib.clone(),
                    shape.clone(),
                    Inventory::paper(&lib),
                    DEFAULT_MAX_STEPS,
                );
                let mut p = SearchPlanner::new(Mask::Full, 0);
                p.plan(state, &mut NodeBudget(1_000_000)).expect("plans")
            })
        });
    }
    g.finish();
    let mut g = c.benchmark_group("plan_large");
    g.sampling_mode(criterion::SamplingMode::Flat);
    for (name, shape) in read_shapes(shapes_in("benchmarks/large")) {
        g.bench_function(&name, |b| {
            b.iter(|| {
                let (inventory, max_steps) = limits::resolve(&shape, &lib, None, None);
                let state = BuildState::new(lib.clone(), shape.clone(), inventory, max_steps);
                let mut p = SearchPlanner::new(Mask::Full, 0);
                p.plan(state, &mut NodeBudget(10_000_000)).expect("plans")
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
