//! A placement (an action): which brick goes where, and the flat action index.

use serde::{Deserialize, Serialize};

use crate::brick::{KindIx, Library};
use crate::grid::{Cell, Dims};

/// A brick of kind `kind` at `(x, y, z)` with orientation `ori`.
///
/// With `ori = 0` a kind of size `[a, b]` covers `x ≤ i < x+a`, `y ≤ j < y+b`
/// of layer `z`; with `ori = 1` the sides swap.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Placement {
    /// Index of the kind in the library.
    pub kind: KindIx,
    /// Lowest stud x.
    pub x: u32,
    /// Lowest stud y.
    pub y: u32,
    /// Layer.
    pub z: u32,
    /// Orientation, 0 or 1 (always 0 for square kinds).
    pub ori: u8,
}

/// The axis-aligned studs a placement covers in its layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Footprint {
    /// Lowest x.
    pub x0: u32,
    /// Lowest y.
    pub y0: u32,
    /// One past the highest x.
    pub x1: u32,
    /// One past the highest y.
    pub y1: u32,
    /// Layer.
    pub z: u32,
}

impl Footprint {
    /// Whether the two footprints share a stud position (in any layers):
    /// one brick lies over or under the other where their layers touch.
    pub fn overlaps_in_plan(&self, other: &Footprint) -> bool {
        self.x0 < other.x1 && other.x0 < self.x1 && self.y0 < other.y1 && other.y0 < self.y1
    }

    /// The cells, x fastest.
    pub fn cells(self) -> impl Iterator<Item = Cell> {
        (self.y0..self.y1).flat_map(move |y| (self.x0..self.x1).map(move |x| [x, y, self.z]))
    }

    /// Number of studs.
    pub fn area(&self) -> u32 {
        (self.x1 - self.x0) * (self.y1 - self.y0)
    }

    /// Whether the footprint lies inside `dims`.
    pub fn inside(&self, dims: Dims) -> bool {
        self.x1 <= dims.x && self.y1 <= dims.y && self.z < dims.z
    }

    /// The same studs one layer up or down (`None` below layer 0).
    pub fn shifted(self, dz: i32) -> Option<Footprint> {
        let z = self.z as i64 + dz as i64;
        (z >= 0).then_some(Footprint {
            z: z as u32,
            ..self
        })
    }
}

impl Placement {
    /// A placement; square kinds get `ori = 0`.
    pub fn new(library: &Library, kind: KindIx, x: u32, y: u32, z: u32, ori: u8) -> Self {
        let ori = if library.kind(kind).is_square() {
            0
        } else {
            ori
        };
        Placement { kind, x, y, z, ori }
    }

    /// The studs it covers.
    pub fn footprint(&self, library: &Library) -> Footprint {
        let (dx, dy) = library.kind(self.kind).extent(self.ori);
        Footprint {
            x0: self.x,
            y0: self.y,
            x1: self.x + dx,
            y1: self.y + dy,
            z: self.z,
        }
    }

    /// The flat action index in a workspace of `dims`: kind, orientation,
    /// layer, y, x (x fastest).
    pub fn action_index(&self, dims: Dims) -> usize {
        ((((self.kind * 2 + self.ori as usize) * dims.z as usize + self.z as usize)
            * dims.y as usize
            + self.y as usize)
            * dims.x as usize)
            + self.x as usize
    }

    /// The placement of a flat action index (inverse of [`Placement::action_index`]).
    pub fn from_action_index(index: usize, dims: Dims) -> Placement {
        let x = index % dims.x as usize;
        let r = index / dims.x as usize;
        let y = r % dims.y as usize;
        let r = r / dims.y as usize;
        let z = r % dims.z as usize;
        let r = r / dims.z as usize;
        Placement {
            kind: r / 2,
            x: x as u32,
            y: y as u32,
            z: z as u32,
            ori: (r % 2) as u8,
        }
    }

    /// The number of flat action indices for a library and workspace.
    pub fn action_count(library: &Library, dims: Dims) -> usize {
        library.len() * 2 * dims.volume()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn footprint_and_orientation() {
        let lib = Library::standard();
        let k = lib.index_of(2).unwrap();
        let p = Placement::new(&lib, k, 1, 2, 3, 1);
        let f = p.footprint(&lib);
        assert_eq!((f.x0, f.y0, f.x1, f.y1, f.z), (1, 2, 5, 4, 3));
        assert_eq!(f.cells().count(), 8);
        let sq = Placement::new(&lib, lib.index_of(12).unwrap(), 0, 0, 0, 1);
        assert_eq!(sq.ori, 0);
    }

    #[test]
    fn action_index_round_trips() {
        let lib = Library::standard();
        let d = Dims::new(5, 6, 7).unwrap();
        let p = Placement {
            kind: 7,
            x: 4,
            y: 5,
            z: 6,
            ori: 1,
        };
        let i = p.action_index(d);
        assert!(i < Placement::action_count(&lib, d));
        assert_eq!(Placement::from_action_index(i, d), p);
        assert_eq!(Placement::action_count(&lib, d) - 1, i);
    }
}
