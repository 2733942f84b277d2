//! **S** — stable: after the step, every brick scores at most 0.99
//! ([`crate::stability::TIE_THRESHOLD`]) under StableLego's force model.

use super::Rejection;
use crate::env::State;
use crate::placement::Placement;
use crate::stability::{Analysis, Analyzer};

/// Places `p` tentatively, analyses the component it joins, and takes it back.
/// Returns the analysis when the step passes. `p` must be collision-free.
pub fn check(state: &mut State, p: &Placement, analyzer: &Analyzer) -> Result<Analysis, Rejection> {
    state.apply(*p);
    let new = state.assembly.len() - 1;
    let a = analyzer.analyse_around(&state.assembly, new);
    state.undo();
    if a.passes() {
        Ok(a)
    } else {
        let (brick, score) = a.weakest().unwrap_or((new, 1.0));
        Err(Rejection::Stability {
            brick,
            score,
            failure: a.failure_of(brick),
        })
    }
}
