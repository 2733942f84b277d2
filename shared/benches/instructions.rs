//! The instruction booklet of the large benchmark plans: grouping into steps
//! (every step checked in every order, `instructions::group_steps`) and the
//! booklet with its pictures, HTML and PDF, timed once each (they take seconds, so no
//! statistics):
//!
//! ```text
//! cargo bench -p brickplan-shared --bench instructions [-- NAME…]
//! ```

use std::time::Instant;

use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::BuildState;
use brickplan_shared::format::{parse, plan::read_plan, shape::read_shape};
use brickplan_shared::instructions::booklet::{html, Booklet, Paper};
use brickplan_shared::instructions::pdf::pdf;
use brickplan_shared::instructions::picture::Palette;
use brickplan_shared::instructions::{group_steps, StepSize};
use brickplan_shared::mask::Mask;
use brickplan_shared::stability::Analyzer;

fn main() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/benchmarks/large/");
    let asked: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let lib = Library::standard();
    println!(
        "{:<12} {:>6} {:>6} {:>9} {:>8} {:>8} {:>8} {:>8}",
        "plan", "bricks", "steps", "group s", "HTML s", "HTML MB", "PDF s", "PDF MB"
    );
    for name in ["pyramid", "house", "tower", "block"] {
        if !asked.is_empty() && !asked.iter().any(|a| a == name) {
            continue;
        }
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
        let t = Instant::now();
        let steps = group_steps(
            &start,
            &plan.steps,
            Mask::Full,
            StepSize::DEFAULT,
            &Analyzer::new(),
        )
        .unwrap();
        let group = t.elapsed().as_secs_f64();
        let b = Booklet {
            title: name,
            library: &lib,
            plan: &plan.steps,
            colours: &plan.colours,
            steps: &steps,
            mask: Mask::Full,
            cut_at: None,
            paper: Paper::A4,
            palette: Palette::Kind,
        };
        let t = Instant::now();
        let text = html(&b);
        let html_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let bytes = pdf(&b);
        let pdf_s = t.elapsed().as_secs_f64();
        println!(
            "{name:<12} {:>6} {:>6} {group:>9.2} {html_s:>8.2} {:>8.2} {pdf_s:>8.2} {:>8.2}",
            plan.steps.len(),
            steps.len(),
            text.len() as f64 / 1e6,
            bytes.len() as f64 / 1e6
        );
    }
}
