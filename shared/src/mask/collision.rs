//! **C** — collision-free: the brick overlaps nothing built and stays in the workspace.

use super::Rejection;
use crate::assembly::Obstruction;
use crate::env::BuildState;
use crate::placement::Placement;

/// Accepts `p` when its cells are free and inside the workspace.
pub fn check(state: &BuildState, p: &Placement) -> Result<(), Rejection> {
    match state.assembly.obstruction(p.footprint(&state.library)) {
        None => Ok(()),
        Some(Obstruction::OutsideWorkspace) => Err(Rejection::OutsideWorkspace),
        Some(Obstruction::Brick { index, cell }) => {
            Err(Rejection::Collision { cell, brick: index })
        }
    }
}
