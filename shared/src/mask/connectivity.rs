//! Path to ground: the heuristic mask's stand-in for S. The brick must be
//! linked to the base plate through knob connections once placed.

use super::Rejection;
use crate::env::BuildState;
use crate::grid::VoxelSet;
use crate::placement::Placement;

/// Accepts `p` when it sits on the plate or touches a grounded brick above or below.
pub fn check(state: &BuildState, p: &Placement) -> Result<(), Rejection> {
    if state.would_be_grounded(p) {
        Ok(())
    } else {
        Err(Rejection::Floating)
    }
}

/// Which of `all` (the placements that pass T∧C∧I∧O now) could ever be
/// linked to the plate: the least fixpoint of "sits on the plate, or
/// touches a grounded brick, or has a stud right above or below a cell
/// that a groundable placement covers". Conflicts between placements are
/// ignored, so this over-approximates what can be built, and a voxel that
/// no groundable placement covers is a dead end. Returns the flags and the
/// cells the groundable placements cover.
pub fn groundable(state: &BuildState, all: &[Placement], slot: &[u32]) -> (Vec<bool>, VoxelSet) {
    let dims = state.target.dims();
    let lib = &state.library;
    let feet: Vec<_> = all.iter().map(|p| p.footprint(lib)).collect();
    // Which placements cover each target voxel (by slot), as compressed
    // lists built by counting.
    let voxels = state.target.voxels.len();
    let mut start = vec![0u32; voxels + 1];
    for f in &feet {
        for c in f.cells() {
            start[slot[dims.index(c)] as usize + 1] += 1;
        }
    }
    for k in 0..voxels {
        start[k + 1] += start[k];
    }
    let mut next = start.clone();
    let mut list = vec![0u32; start[voxels] as usize];
    for (i, f) in feet.iter().enumerate() {
        for c in f.cells() {
            let s = slot[dims.index(c)] as usize;
            list[next[s] as usize] = i as u32;
            next[s] += 1;
        }
    }
    let mut g: Vec<bool> = all.iter().map(|p| state.would_be_grounded(p)).collect();
    let mut covered = VoxelSet::new(dims);
    let mut work: Vec<usize> = (0..all.len()).filter(|&i| g[i]).collect();
    // A placement becomes groundable when a cell right above or below one of
    // its cells is covered by a groundable placement: spread from each one.
    while let Some(i) = work.pop() {
        for c in feet[i].cells() {
            if covered.contains(c) {
                continue;
            }
            covered.insert(c);
            for z in [c[2].checked_sub(1), (c[2] + 1 < dims.z).then_some(c[2] + 1)] {
                let Some(z) = z else { continue };
                let s = slot[dims.index([c[0], c[1], z])];
                if s == u32::MAX {
                    continue;
                }
                let s = s as usize;
                for &j in &list[start[s] as usize..start[s + 1] as usize] {
                    if !g[j as usize] {
                        g[j as usize] = true;
                        work.push(j as usize);
                    }
                }
            }
        }
    }
    (g, covered)
}

/// Per cell of the workspace, its target voxel's slot (`u32::MAX` outside
/// the target).
pub fn voxel_slots(state: &BuildState) -> Vec<u32> {
    let dims = state.target.dims();
    let mut slot = vec![u32::MAX; dims.volume()];
    for (i, c) in state.target.voxels.iter().enumerate() {
        slot[dims.index(c)] = i as u32;
    }
    slot
}
