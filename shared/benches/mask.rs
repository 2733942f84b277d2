//! Criterion benchmark of the full mask: enumerating every valid action of
//! one step (T, C, I, O on every candidate, S on the survivors) on the
//! 100-voxel `lamp` of the stablelego benchmark set, half built along its
//! witness plan (the paper: about 0.2 s per step); and, on the same state,
//! the cheap stage alone, with the dead-end rules MCTS and the lookahead run
//! per step, and `sealed_region` alone.

use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::{BuildState, DEFAULT_MAX_STEPS};
use brickplan_shared::format::plan::read_plan;
use brickplan_shared::format::{parse, shape::read_shape};
use brickplan_shared::mask::{
    cheap_actions, cheap_actions_or_dead_end, sealed_region, valid_actions, Mask,
};
use brickplan_shared::stability::Analyzer;
use criterion::{criterion_group, criterion_main, Criterion};

fn bench(c: &mut Criterion) {
    let root = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../assets/benchmarks/stablelego/"
    );
    let read = |f: &str| parse(&std::fs::read_to_string(format!("{root}{f}")).unwrap()).unwrap();
    let lib = Library::standard();
    let shape = read_shape(&read("lamp.json"), &lib).unwrap();
    assert_eq!(shape.voxels.len(), 100);
    let plan = read_plan(&read("lamp.plan.json"), &lib).unwrap();
    let mut state = BuildState::new(
        lib.clone(),
        shape,
        Inventory::paper(&lib),
        DEFAULT_MAX_STEPS,
    );
    for p in &plan.steps[..plan.steps.len() / 2] {
        state.apply(*p);
    }
    let analyzer = Analyzer::new();
    let n = valid_actions(&mut state, Mask::Full, &analyzer).len();
    assert!(n > 0);
    let mut g = c.benchmark_group("mask_enumeration");
    g.bench_function(format!("lamp_100_voxels_half_built_{n}_valid"), |b| {
        b.iter(|| valid_actions(&mut state, Mask::Full, &analyzer))
    });
    // What MCTS and the dead-end lookahead run per step: the cheap stage
    // with the dead-end rules, beside the cheap stage alone.
    let stage = Mask::Full.cheap_stage();
    assert!(cheap_actions_or_dead_end(&state, stage).is_ok());
    g.bench_function("lamp_half_built_cheap_stage", |b| {
        b.iter(|| cheap_actions(&state, stage))
    });
    g.bench_function("lamp_half_built_cheap_stage_or_dead_end", |b| {
        b.iter(|| cheap_actions_or_dead_end(&state, stage))
    });
    g.bench_function("lamp_half_built_sealed_region", |b| {
        b.iter(|| sealed_region(&state))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
