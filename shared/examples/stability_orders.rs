//! The cold stability analysis of one structure in several listing orders:
//! as given, bottom-up (by layer), top-down and shuffled (seeded).
//!
//! `cargo run --release -p brickplan-shared --example stability_orders -- PLAN.json [LIBRARY.json] [REPEATS]`
//! prints per order the median time of REPEATS cold analyses (default 5),
//! the simplex pivots and factorisations of one, and the verdict and largest
//! score (which must not depend on the order). Then the warm walk of the
//! given order (each brick pushed and its component re-checked, as `check`
//! and the booklet do): the mean and largest re-check time and pivots.

use std::time::Instant;

use brickplan_shared::assembly::Assembly;
use brickplan_shared::brick::Library;
use brickplan_shared::format::library::read_library;
use brickplan_shared::format::parse;
use brickplan_shared::format::plan::{read_plan, structure_assembly};
use brickplan_shared::rng::Rng;
use brickplan_shared::stability::{Analyzer, ForceModel};

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args.next().expect("a plan document");
    let read = |f: &str| parse(&std::fs::read_to_string(f).expect("readable")).expect("JSON");
    let lib = match args.next().filter(|a| a != "-") {
        Some(l) => read_library(&read(&l)).expect("a library").library,
        None => Library::standard(),
    };
    let repeats: usize = args.next().and_then(|v| v.parse().ok()).unwrap_or(5);
    let plan = read_plan(&read(&path), &lib).expect("a plan");
    let mut orders: Vec<(String, Vec<usize>)> = Vec::new();
    let n = plan.steps.len();
    let given: Vec<usize> = (0..n).collect();
    let mut up = given.clone();
    up.sort_by_key(|&i| plan.steps[i].z);
    let mut down = given.clone();
    down.sort_by_key(|&i| std::cmp::Reverse(plan.steps[i].z));
    orders.push(("given".into(), given.clone()));
    orders.push(("bottom-up".into(), up));
    orders.push(("top-down".into(), down));
    orders.push(("reversed".into(), given.iter().rev().copied().collect()));
    for seed in 1..=3u64 {
        let mut s = given.clone();
        Rng::new(seed).shuffle(&mut s);
        orders.push((format!("shuffled {seed}"), s));
    }
    let analyzer = Analyzer::new();
    println!("{path}: {n} bricks");
    for (name, order) in orders {
        let mut p = plan.clone();
        p.steps = order.iter().map(|&i| plan.steps[i]).collect();
        let asm: Assembly = structure_assembly(&p, &lib).expect("no overlaps");
        let mut times = Vec::new();
        let mut verdict = (false, 0.0);
        for _ in 0..repeats.max(1) {
            let t = Instant::now();
            let a = analyzer.analyse(&asm);
            times.push(t.elapsed().as_secs_f64() * 1e3);
            verdict = (a.stable(), a.max_score());
        }
        times.sort_by(f64::total_cmp);
        let mut m = ForceModel::new(analyzer.constants, false);
        for b in 0..asm.len() {
            m.push(b);
        }
        m.analyse_all(&asm);
        println!(
            "{name:>12}: {:9.3} ms  pivots {:6}  factorisations {:4}  stable {}  max score {:.6}",
            times[times.len() / 2],
            m.pivots(),
            m.refactors(),
            verdict.0,
            verdict.1
        );
    }
    let asm = structure_assembly(&plan, &lib).expect("no overlaps");
    let mut m = ForceModel::new(analyzer.constants, true);
    let (mut total, mut worst, mut worst_pivots, mut worst_at) = (0.0, 0.0f64, 0u64, 0);
    let mut pivots = Vec::new();
    for b in 0..asm.len() {
        let before = m.pivots();
        let t = Instant::now();
        m.push(b);
        m.analyse_around(&asm, b);
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let p = m.pivots() - before;
        pivots.push(p);
        total += ms;
        worst = worst.max(ms);
        if p > worst_pivots {
            (worst_pivots, worst_at) = (p, b);
        }
    }
    pivots.sort_unstable();
    println!(
        "walk: {n} re-checks, {total:.1} ms ({:.3} ms each), slowest {worst:.2} ms; pivots median {} p90 {} max {worst_pivots} (brick {worst_at}); total {}",
        total / n.max(1) as f64,
        pivots[pivots.len() / 2],
        pivots[pivots.len() * 9 / 10],
        m.pivots()
    );
}
