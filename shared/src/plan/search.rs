//! The training-free planner: depth-first search with backtracking over the
//! masked actions.
//!
//! - **Branching.** At each node the planner picks one uncovered target voxel
//!   and tries every valid placement that covers it. The voxel is the most
//!   constrained one (fewest candidates) of the lowest layer that has any
//!   candidate, so the build grows bottom-up and cantilever tips, which few
//!   bricks can reach, are decided first. Voxels that no brick can reach yet
//!   (those hanging under a later layer) wait until something above links them.
//! - **Ordering.** Candidates are ranked by size and by how firmly they are
//!   held: studs resting on or hanging from built bricks, and the number of
//!   distinct bricks they interlock with. Ties are broken by the seed. With
//!   a prior (a trained generalist policy), its logits rank them instead.
//! - **Dead ends.** A node is abandoned when some uncovered voxel has no
//!   placement left that passes T∧C∧I∧O (occupancy only grows and the
//!   inventory only shrinks, so such a voxel can never be covered) and, for
//!   the masks that need a path to the plate, could ever be linked to it (a
//!   stud over or under a target voxel, or on the plate); or when the largest
//!   bricks left cannot finish within the step limit.
//! - **Deferral.** A voxel that could also be covered later (by a brick that
//!   a brick above or below will hold) may be deferred, and the search
//!   branches elsewhere first: before its current candidates when more than
//!   three times as many of its viable bricks can go in only later (a
//!   cantilever's underside hung from the layer above, rather than the one
//!   brick that reaches it now deciding the region), otherwise once every
//!   current candidate has failed.
//! - **Restarts.** Runs get a node cap that doubles; runs after the first add
//!   seeded noise to the ranking (depth-first search is heavy-tailed).
//! - **Stability** (masks `full`, `robot`) is checked lazily: a step's S (and
//!   U) check runs once the subtree under it has grown past a few dozen nodes,
//!   or when the target is complete, on the component the brick joins, always
//!   on the step's own prefix. Most branches die by the cheap checks, so an LP
//!   is spent only on the steps that stay; a step that fails sends the search
//!   back to the frame that placed it.
//! - **Backjumping** (even runs): when every candidate of a node overloads an
//!   earlier brick, the search jumps back to the latest of those bricks and
//!   tries another brick there (the decomposition of the layer that carries a
//!   cantilever, not the cantilever, is what has to change). Odd runs search
//!   chronologically, so exhaustion is still proved by a run that ends uncut.

use super::{Budget, Impossibility, PlanError, PlanOutcome, Planner, Prior, Rejected};
use crate::env::BuildState;
use crate::grid::Cell;
use crate::mask::robot::Manipulation;
use crate::mask::stability::StabilityCache;
use crate::mask::{self, Mask, Rejection, ScoreBoard};
use crate::placement::Placement;
use crate::rng::mix;
use crate::stability::Analyzer;

/// Depth-first search over masked actions.
#[derive(Debug, Clone)]
pub struct SearchPlanner {
    /// The mask every step must pass.
    pub mask: Mask,
    /// Seed for breaking ties between equally ranked candidates.
    pub seed: u64,
    /// The stability analysis (used by the `full` mask).
    pub analyzer: Analyzer,
    /// A learnt ranking (a trained generalist) that orders the candidates
    /// instead of the hand-made rank (`None`: the hand-made rank).
    pub prior: Option<std::sync::Arc<dyn Prior>>,
}

impl SearchPlanner {
    /// A planner with `mask` and `seed`.
    pub fn new(mask: Mask, seed: u64) -> Self {
        SearchPlanner {
            mask,
            seed,
            analyzer: Analyzer::new(),
            prior: None,
        }
    }
}

/// Rank units per logit of the prior (the hand-made rank gives 3 per stud
/// of area; restarts jitter by [`NOISE`]).
const PRIOR_SCALE: f32 = 30.0;

struct Search<'a> {
    state: BuildState,
    mask: Mask,
    analyzer: &'a Analyzer,
    prior: Option<&'a dyn Prior>,
    budget: &'a mut dyn Budget,
    seed: u64,
    noise: i64,
    nodes: u64,
    run_nodes: u64,
    cap: u64,
    best_covered: usize,
    best_partial: Vec<Placement>,
    aborted: bool,
    restart: bool,
    board: ScoreBoard,
    cache: StabilityCache,
    scores: Vec<Option<f64>>,
    manipulations: Vec<Option<Manipulation>>,
    cells: Vec<Cell>,
    /// Per workspace cell, its position in `cells` (`u32::MAX` off the target).
    slot: Vec<u32>,
    deferred: Vec<Cell>,
    /// Whether steps need the deferred S/U check (masks `full` and `robot`).
    verifies: bool,
    /// Steps `..verified` passed S/U (or need no check).
    verified: usize,
    /// Per step, `run_nodes` when it was placed.
    placed_at: Vec<u64>,
    /// Whether this run backjumps on overloaded bricks.
    backjumps: bool,
    /// Whether this run took a backjump (so its failure proves nothing).
    jumped: bool,
    /// S and U rejections of deferred checks, over all runs.
    rejected: Rejected,
}

impl Planner for SearchPlanner {
    fn plan(
        &mut self,
        start: BuildState,
        budget: &mut dyn Budget,
    ) -> Result<PlanOutcome, PlanError> {
        if let Some(why) = impossible(&start, self.mask) {
            return Err(PlanError::Impossible(why));
        }
        let cells: Vec<Cell> = start.target.voxels.iter().collect();
        let slot = mask::connectivity::voxel_slots(&start);
        // Reported scores come from a replay of the plan (what `check` and
        // the page compute), not from the search's own history: ties between
        // optimal force distributions make a brick's score depend on the
        // path the simplex took, never the verdict.
        let replay = self.mask.runs_stability().then(|| start.clone());
        // The search's analyses stop with the budget; the replay of a plan
        // found runs to its end.
        let analyzer = self.analyzer.interrupted_by(budget.interrupt());
        let mut s = Search {
            state: start,
            mask: self.mask,
            analyzer: &analyzer,
            prior: self.prior.as_deref(),
            budget,
            seed: self.seed,
            noise: 0,
            nodes: 0,
            run_nodes: 0,
            cap: u64::MAX,
            best_covered: 0,
            best_partial: Vec::new(),
            aborted: false,
            restart: false,
            board: ScoreBoard::default(),
            cache: StabilityCache::new(),
            scores: Vec::new(),
            manipulations: Vec::new(),
            cells,
            slot,
            deferred: Vec::new(),
            verifies: self.mask.runs_stability(),
            verified: 0,
            placed_at: Vec::new(),
            backjumps: false,
            jumped: false,
            rejected: Rejected::default(),
        };
        // Restarts: depth-first search is heavy-tailed (an early choice can fail
        // only many steps later), so each run gets a node cap that doubles, and
        // runs after the first perturb the ranking with seeded noise.
        for run in 0u32.. {
            s.seed = mix(self.seed ^ u64::from(run).wrapping_mul(0xA24B_AED4_963E_E407));
            s.noise = if run == 0 { 0 } else { NOISE };
            s.cap = FIRST_RUN_NODES.saturating_mul(1 << run.min(40));
            s.run_nodes = 0;
            // Even runs backjump over overloaded bricks; odd runs search
            // chronologically, so an odd run that ends uncut proves exhaustion.
            s.backjumps = run % 2 == 0;
            s.jumped = false;
            s.restart = false;
            if s.dfs() == Flow::Found {
                let steps = s.state.assembly.placements();
                let (step_scores, manipulations) = match replay {
                    Some(start) => {
                        let report = mask::check_plan(start, &steps, self.mask, &self.analyzer);
                        report
                            .steps
                            .iter()
                            .map(|c| (c.max_score, c.manipulation))
                            .unzip()
                    }
                    None => (s.scores, s.manipulations),
                };
                return Ok(PlanOutcome {
                    steps,
                    step_scores,
                    manipulations,
                    nodes: s.nodes,
                    lp_solves: s.cache.misses,
                });
            }
            if s.aborted {
                return Err(PlanError::TimeLimit {
                    best_covered: s.best_covered,
                    target: s.state.target.voxels.len(),
                    nodes: s.nodes,
                    best_partial: s.best_partial,
                    rejected: s.rejected,
                });
            }
            if !s.restart && !s.jumped {
                // The run explored its whole tree: no cap or backjump cut it short.
                break;
            }
            while s.state.undo().is_some() {}
            s.scores.clear();
            s.manipulations.clear();
            s.placed_at.clear();
            s.verified = 0;
            s.board = ScoreBoard::default();
        }
        Err(PlanError::Exhausted {
            nodes: s.nodes,
            rejected: s.rejected,
        })
    }
}

/// Nodes a step's subtree may grow to before its S/U check runs.
const LAZY_NODES: u64 = 64;

/// Nodes of the first run; each restart doubles the cap.
const FIRST_RUN_NODES: u64 = 64;

/// A voxel with more than this many times as many viable bricks later as
/// now is deferred before its current candidates are tried.
const DEFER_FIRST: u32 = 3;

/// Amplitude of the ranking noise in restarts (rank units: one stud of area is 3).
const NOISE: i64 = 12;

/// Static proofs that no plan exists (the cheap step bound first: it also
/// stops huge shapes before any per-voxel work).
fn impossible(state: &BuildState, mask: Mask) -> Option<Impossibility> {
    let needed = steps_lower_bound(state, state.target.voxels.len());
    if needed == usize::MAX {
        let studs = (0..state.library.len())
            .map(|k| u64::from(state.library.kind(k).studs()) * u64::from(state.inventory.count(k)))
            .sum();
        return Some(Impossibility::NotEnoughBricks {
            studs,
            voxels: state.target.voxels.len(),
        });
    }
    if needed > state.max_steps {
        return Some(Impossibility::TooFewSteps {
            needed,
            max_steps: state.max_steps,
        });
    }
    if let Some(c) = state.target.voxels.iter().find(|&c| {
        !mask::placements_covering(state, c)
            .iter()
            .any(|p| mask::task::check(state, p).is_ok())
    }) {
        return Some(Impossibility::UncoverableVoxel(c));
    }
    if mask.needs_path_to_plate() {
        // S and the path to ground need every brick linked to the plate
        // through knob connections; side contacts carry no weight.
        let slot = mask::connectivity::voxel_slots(state);
        let (_, anchored) = mask::connectivity::groundable(
            state,
            &mask::cheap_actions(state, Mask::Operable),
            &slot,
        );
        if let Some(c) = state.target.voxels.iter().find(|&c| !anchored.contains(c)) {
            return Some(Impossibility::Unanchorable(c));
        }
    }
    None
}

fn steps_lower_bound(state: &BuildState, cells: usize) -> usize {
    crate::limits::steps_lower_bound(&state.library, &state.inventory, cells)
}

/// The voxel a node branches on.
struct Branch {
    /// The most constrained uncovered voxel of the lowest layer.
    voxel: Cell,
    /// The placements covering it that can go in now.
    cands: Vec<Placement>,
    /// How many placements covering it can go in now.
    now: u32,
    /// How many could ever cover it and be linked to the plate (now or later).
    alive: u32,
}

/// How a subtree of the search ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Flow {
    /// The target is built and every step passed the mask.
    Found,
    /// No completion below this node (the node's brick is undone).
    Failed,
    /// Budget or restart cap: the search stops (the node's brick is undone).
    Stop,
    /// Step `j` failed the deferred S/U check: the state is already back at
    /// the prefix before step `j`, and the frame that placed it goes on with
    /// its next candidate. The second field is the earlier brick that S found
    /// overloaded, if any (the culprit for backjumping).
    Unwind(usize, Option<usize>),
    /// Every candidate of a node overloaded some earlier brick, the latest of
    /// them being step `w`: the frames above step `w` give up at once (their
    /// bricks are undone) and the frame that placed step `w` tries its next
    /// candidate. A heuristic cut: a run that takes one cannot prove that no
    /// plan exists.
    Backjump(usize),
}

impl Search<'_> {
    fn dfs(&mut self) -> Flow {
        if self.state.done() {
            // Deferred checks of every step not verified yet, oldest first.
            while self.verified < self.state.steps() {
                if let Err((j, w)) = self.verify_next() {
                    return Flow::Unwind(j, w);
                }
            }
            return Flow::Found;
        }
        if !self.verifies && self.state.built.len() > self.best_covered {
            self.best_covered = self.state.built.len();
            self.best_partial = self.state.assembly.placements();
            self.budget.progress(
                self.best_covered,
                self.state.target.voxels.len(),
                self.best_partial.len(),
            );
        }
        let left = self.state.max_steps - self.state.steps();
        if left == 0 || steps_lower_bound(&self.state, self.state.remaining()) > left {
            self.rejected.step_limit += 1;
            return Flow::Failed;
        }
        self.nodes += 1;
        self.run_nodes += 1;
        if self.budget.exhausted() {
            self.aborted = true;
            return Flow::Failed;
        }
        if self.run_nodes > self.cap {
            self.restart = true;
            return Flow::Failed;
        }
        // Lazy S (and U): a step is checked once the subtree under it has
        // grown past `LAZY_NODES` nodes, or when the target is complete. Most
        // branches die by the cheap checks first, and an LP is spent only on
        // the steps that stay.
        while self.verified < self.state.steps()
            && self.run_nodes - self.placed_at[self.verified] > LAZY_NODES
        {
            if let Err((j, w)) = self.verify_next() {
                return Flow::Unwind(j, w);
            }
        }
        let depth = self.state.steps();
        let Some(Branch {
            voxel,
            mut cands,
            now,
            alive,
        }) = self.branch()
        else {
            return Flow::Failed;
        };
        // Deferral: if the voxel could also be covered later (by a brick that
        // some brick above or below will hold), it may be left for later and
        // the search branches elsewhere. When most of its viable bricks can
        // go in only later, that comes first: committing the voxel to one of
        // the few that fit now decides a whole region of the layer too early
        // (a cantilever's underside is best hung from the layer above).
        let mut may_defer = now < alive && !self.deferred.contains(&voxel);
        if may_defer && alive > DEFER_FIRST * now {
            self.deferred.push(voxel);
            let flow = self.dfs();
            self.deferred.pop();
            if flow != Flow::Failed {
                return flow;
            }
            may_defer = false;
        }
        let salt = mix(self.seed ^ (self.nodes << 20));
        let learnt: Option<Vec<f32>> = self.prior.map(|prior| prior.scores(&self.state, &cands));
        let mut ranked: Vec<(i64, u64, Placement)> = cands
            .drain(..)
            .enumerate()
            .map(|(i, p)| {
                let tie = mix(salt ^ p.action_index(self.state.target.dims()) as u64);
                let jitter = if self.noise > 0 {
                    (tie % (2 * self.noise as u64 + 1)) as i64 - self.noise
                } else {
                    0
                };
                let rank = match &learnt {
                    Some(l) => (l[i] * PRIOR_SCALE) as i64,
                    None => self.rank(&p),
                };
                (rank + jitter, tie, p)
            })
            .collect();
        ranked.sort_unstable_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
        // The latest overloaded brick while every candidate so far overloaded
        // an earlier one (`None` once any failed otherwise).
        let mut culprit = Some(None);
        for (_, _, p) in ranked {
            match self.descend(p) {
                Flow::Unwind(j, w) if j == depth => {
                    culprit = match (culprit, w) {
                        (Some(c), Some(w)) => Some(Some(c.map_or(w, |c: usize| c.max(w)))),
                        _ => None,
                    };
                }
                Flow::Failed => culprit = None,
                Flow::Backjump(w) if w == depth => culprit = None,
                // `Stop` (budget or restart cap) and unwinds to earlier frames.
                other => return other,
            }
        }
        if let (true, Some(Some(w))) = (self.backjumps, culprit) {
            if w + 1 < depth {
                self.jumped = true;
                return Flow::Backjump(w);
            }
        }
        // Every candidate that can go in now failed: defer the voxel if it
        // could still be covered later.
        if may_defer {
            self.deferred.push(voxel);
            let flow = self.dfs();
            self.deferred.pop();
            return flow;
        }
        Flow::Failed
    }

    /// Places `p` and searches on. On `Failed` and `Stop` the brick is
    /// undone; on `Unwind` the state is already at the failing step's prefix.
    fn descend(&mut self, p: Placement) -> Flow {
        self.state.apply(p);
        self.placed_at.push(self.run_nodes);
        if !self.verifies {
            self.scores.push(None);
            self.manipulations.push(None);
            self.verified += 1;
        }
        let flow = self.dfs();
        if matches!(flow, Flow::Failed | Flow::Stop | Flow::Backjump(_)) {
            self.pop_step();
        }
        if flow == Flow::Failed && (self.aborted || self.restart) {
            return Flow::Stop;
        }
        flow
    }

    /// Undoes the last step and its record.
    fn pop_step(&mut self) {
        self.state.undo();
        self.placed_at.pop();
        if self.verified > self.state.steps() {
            self.verified -= 1;
            self.scores.pop();
            self.manipulations.pop();
            if self.verifies {
                self.board.undo();
            }
        }
    }

    /// Checks S (and U for the robot mask) of the oldest unverified step on
    /// its own prefix. On failure the state is left at that prefix (the later
    /// steps are dropped) and the step's index is returned.
    fn verify_next(&mut self) -> Result<(), (usize, Option<usize>)> {
        let k = self.verified;
        let mut tail = Vec::with_capacity(self.state.steps() - k);
        while self.state.steps() > k {
            tail.extend(self.state.undo());
        }
        tail.reverse();
        let p = tail[0];
        let verdict = mask::check_costly(
            &mut self.state,
            &p,
            self.mask,
            self.analyzer,
            Some(&mut self.cache),
        );
        let checked = match verdict {
            Ok(mask::Verdict {
                analysis: Some(a),
                manipulation,
            }) => Ok((a, manipulation)),
            // Only masks with S verify steps.
            Ok(_) => Err(None),
            Err(r) => {
                self.rejected.count(&r);
                match r {
                    Rejection::Stability { brick, .. } if brick < k => Err(Some(brick)),
                    _ => Err(None),
                }
            }
        };
        let (analysis, manipulation) = match checked {
            Ok(v) => v,
            Err(w) => {
                self.placed_at.truncate(k);
                return Err((k, w));
            }
        };
        self.board.record(k, &analysis);
        self.scores.push(Some(self.board.max()));
        self.manipulations.push(manipulation);
        self.verified += 1;
        for q in tail {
            self.state.apply(q);
        }
        // The verified prefix is the best partial build worth reporting.
        let covered: usize = self.state.assembly.bricks()[..self.verified]
            .iter()
            .map(|b| b.footprint.area() as usize)
            .sum();
        if covered > self.best_covered {
            self.best_covered = covered;
            self.best_partial = self.state.assembly.placements()[..self.verified].to_vec();
            self.budget
                .progress(covered, self.state.target.voxels.len(), self.verified);
        }
        Ok(())
    }

    /// The voxel to branch on and its candidates; `None` at a dead end.
    /// Deferred voxels are chosen only when no other voxel can be.
    fn branch(&self) -> Option<Branch> {
        // The preset's cheap stage, whose path-to-plate part (when it has
        // one) is checked here per placement, after the groundability
        // closure over the rest.
        let cheap = self.mask.cheap_stage();
        let base = if cheap.needs_path_to_plate() {
            Mask::Operable
        } else {
            cheap
        };
        let all = mask::cheap_actions(&self.state, base);
        let viable = if cheap == base {
            vec![true; all.len()]
        } else {
            mask::connectivity::groundable(&self.state, &all, &self.slot).0
        };
        let lib = &self.state.library;
        let dims = self.state.target.dims();
        // Per target voxel (by its slot in `cells`): viable placements covering
        // it, and how many of those can go in now.
        let mut alive = vec![0u32; self.cells.len()];
        let mut valid_now = vec![0u32; self.cells.len()];
        let now: Vec<bool> = all
            .iter()
            .zip(&viable)
            .map(|(p, &v)| {
                v && (cheap == base || mask::connectivity::check(&self.state, p).is_ok())
            })
            .collect();
        for (i, p) in all.iter().enumerate() {
            if !viable[i] {
                continue;
            }
            for c in p.footprint(lib).cells() {
                // Every cell of a placement that passes T is a target voxel.
                let slot = self.slot[dims.index(c)] as usize;
                alive[slot] += 1;
                valid_now[slot] += u32::from(now[i]);
            }
        }
        // (deferred, layer, count) orders the choice.
        let mut best: Option<((bool, u32, u32), usize)> = None;
        for (slot, &c) in self.cells.iter().enumerate() {
            if self.state.built.contains(c) {
                continue;
            }
            if alive[slot] == 0 {
                // No placement can ever cover it and be linked to the plate.
                return None;
            }
            if valid_now[slot] == 0 {
                continue;
            }
            let key = (self.deferred.contains(&c), c[2], valid_now[slot]);
            if best.is_none_or(|b| key < b.0) {
                best = Some((key, slot));
            }
        }
        let (_, slot) = best?;
        let c = self.cells[slot];
        let valid: Vec<Placement> = all
            .iter()
            .zip(&now)
            .filter(|(p, &n)| n && p.footprint(lib).cells().any(|d| d == c))
            .map(|(p, _)| *p)
            .collect();
        Some(Branch {
            voxel: c,
            cands: valid,
            now: valid_now[slot],
            alive: alive[slot],
        })
    }

    /// How good a candidate looks: size, studs held from below or above, and
    /// distinct bricks it interlocks with.
    fn rank(&self, p: &Placement) -> i64 {
        let f = p.footprint(&self.state.library);
        let asm = &self.state.assembly;
        let mut held = 0i64;
        let mut touching: Vec<usize> = Vec::new();
        for c in f.cells() {
            if c[2] == 0 {
                held += 1;
            } else if let Some(o) = asm.occupant([c[0], c[1], c[2] - 1]) {
                held += 1;
                touching.push(o);
            }
            if let Some(o) = asm.occupant([c[0], c[1], c[2] + 1]) {
                held += 1;
                touching.push(o);
            }
        }
        touching.sort_unstable();
        touching.dedup();
        let plate = (p.z == 0) as i64;
        3 * f.area() as i64 + 4 * held + 8 * (touching.len() as i64 + plate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brick::{Inventory, Library};
    use crate::grid::{Dims, Shape};
    use crate::plan::NodeBudget;

    #[test]
    fn a_single_layer_table_top_cannot_be_anchored() {
        // Four 1x1 legs under a one-layer 6x6 top: the middle studs of the top
        // can be reached by no brick that also rests on a leg, and side
        // contacts carry no weight.
        let d = Dims::new(6, 6, 3).unwrap();
        let mut cells = Vec::new();
        for (x, y) in [(0, 0), (5, 0), (0, 5), (5, 5)] {
            cells.extend([[x, y, 0], [x, y, 1]]);
        }
        for x in 0..6 {
            for y in 0..6 {
                cells.push([x, y, 2]);
            }
        }
        cells.sort();
        cells.dedup();
        let lib = Library::standard();
        let shape = Shape::new("t", d, &cells).unwrap();
        let state = BuildState::new(lib.clone(), shape, Inventory::paper(&lib), 60);
        let err = SearchPlanner::new(Mask::Full, 0)
            .plan(state.clone(), &mut NodeBudget(1000))
            .unwrap_err();
        assert!(
            matches!(err, PlanError::Impossible(Impossibility::Unanchorable(c)) if c[2] == 2),
            "{err:?}"
        );
        // The intuitive mask does not care about links: it builds it.
        assert!(SearchPlanner::new(Mask::Intuitive, 0)
            .plan(state, &mut NodeBudget(10_000))
            .is_ok());
    }

    #[test]
    fn a_robot_that_cannot_press_a_cantilever_says_so() {
        // A 1x2 on the plate carries a four-stud overhang on the layer above.
        // Every brick that reaches the overhang is pressed on it with 1 kg;
        // nothing can support it from below (the plate is in the way), so
        // the robot mask fails, and says that the press breaks it.
        let d = Dims::new(6, 1, 2).unwrap();
        let mut cells = vec![[0, 0, 0], [1, 0, 0]];
        cells.extend((0..6).map(|x| [x, 0, 1]));
        let lib = Library::standard();
        let shape = Shape::new("ledge", d, &cells).unwrap();
        let state = BuildState::new(lib.clone(), shape, Inventory::paper(&lib), 60);
        assert!(SearchPlanner::new(Mask::Full, 0)
            .plan(state.clone(), &mut NodeBudget(10_000))
            .is_ok());
        let err = SearchPlanner::new(Mask::Robot, 0)
            .plan(state, &mut NodeBudget(10_000))
            .unwrap_err();
        let rejected = match &err {
            PlanError::Exhausted { rejected, .. } | PlanError::TimeLimit { rejected, .. } => {
                *rejected
            }
            other => panic!("{other:?}"),
        };
        assert!(rejected.robot_breaks > 0, "{err}");
        assert!(
            err.to_string().contains("the press breaks the structure"),
            "{err}"
        );
    }
}
