//! Wall-clock budgets for the planners: the shared crate has no clock, so its
//! searches ask a [`Budget`] when to stop, and this one answers from the time.

use std::time::{Duration, Instant};

use brickplan_shared::limits;
use brickplan_shared::plan::Budget;
use brickplan_shared::stability::{Analyzer, Interrupt};

/// `analyzer`, interrupted [`limits::EXPLAIN_SECONDS`] from now: what a
/// planner that gave up may spend explaining why.
pub fn explaining(analyzer: &Analyzer) -> Analyzer {
    let c = Clock::new(Duration::from_secs_f64(limits::EXPLAIN_SECONDS), None);
    analyzer.interrupted_by(c.interrupt())
}

/// A deadline, optionally ticking a progress spinner: the best partial
/// build's voxels and steps, the search nodes, the time.
pub struct Clock {
    started: Instant,
    deadline: Instant,
    bar: Option<indicatif::ProgressBar>,
    nodes: u64,
    /// Best partial build: (covered, target, steps).
    best: Option<(usize, usize, usize)>,
    /// Time per decision of a planner that commits to one action at a time
    /// (MCTS), and when the current decision's time ends.
    step: Option<(Duration, Instant)>,
}

impl Clock {
    /// A budget that runs out `limit` from now.
    pub fn new(limit: Duration, bar: Option<indicatif::ProgressBar>) -> Self {
        let now = Instant::now();
        Clock {
            started: now,
            deadline: now + limit,
            bar,
            nodes: 0,
            best: None,
            step: None,
        }
    }

    /// The budget with `per_step` for each decision of a planner that
    /// commits to one action at a time (the paper's MCTS regime: about 15 s
    /// a step); the whole search still ends at the deadline.
    pub fn with_step_limit(mut self, per_step: Duration) -> Self {
        self.step = Some((per_step, Instant::now() + per_step));
        self
    }

    /// The spinner, if any (to clear it when the search ends).
    pub fn bar(&self) -> Option<&indicatif::ProgressBar> {
        self.bar.as_ref()
    }
}

impl Clock {
    fn message(&self) -> String {
        let t = self.started.elapsed().as_secs_f64();
        match self.best {
            Some((covered, target, steps)) => format!(
                "{covered} of {target} voxels covered ({:.0}%) in {steps} steps, {} search nodes, {t:.1} s",
                100.0 * covered as f64 / target.max(1) as f64,
                self.nodes
            ),
            None => format!("{} search nodes, {t:.1} s", self.nodes),
        }
    }
}

impl Budget for Clock {
    fn exhausted(&mut self) -> bool {
        self.nodes += 1;
        if let Some(bar) = &self.bar {
            if self.nodes.is_multiple_of(16) {
                bar.set_message(self.message());
                bar.tick();
            }
        }
        Instant::now() >= self.deadline
    }

    fn progress(&mut self, covered: usize, target: usize, steps: usize) {
        self.best = Some((covered, target, steps));
        if let Some(bar) = &self.bar {
            bar.set_message(self.message());
        }
    }

    fn decision(&mut self) {
        if let Some((per_step, end)) = &mut self.step {
            *end = Instant::now() + *per_step;
        }
    }

    fn decision_spent(&mut self) -> bool {
        self.step.is_some_and(|(_, end)| Instant::now() >= end)
    }

    fn interrupt(&self) -> Interrupt {
        let deadline = self.deadline;
        Interrupt::when(move || Instant::now() >= deadline)
    }
}
