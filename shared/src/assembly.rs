//! An assembly: the bricks placed so far, the occupancy grid and the contact
//! graph (who rests on whom, who touches whom).

use crate::brick::Library;
use crate::grid::{Cell, Dims};
use crate::placement::{Footprint, Placement};

/// A brick that is part of an assembly, with what the physics needs of its kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlacedBrick {
    /// Where it is.
    pub placement: Placement,
    /// The studs it covers.
    pub footprint: Footprint,
    /// Its mass in kg.
    pub mass_kg: f64,
    /// Whether its connections have 4 contact points (1×N) rather than 3 (2×N).
    pub four_point: bool,
}

const EMPTY: u32 = u32::MAX;

/// Placed bricks and the occupancy of every cell.
///
/// Bricks are indexed in the order they were placed. [`Assembly::pop`] undoes
/// the last placement, which is what search planners need.
#[derive(Debug, Clone)]
pub struct Assembly {
    dims: Dims,
    bricks: Vec<PlacedBrick>,
    occ: Vec<u32>,
}

/// Which brick (if any) a placement would overlap.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Obstruction {
    /// The footprint leaves the workspace.
    OutsideWorkspace,
    /// The footprint overlaps brick `index` at `cell`.
    Brick {
        /// Index of the brick in place.
        index: usize,
        /// A shared cell.
        cell: Cell,
    },
}

impl Assembly {
    /// An empty assembly in a workspace.
    pub fn new(dims: Dims) -> Self {
        Assembly {
            dims,
            bricks: Vec::new(),
            occ: vec![EMPTY; dims.volume()],
        }
    }

    /// The workspace.
    pub fn dims(&self) -> Dims {
        self.dims
    }

    /// The bricks in placement order.
    pub fn bricks(&self) -> &[PlacedBrick] {
        &self.bricks
    }

    /// The placements in build order (the plan that built this assembly).
    pub fn placements(&self) -> Vec<Placement> {
        self.bricks.iter().map(|b| b.placement).collect()
    }

    /// Number of bricks.
    pub fn len(&self) -> usize {
        self.bricks.len()
    }

    /// Whether nothing is placed.
    pub fn is_empty(&self) -> bool {
        self.bricks.is_empty()
    }

    /// The brick occupying `c`, if any (cells outside the workspace are empty).
    #[inline]
    pub fn occupant(&self, c: Cell) -> Option<usize> {
        if !self.dims.contains(c) {
            return None;
        }
        let v = self.occ[self.dims.index(c)];
        (v != EMPTY).then_some(v as usize)
    }

    /// Whether `c` is occupied.
    #[inline]
    pub fn occupied(&self, c: Cell) -> bool {
        self.occupant(c).is_some()
    }

    /// What stops `footprint` from being placed, if anything.
    pub fn obstruction(&self, footprint: Footprint) -> Option<Obstruction> {
        if !footprint.inside(self.dims) {
            return Some(Obstruction::OutsideWorkspace);
        }
        footprint.cells().find_map(|c| {
            self.occupant(c)
                .map(|index| Obstruction::Brick { index, cell: c })
        })
    }

    /// Places a brick; fails without change when it does not fit.
    pub fn place(&mut self, library: &Library, p: Placement) -> Result<usize, Obstruction> {
        let footprint = p.footprint(library);
        if let Some(o) = self.obstruction(footprint) {
            return Err(o);
        }
        let kind = library.kind(p.kind);
        let index = self.bricks.len();
        for c in footprint.cells() {
            let i = self.dims.index(c);
            self.occ[i] = index as u32;
        }
        self.bricks.push(PlacedBrick {
            placement: p,
            footprint,
            mass_kg: kind.mass_kg,
            four_point: kind.four_point(),
        });
        Ok(index)
    }

    /// Sets the mass of brick `b` (kg; negative for a virtual brick that
    /// pushes up, as a robot's support does).
    pub fn set_mass(&mut self, b: usize, kg: f64) {
        if let Some(brick) = self.bricks.get_mut(b) {
            brick.mass_kg = kg;
        }
    }

    /// The same bricks in a workspace that is `extra` layers taller (room for
    /// virtual bricks above the top layer).
    pub fn taller(&self, library: &Library, extra: u32) -> Assembly {
        let d = self.dims;
        let dims = Dims {
            z: d.z + extra,
            ..d
        };
        let mut out = Assembly::new(dims);
        for b in &self.bricks {
            // The bricks fit: they fitted in the lower workspace.
            let i = out.place(library, b.placement).unwrap_or(usize::MAX);
            out.set_mass(i, b.mass_kg);
        }
        out
    }

    /// The same bricks (masses included) listed in `order`: `order[i]` is
    /// the brick that comes `i`-th. `order` must hold every index once
    /// (panics on one out of range).
    pub fn relisted(&self, order: &[usize]) -> Assembly {
        debug_assert_eq!(order.len(), self.bricks.len());
        let mut out = Assembly::new(self.dims);
        for &b in order {
            let brick = self.bricks[b];
            for c in brick.footprint.cells() {
                let i = out.dims.index(c);
                out.occ[i] = out.bricks.len() as u32;
            }
            out.bricks.push(brick);
        }
        out
    }

    /// Removes the last brick placed.
    pub fn pop(&mut self) -> Option<PlacedBrick> {
        let b = self.bricks.pop()?;
        for c in b.footprint.cells() {
            let i = self.dims.index(c);
            self.occ[i] = EMPTY;
        }
        Some(b)
    }

    /// Bricks directly below brick `b` (each once), in ascending order.
    pub fn below(&self, b: usize) -> Vec<usize> {
        self.layer_neighbours(b, -1)
    }

    /// Bricks directly above brick `b` (each once), in ascending order.
    pub fn above(&self, b: usize) -> Vec<usize> {
        self.layer_neighbours(b, 1)
    }

    fn layer_neighbours(&self, b: usize, dz: i32) -> Vec<usize> {
        let mut out: Vec<usize> = match self.bricks[b].footprint.shifted(dz) {
            Some(f) => f.cells().filter_map(|c| self.occupant(c)).collect(),
            None => Vec::new(),
        };
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Whether brick `b` sits on the base plate.
    pub fn on_base(&self, b: usize) -> bool {
        self.bricks[b].footprint.z == 0
    }

    /// Whether every brick is connected to the base plate through knob
    /// connections (the path-to-ground check of the heuristic mask).
    pub fn all_grounded(&self) -> bool {
        self.grounded().iter().all(|&g| g)
    }

    /// For each brick, whether a chain of knob connections links it to the base plate.
    pub fn grounded(&self) -> Vec<bool> {
        let n = self.bricks.len();
        let mut seen = vec![false; n];
        let mut stack: Vec<usize> = (0..n).filter(|&b| self.on_base(b)).collect();
        for &b in &stack {
            seen[b] = true;
        }
        while let Some(b) = stack.pop() {
            for nb in self.below(b).into_iter().chain(self.above(b)) {
                if !seen[nb] {
                    seen[nb] = true;
                    stack.push(nb);
                }
            }
        }
        seen
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn place_collide_pop() {
        let lib = Library::standard();
        let d = Dims::new(6, 6, 3).unwrap();
        let mut a = Assembly::new(d);
        let k24 = lib.index_of(2).unwrap();
        let k11 = lib.index_of(10).unwrap();
        a.place(&lib, Placement::new(&lib, k24, 0, 0, 0, 0))
            .unwrap();
        let e = a
            .place(&lib, Placement::new(&lib, k11, 1, 3, 0, 0))
            .unwrap_err();
        assert_eq!(
            e,
            Obstruction::Brick {
                index: 0,
                cell: [1, 3, 0]
            }
        );
        assert_eq!(
            a.place(&lib, Placement::new(&lib, k24, 3, 0, 0, 1)),
            Err(Obstruction::OutsideWorkspace)
        );
        a.place(&lib, Placement::new(&lib, k11, 1, 3, 1, 0))
            .unwrap();
        assert_eq!(a.below(1), vec![0]);
        assert_eq!(a.above(0), vec![1]);
        assert!(a.all_grounded());
        a.place(&lib, Placement::new(&lib, k11, 5, 5, 1, 0))
            .unwrap();
        assert_eq!(a.grounded(), vec![true, true, false]);
        a.pop();
        a.pop();
        assert!(!a.occupied([1, 3, 1]));
        assert_eq!(a.len(), 1);
    }
}
