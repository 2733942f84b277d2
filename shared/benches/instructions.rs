//! The instruction booklet of the large benchmark plans: grouping into steps
//! (every step checked in every order, `instructions::group_steps`) and the
//! booklet with its pictures, HTML and PDF, timed once each (they take seconds, so no
//! statistics):
//!
//! ```text
//! cargo bench -p brickplan-shared --bench instructions [-- NAME…]
//! ```
//!
//! `-- pictures [NAME…]` times the step pictures alone: every brick its own
//! step, each drawn as the booklet draws it (`draw_step`, rastered 360
//! pixels wide, PNG-encoded), with no grouping before them.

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
    if asked.iter().any(|a| a == "pictures") {
        pictures(root, &asked, &lib);
        return;
    }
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

/// Every brick of each plan a step, its picture drawn, rastered and encoded.
fn pictures(root: &str, asked: &[String], lib: &Library) {
    use brickplan_shared::instructions::picture::draw_step;
    println!(
        "{:<12} {:>6} {:>9} {:>9} {:>9} {:>8}",
        "plan", "bricks", "draw s", "raster s", "PNG s", "PNG MB"
    );
    for name in ["pyramid", "house", "tower", "block"] {
        if asked.len() > 1 && !asked.iter().any(|a| a == name) {
            continue;
        }
        let text = std::fs::read_to_string(format!("{root}{name}.plan.json")).unwrap();
        let plan = read_plan(&parse(&text).unwrap(), lib).unwrap();
        let (mut draw, mut raster, mut png, mut bytes) = (0.0, 0.0, 0.0, 0usize);
        for i in 0..plan.steps.len() {
            let t = Instant::now();
            let pic = draw_step(&plan.steps[..=i], &[i], lib, Palette::Kind.into());
            draw += t.elapsed().as_secs_f64();
            let t = Instant::now();
            let img = pic.raster(360);
            raster += t.elapsed().as_secs_f64();
            let t = Instant::now();
            bytes += img.png().len();
            png += t.elapsed().as_secs_f64();
        }
        println!(
            "{name:<12} {:>6} {draw:>9.3} {raster:>9.3} {png:>9.3} {:>8.2}",
            plan.steps.len(),
            bytes as f64 / 1e6
        );
    }
}
