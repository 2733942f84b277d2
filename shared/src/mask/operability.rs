//! **O** — operable: the layer right above or right below the brick's
//! footprint is free, so it can be pressed on. The base plate counts as
//! occupied below `z = 0`; above the workspace's top layer is free.

use super::Rejection;
use crate::env::BuildState;
use crate::placement::Placement;

/// Accepts `p` when it can be pressed from above or from below.
pub fn check(state: &BuildState, p: &Placement) -> Result<(), Rejection> {
    let f = p.footprint(&state.library);
    let free = |dz: i32| {
        f.shifted(dz)
            .is_some_and(|g| g.cells().all(|c| !state.assembly.occupied(c)))
    };
    if free(1) || (p.z > 0 && free(-1)) {
        Ok(())
    } else {
        Err(Rejection::Operability)
    }
}
