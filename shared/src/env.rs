//! The paper's MDP: a state (target, built voxels, placed bricks, inventory),
//! actions (placements, with a flat index encoding), the transition, the
//! reward (newly covered target voxels over all target voxels), at most
//! `max_steps` steps, done when the target is built, truncated when no valid
//! action is left or the step limit is reached. Planners and learners share it.

use crate::assembly::Assembly;
use crate::brick::{Inventory, Library};
use crate::grid::{Shape, VoxelSet};
use crate::placement::Placement;
use crate::robot::RobotModel;
use crate::stability::{Analysis, Analyzer, ForceModel};

/// The paper's step limit (what a shape at the paper's scale gets when none
/// is given; see [`crate::limits`]).
pub const DEFAULT_MAX_STEPS: usize = crate::limits::PAPER_MAX_STEPS;

/// A build in progress.
#[derive(Debug, Clone)]
pub struct BuildState {
    /// The brick library.
    pub library: Library,
    /// The target shape.
    pub target: Shape,
    /// Bricks placed so far.
    pub assembly: Assembly,
    /// Bricks left.
    pub inventory: Inventory,
    /// Target voxels covered so far.
    pub built: VoxelSet,
    /// Step limit.
    pub max_steps: usize,
    /// The robot that performs the steps (used by the `robot` mask).
    pub robot: RobotModel,
    grounded: Vec<bool>,
    undo: Vec<Vec<usize>>,
    /// StableLego's force model of the assembly, following every step once S
    /// has been asked for (so each check re-optimises from the last one).
    forces: Option<Box<ForceModel>>,
}

/// What a transition returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// Newly covered target voxels over all target voxels.
    pub reward: f64,
    /// The target is built.
    pub done: bool,
    /// The step limit is reached without the target built.
    pub truncated: bool,
}

impl BuildState {
    /// The start state with the inventory and step limit given, each
    /// defaulting to what suits the shape ([`crate::limits::resolve`]: the
    /// paper's at the paper's scale).
    pub fn with_limits(
        library: Library,
        target: Shape,
        inventory: Option<Inventory>,
        max_steps: Option<usize>,
    ) -> Self {
        let (inventory, max_steps) =
            crate::limits::resolve(&target, &library, inventory, max_steps);
        BuildState::new(library, target, inventory, max_steps)
    }

    /// The start state: nothing built.
    pub fn new(library: Library, target: Shape, inventory: Inventory, max_steps: usize) -> Self {
        let dims = target.dims();
        BuildState {
            library,
            assembly: Assembly::new(dims),
            built: VoxelSet::new(dims),
            target,
            inventory,
            max_steps,
            robot: RobotModel::default(),
            grounded: Vec::new(),
            undo: Vec::new(),
            forces: None,
        }
    }

    /// Steps taken.
    pub fn steps(&self) -> usize {
        self.assembly.len()
    }

    /// Whether the target is built.
    pub fn done(&self) -> bool {
        self.built.len() == self.target.voxels.len()
    }

    /// Target voxels not yet covered.
    pub fn remaining(&self) -> usize {
        self.target.voxels.len() - self.built.len()
    }

    /// Whether brick `b` is linked to the base plate by knob connections.
    pub fn is_grounded(&self, b: usize) -> bool {
        self.grounded.get(b).copied().unwrap_or(false)
    }

    /// Whether a brick at `p` would be linked to the base plate (it sits on the
    /// plate, or touches a grounded brick above or below).
    pub fn would_be_grounded(&self, p: &Placement) -> bool {
        if p.z == 0 {
            return true;
        }
        let f = p.footprint(&self.library);
        [-1, 1].into_iter().any(|dz| {
            f.shifted(dz).is_some_and(|g| {
                g.cells()
                    .any(|c| self.assembly.occupant(c).is_some_and(|o| self.grounded[o]))
            })
        })
    }

    /// Places `p` without checking any constraint (the mask is the caller's
    /// job); panics if it collides, so check collision first.
    pub fn apply(&mut self, p: Placement) -> Transition {
        let grounded = self.would_be_grounded(&p);
        let before = self.built.len();
        let idx = self
            .assembly
            .place(&self.library, p)
            .expect("apply: placement collides; check the mask first");
        let taken = self.inventory.take(p.kind);
        debug_assert!(taken, "apply: no brick of this kind left");
        for c in self.assembly.bricks()[idx].footprint.cells() {
            if self.target.voxels.contains(c) {
                self.built.insert(c);
            }
        }
        self.grounded.push(grounded);
        if let Some(f) = &mut self.forces {
            f.push(idx);
        }
        let mut flipped = Vec::new();
        if grounded && self.grounded.iter().any(|g| !g) {
            // The new brick may link floating bricks to the plate.
            let now = self.assembly.grounded();
            for (b, g) in self.grounded.iter_mut().enumerate() {
                if now[b] && !*g {
                    *g = true;
                    flipped.push(b);
                }
            }
        }
        self.undo.push(flipped);
        let reward = (self.built.len() - before) as f64 / self.target.voxels.len() as f64;
        let done = self.done();
        Transition {
            reward,
            done,
            truncated: !done && self.steps() >= self.max_steps,
        }
    }

    /// Undoes the last [`BuildState::apply`].
    pub fn undo(&mut self) -> Option<Placement> {
        let b = self.assembly.pop()?;
        if let Some(f) = &mut self.forces {
            f.pop();
        }
        self.inventory.give_back(b.placement.kind);
        for c in b.footprint.cells() {
            self.built.remove(c);
        }
        self.grounded.pop();
        for n in self.undo.pop().unwrap_or_default() {
            self.grounded[n] = false;
        }
        Some(b.placement)
    }
}

impl BuildState {
    /// StableLego's analysis of the component of brick `b`, from the force
    /// model that follows the build: warm from the previous analysis (the
    /// model is made from the assembly on first use, and again when
    /// `analyzer`'s constants differ).
    pub fn analyse_around(&mut self, b: usize, analyzer: &Analyzer) -> Analysis {
        if self
            .forces
            .as_ref()
            .is_none_or(|f| *f.constants() != analyzer.constants)
        {
            let mut m = ForceModel::new(analyzer.constants, true);
            for i in 0..self.assembly.len() {
                m.push(i);
            }
            self.forces = Some(Box::new(m));
        }
        let f = self.forces.as_mut().expect("made above");
        f.set_interrupt(analyzer.interrupt.clone());
        f.analyse_around(&self.assembly, b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Dims;

    #[test]
    fn reward_done_and_undo() {
        let lib = Library::standard();
        let d = Dims::new(4, 2, 2).unwrap();
        let shape = Shape::new("s", d, &[[0, 0, 0], [1, 0, 0], [0, 0, 1], [1, 0, 1]]).unwrap();
        let inv = Inventory::paper(&lib);
        let mut s = BuildState::new(lib.clone(), shape, inv, 2);
        let k12 = lib.index_of(9).unwrap();
        let t = s.apply(Placement::new(&lib, k12, 0, 0, 0, 1));
        assert_eq!(t.reward, 0.5);
        assert!(!t.done && !t.truncated);
        // A floating brick, then the one that links it to the plate.
        let t = s.apply(Placement::new(&lib, k12, 0, 0, 1, 1));
        assert!(t.done);
        assert!(s.is_grounded(1));
        s.undo();
        assert_eq!(s.remaining(), 2);
        assert_eq!(s.inventory.count(k12), 49);
    }
}
