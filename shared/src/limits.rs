//! The step limit and the inventory a plan gets when the user names none,
//! decided here for every edge (CLI, API, page, eval).
//!
//! A shape is **at the paper's scale** when the paper's inventory and step
//! limit could cover it at all: the paper's bricks hold at least as many studs
//! as the shape has voxels, and its largest bricks would need at most 60
//! steps. Every shape of the paper's benchmark sets is. Such a shape gets the
//! paper's defaults (60 steps, the paper's counts), so the paper's regime is
//! reproduced unchanged. A larger shape gets one step per voxel (no plan can
//! need more: every step covers at least one voxel) and an unlimited supply of
//! every brick; an explicit limit or inventory is always honoured, and a plan
//! that runs into one says which and how to raise it.

use crate::brick::{Inventory, Library};
use crate::grid::Shape;

/// The paper's step limit.
pub const PAPER_MAX_STEPS: usize = 60;

/// Largest side of a workspace the solvers take (a plan, a mask, a check,
/// a generated shape; the page's sculpting workspace too).
pub const SOLVE_SIDE: u32 = 64;

/// Largest step limit (`max_steps`) a plan request may ask for.
pub const PLAN_STEPS_MAX: usize = 10_000;

/// Seconds a plan may take when the request names no limit.
pub const DEFAULT_LIMIT_S: f64 = 10.0;

/// Longest synchronous solve (the server answers while the client waits),
/// seconds.
pub const SYNC_LIMIT_S: f64 = 60.0;

/// Longest solve run as a job (the server's asynchronous plans, the page's
/// planner in its worker), seconds.
pub const ASYNC_LIMIT_S: f64 = 600.0;

/// Environment steps a training run takes when none are named (`brickplan
/// train`, `eval`'s per-shape training, `POST /api/v1/jobs`).
pub const TRAIN_STEPS_DEFAULT: u64 = 200_000;

/// Most environment steps a training job may ask for (`POST
/// /api/v1/jobs`, the page's training form).
pub const TRAIN_STEPS_MAX: u64 = 2_000_000;

/// Most bricks one stability analysis takes (`brickplan stability`, and
/// the API's lower `STEPS_MAX`): an easy 8,192-brick wall solves in about
/// 4.4 s and 0.45 GB, and the cost grows faster than the count.
pub const STRUCTURE_BRICKS_MAX: usize = 8192;

/// Most part references an LDraw import walks (every type-1 line, once
/// per time its sub-model is placed): a model that nests sub-models many
/// times over is refused before it costs unbounded time.
pub const LDRAW_LINES_MAX: usize = 1_000_000;

/// Seconds a planner that gave up may spend explaining why
/// ([`crate::plan::explain::why_no_plan`]): its analyses are interrupted
/// then, so an answer comes within its time limit and this.
pub const EXPLAIN_SECONDS: f64 = 0.5;

/// Seconds the API's building instructions may spend grouping a stored
/// plan's bricks into steps (each step checked in every order); past
/// them, every brick left is a step of its own
/// ([`crate::instructions::group_steps_within`]).
pub const INSTRUCTIONS_SECONDS: f64 = 30.0;

/// A lower bound on the steps that cover `cells` voxels with `inventory`:
/// the largest bricks first, as if every stud could be used. `usize::MAX`
/// when the inventory holds fewer studs than that.
pub fn steps_lower_bound(library: &Library, inventory: &Inventory, cells: usize) -> usize {
    let mut areas: Vec<(u32, u32)> = library
        .bricks
        .iter()
        .enumerate()
        .map(|(k, b)| (b.studs(), inventory.count(k)))
        .filter(|a| a.1 > 0)
        .collect();
    areas.sort_unstable_by_key(|a| std::cmp::Reverse(a.0));
    let (mut left, mut n) = (cells as u64, 0usize);
    for (area, count) in areas {
        if left == 0 {
            break;
        }
        let take = left.div_ceil(u64::from(area)).min(u64::from(count));
        n += take as usize;
        left = left.saturating_sub(take * u64::from(area));
    }
    if left > 0 {
        usize::MAX
    } else {
        n
    }
}

/// Whether the paper's inventory and step limit could cover `shape` at all.
pub fn at_paper_scale(shape: &Shape, library: &Library) -> bool {
    steps_lower_bound(library, &Inventory::paper(library), shape.voxels.len()) <= PAPER_MAX_STEPS
}

/// The step limit for `shape` when none is given: the paper's 60 at the
/// paper's scale, else one step per voxel.
pub fn default_max_steps(shape: &Shape, library: &Library) -> usize {
    if at_paper_scale(shape, library) {
        PAPER_MAX_STEPS
    } else {
        shape.voxels.len().max(PAPER_MAX_STEPS)
    }
}

/// Seconds an evaluation gives each shape and row at the paper's scale.
pub const PAPER_EVAL_SECONDS: f64 = 10.0;

/// Seconds an evaluation gives each shape and row beyond the paper's scale
/// (the large set's slowest model plans in about 15 s on 2 cores).
pub const LARGE_EVAL_SECONDS: f64 = 60.0;

/// An evaluation's time limit for `shape` when none is given.
pub fn default_eval_seconds(shape: &Shape, library: &Library) -> f64 {
    if at_paper_scale(shape, library) {
        PAPER_EVAL_SECONDS
    } else {
        LARGE_EVAL_SECONDS
    }
}

/// The inventory for `shape` when none is given: the paper's counts at the
/// paper's scale, else an unlimited supply.
pub fn default_inventory(shape: &Shape, library: &Library) -> Inventory {
    if at_paper_scale(shape, library) {
        Inventory::paper(library)
    } else {
        Inventory::unlimited(library)
    }
}

/// The inventory and step limit of a plan for `shape`: the ones given, or
/// the defaults above.
pub fn resolve(
    shape: &Shape,
    library: &Library,
    inventory: Option<Inventory>,
    max_steps: Option<usize>,
) -> (Inventory, usize) {
    (
        inventory.unwrap_or_else(|| default_inventory(shape, library)),
        max_steps.unwrap_or_else(|| default_max_steps(shape, library)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Dims;

    fn block(x: u32, y: u32, z: u32) -> Shape {
        let d = Dims::new(x, y, z).unwrap();
        let cells: Vec<_> = (0..z)
            .flat_map(|k| (0..y).flat_map(move |j| (0..x).map(move |i| [i, j, k])))
            .collect();
        Shape::new("b", d, &cells).unwrap()
    }

    #[test]
    fn small_shapes_keep_the_papers_defaults_and_large_ones_get_enough() {
        let lib = Library::standard();
        let small = block(8, 4, 4);
        assert!(at_paper_scale(&small, &lib));
        assert_eq!(default_max_steps(&small, &lib), PAPER_MAX_STEPS);
        assert_eq!(default_inventory(&small, &lib), Inventory::paper(&lib));
        assert_eq!(default_eval_seconds(&small, &lib), PAPER_EVAL_SECONDS);
        // 4,000 voxels: more studs than the paper's bricks hold.
        let big = block(20, 20, 10);
        assert!(!at_paper_scale(&big, &lib));
        assert_eq!(default_max_steps(&big, &lib), 4000);
        assert_eq!(default_inventory(&big, &lib), Inventory::unlimited(&lib));
        assert_eq!(default_eval_seconds(&big, &lib), LARGE_EVAL_SECONDS);
        // 700 voxels fit the paper's studs but need more than 60 steps.
        let wide = block(35, 20, 1);
        assert!(steps_lower_bound(&lib, &Inventory::paper(&lib), 700) > PAPER_MAX_STEPS);
        assert!(!at_paper_scale(&wide, &lib));
    }
}
