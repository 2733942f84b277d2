//! Instructions people build from: a plan's placements grouped into steps of
//! a few bricks each ([`group_steps`]), each step checked to be safe in any
//! order a person may place its bricks; pictures of the build after each
//! step ([`picture`]) and the booklet that shows them ([`booklet`]).
//!
//! The one-brick-per-step plan stays the source of truth: a step is a run of
//! consecutive placements of the plan, in the plan's order.
//!
//! **What is checked.** Inside a step, a brick *attaches to* an earlier brick
//! of the same step when their footprints overlap in neighbouring layers (it
//! sits on it, or hangs under it). A person places a brick after the bricks
//! it attaches to, but otherwise in any order. So for every set `D` of the
//! step's bricks that is closed under "attaches to" (every order's prefix is
//! such a set), and every brick `b` of the step outside `D` whose attached
//! bricks are all in `D`, `b` must pass the plan's mask (T, C, I, O, S, and U
//! for the robot mask) when placed on the build before the step plus `D`.
//! That is every order a person can follow, exactly: at most 2^7 sets for a
//! step of 7 bricks.

pub mod booklet;
pub mod pdf;
pub mod picture;

use std::ops::Range;

use crate::brick::Library;
use crate::env::BuildState;
use crate::mask::stability::StabilityCache;
use crate::mask::{self, Mask};
use crate::placement::Placement;
use crate::plan::{Budget, NodeBudget};
use crate::stability::Analyzer;

/// Bricks per instruction step (`--bricks-per-step`; the default
/// 1 to 7, 1 to 3 for young builders).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepSize {
    /// Fewest bricks a step aims for (a step ends earlier only where the
    /// next brick cannot join it safely, or the plan ends).
    pub min: usize,
    /// Most bricks in a step.
    pub max: usize,
}

impl StepSize {
    /// Largest `max`: [`order_safe`] checks up to 2^max sets.
    pub const LARGEST: usize = 7;

    /// The default, 1 to 7 bricks.
    pub const DEFAULT: StepSize = StepSize { min: 1, max: 7 };

    /// `MIN..MAX` or `N` (1 ≤ MIN ≤ MAX ≤ 7).
    pub fn parse(s: &str) -> Result<StepSize, String> {
        let (a, b) = match s.split_once("..") {
            Some((a, b)) => (a, b.trim_start_matches('=')),
            None => (s, s),
        };
        let n = |t: &str| t.trim().parse::<usize>().ok();
        match (n(a), n(b)) {
            (Some(min), Some(max)) if 1 <= min && min <= max && max <= Self::LARGEST => {
                Ok(StepSize { min, max })
            }
            _ => Err(format!(
                "expected MIN..MAX or N with 1 <= MIN <= MAX <= {}, got {s:?}",
                Self::LARGEST
            )),
        }
    }
}

/// Why a plan cannot be grouped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GroupError {
    /// The plan itself fails its mask at this step (check it first).
    #[error("step {step} of the plan fails the {mask} mask: {reason}")]
    PlanFails {
        /// 0-based index in the plan.
        step: usize,
        /// The mask.
        mask: Mask,
        /// Why.
        reason: String,
    },
}

/// Groups `plan` (placed in order from `start`) into instruction steps of
/// `size` bricks, each safe in any order under `mask` (see the module's
/// docs). Bricks of one layer and one region stay together: once a step has
/// `size.min` bricks, it ends where the next brick changes layer, and once
/// it has half of `size.max` too, where the next brick lies more than
/// [`REGION_GAP`] studs from the step's bricks and is not the mirror image
/// of one of them (mirror halves: about the plan's middle across x or y,
/// or both).
pub fn group_steps(
    start: &BuildState,
    plan: &[Placement],
    mask: Mask,
    size: StepSize,
    analyzer: &Analyzer,
) -> Result<Vec<Range<usize>>, GroupError> {
    let grouping =
        group_steps_within(start, plan, mask, size, analyzer, &mut NodeBudget(u64::MAX))?;
    Ok(grouping.steps)
}

/// Instruction steps, and where a time limit cut their grouping short.
#[derive(Debug, Clone, PartialEq)]
pub struct Grouping {
    /// The steps: runs of the plan.
    pub steps: Vec<Range<usize>>,
    /// The plan index from which every step holds one brick, checked by
    /// the mask's cheap rules only (no stability analysis), because the
    /// budget ran out; `None` when the grouping finished (and every step
    /// was checked in full).
    pub cut_at: Option<usize>,
}

/// [`group_steps`] within `budget`: once it is spent (asked before each
/// brick joins a step, and inside the analyses of the orders), every brick
/// left becomes a step of its own, checked by the cheap rules only (the
/// plan's own order would cost an analysis a brick: on a tall model,
/// seconds past the limit), so a booklet comes at once and says where its
/// checks stopped ([`Grouping::cut_at`]).
pub fn group_steps_within(
    start: &BuildState,
    plan: &[Placement],
    mask: Mask,
    size: StepSize,
    analyzer: &Analyzer,
    budget: &mut dyn Budget,
) -> Result<Grouping, GroupError> {
    // The orders' analyses stop with the budget; the plan's own order is
    // checked up to where the budget ran out.
    let orders = analyzer.interrupted_by(budget.interrupt());
    let mut cut_at = None;
    let mut state = start.clone();
    let mut memo = memo();
    let mirror = Mirror::of(&state, plan);
    let mut steps = Vec::new();
    let mut i = 0;
    while i < plan.len() {
        // The plan's own order must pass: the step's first brick (past the
        // cut, the cheap rules only).
        let checked = if cut_at.is_some() {
            mask::check_cheap(&state, &plan[i], mask)
        } else {
            check(&mut state, &plan[i], mask, analyzer, &mut memo)
        };
        if let Err(r) = checked {
            return Err(GroupError::PlanFails {
                step: i,
                mask,
                reason: r.to_string(),
            });
        }
        let mut end = i + 1;
        while cut_at.is_none() && end < plan.len() && end - i < size.max {
            if budget.exhausted() {
                cut_at = Some(end);
                break;
            }
            let n = end - i;
            if n >= size.min && plan[end].z != plan[end - 1].z {
                break;
            }
            if n >= size.min.max(size.max / 2)
                && !near(&state, &plan[i..end], &plan[end])
                && !mirror.pairs(&state, &plan[i..end], &plan[end])
            {
                break;
            }
            // The orders without the new brick were checked already.
            if !orders_with_last_safe(&mut state, &plan[i..=end], mask, &orders, &mut memo) {
                if budget.exhausted() {
                    // Cut short, not unsafe: the step ends all the same.
                    cut_at = Some(end);
                }
                break;
            }
            end += 1;
        }
        for p in &plan[i..end] {
            state.apply(*p);
        }
        steps.push(i..end);
        i = end;
    }
    Ok(Grouping { steps, cut_at })
}

/// Whether brick `i` of `placed` is pressed on from below when it is
/// placed: it is above the plate, no earlier brick lies under it, and an
/// earlier one lies over it (it hangs under a brick already built).
pub fn pressed_from_below(placed: &[Placement], i: usize, library: &Library) -> bool {
    let f = placed[i].footprint(library);
    if f.z == 0 {
        return false;
    }
    let (mut under, mut over) = (false, false);
    for p in &placed[..i] {
        let g = p.footprint(library);
        if f.overlaps_in_plan(&g) {
            under |= g.z + 1 == f.z;
            over |= g.z == f.z + 1;
        }
    }
    !under && over
}

/// Studs between a brick and the rest of its step beyond which it starts a
/// new step (once the step has its fewest bricks).
pub const REGION_GAP: u32 = 2;

fn near(state: &BuildState, step: &[Placement], next: &Placement) -> bool {
    let lib = &state.library;
    let n = next.footprint(lib);
    step.iter().any(|p| {
        let f = p.footprint(lib);
        let gap_x = f.x0.saturating_sub(n.x1).max(n.x0.saturating_sub(f.x1));
        let gap_y = f.y0.saturating_sub(n.y1).max(n.y0.saturating_sub(f.y1));
        gap_x.max(gap_y) <= REGION_GAP
    })
}

/// The plan's middle planes: a footprint `[x0, x1)` mirrors to
/// `[sx - x1, sx - x0)` across x (likewise y).
struct Mirror {
    sx: i64,
    sy: i64,
}

impl Mirror {
    fn of(state: &BuildState, plan: &[Placement]) -> Mirror {
        let lib = &state.library;
        let (mut x0, mut x1, mut y0, mut y1) = (i64::MAX, i64::MIN, i64::MAX, i64::MIN);
        for p in plan {
            let f = p.footprint(lib);
            x0 = x0.min(f.x0 as i64);
            x1 = x1.max(f.x1 as i64);
            y0 = y0.min(f.y0 as i64);
            y1 = y1.max(f.y1 as i64);
        }
        Mirror {
            sx: x0 + x1,
            sy: y0 + y1,
        }
    }

    /// Whether `next` is the mirror image of a brick of `step`.
    fn pairs(&self, state: &BuildState, step: &[Placement], next: &Placement) -> bool {
        let lib = &state.library;
        let n = next.footprint(lib);
        let (nx, ny) = ((n.x0 as i64, n.x1 as i64), (n.y0 as i64, n.y1 as i64));
        step.iter().any(|p| {
            let f = p.footprint(lib);
            let (fx, fy) = ((f.x0 as i64, f.x1 as i64), (f.y0 as i64, f.y1 as i64));
            let mx = (self.sx - fx.1, self.sx - fx.0);
            let my = (self.sy - fy.1, self.sy - fy.0);
            f.z == n.z && (nx, ny) != (fx, fy) && [(mx, fy), (fx, my), (mx, my)].contains(&(nx, ny))
        })
    }
}

/// Whether `b` attaches to `a`: their footprints overlap in neighbouring
/// layers (it sits on `a` or hangs under it).
fn attaches(state: &BuildState, b: &Placement, a: &Placement) -> bool {
    let lib = &state.library;
    let (f, g) = (b.footprint(lib), a.footprint(lib));
    f.z.abs_diff(g.z) == 1 && f.overlaps_in_plan(&g)
}

/// Whether the bricks of `step`, placed on `state`, pass `mask` in every
/// order a person may place them (the module's docs). `state` is left as
/// it was.
pub fn order_safe(
    state: &mut BuildState,
    step: &[Placement],
    mask: Mask,
    analyzer: &Analyzer,
) -> bool {
    let mut memo = memo();
    (1..=step.len()).all(|n| orders_with_last_safe(state, &step[..n], mask, analyzer, &mut memo))
}

/// The S memo of one grouping. A step's orders meet the same structures
/// many times (the build plus a set of the step's bricks is reached by
/// every order of that set), and the grouping of a step meets again the
/// structures its growing step met; every analysis is of a whole model's
/// component, so any size is worth keeping. The memo is exact (keyed by the
/// component's placements).
fn memo() -> StabilityCache {
    StabilityCache::with_max_bricks(usize::MAX)
}

/// [`mask::check_step`] with S through `memo`.
fn check(
    state: &mut BuildState,
    p: &Placement,
    mask: Mask,
    analyzer: &Analyzer,
    memo: &mut StabilityCache,
) -> Result<(), mask::Rejection> {
    mask::check_cheap(state, p, mask)?;
    mask::check_costly(state, p, mask, analyzer, Some(memo)).map(|_| ())
}

/// [`order_safe`] for the placements that involve the step's last brick
/// (it is placed, or it is among those placed before): what joining it to
/// a step that is order-safe without it adds.
fn orders_with_last_safe(
    state: &mut BuildState,
    step: &[Placement],
    mask: Mask,
    analyzer: &Analyzer,
    memo: &mut StabilityCache,
) -> bool {
    let k = step.len();
    debug_assert!(k <= StepSize::LARGEST);
    // needs[b]: the earlier bricks of the step that b attaches to, and
    // those they attach to (transitively), as a bit set.
    let mut needs = vec![0u32; k];
    for b in 0..k {
        for a in 0..b {
            if attaches(state, &step[b], &step[a]) {
                needs[b] |= (1 << a) | needs[a];
            }
        }
    }
    // Depth first over the closed sets in index order (a brick's needs
    // come before it, so every set reached is closed): one placement and one
    // undo per set, not one per member.
    let mut cx = Dfs {
        state,
        step,
        needs: &needs,
        mask,
        analyzer,
        memo,
    };
    cx.visit(0, 0)
}

struct Dfs<'a> {
    state: &'a mut BuildState,
    step: &'a [Placement],
    needs: &'a [u32],
    mask: Mask,
    analyzer: &'a Analyzer,
    memo: &'a mut StabilityCache,
}

impl Dfs<'_> {
    /// Bricks `j..` decided below `set` (placed on the state): every check
    /// passes.
    fn visit(&mut self, j: usize, set: u32) -> bool {
        let k = self.step.len();
        if j == k {
            return self.check(set);
        }
        if !self.visit(j + 1, set) {
            return false;
        }
        if self.needs[j] & !set != 0 {
            return true;
        }
        self.state.apply(self.step[j]);
        let ok = self.visit(j + 1, set | (1 << j));
        self.state.undo();
        ok
    }

    /// The checks new with the last brick on the build plus `set`: placing
    /// the last brick, or any brick once the last is in.
    fn check(&mut self, set: u32) -> bool {
        let k = self.step.len();
        let last = k - 1;
        let has_last = set & (1 << last) != 0;
        (0..k)
            .filter(|&b| set & (1 << b) == 0 && self.needs[b] & !set == 0)
            .filter(|&b| has_last || b == last)
            .all(|b| {
                check(
                    self.state,
                    &self.step[b],
                    self.mask,
                    self.analyzer,
                    self.memo,
                )
                .is_ok()
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brick::Inventory;
    use crate::grid::{Dims, Shape};

    fn state_for(plan: &[Placement], lib: &Library, dims: Dims) -> BuildState {
        let cells: Vec<_> = plan
            .iter()
            .flat_map(|p| p.footprint(lib).cells().collect::<Vec<_>>())
            .collect();
        let shape = Shape::new("t", dims, &cells).unwrap();
        BuildState::new(lib.clone(), shape, Inventory::unlimited(lib), 1000)
    }

    fn kind(lib: &Library, id: u32) -> usize {
        lib.index_of(id).unwrap()
    }

    #[test]
    fn step_sizes_parse_and_bad_ones_say_why() {
        assert_eq!(StepSize::parse("1..3"), Ok(StepSize { min: 1, max: 3 }));
        assert_eq!(StepSize::parse("2..=5"), Ok(StepSize { min: 2, max: 5 }));
        assert_eq!(StepSize::parse("4"), Ok(StepSize { min: 4, max: 4 }));
        for bad in ["0..3", "3..2", "1..8", "x", ""] {
            let e = StepSize::parse(bad).unwrap_err();
            assert!(e.contains("MIN..MAX"), "{bad}: {e}");
        }
    }

    #[test]
    fn a_row_on_the_plate_is_one_step_and_a_new_layer_starts_another() {
        let lib = Library::standard();
        let b24 = kind(&lib, 2);
        let mut plan: Vec<Placement> = (0..3)
            .map(|i| Placement::new(&lib, b24, 4 * i, 0, 0, 1))
            .collect();
        plan.push(Placement::new(&lib, b24, 2, 0, 1, 1));
        let start = state_for(&plan, &lib, Dims::new(12, 2, 2).unwrap());
        let analyzer = Analyzer::new();
        let size = StepSize { min: 3, max: 7 };
        let steps = group_steps(&start, &plan, Mask::Full, size, &analyzer).unwrap();
        assert_eq!(steps, vec![0..3, 3..4]);
        let size = StepSize { min: 1, max: 2 };
        let steps = group_steps(&start, &plan, Mask::Full, size, &analyzer).unwrap();
        assert_eq!(steps, vec![0..2, 2..3, 3..4]);
    }

    #[test]
    fn a_grouping_out_of_time_gives_the_rest_one_brick_a_step() {
        let lib = Library::standard();
        let b24 = kind(&lib, 2);
        // Two layers of three 2x4s: two steps of three when time allows.
        let plan: Vec<Placement> = (0..6)
            .map(|i| Placement::new(&lib, b24, 4 * (i % 3), 0, i / 3, 1))
            .collect();
        let start = state_for(&plan, &lib, Dims::new(12, 2, 2).unwrap());
        let analyzer = Analyzer::new();
        let size = StepSize { min: 3, max: 7 };
        let whole = group_steps(&start, &plan, Mask::Full, size, &analyzer).unwrap();
        assert_eq!(whole, vec![0..3, 3..6]);
        let within = |nodes: u64| {
            let mut budget = crate::plan::NodeBudget(nodes);
            group_steps_within(&start, &plan, Mask::Full, size, &analyzer, &mut budget).unwrap()
        };
        assert_eq!(
            within(u64::MAX),
            Grouping {
                steps: whole.clone(),
                cut_at: None
            }
        );
        // Spent at once: every brick a step of its own.
        let g = within(0);
        assert_eq!(g.cut_at, Some(1));
        assert_eq!(g.steps, (0..6).map(|i| i..i + 1).collect::<Vec<_>>());
        // Spent in the second layer: the first step as before, the rest
        // from the cut one brick each.
        for nodes in 1..5 {
            let g = within(nodes);
            let cut = g.cut_at.expect("the budget runs out");
            assert!(
                g.steps.iter().all(|r| r.end <= cut || r.len() == 1),
                "{g:?}"
            );
            let covered: Vec<usize> = g.steps.iter().flat_map(|r| r.clone()).collect();
            assert_eq!(covered, (0..6).collect::<Vec<_>>(), "{g:?}");
            assert_eq!(g.steps[0], 0..3.min(cut), "{nodes}: {g:?}");
        }
    }

    #[test]
    fn mirror_halves_stay_in_one_step_and_other_far_bricks_do_not() {
        let lib = Library::standard();
        let b24 = kind(&lib, 2);
        let at = |x: u32| Placement::new(&lib, b24, x, 0, 0, 1);
        // Three bricks on the left of a 24-stud row, then the mirror image
        // of the first (20..24), then the gap filled towards the middle.
        let plan = vec![at(0), at(4), at(8), at(20), at(16), at(12)];
        let start = state_for(&plan, &lib, Dims::new(24, 2, 1).unwrap());
        let analyzer = Analyzer::new();
        let steps = group_steps(&start, &plan, Mask::Full, StepSize::DEFAULT, &analyzer).unwrap();
        assert_eq!(steps, vec![0..6]);
        // A far brick that mirrors none (a 1x2 at 18..20; 4..6 would be
        // its image): a new step.
        let b12 = kind(&lib, 9);
        let plan = vec![
            at(0),
            at(4),
            at(8),
            Placement::new(&lib, b12, 18, 0, 0, 1),
            at(20),
        ];
        let start = state_for(&plan, &lib, Dims::new(24, 2, 1).unwrap());
        let steps = group_steps(&start, &plan, Mask::Full, StepSize::DEFAULT, &analyzer).unwrap();
        assert_eq!(steps[0], 0..3, "{steps:?}");
    }

    #[test]
    fn a_brick_an_unattached_brick_of_its_step_could_block_splits_the_step() {
        // The robot's gripper reaches a stud beyond the brick. A 1x1 on the
        // plate (b) and a 1x1 on the layer above beside it (c, on d): c does
        // not attach to b, so a person may place c first, and then b cannot
        // be gripped. Under the full mask (no gripper) either order works.
        let lib = Library::standard();
        let b11 = kind(&lib, 10);
        let d = Placement::new(&lib, b11, 1, 0, 0, 0);
        let b = Placement::new(&lib, b11, 0, 0, 0, 0);
        let c = Placement::new(&lib, b11, 1, 0, 1, 0);
        let mut state = state_for(&[d, b, c], &lib, Dims::new(3, 1, 3).unwrap());
        state.robot.gripper = crate::robot::Volume {
            margin_long: 1,
            margin_short: 1,
            height: 2,
        };
        let analyzer = Analyzer::new();
        state.apply(d);
        assert!(order_safe(&mut state, &[b, c], Mask::Full, &analyzer));
        assert!(!order_safe(&mut state, &[b, c], Mask::Robot, &analyzer));
        // The plan's own order passes the robot mask, so it is a plan; the
        // grouping keeps b and c apart.
        assert!(mask::check_step(&mut state, &b, Mask::Robot, &analyzer).is_ok());
        state.undo();
        let steps = group_steps(
            &state,
            &[d, b, c],
            Mask::Robot,
            StepSize::DEFAULT,
            &analyzer,
        )
        .unwrap();
        assert!(
            !steps.iter().any(|s| s.contains(&1) && s.contains(&2)),
            "{steps:?}"
        );
        assert_eq!(steps.iter().map(|s| s.len()).sum::<usize>(), 3);
    }

    #[test]
    fn past_the_time_limit_only_the_cheap_rules_are_checked() {
        let lib = Library::standard();
        let b24 = kind(&lib, 2);
        // A brick on the plate, then one floating at layer 1 beside it
        // (only the stability analysis refuses it), then a collision.
        let plan = vec![
            Placement::new(&lib, b24, 0, 0, 0, 1),
            Placement::new(&lib, b24, 4, 0, 1, 1),
        ];
        let start = state_for(&plan, &lib, Dims::new(8, 2, 2).unwrap());
        let analyzer = Analyzer::new();
        let size = StepSize::DEFAULT;
        let e = group_steps(&start, &plan, Mask::Full, size, &analyzer).unwrap_err();
        assert!(matches!(e, GroupError::PlanFails { step: 1, .. }), "{e}");
        // Out of time at once: the floating brick is its own step, unchecked
        // by the analysis, and the grouping says where its checks stopped.
        let mut spent = crate::plan::NodeBudget(0);
        let g = group_steps_within(&start, &plan, Mask::Full, size, &analyzer, &mut spent).unwrap();
        assert_eq!(g.cut_at, Some(1));
        assert_eq!(g.steps, vec![0..1, 1..2]);
        // The cheap rules still hold past the cut: the same brick twice
        // collides.
        let twice = vec![plan[0], plan[1], plan[1]];
        let mut spent = crate::plan::NodeBudget(0);
        let e = group_steps_within(&start, &twice, Mask::Full, size, &analyzer, &mut spent)
            .unwrap_err();
        assert!(matches!(e, GroupError::PlanFails { step: 2, .. }), "{e}");
    }

    #[test]
    fn a_plan_that_fails_its_mask_is_refused() {
        let lib = Library::standard();
        let b24 = kind(&lib, 2);
        // Floating: layer 1 with nothing under it.
        let plan = vec![Placement::new(&lib, b24, 0, 0, 1, 1)];
        let start = state_for(&plan, &lib, Dims::new(4, 2, 2).unwrap());
        let e = group_steps(
            &start,
            &plan,
            Mask::Full,
            StepSize::DEFAULT,
            &Analyzer::new(),
        )
        .unwrap_err();
        assert!(matches!(e, GroupError::PlanFails { step: 0, .. }), "{e}");
    }
}
