//! Self-supervised shape generation (the paper's §Self-supervised Shape
//! Generation): grow a random structure with actions valid under the full
//! mask, then take the voxels it covers as a target and the sequence itself as
//! a witness plan.
//!
//! For each shape a length is drawn uniformly in `1..=max_steps`. The first
//! brick goes anywhere on the plate; each later brick is drawn uniformly among
//! the placements valid under C ∧ I ∧ O ∧ S (T is vacuous while growing) with
//! `|x_t − x_{t−1}| ≤ 2` and `|y_t − y_{t−1}| ≤ 2`. Growth stops early when no
//! such placement is left. The result is cropped to its bounding box in x and
//! y (the plate is unbounded, so translation changes nothing physical).

use crate::brick::{Inventory, Library};
use crate::env::BuildState;
use crate::error::Result;
use crate::grid::{Cell, Dims, Shape};
use crate::mask::{self, Mask, ScoreBoard};
use crate::placement::Placement;
use crate::rng::Rng;
use crate::stability::Analyzer;

/// The largest step between consecutive bricks, in studs along x and y.
pub const MAX_STRIDE: u32 = 2;

/// A generated shape and its witness.
#[derive(Debug, Clone)]
pub struct Generated {
    /// The covered voxels, cropped to their bounding box in x and y.
    pub shape: Shape,
    /// The growing sequence, translated like the shape: a valid plan for it.
    pub steps: Vec<Placement>,
    /// The weakest brick's score after each step.
    pub step_scores: Vec<Option<f64>>,
}

/// Grows one shape in a workspace of `dims` with at most `max_steps` bricks.
pub fn generate(
    name: &str,
    library: &Library,
    inventory: &Inventory,
    dims: Dims,
    max_steps: usize,
    rng: &mut Rng,
    analyzer: &Analyzer,
) -> Result<Generated> {
    let all: Vec<Cell> = (0..dims.volume()).map(|i| dims.cell(i)).collect();
    let space = Shape::new(name, dims, &all)?;
    let mut state = BuildState::new(library.clone(), space, inventory.clone(), max_steps.max(1));
    let length = 1 + rng.below(max_steps.max(1));
    let mut board = ScoreBoard::default();
    let mut scores = Vec::new();
    let mut last: Option<Placement> = None;
    for _ in 0..length {
        let mut cands = candidates(&state, last.as_ref());
        rng.shuffle(&mut cands);
        let mut chosen = None;
        for p in cands {
            if let Ok(a) = mask::stability::check(&mut state, &p, analyzer) {
                chosen = Some((p, a));
                break;
            }
        }
        let Some((p, a)) = chosen else { break };
        board.record(state.steps(), &a);
        scores.push(Some(board.max()));
        state.apply(p);
        last = Some(p);
    }
    let steps: Vec<Placement> = state.assembly.placements();
    crop(name, library, &steps, scores)
}

/// Placements that pass C ∧ I ∧ O and could be linked to the plate, within
/// the stride of the last brick (anywhere on the plate for the first).
fn candidates(state: &BuildState, last: Option<&Placement>) -> Vec<Placement> {
    let dims = state.target.dims();
    let (xs, ys, zs) = match last {
        None => (0..dims.x, 0..dims.y, 0..1),
        Some(l) => (
            l.x.saturating_sub(MAX_STRIDE)..(l.x + MAX_STRIDE + 1).min(dims.x),
            l.y.saturating_sub(MAX_STRIDE)..(l.y + MAX_STRIDE + 1).min(dims.y),
            0..dims.z,
        ),
    };
    let mut out = Vec::new();
    for (kind, ori, (dx, dy)) in mask::stocked_orientations(state) {
        for z in zs.clone() {
            for y in ys.clone() {
                for x in xs.clone() {
                    if x + dx > dims.x || y + dy > dims.y {
                        continue;
                    }
                    let p = Placement { kind, x, y, z, ori };
                    if mask::check_cheap(state, &p, Mask::Full).is_ok()
                        && state.would_be_grounded(&p)
                    {
                        out.push(p);
                    }
                }
            }
        }
    }
    out
}

fn crop(
    name: &str,
    library: &Library,
    steps: &[Placement],
    step_scores: Vec<Option<f64>>,
) -> Result<Generated> {
    let fps: Vec<_> = steps.iter().map(|p| p.footprint(library)).collect();
    let x0 = fps.iter().map(|f| f.x0).min().unwrap_or(0);
    let y0 = fps.iter().map(|f| f.y0).min().unwrap_or(0);
    let x1 = fps.iter().map(|f| f.x1).max().unwrap_or(1);
    let y1 = fps.iter().map(|f| f.y1).max().unwrap_or(1);
    let z1 = fps.iter().map(|f| f.z + 1).max().unwrap_or(1);
    let dims = Dims::new(x1 - x0, y1 - y0, z1).map_err(|e| e.at("size"))?;
    let steps: Vec<Placement> = steps
        .iter()
        .map(|p| Placement {
            x: p.x - x0,
            y: p.y - y0,
            ..*p
        })
        .collect();
    let cells: Vec<Cell> = steps
        .iter()
        .flat_map(|p| p.footprint(library).cells())
        .collect();
    Ok(Generated {
        shape: Shape::new(name, dims, &cells)?,
        steps,
        step_scores,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::DEFAULT_MAX_STEPS;
    use crate::mask::check_plan;

    #[test]
    fn generated_witness_passes_the_full_mask_and_is_reproducible() {
        let lib = Library::standard();
        let inv = Inventory::paper(&lib);
        let dims = Dims::new(12, 12, 6).unwrap();
        let an = Analyzer::new();
        for seed in 0..6 {
            let g = generate("g", &lib, &inv, dims, 12, &mut Rng::new(seed), &an).unwrap();
            assert!(!g.steps.is_empty() && g.steps.len() <= 12);
            assert_eq!(g.step_scores.len(), g.steps.len());
            let state =
                BuildState::new(lib.clone(), g.shape.clone(), inv.clone(), DEFAULT_MAX_STEPS);
            let report = check_plan(state, &g.steps, Mask::Full, &an);
            assert_eq!(report.fault, None, "seed {seed}");
            // Consecutive bricks stay within the stride.
            for w in g.steps.windows(2) {
                assert!(w[0].x.abs_diff(w[1].x) <= MAX_STRIDE);
                assert!(w[0].y.abs_diff(w[1].y) <= MAX_STRIDE);
            }
            let again = generate("g", &lib, &inv, dims, 12, &mut Rng::new(seed), &an).unwrap();
            assert_eq!(again.steps, g.steps);
        }
    }
}
