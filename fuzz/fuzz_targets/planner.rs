//! The planner on tiny shapes: the bytes pick a workspace of at most
//! 4×4×3 and its voxels; the search runs with a node budget; whatever plan
//! it returns passes `check_plan` under the mask it planned with.
#![no_main]
use brickplan_fuzz::{tiny_shape, Nodes};
use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::BuildState;
use brickplan_shared::mask::{check_plan, Mask};
use brickplan_shared::plan::search::SearchPlanner;
use brickplan_shared::plan::Planner;
use brickplan_shared::stability::Analyzer;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let [a, b, bits @ ..] = data else { return };
    let Some(shape) = tiny_shape(*a, *b, bits) else {
        return;
    };
    let mask = Mask::ALL[usize::from(b / 3) % Mask::ALL.len()];
    let library = Library::standard();
    let state = BuildState::new(library.clone(), shape, Inventory::paper(&library), 60);
    let mut planner = SearchPlanner::new(mask, u64::from(*b));
    if let Ok(outcome) = planner.plan(state.clone(), &mut Nodes(2000)) {
        let report = check_plan(state, &outcome.steps, mask, &Analyzer::new());
        assert!(report.fault.is_none(), "{:?}", report.fault);
    }
});
