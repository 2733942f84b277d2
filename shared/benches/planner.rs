//! Criterion benchmark of the search planner (full mask) on every benchmark
//! shape of `assets/shapes/` and both StableLego reference objects.

use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::{State, DEFAULT_MAX_STEPS};
use brickplan_shared::format::{parse, shape::read_shape};
use brickplan_shared::mask::Mask;
use brickplan_shared::plan::search::SearchPlanner;
use brickplan_shared::plan::{NodeBudget, Planner};
use criterion::{criterion_group, criterion_main, Criterion};

fn shapes() -> Vec<(String, brickplan_shared::grid::Shape)> {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/");
    let lib = Library::standard();
    let mut paths: Vec<std::path::PathBuf> = std::fs::read_dir(format!("{root}shapes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    paths.sort();
    paths.push(format!("{root}reference/stablelego_object_3.shape.json").into());
    paths.push(format!("{root}reference/stablelego_object_4.shape.json").into());
    paths
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            let name = p.file_stem().unwrap().to_string_lossy().into_owned();
            (name, read_shape(&parse(&text).unwrap(), &lib).unwrap())
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let lib = Library::standard();
    let mut g = c.benchmark_group("plan_full_mask");
    for (name, shape) in shapes() {
        g.bench_function(&name, |b| {
            b.iter(|| {
                let state = State::new(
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
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
