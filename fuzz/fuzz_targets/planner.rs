//! The planner on tiny shapes: the bytes pick a workspace of at most
//! 4×4×3 and its voxels; the search runs with a node budget; whatever plan
//! it returns passes `check_plan` under the mask it planned with.
#![no_main]
use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::BuildState;
use brickplan_shared::grid::{Dims, Shape};
use brickplan_shared::mask::{check_plan, Mask};
use brickplan_shared::plan::search::SearchPlanner;
use brickplan_shared::plan::{Budget, Planner};
use brickplan_shared::stability::Analyzer;
use libfuzzer_sys::fuzz_target;

struct Nodes(u32);

impl Budget for Nodes {
    fn exhausted(&mut self) -> bool {
        self.0 = self.0.saturating_sub(1);
        self.0 == 0
    }
}

fuzz_target!(|data: &[u8]| {
    let [a, b, bits @ ..] = data else { return };
    let (x, y, z) = (
        u32::from(a % 4) + 1,
        u32::from(a / 4 % 4) + 1,
        u32::from(b % 3) + 1,
    );
    let Ok(dims) = Dims::new(x, y, z) else { return };
    let mut cells = Vec::new();
    for (i, c) in (0..x * y * z)
        .map(|i| [i % x, i / x % y, i / (x * y)])
        .enumerate()
    {
        if bits.get(i / 8).is_some_and(|byte| byte >> (i % 8) & 1 == 1) {
            cells.push(c);
        }
    }
    if cells.is_empty() {
        return;
    }
    let mask = Mask::ALL[usize::from(b / 3) % Mask::ALL.len()];
    let library = Library::standard();
    let Ok(shape) = Shape::new("fuzz", dims, &cells) else {
        return;
    };
    let state = BuildState::new(library.clone(), shape, Inventory::paper(&library), 60);
    let mut planner = SearchPlanner::new(mask, u64::from(*b));
    if let Ok(outcome) = planner.plan(state.clone(), &mut Nodes(2000)) {
        let report = check_plan(state, &outcome.steps, mask, &Analyzer::new());
        assert!(report.fault.is_none(), "{:?}", report.fault);
    }
});
