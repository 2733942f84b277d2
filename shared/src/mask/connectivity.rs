//! Path to ground: the heuristic mask's stand-in for S. The brick must be
//! linked to the base plate through knob connections once placed.

use super::Rejection;
use crate::env::BuildState;
use crate::placement::Placement;

/// Accepts `p` when it sits on the plate or touches a grounded brick above or below.
pub fn check(state: &BuildState, p: &Placement) -> Result<(), Rejection> {
    if state.would_be_grounded(p) {
        Ok(())
    } else {
        Err(Rejection::Floating)
    }
}
