//! Criterion benchmarks of the stability analysis on StableLego's two dataset
//! objects (43 and 34 bricks), the whole analysis and the S-mask case (the
//! component around the last brick).

use brickplan_shared::brick::Library;
use brickplan_shared::format::library::read_library;
use brickplan_shared::format::parse;
use brickplan_shared::format::plan::{read_plan, structure_assembly};
use brickplan_shared::stability::Analyzer;
use criterion::{criterion_group, criterion_main, Criterion};

fn load(n: u32) -> (Library, brickplan_shared::assembly::Assembly) {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/reference/");
    let read = |f: &str| parse(&std::fs::read_to_string(format!("{root}{f}")).unwrap()).unwrap();
    let lib = read_library(&read("stablelego_lego_library.json"))
        .unwrap()
        .library;
    let plan = read_plan(&read(&format!("stablelego_object_{n}.layout.json")), &lib).unwrap();
    let asm = structure_assembly(&plan, &lib).unwrap();
    (lib, asm)
}

fn bench(c: &mut Criterion) {
    let analyzer = Analyzer::new();
    for n in [3, 4] {
        let (_lib, asm) = load(n);
        let bricks = asm.len();
        c.bench_function(&format!("analyse object_{n} ({bricks} bricks)"), |b| {
            b.iter(|| analyzer.analyse(std::hint::black_box(&asm)))
        });
        c.bench_function(&format!("analyse_around last brick object_{n}"), |b| {
            b.iter(|| analyzer.analyse_around(std::hint::black_box(&asm), bricks - 1))
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench
}
criterion_main!(benches);
