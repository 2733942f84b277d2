//! Instruction steps and the booklet on tiny shapes: the bytes pick a
//! workspace of at most 4×4×3, its voxels and a step size; the planner's plan
//! is grouped; the steps are the plan cut into runs of at most the step size,
//! each passes the order check again, the booklet (some bricks painted) has
//! one step element per step and counts every brick once in its parts, and
//! its PDF a page per booklet page.
#![no_main]
use brickplan_fuzz::{tiny_shape, Nodes};
use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::BuildState;
use brickplan_shared::instructions::booklet::{html, Booklet, Paper};
use brickplan_shared::instructions::pdf::pdf;
use brickplan_shared::instructions::picture::Palette;
use brickplan_shared::instructions::{group_steps, order_safe, StepSize};
use brickplan_shared::mask::Mask;
use brickplan_shared::plan::search::SearchPlanner;
use brickplan_shared::plan::Planner;
use brickplan_shared::stability::Analyzer;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let [a, b, c, bits @ ..] = data else { return };
    let Some(shape) = tiny_shape(*a, *b, bits) else {
        return;
    };
    let max = usize::from(c % 7) + 1;
    let size = StepSize {
        min: usize::from(c / 7) % max + 1,
        max,
    };
    let mask = [Mask::Full, Mask::Operable][usize::from(b / 3) % 2];
    let library = Library::standard();
    let start = BuildState::new(library.clone(), shape, Inventory::paper(&library), 60);
    let mut planner = SearchPlanner::new(mask, u64::from(*b));
    let Ok(outcome) = planner.plan(start.clone(), &mut Nodes(2000)) else {
        return;
    };
    let analyzer = Analyzer::new();
    let plan = &outcome.steps;
    let steps = group_steps(&start, plan, mask, size, &analyzer).expect("a checked plan groups");
    assert_eq!(steps.first().map(|s| s.start), Some(0));
    assert_eq!(steps.last().map(|s| s.end), Some(plan.len()));
    let mut state = start.clone();
    for s in &steps {
        assert!((1..=size.max).contains(&s.len()), "{s:?} for {size:?}");
        assert!(
            order_safe(&mut state, &plan[s.clone()], mask, &analyzer),
            "{s:?}"
        );
        for p in &plan[s.clone()] {
            state.apply(*p);
        }
    }
    let palette = if steps.len() % 2 == 0 {
        Palette::Kind
    } else {
        Palette::Lego
    };
    // Some bricks painted, from the bytes: each part of the parts list is a
    // kind in a colour.
    let catalogue = &brickplan_shared::colour::CATALOGUE;
    let colours: Vec<Option<u32>> = (0..plan.len())
        .map(|i| {
            let v = usize::from(bits.get(i).copied().unwrap_or(0));
            (v % 3 == 0).then(|| catalogue[v % catalogue.len()].ldraw)
        })
        .collect();
    let booklet = Booklet {
        title: "fuzz",
        library: &library,
        plan,
        colours: &colours,
        steps: &steps,
        mask,
        cut_at: None,
        paper: Paper::A4,
        palette,
    };
    let counted: usize = booklet.parts().iter().map(|p| p.1).sum();
    assert_eq!(counted, plan.len());
    let text = html(&booklet);
    assert_eq!(text.matches("class=\"step\"").count(), steps.len());
    let bytes = pdf(&booklet);
    let pages = booklet.pages().len();
    assert!(bytes.starts_with(b"%PDF-"));
    assert!(String::from_utf8_lossy(&bytes).contains(&format!("/Count {pages}")));
});
