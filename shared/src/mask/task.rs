//! **T** — task-oriented: the brick lies inside the target shape.

use super::Rejection;
use crate::env::BuildState;
use crate::placement::Placement;

/// Accepts `p` when every cell it covers is a target voxel.
pub fn check(state: &BuildState, p: &Placement) -> Result<(), Rejection> {
    let f = p.footprint(&state.library);
    match f.cells().find(|&c| !state.target.voxels.contains(c)) {
        Some(cell) => Err(Rejection::Task { cell }),
        None => Ok(()),
    }
}
