//! Wall-clock budgets for the planners: the shared crate has no clock, so its
//! searches ask a [`Budget`] when to stop, and this one answers from the time.

use std::time::{Duration, Instant};

use brickplan_shared::plan::Budget;

/// A deadline, optionally ticking a progress spinner with the node count.
pub struct Clock {
    deadline: Instant,
    bar: Option<indicatif::ProgressBar>,
    nodes: u64,
}

impl Clock {
    /// A budget that runs out `limit` from now.
    pub fn new(limit: Duration, bar: Option<indicatif::ProgressBar>) -> Self {
        Clock {
            deadline: Instant::now() + limit,
            bar,
            nodes: 0,
        }
    }

    /// The spinner, if any (to clear it when the search ends).
    pub fn bar(&self) -> Option<&indicatif::ProgressBar> {
        self.bar.as_ref()
    }
}

impl Budget for Clock {
    fn exhausted(&mut self) -> bool {
        self.nodes += 1;
        if let Some(bar) = &self.bar {
            if self.nodes.is_multiple_of(16) {
                bar.set_message(format!("{} search nodes", self.nodes));
                bar.tick();
            }
        }
        Instant::now() >= self.deadline
    }
}
