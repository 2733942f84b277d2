//! The paper's MCTS baseline: UCT over the masked actions with random
//! rollouts.
//!
//! At each decision the planner grows a search tree from the current state
//! for a number of iterations (the per-decision budget: `iterations`, or
//! fewer when the [`Budget`]'s share for the decision is spent first, as a
//! time per step is). An iteration
//! descends by UCT, expands one untried action, and finishes with a random
//! rollout under the same mask for at most `max_lookahead` steps (or until a
//! voxel can no longer be filled); its reward
//! is the share of target voxels covered at the end (the sum of the MDP's step
//! rewards). The most visited action is then taken, and its subtree is kept
//! for the next decision. A rollout that completes the target is kept and
//! returned at once.
//!
//! Dead ends are remembered: a node whose every valid action is expanded and
//! leads to a dead end (or that has none left and is not the target, or that
//! has a voxel no step can fill: [`mask::unfillable_voxel`]) is dead;
//! selection and the decision pass dead children by, and a dead root ends
//! the search at once instead of spending the decision's budget on a state
//! no action can finish.
//!
//! Actions are drawn lazily: the cheap constraints are enumerated when a node
//! (or rollout state) is first visited, and S runs only on the action about
//! to be taken, so a uniform draw among the cheap survivors that S accepts is
//! a uniform draw among the valid actions.

use super::{Budget, PlanError, PlanOutcome, Planner, Rejected};
use crate::env::BuildState;
use crate::mask::{self, Mask};
use crate::placement::Placement;
use crate::rng::Rng;
use crate::stability::Analyzer;

/// The paper's look-ahead.
pub const DEFAULT_LOOKAHEAD: usize = 100;
/// Iterations (rollouts) per decision by default.
pub const DEFAULT_ITERATIONS: u32 = 32;

/// UCT with random rollouts.
#[derive(Debug, Clone)]
pub struct MctsPlanner {
    /// The mask every action (in the tree and in rollouts) must pass.
    pub mask: Mask,
    /// Seed of the rollouts.
    pub seed: u64,
    /// Iterations per decision.
    pub iterations: u32,
    /// Rollout length limit.
    pub max_lookahead: usize,
    /// UCT exploration constant.
    pub exploration: f64,
    /// The stability analysis.
    pub analyzer: Analyzer,
}

impl MctsPlanner {
    /// A planner with the paper's look-ahead and the default budget.
    pub fn new(mask: Mask, seed: u64) -> Self {
        MctsPlanner {
            mask,
            seed,
            iterations: DEFAULT_ITERATIONS,
            max_lookahead: DEFAULT_LOOKAHEAD,
            exploration: std::f64::consts::SQRT_2,
            analyzer: Analyzer::new(),
        }
    }
}

struct Node {
    action: Option<Placement>,
    children: Vec<usize>,
    /// Cheap-valid actions not yet expanded (`None`: not enumerated yet).
    untried: Option<Vec<Placement>>,
    visits: u32,
    value: f64,
    /// No completion lies below: every valid action is expanded and dead,
    /// or none is left.
    dead: bool,
}

impl Node {
    fn new(action: Option<Placement>) -> Self {
        Node {
            action,
            children: Vec::new(),
            untried: None,
            visits: 0,
            value: 0.0,
            dead: false,
        }
    }
}

struct Tree<'a> {
    nodes: Vec<Node>,
    mask: Mask,
    analyzer: &'a Analyzer,
    rng: Rng,
    lookahead: usize,
    exploration: f64,
    lp_solves: u64,
    /// A complete sequence found by a rollout, from the start.
    solution: Option<Vec<Placement>>,
    /// The budget ran out inside an iteration.
    stopped: bool,
}

impl Planner for MctsPlanner {
    fn plan(
        &mut self,
        start: BuildState,
        budget: &mut dyn Budget,
    ) -> Result<PlanOutcome, PlanError> {
        let mut state = start;
        // The tree's analyses stop with the budget; the replay of a plan
        // found runs to its end.
        let analyzer = self.analyzer.interrupted_by(budget.interrupt());
        let mut tree = Tree {
            nodes: vec![Node::new(None)],
            mask: self.mask,
            analyzer: &analyzer,
            rng: Rng::new(self.seed),
            lookahead: self.max_lookahead,
            exploration: self.exploration,
            lp_solves: 0,
            solution: None,
            stopped: false,
        };
        let mut root = 0usize;
        let mut iterations = 0u64;
        while !state.done() && state.steps() < state.max_steps {
            budget.decision();
            for i in 0..self.iterations {
                // At least one iteration a decision, so the build goes on.
                if i > 0 && budget.decision_spent() {
                    break;
                }
                iterations += 1;
                if !tree.stopped {
                    tree.iterate(&mut state, root, budget);
                }
                if tree.stopped {
                    return Err(PlanError::TimeLimit {
                        best_covered: state.built.len(),
                        target: state.target.voxels.len(),
                        nodes: iterations,
                        best_partial: state.assembly.placements(),
                        rejected: Rejected::default(),
                    });
                }
                if tree.solution.is_some() || tree.nodes[root].dead {
                    break;
                }
            }
            if let Some(steps) = tree.solution.take() {
                return Ok(self.outcome(state, steps, iterations, tree.lp_solves));
            }
            let Some(child) = tree.best_child(root) else {
                // No valid action is left, or each leads to a dead end: the
                // episode is truncated.
                return Err(PlanError::Exhausted {
                    nodes: iterations,
                    rejected: Rejected::default(),
                });
            };
            let p = tree.nodes[child].action.expect("a child has an action");
            state.apply(p);
            root = child;
        }
        if state.done() {
            let steps = state.assembly.placements();
            return Ok(self.outcome(state, steps, iterations, tree.lp_solves));
        }
        Err(PlanError::Exhausted {
            nodes: iterations,
            rejected: Rejected::default(),
        })
    }
}

impl MctsPlanner {
    fn outcome(
        &self,
        mut state: BuildState,
        steps: Vec<Placement>,
        nodes: u64,
        lp: u64,
    ) -> PlanOutcome {
        while state.undo().is_some() {}
        let (step_scores, manipulations) = if self.mask.runs_stability() {
            let report = mask::check_plan(state, &steps, self.mask, &self.analyzer);
            report
                .steps
                .iter()
                .map(|s| (s.max_score, s.manipulation))
                .unzip()
        } else {
            (vec![None; steps.len()], vec![None; steps.len()])
        };
        PlanOutcome {
            steps,
            step_scores,
            manipulations,
            nodes,
            lp_solves: lp,
        }
    }
}

impl Tree<'_> {
    /// One iteration from `root` (whose state is `state`); leaves `state` as
    /// it was. The budget is asked before every placement the iteration tries,
    /// so an iteration stops mid-rollout when it runs out (`stopped`).
    fn iterate(&mut self, state: &mut BuildState, root: usize, budget: &mut dyn Budget) {
        let mut path = vec![root];
        let mut applied = 0usize;
        let mut node = root;
        // Selection and expansion.
        loop {
            if state.done() || state.steps() >= state.max_steps {
                break;
            }
            if self.nodes[node].untried.is_none() {
                // A state with a voxel no step can fill has nothing to try:
                // it is dead at once, not after its subtree is exhausted.
                let mut cheap =
                    mask::cheap_actions_or_dead_end(state, self.mask).unwrap_or_default();
                self.rng.shuffle(&mut cheap);
                self.nodes[node].untried = Some(cheap);
            }
            if self.out_of_budget(budget) {
                break;
            }
            if let Some(p) = self.draw_untried(state, node, budget) {
                let child = self.nodes.len();
                self.nodes.push(Node::new(Some(p)));
                self.nodes[node].children.push(child);
                state.apply(p);
                applied += 1;
                path.push(child);
                break;
            }
            let Some(next) = self.select(node) else { break };
            let p = self.nodes[next].action.expect("a child has an action");
            state.apply(p);
            applied += 1;
            path.push(next);
            node = next;
        }
        // A node whose valid actions are all expanded and dead (or that has
        // none) is dead, and so is every node above it whose other children
        // are dead too.
        // The leaf at the step limit is dead too.
        if !self.stopped && !state.done() {
            let leaf = path.len() - 1;
            for (i, &n) in path.iter().enumerate().rev() {
                let node = &self.nodes[n];
                let at_limit = i == leaf && state.steps() >= state.max_steps;
                let expanded = node.untried.as_ref().is_some_and(|u| u.is_empty());
                if !(at_limit || expanded && node.children.iter().all(|&c| self.nodes[c].dead)) {
                    break;
                }
                self.nodes[n].dead = true;
            }
        }
        // Rollout.
        let rolled = self.rollout(state, budget);
        let reward = state.built.len() as f64 / state.target.voxels.len() as f64;
        if state.done() {
            self.solution = Some(state.assembly.placements());
        }
        for _ in 0..rolled + applied {
            state.undo();
        }
        for n in path {
            self.nodes[n].visits += 1;
            self.nodes[n].value += reward;
        }
    }

    /// Whether the budget is spent (remembered in `stopped`).
    fn out_of_budget(&mut self, budget: &mut dyn Budget) -> bool {
        self.stopped = self.stopped || budget.exhausted();
        self.stopped
    }

    /// Pops untried actions of `node` until one passes S; `None` when none is
    /// left or the budget ran out.
    fn draw_untried(
        &mut self,
        state: &mut BuildState,
        node: usize,
        budget: &mut dyn Budget,
    ) -> Option<Placement> {
        loop {
            if self.out_of_budget(budget) {
                return None;
            }
            let p = self.nodes[node].untried.as_mut()?.pop()?;
            if self.passes_s(state, &p) {
                return Some(p);
            }
        }
    }

    /// The rest of the pipeline (the path to the plate, then S and U) on an
    /// action that passes the preset's own cheap constraints. The tree draws
    /// from those, so that its random order is that of the preset's actions.
    fn passes_s(&mut self, state: &mut BuildState, p: &Placement) -> bool {
        if !self.mask.runs_stability() {
            return true;
        }
        if mask::check_cheap(state, p, self.mask.cheap_stage()).is_err() {
            return false;
        }
        self.lp_solves += 1;
        mask::check_costly(state, p, self.mask, self.analyzer, None).is_ok()
    }

    /// The action to take at `node`: its most visited child that is not a
    /// dead end (ties: the higher value).
    fn best_child(&self, node: usize) -> Option<usize> {
        self.nodes[node]
            .children
            .iter()
            .copied()
            .filter(|&c| !self.nodes[c].dead)
            .max_by(|&a, &b| {
                let (na, nb) = (&self.nodes[a], &self.nodes[b]);
                na.visits
                    .cmp(&nb.visits)
                    .then(na.value.total_cmp(&nb.value))
            })
    }

    /// The UCT choice among expanded children that are not dead ends.
    fn select(&self, node: usize) -> Option<usize> {
        let n = &self.nodes[node];
        let ln = f64::from(n.visits.max(1)).ln();
        n.children
            .iter()
            .copied()
            .filter(|&c| !self.nodes[c].dead)
            .max_by(|&a, &b| {
                let u = |c: usize| {
                    let c = &self.nodes[c];
                    let v = f64::from(c.visits.max(1));
                    c.value / v + self.exploration * (ln / v).sqrt()
                };
                u(a).total_cmp(&u(b))
            })
    }

    /// A random rollout under the mask; returns the steps it applied.
    fn rollout(&mut self, state: &mut BuildState, budget: &mut dyn Budget) -> usize {
        let mut applied = 0;
        while applied < self.lookahead && !state.done() && state.steps() < state.max_steps {
            // It ends where a voxel can no longer be filled.
            let Ok(mut cands) = mask::cheap_actions_or_dead_end(state, self.mask) else {
                break;
            };
            let mut chosen = None;
            while !cands.is_empty() && !self.out_of_budget(budget) {
                let p = cands.swap_remove(self.rng.below(cands.len()));
                if self.passes_s(state, &p) {
                    chosen = Some(p);
                    break;
                }
            }
            let Some(p) = chosen else { break };
            state.apply(p);
            applied += 1;
        }
        applied
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brick::{Inventory, Library};
    use crate::grid::{Dims, Shape};
    use crate::plan::NodeBudget;

    #[test]
    fn mcts_builds_a_small_wall_and_its_plan_checks() {
        let lib = Library::standard();
        let d = Dims::new(4, 1, 2).unwrap();
        let cells: Vec<_> = (0..4).flat_map(|x| [[x, 0, 0], [x, 0, 1]]).collect();
        let shape = Shape::new("wall", d, &cells).unwrap();
        let state = BuildState::new(lib.clone(), shape, Inventory::paper(&lib), 60);
        let mut planner = MctsPlanner::new(Mask::Full, 1);
        let out = planner
            .plan(state.clone(), &mut NodeBudget(10_000))
            .expect("a 4x1x2 wall is easy");
        let report = mask::check_plan(state, &out.steps, Mask::Full, &Analyzer::new());
        assert_eq!(report.fault, None);
        assert_eq!(out.step_scores.len(), out.steps.len());
    }

    #[test]
    fn mcts_reports_the_budget() {
        let lib = Library::standard();
        let d = Dims::new(8, 8, 3).unwrap();
        let cells: Vec<_> = (0..64).map(|i| [i % 8, i / 8, 0]).collect();
        let shape = Shape::new("slab", d, &cells).unwrap();
        let state = BuildState::new(lib.clone(), shape, Inventory::paper(&lib), 60);
        let err = MctsPlanner::new(Mask::Operable, 0)
            .plan(state, &mut NodeBudget(0))
            .unwrap_err();
        assert!(matches!(err, PlanError::TimeLimit { .. }), "{err:?}");
    }
    /// A budget whose every decision is spent at once: one iteration per
    /// decision, however many `iterations` allows.
    #[test]
    fn a_spent_decision_takes_the_best_action_after_one_iteration() {
        struct OneEach {
            decisions: u64,
        }
        impl Budget for OneEach {
            fn exhausted(&mut self) -> bool {
                false
            }
            fn decision(&mut self) {
                self.decisions += 1;
            }
            fn decision_spent(&mut self) -> bool {
                true
            }
        }
        let lib = Library::standard();
        let d = Dims::new(4, 2, 3).unwrap();
        let cells: Vec<_> = (0..24).map(|i| [i % 4, (i / 4) % 2, i / 8]).collect();
        let shape = Shape::new("block", d, &cells).unwrap();
        let state = BuildState::new(lib.clone(), shape, Inventory::paper(&lib), 60);
        let mut planner = MctsPlanner::new(Mask::Full, 3);
        planner.iterations = 1000;
        let mut budget = OneEach { decisions: 0 };
        // One rollout a decision is nearly a random walk: it may dead-end.
        let nodes = match planner.plan(state.clone(), &mut budget) {
            Ok(out) => {
                let report = mask::check_plan(state, &out.steps, Mask::Full, &Analyzer::new());
                assert_eq!(report.fault, None);
                out.nodes
            }
            Err(PlanError::Exhausted { nodes, .. }) => nodes,
            Err(e) => panic!("{e:?}"),
        };
        assert!(budget.decisions > 1);
        assert_eq!(nodes, budget.decisions);
    }
    /// A column of two voxels with one 1×1 in stock: after the first brick no
    /// action is valid. The dead root ends the search at once, not after a
    /// million idle iterations.
    #[test]
    fn a_dead_end_ends_the_search_at_once() {
        let lib = Library::standard();
        let d = Dims::new(1, 1, 2).unwrap();
        let shape = Shape::new("column", d, &[[0, 0, 0], [0, 0, 1]]).unwrap();
        let mut inventory = Inventory::paper(&lib);
        for (k, c) in inventory.counts.iter_mut().enumerate() {
            *c = u32::from(lib.kind(k).studs() == 1);
        }
        let state = BuildState::new(lib.clone(), shape, inventory, 60);
        let mut planner = MctsPlanner::new(Mask::Full, 0);
        planner.iterations = 1_000_000;
        let err = planner.plan(state, &mut NodeBudget(u64::MAX)).unwrap_err();
        let PlanError::Exhausted { nodes, .. } = err else {
            panic!("{err:?}")
        };
        assert!(nodes < 10, "{nodes} iterations");
    }

    /// A start with a cell shut in between two built bricks is dead before
    /// any of its valid actions (the other column's) is tried.
    #[test]
    fn a_voxel_no_step_can_fill_kills_the_node_at_once() {
        let lib = Library::standard();
        let k11 = lib.index_of(10).unwrap();
        let d = Dims::new(2, 1, 3).unwrap();
        let cells: Vec<[u32; 3]> = (0..6).map(|i| d.cell(i)).collect();
        let shape = Shape::new("columns", d, &cells).unwrap();
        let mut state = BuildState::new(lib.clone(), shape, Inventory::paper(&lib), 60);
        state.apply(Placement::new(&lib, k11, 0, 0, 0, 0));
        state.apply(Placement::new(&lib, k11, 0, 0, 2, 0));
        assert!(!mask::cheap_actions(&state, Mask::Full).is_empty());
        let mut planner = MctsPlanner::new(Mask::Full, 0);
        planner.iterations = 1_000_000;
        let err = planner.plan(state, &mut NodeBudget(u64::MAX)).unwrap_err();
        let PlanError::Exhausted { nodes, .. } = err else {
            panic!("{err:?}")
        };
        assert_eq!(nodes, 1, "only the root");
    }

    /// Selection and the decision pass a dead child by, however often it
    /// was visited.
    #[test]
    fn dead_children_are_never_chosen() {
        let analyzer = Analyzer::new();
        let p = Placement {
            kind: 0,
            x: 0,
            y: 0,
            z: 0,
            ori: 0,
        };
        let mut tree = Tree {
            nodes: vec![Node::new(None), Node::new(Some(p)), Node::new(Some(p))],
            mask: Mask::Full,
            analyzer: &analyzer,
            rng: Rng::new(0),
            lookahead: DEFAULT_LOOKAHEAD,
            exploration: std::f64::consts::SQRT_2,
            lp_solves: 0,
            solution: None,
            stopped: false,
        };
        tree.nodes[0].children = vec![1, 2];
        tree.nodes[0].visits = 11;
        (tree.nodes[1].visits, tree.nodes[1].value) = (10, 9.0);
        (tree.nodes[2].visits, tree.nodes[2].value) = (1, 0.1);
        // Alive, the most visited is taken, and UCT explores the other.
        assert_eq!(tree.best_child(0), Some(1));
        assert_eq!(tree.select(0), Some(2));
        tree.nodes[1].dead = true;
        assert_eq!(tree.best_child(0), Some(2));
        (tree.nodes[1].dead, tree.nodes[2].dead) = (false, true);
        assert_eq!(tree.select(0), Some(1));
        tree.nodes[1].dead = true;
        assert_eq!(tree.best_child(0), None);
        assert_eq!(tree.select(0), None);
    }
}
