//! **I** — inventory: a brick of that kind is left.

use super::Rejection;
use crate::env::BuildState;
use crate::placement::Placement;

/// Accepts `p` when the inventory still has its kind.
pub fn check(state: &BuildState, p: &Placement) -> Result<(), Rejection> {
    if state.inventory.count(p.kind) > 0 {
        Ok(())
    } else {
        Err(Rejection::Inventory {
            brick_id: state.library.kind(p.kind).id,
        })
    }
}
