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
    /// Per brick: the bricks it touches (above, below or beside), kept as
    /// bricks come and go, so the contact graph's floods (a component, a
    /// memo key) read lists instead of probing the grid around every brick.
    /// A brick's later neighbours come after its earlier ones, in placement
    /// order, so a pop takes the popped brick off the end of each list.
    contacts: Vec<Contacts>,
}

/// One brick's neighbours in the contact graph (inline up to a dozen: no
/// allocation per brick, so cloning an assembly stays a copy).
type Contacts = smallvec::SmallVec<[u32; 12]>;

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
            contacts: Vec::new(),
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
        self.push_brick(PlacedBrick {
            placement: p,
            footprint,
            mass_kg: kind.mass_kg,
            four_point: kind.four_point(),
        });
        Ok(index)
    }

    /// Adds a brick whose footprint is free: the grid and the contact lists.
    fn push_brick(&mut self, brick: PlacedBrick) {
        let index = self.bricks.len() as u32;
        for c in brick.footprint.cells() {
            let i = self.dims.index(c);
            self.occ[i] = index;
        }
        self.bricks.push(brick);
        let mut mine = Contacts::new();
        self.probe_contacts(index as usize, &mut mine);
        for &o in &mine {
            self.contacts[o as usize].push(index);
        }
        self.contacts.push(mine);
    }

    /// The bricks touching brick `b`, read from the grid around it (each
    /// once, ascending).
    fn probe_contacts(&self, b: usize, out: &mut Contacts) {
        out.clear();
        let f = self.bricks[b].footprint;
        let z = f.z;
        let mut at = |c: Cell| {
            if let Some(o) = self.occupant(c) {
                let o = o as u32;
                // Runs of one neighbour's cells come one after another.
                if o as usize != b && out.last() != Some(&o) {
                    out.push(o);
                }
            }
        };
        // Above and below every cell; beside only the cells on the edge
        // (the others' side neighbours are the brick itself).
        for layer in [z.checked_sub(1), Some(z + 1)].into_iter().flatten() {
            for x in f.x0..f.x1 {
                for y in f.y0..f.y1 {
                    at([x, y, layer]);
                }
            }
        }
        for y in f.y0..f.y1 {
            if f.x0 > 0 {
                at([f.x0 - 1, y, z]);
            }
            at([f.x1, y, z]);
        }
        for x in f.x0..f.x1 {
            if f.y0 > 0 {
                at([x, f.y0 - 1, z]);
            }
            at([x, f.y1, z]);
        }
        out.sort_unstable();
        out.dedup();
    }

    /// The bricks brick `b` touches (above, below or beside it), in
    /// ascending order (those placed before it, then those placed after, in
    /// placement order).
    pub fn contacts(&self, b: usize) -> &[u32] {
        &self.contacts[b]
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
            out.push_brick(self.bricks[b]);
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
        let gone = self.bricks.len() as u32;
        if let Some(mine) = self.contacts.pop() {
            for &o in &mine {
                let theirs = &mut self.contacts[o as usize];
                debug_assert_eq!(theirs.last(), Some(&gone));
                theirs.pop();
            }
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

    /// The contacts of brick `b` one layer up (`dz = 1`) or down (ascending,
    /// as the contact list is).
    fn layer_neighbours(&self, b: usize, dz: i64) -> Vec<usize> {
        let z = i64::from(self.bricks[b].footprint.z) + dz;
        self.contacts[b]
            .iter()
            .map(|&o| o as usize)
            .filter(|&o| i64::from(self.bricks[o].footprint.z) == z)
            .collect()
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
    fn the_contact_lists_follow_places_pops_and_relistings() {
        let lib = Library::standard();
        let mut rng = crate::rng::Rng::new(5);
        let d = Dims::new(8, 8, 4).unwrap();
        let mut a = Assembly::new(d);
        let kinds: Vec<usize> = [2, 3, 5, 10]
            .iter()
            .map(|&id| lib.index_of(id).unwrap())
            .collect();
        // The lists against the grid probed afresh, both ways round.
        let agrees = |a: &Assembly| {
            for b in 0..a.len() {
                let mut fresh = Contacts::new();
                a.probe_contacts(b, &mut fresh);
                let mut listed: Vec<u32> = a.contacts(b).to_vec();
                listed.sort_unstable();
                assert_eq!(listed, fresh.to_vec(), "brick {b}");
                for &o in a.contacts(b) {
                    assert!(a.contacts(o as usize).contains(&(b as u32)));
                }
            }
        };
        for round in 0..200 {
            if round % 3 == 2 && !a.is_empty() {
                a.pop();
            } else {
                let k = kinds[rng.below(kinds.len())];
                let p = Placement::new(
                    &lib,
                    k,
                    rng.below(8) as u32,
                    rng.below(8) as u32,
                    rng.below(4) as u32,
                    rng.below(2) as u8,
                );
                let _ = a.place(&lib, p);
            }
            agrees(&a);
        }
        assert!(a.len() > 5, "{} bricks", a.len());
        let reversed: Vec<usize> = (0..a.len()).rev().collect();
        agrees(&a.relisted(&reversed));
    }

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
