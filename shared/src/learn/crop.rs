//! The paper network's workspace cropped to the target: per-shape training
//! whose cost follows the target, not the workspace.
//!
//! The paper network has a logit per placement of its workspace and a first
//! dense layer of 32·X·Y × 512, so a 139-voxel target in a 20×20×20
//! workspace trains a network over 128,000 placements. Every brick of a
//! plan lies inside the target (T), so the placements outside its bounding
//! box are never valid; and every constraint looks at the build and the
//! target only, the same wherever the box sits on the plate: C (collision
//! with built bricks), I (stock), O (pressable from above or below, free
//! beyond the workspace), S (StableLego's forces do not depend on where the
//! structure stands). So the network trains on the target moved into a
//! workspace of its bounding box — x and y from the target's lowest to its
//! highest stud, z from the plate to its top layer — and deploys there, its
//! plan moved back. The robot mask (U) is the exception: its support tool
//! may stand anywhere on the plate, outside the target's box, so a robot
//! policy trains on the whole workspace.

use crate::env::BuildState;
use crate::error::{Error, Result};
use crate::grid::{Cell, Dims, Shape};
use crate::mask::Mask;
use crate::placement::Placement;

/// A box of the workspace: its lowest stud `(x, y)` (layers start at the
/// plate) and its size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Crop {
    /// The box's lowest stud in x and y.
    pub offset: [u32; 2],
    /// The box's size: the cropped workspace.
    pub dims: Dims,
}

/// Whether policies under `mask` (`None`: vanilla RL) may be cropped: every
/// preset but the robot's (see the module).
pub fn croppable(mask: Option<Mask>) -> bool {
    mask != Some(Mask::Robot)
}

impl Crop {
    /// The target's bounding box in x and y, from the plate to its top
    /// layer in z.
    pub fn around(target: &Shape) -> Crop {
        let mut lo = [u32::MAX; 2];
        let mut hi = [0u32; 3];
        for c in target.voxels.iter() {
            for k in 0..2 {
                lo[k] = lo[k].min(c[k]);
            }
            for k in 0..3 {
                hi[k] = hi[k].max(c[k]);
            }
        }
        let lo = if lo[0] == u32::MAX { [0, 0] } else { lo };
        let dims = Dims::new(hi[0] - lo[0] + 1, hi[1] - lo[1] + 1, hi[2] + 1)
            .expect("a box inside a valid workspace is valid");
        Crop { offset: lo, dims }
    }

    /// A crop of size `dims` holding `target`: at its bounding box's lowest
    /// corner, as long as the box fits in `dims` (a policy trained on a box
    /// of that size serves any target that fits).
    pub fn fitting(target: &Shape, dims: Dims) -> Option<Crop> {
        let b = Crop::around(target);
        (b.dims.x <= dims.x && b.dims.y <= dims.y && b.dims.z <= dims.z).then_some(Crop {
            offset: b.offset,
            dims,
        })
    }

    /// The smallest box size that holds the bounding box of each target
    /// (one network for shapes of one workspace).
    pub fn union_dims<'a>(targets: impl IntoIterator<Item = &'a Shape>) -> Option<Dims> {
        let mut ext: Option<[u32; 3]> = None;
        for t in targets {
            let d = Crop::around(t).dims;
            let e = ext.get_or_insert([1; 3]);
            *e = [e[0].max(d.x), e[1].max(d.y), e[2].max(d.z)];
        }
        ext.map(|e| Dims::new(e[0], e[1], e[2]).expect("boxes of valid workspaces"))
    }

    /// `c` in the crop's coordinates.
    fn inward(&self, c: Cell) -> Cell {
        [c[0] - self.offset[0], c[1] - self.offset[1], c[2]]
    }

    /// `target` moved into the crop (its paint with it); an error when a
    /// voxel falls outside the crop.
    pub fn shape(&self, target: &Shape) -> Result<Shape> {
        let mut cells = Vec::with_capacity(target.voxels.len());
        for c in target.voxels.iter() {
            if c[0] < self.offset[0] || c[1] < self.offset[1] {
                return Err(Error::format(
                    "voxels",
                    format!("cell {c:?} lies outside the crop at {:?}", self.offset),
                ));
            }
            cells.push(self.inward(c));
        }
        let mut moved = Shape::new(target.name.clone(), self.dims, &cells)?;
        for (c, code) in target.paint.iter() {
            moved.paint.set(self.inward(c), Some(code));
        }
        Ok(moved)
    }

    /// The start `start` moved into the crop: its target moved, the same
    /// library, stock, step limit and robot; nothing built.
    pub fn state(&self, start: &BuildState) -> Result<BuildState> {
        let mut s = BuildState::new(
            start.library.clone(),
            self.shape(&start.target)?,
            start.inventory.clone(),
            start.max_steps,
        );
        s.robot = start.robot.clone();
        Ok(s)
    }

    /// A placement of the crop moved back to the workspace.
    pub fn back(&self, p: Placement) -> Placement {
        Placement {
            x: p.x + self.offset[0],
            y: p.y + self.offset[1],
            ..p
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brick::{Inventory, Library};
    use crate::mask::valid_actions;
    use crate::rng::Rng;
    use crate::stability::Analyzer;

    fn shape(cells: &[Cell], dims: Dims) -> Shape {
        Shape::new("t", dims, cells).unwrap()
    }

    #[test]
    fn the_crop_is_the_targets_box_from_the_plate() {
        let d = Dims::new(20, 20, 20).unwrap();
        let s = shape(&[[5, 7, 0], [9, 7, 0], [6, 12, 3]], d);
        let c = Crop::around(&s);
        assert_eq!(c.offset, [5, 7]);
        assert_eq!((c.dims.x, c.dims.y, c.dims.z), (5, 6, 4));
        let moved = c.shape(&s).unwrap();
        let cells: Vec<Cell> = moved.voxels.iter().collect();
        assert_eq!(cells, vec![[0, 0, 0], [4, 0, 0], [1, 5, 3]]);
        let lib = Library::standard();
        let p = Placement::new(&lib, 0, 1, 5, 3, 0);
        assert_eq!(c.back(p), Placement { x: 6, y: 12, ..p });
        // A bigger crop fits it; a smaller one does not.
        assert!(Crop::fitting(&s, Dims::new(6, 6, 4).unwrap()).is_some());
        assert!(Crop::fitting(&s, Dims::new(4, 6, 4).unwrap()).is_none());
        let other = shape(&[[0, 0, 0], [7, 0, 1]], d);
        let u = Crop::union_dims([&s, &other]).unwrap();
        assert_eq!((u.x, u.y, u.z), (8, 6, 4));
        assert!(croppable(Some(Mask::Full)) && croppable(None));
        assert!(!croppable(Some(Mask::Robot)));
    }

    /// The mask in the crop is the mask in the workspace, moved: on random
    /// partial builds of a target in a big workspace, every preset but the
    /// robot's accepts the same placements (moved back) in both.
    #[test]
    fn every_preset_but_the_robots_accepts_the_same_placements_in_the_crop() {
        let lib = Library::standard();
        let d = Dims::new(14, 12, 6).unwrap();
        let mut rng = Rng::new(7);
        let analyzer = Analyzer::new();
        for trial in 0..6 {
            // A blob of columns and a bridge, away from the origin.
            let (ox, oy) = (3 + trial % 4, 2 + trial % 3);
            let mut cells = Vec::new();
            for x in 0..5 {
                for y in 0..3 {
                    let h = 1 + (x + y + trial) % 3;
                    for z in 0..h {
                        cells.push([ox + x, oy + y, z]);
                    }
                }
            }
            let target = shape(&cells, d);
            let full =
                BuildState::new(lib.clone(), target.clone(), Inventory::unlimited(&lib), 200);
            let crop = Crop::around(&target);
            let mut small = crop.state(&full).unwrap();
            let mut big = full.clone();
            for step in 0..8 {
                for mask in [Mask::Intuitive, Mask::Operable, Mask::Heuristic, Mask::Full] {
                    let mut in_crop: Vec<Placement> = valid_actions(&mut small, mask, &analyzer)
                        .into_iter()
                        .map(|p| crop.back(p))
                        .collect();
                    let mut in_full = valid_actions(&mut big, mask, &analyzer);
                    in_crop.sort_by_key(|p| (p.kind, p.x, p.y, p.z, p.ori));
                    in_full.sort_by_key(|p| (p.kind, p.x, p.y, p.z, p.ori));
                    assert_eq!(in_crop, in_full, "trial {trial} step {step} {mask:?}");
                }
                let valid = valid_actions(&mut small, Mask::Full, &analyzer);
                if valid.is_empty() {
                    break;
                }
                let p = valid[rng.below(valid.len())];
                small.apply(p);
                big.apply(crop.back(p));
            }
        }
    }
}
