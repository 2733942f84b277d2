//! Criterion benchmarks of the stability analysis: StableLego's two dataset
//! objects (43 and 34 bricks, their own layouts), brickplan's 40-brick
//! witness plan of object 3's shape, and 300- and 1,004-brick prefixes of the
//! large set's witness plans (the solid block and the castle).
//!
//! - `cold`: one analysis from nothing (a fresh model, every brick, one solve);
//! - `cold, reversed` and `cold, shuffled`: the same structure listed the
//!   other way round (top-down for a plan built bottom-up) and in a seeded
//!   random order: the cold analysis must not depend on the listing (a
//!   structure from a file or a request comes in any order). The 204-brick
//!   pyramid top of `assets/reference/orders` is the case that found it.
//! - `recheck`: the mask's case, the model of every brick but the last
//!   already optimal, then the last brick added and its component analysed
//!   (the warm-started path every planner and `check` take);
//! - `walk`: the last 50 bricks (all of a shorter plan) added one after the
//!   other, each re-checked (divide by their number for the mean re-check);
//! - with `--features reference`, `previous`: the interior-point analysis this
//!   one replaced (Clarabel, the ties rule as a second LP), as the baseline.

use brickplan_shared::assembly::Assembly;
use brickplan_shared::brick::Library;
use brickplan_shared::format::library::read_library;
use brickplan_shared::format::parse;
use brickplan_shared::format::plan::{read_plan, structure_assembly};
use brickplan_shared::rng::Rng;
use brickplan_shared::stability::{Analyzer, ForceModel};
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};

fn read(path: &str) -> serde_json::Value {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/");
    parse(&std::fs::read_to_string(format!("{root}{path}")).unwrap()).unwrap()
}

/// A StableLego dataset object as its own library describes it.
fn object(n: u32) -> Assembly {
    let lib = read_library(&read("reference/stablelego_lego_library.json"))
        .unwrap()
        .library;
    let plan = read_plan(
        &read(&format!("reference/stablelego_object_{n}.layout.json")),
        &lib,
    )
    .unwrap();
    structure_assembly(&plan, &lib).unwrap()
}

/// The first `bricks` steps of a large-set witness plan.
fn prefix(name: &str, bricks: usize) -> Assembly {
    witness(&format!("large/{name}"), bricks)
}

/// The first `bricks` steps of a benchmark shape's witness plan.
fn witness(name: &str, bricks: usize) -> Assembly {
    let lib = Library::standard();
    let mut plan = read_plan(&read(&format!("benchmarks/{name}.plan.json")), &lib).unwrap();
    assert!(
        plan.steps.len() >= bricks,
        "{name} has {} steps",
        plan.steps.len()
    );
    plan.steps.truncate(bricks);
    structure_assembly(&plan, &lib).unwrap()
}

/// The pyramid top of `assets/reference/orders` (204 2×4 bricks, bottom-up).
fn pyramid_top() -> Assembly {
    let lib = Library::standard();
    let plan = read_plan(&read("reference/orders/top8_fwd.plan.json"), &lib).unwrap();
    structure_assembly(&plan, &lib).unwrap()
}

/// An undoable model of the assembly's first `n` bricks, optimal.
fn model_of(asm: &Assembly, n: usize) -> ForceModel {
    let mut m = ForceModel::new(Analyzer::new().constants, true);
    for b in 0..n {
        m.push(b);
    }
    if n > 0 {
        m.analyse_around(asm, n - 1);
    }
    m
}

fn bench(c: &mut Criterion) {
    let analyzer = Analyzer::new();
    orders(c, &analyzer);
    let cases = [
        ("object_3".to_string(), object(3)),
        ("object_4".to_string(), object(4)),
        // object_3's shape as brickplan builds it (the layout's own order
        // is no build order: its prefixes collapse and its last brick joins
        // two parts).
        (
            "stablelego/object_3 plan".to_string(),
            witness("stablelego/object_3", 40),
        ),
        ("block[..300]".to_string(), prefix("block", 300)),
        ("castle[..1004]".to_string(), prefix("castle", 1004)),
    ];
    for (name, asm) in &cases {
        let n = asm.len();
        let mut g = c.benchmark_group(format!("{name} ({n} bricks)"));
        g.bench_function("cold", |b| {
            b.iter(|| analyzer.analyse(std::hint::black_box(asm)))
        });
        let before_last = model_of(asm, n - 1);
        g.bench_function("recheck", |b| {
            b.iter_batched(
                || before_last.clone(),
                |mut m| {
                    m.push(n - 1);
                    let a = m.analyse_around(asm, n - 1);
                    (m, a)
                },
                BatchSize::LargeInput,
            )
        });
        if !name.starts_with("object_") {
            let w = n.min(50);
            let before_walk = model_of(asm, n - w);
            g.bench_function(format!("walk ({w} rechecks)"), |b| {
                b.iter_batched(
                    || before_walk.clone(),
                    |mut m| {
                        let mut stable = 0;
                        for k in n - w..n {
                            m.push(k);
                            stable += usize::from(m.analyse_around(asm, k).passes());
                        }
                        (m, stable)
                    },
                    BatchSize::LargeInput,
                )
            });
        }
        #[cfg(feature = "reference")]
        g.bench_function("previous (cold)", |b| {
            b.iter(|| {
                brickplan_shared::stability::reference::previous_analysis(
                    std::hint::black_box(asm),
                    &analyzer.constants,
                )
            })
        });
        g.finish();
    }
}

/// The cold analysis of one structure in three listing orders.
fn orders(c: &mut Criterion, analyzer: &Analyzer) {
    let cases = [
        ("object_3", object(3)),
        ("pyramid top", pyramid_top()),
        ("block[..200]", prefix("block", 200)),
    ];
    for (name, asm) in &cases {
        let n = asm.len();
        let mut shuffled: Vec<usize> = (0..n).collect();
        Rng::new(7).shuffle(&mut shuffled);
        let reversed: Vec<usize> = (0..n).rev().collect();
        let listings = [
            ("as listed", asm.clone()),
            ("reversed", asm.relisted(&reversed)),
            ("shuffled", asm.relisted(&shuffled)),
        ];
        let mut g = c.benchmark_group(format!("{name} ({n} bricks), cold"));
        for (order, a) in &listings {
            g.bench_function(*order, |b| {
                b.iter(|| analyzer.analyse(std::hint::black_box(a)))
            });
        }
        g.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
