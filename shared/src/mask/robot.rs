//! **U** — robot manipulability (the paper's §Robot Manipulability): the
//! robot's gripper can reach the brick and the structure survives the press.
//!
//! The press is a virtual brick `a′` of the same kind and position as the new
//! brick `a`, one layer above it (grasp from the top, pushing down with the
//! press weight) or below it (grasp from the bottom, pushing up). The step is
//! possible when `G ∪ a ∪ a′` is stable. Otherwise a support is sought: a
//! virtual brick `a*` of the same kind that touches the structure on the side
//! opposite to the press and pushes against it with the press weight, such
//! that `G ∪ a ∪ a′ ∪ a*` is stable. The gripper occupies a box `V_R` on the
//! grasp side of the brick, and the support tool a box behind `a*`; neither
//! may meet the built structure (the base plate blocks anything below
//! `z = 0`). Scores of the virtual bricks themselves do not count: the robot
//! holds them.

use std::fmt;

use super::Rejection;
use crate::assembly::Assembly;
use crate::brick::Library;
use crate::env::BuildState;
use crate::grid::Cell;
use crate::placement::Placement;
// The robot's description lives below the build state, which carries it.
pub use crate::robot::{Grasp, RobotModel, Volume};
use crate::stability::{component_of, Analyzer, TIE_THRESHOLD};

/// How the robot performs a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Manipulation {
    /// The grasp side.
    pub grasp: Grasp,
    /// Where the support brick goes, if the press needs one.
    pub support: Option<Placement>,
}

/// Why U rejects a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RobotFault {
    /// No grasp side has room for the gripper.
    NoRoom,
    /// The press breaks the structure and no support position holds it; the
    /// weakest real brick's score under the best grasp without support.
    Breaks {
        /// The grasp side tried first with room.
        grasp: Grasp,
        /// The weakest real brick's score under the press.
        score: f64,
    },
    /// The time limit cut an analysis of the press short: no verdict.
    TimeLimit,
}

impl fmt::Display for RobotFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RobotFault::NoRoom => write!(f, "no grasp side has room for the gripper"),
            RobotFault::Breaks { grasp, score } => write!(
                f,
                "the press from the {} breaks the structure (weakest brick scores {score:.4}) and no support position holds it",
                grasp.name()
            ),
            RobotFault::TimeLimit => {
                write!(f, "the time limit cut the analysis of the press short")
            }
        }
    }
}

/// A box of cells, half-open on every axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Cuboid {
    lo: [u32; 3],
    hi: [u32; 3],
}

impl Cuboid {
    fn contains(&self, c: Cell) -> bool {
        (0..3).all(|a| self.lo[a] <= c[a] && c[a] < self.hi[a])
    }

    fn cells(self) -> impl Iterator<Item = Cell> {
        (self.lo[2]..self.hi[2]).flat_map(move |z| {
            (self.lo[1]..self.hi[1])
                .flat_map(move |y| (self.lo[0]..self.hi[0]).map(move |x| [x, y, z]))
        })
    }
}

/// The footprint of `p` grown by a tool volume's margins (clipped at 0) on
/// layers `z0..z1`, clipped to the workspace (beyond it is free air, and the
/// top is open); `None` when it would reach into the base plate (`z0 < 0`).
fn tool_volume(state: &BuildState, p: &Placement, v: Volume, z0: i64, z1: i64) -> Option<Cuboid> {
    if z0 < 0 {
        return None;
    }
    let dims = state.assembly.dims();
    let (dx, dy) = state.library.kind(p.kind).extent(p.ori);
    let (mx, my) = if dx >= dy {
        (v.margin_long, v.margin_short)
    } else {
        (v.margin_short, v.margin_long)
    };
    Some(Cuboid {
        lo: [p.x.saturating_sub(mx), p.y.saturating_sub(my), z0 as u32],
        hi: [
            (p.x + dx + mx).min(dims.x),
            (p.y + dy + my).min(dims.y),
            z1.min(i64::from(dims.z)) as u32,
        ],
    })
}

/// The gripper's volume for `p` grasped from `grasp` (its first layer is `a′`).
fn gripper_volume(state: &BuildState, p: &Placement, grasp: Grasp) -> Option<Cuboid> {
    let z = i64::from(p.z);
    let h = i64::from(state.robot.gripper.height);
    match grasp {
        Grasp::Top => tool_volume(state, p, state.robot.gripper, z + 1, z + 1 + h),
        Grasp::Bottom => tool_volume(state, p, state.robot.gripper, z - h, z),
    }
}

/// The built structure with `p` placed, in a workspace one layer taller (room
/// for a press above the top layer): the scratch assembly every trial of one
/// check adds its virtual bricks to and takes them back from.
struct Scratch {
    asm: Assembly,
    /// Index of `p`; `None` when it does not fit (then nothing holds).
    new: Option<usize>,
}

impl Scratch {
    fn new(state: &BuildState, p: &Placement) -> Self {
        let mut asm = state.assembly.taller(&state.library, 1);
        let new = asm.place(&state.library, *p).ok();
        Scratch { asm, new }
    }

    /// Adds the virtual bricks (placement, mass), analyses `p`'s component,
    /// takes them back, and returns the largest score of a real brick (1 when
    /// a virtual brick does not fit or the solver fails; `None` when the
    /// analyzer's interrupt cut the analysis short).
    fn worst_real_score(
        &mut self,
        library: &Library,
        virtuals: &[(Placement, f64)],
        analyzer: &Analyzer,
    ) -> Option<f64> {
        let Some(new) = self.new else {
            return Some(1.0);
        };
        let real = self.asm.len();
        let mut fits = true;
        for &(v, kg) in virtuals {
            match self.asm.place(library, v) {
                Ok(i) => self.asm.set_mass(i, kg),
                Err(_) => {
                    fits = false;
                    break;
                }
            }
        }
        let worst = if fits {
            let a = analyzer.analyse_component(&self.asm, component_of(&self.asm, new));
            if a.interrupted() {
                None
            } else if a.converged {
                Some(
                    a.bricks
                        .iter()
                        .zip(&a.scores)
                        .filter(|(&b, _)| b < real)
                        .map(|(_, &s)| s)
                        .fold(0.0, f64::max),
                )
            } else {
                Some(1.0)
            }
        } else {
            Some(1.0)
        };
        while self.asm.len() > real {
            self.asm.pop();
        }
        worst
    }
}

/// Checks U for `p` (which must already pass C): the first grasp side with
/// room whose press the structure survives, with a support if needed.
pub fn check(
    state: &BuildState,
    p: &Placement,
    analyzer: &Analyzer,
) -> Result<Manipulation, Rejection> {
    let model = &state.robot;
    let z = i64::from(p.z);
    let mut scratch = Scratch::new(state, p);
    let mut first_break: Option<RobotFault> = None;
    for &grasp in &model.grasps {
        let Some(gripper) = gripper_volume(state, p, grasp) else {
            continue;
        };
        if gripper.cells().any(|c| state.assembly.occupied(c)) {
            continue;
        }
        let (press_z, kg) = match grasp {
            Grasp::Top => (z + 1, model.press_kg),
            Grasp::Bottom => (z - 1, -model.press_kg),
        };
        let press = Placement {
            z: press_z as u32,
            ..*p
        };
        let cut = || Rejection::Robot {
            fault: RobotFault::TimeLimit,
        };
        let score = scratch
            .worst_real_score(&state.library, &[(press, kg)], analyzer)
            .ok_or_else(cut)?;
        if score <= TIE_THRESHOLD {
            return Ok(Manipulation {
                grasp,
                support: None,
            });
        }
        if first_break.is_none() {
            first_break = Some(RobotFault::Breaks { grasp, score });
        }
        for s in support_candidates(state, p, grasp, gripper) {
            let score = scratch
                .worst_real_score(&state.library, &[(press, kg), (s, -kg)], analyzer)
                .ok_or_else(cut)?;
            if score <= TIE_THRESHOLD {
                return Ok(Manipulation {
                    grasp,
                    support: Some(s),
                });
            }
        }
    }
    Err(Rejection::Robot {
        fault: first_break.unwrap_or(RobotFault::NoRoom),
    })
}

/// Support positions for a press on `p` from `grasp`, nearest first: the same
/// kind, in free cells outside the gripper's volume, touching the structure
/// (or `p`) on the side opposite to the press, with room for the support tool
/// behind it (clear of the structure, `p` and the gripper).
fn support_candidates(
    state: &BuildState,
    p: &Placement,
    grasp: Grasp,
    gripper: Cuboid,
) -> Vec<Placement> {
    let model = &state.robot;
    let asm = &state.assembly;
    let dims = asm.dims();
    let lib = &state.library;
    let kind = lib.kind(p.kind);
    let pf = p.footprint(lib);
    let occupied = |c: Cell| asm.occupied(c) || pf.cells().any(|d| d == c);
    let mut out: Vec<(u32, Placement)> = Vec::new();
    let centre = |q: &Placement| {
        let f = q.footprint(lib);
        (f.x0 + f.x1, f.y0 + f.y1)
    };
    let (pcx, pcy) = centre(p);
    let h = i64::from(model.support.height);
    for ori in 0..if kind.is_square() { 1 } else { 2 } {
        let (dx, dy) = kind.extent(ori);
        // A support pushing down from above may sit on the top layer, in the
        // free air over the workspace (the scratch assembly has that layer).
        let top = match grasp {
            Grasp::Top => dims.z,
            Grasp::Bottom => dims.z + 1,
        };
        for zs in 0..top {
            for y in 0..dims.y.saturating_sub(dy - 1) {
                for x in 0..dims.x.saturating_sub(dx - 1) {
                    let s = Placement {
                        kind: p.kind,
                        x,
                        y,
                        z: zs,
                        ori,
                    };
                    let f = s.footprint(lib);
                    if f.cells().any(|c| occupied(c) || gripper.contains(c)) {
                        continue;
                    }
                    // Touches what it must push: from below for a top press.
                    let touches = match grasp {
                        Grasp::Top => {
                            zs + 1 < dims.z && f.cells().any(|c| occupied([c[0], c[1], zs + 1]))
                        }
                        Grasp::Bottom => {
                            zs > 0 && f.cells().any(|c| occupied([c[0], c[1], zs - 1]))
                        }
                    };
                    if !touches {
                        continue;
                    }
                    let zi = i64::from(zs);
                    let tool = match grasp {
                        Grasp::Top => tool_volume(state, &s, model.support, zi - h, zi),
                        Grasp::Bottom => tool_volume(state, &s, model.support, zi + 1, zi + 1 + h),
                    };
                    let room = tool
                        .is_some_and(|t| t.cells().all(|c| !occupied(c) && !gripper.contains(c)));
                    if !room {
                        continue;
                    }
                    let (cx, cy) = centre(&s);
                    let d = cx.abs_diff(pcx) + cy.abs_diff(pcy) + 2 * zs.abs_diff(p.z);
                    out.push((d, s));
                }
            }
        }
    }
    out.sort_by_key(|e| (e.0, e.1));
    out.into_iter()
        .take(model.max_support_candidates)
        .map(|e| e.1)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brick::{Inventory, Library};
    use crate::grid::{Dims, Shape};

    fn state(cells: &[[u32; 3]], dims: Dims) -> BuildState {
        let lib = Library::standard();
        let shape = Shape::new("s", dims, cells).unwrap();
        BuildState::new(lib.clone(), shape, Inventory::paper(&lib), 60)
    }

    #[test]
    fn a_brick_on_the_plate_takes_the_press_from_the_top() {
        let d = Dims::new(4, 2, 2).unwrap();
        let s = state(&[[0, 0, 0], [1, 0, 0]], d);
        let k = s.library.index_of(9).unwrap();
        let p = Placement::new(&s.library, k, 0, 0, 0, 1);
        let m = check(&s, &p, &Analyzer::new()).unwrap();
        assert_eq!(
            m,
            Manipulation {
                grasp: Grasp::Top,
                support: None
            }
        );
    }

    #[test]
    fn a_cantilever_tip_needs_a_support_and_a_blocked_gripper_has_no_room() {
        // Two 1x2 stacked at x = 0..2 carry a 1x4 cantilevered to x = 4; the
        // new 1x2 goes on its free end. The 1 kg press there would tear the
        // cantilever off; a support right below it, pushing up, holds it.
        let d = Dims::new(4, 1, 5).unwrap();
        let mut cells = vec![
            [0, 0, 0],
            [1, 0, 0],
            [0, 0, 1],
            [1, 0, 1],
            [2, 0, 3],
            [3, 0, 3],
        ];
        cells.extend((0..4).map(|x| [x, 0, 2]));
        let mut s = state(&cells, d);
        let lib = s.library.clone();
        let k12 = lib.index_of(9).unwrap();
        let k14 = lib.index_of(5).unwrap();
        s.apply(Placement::new(&lib, k12, 0, 0, 0, 1));
        s.apply(Placement::new(&lib, k12, 0, 0, 1, 1));
        s.apply(Placement::new(&lib, k14, 0, 0, 2, 1));
        let tip = Placement::new(&lib, k12, 2, 0, 3, 1);
        let an = Analyzer::new();
        let m = check(&s, &tip, &an).unwrap();
        assert_eq!(m.grasp, Grasp::Top);
        let support = m.support.expect("the press needs a support");
        assert_eq!(
            (support.x, support.z),
            (2, 1),
            "right below the press: {support:?}"
        );
        // Without supports the press breaks the structure.
        s.robot.max_support_candidates = 0;
        s.robot.grasps = vec![Grasp::Top];
        assert!(matches!(
            check(&s, &tip, &an),
            Err(Rejection::Robot {
                fault: RobotFault::Breaks {
                    grasp: Grasp::Top,
                    ..
                }
            })
        ));
        // A gripper that needs the layer below the plate has no room.
        s.robot.grasps = vec![Grasp::Bottom];
        let on_plate = Placement::new(&lib, k12, 2, 0, 0, 1);
        assert_eq!(
            check(&s, &on_plate, &an),
            Err(Rejection::Robot {
                fault: RobotFault::NoRoom
            })
        );
        assert!(RobotModel::default().validate().is_ok());
        let bad = RobotModel {
            press_kg: f64::NAN,
            ..RobotModel::default()
        };
        assert!(bad.validate().unwrap_err().starts_with("press_kg"));
    }

    #[test]
    fn a_brick_hung_under_the_top_layer_is_supported_from_the_air_above() {
        // A column of 1x2 at x = 0..2, z = 0..3, carries a 1x4 arm on the top
        // layer (z = 3) out to x = 4; the new 1x2 hangs under the arm's tip at
        // z = 2. The arm blocks a top grasp, so the gripper comes from below
        // and pushes up; only a support pressing down on the arm from above
        // the workspace's top layer (z = 4) balances it.
        let d = Dims::new(4, 1, 4).unwrap();
        let mut cells: Vec<[u32; 3]> = (0..3).flat_map(|z| [[0, 0, z], [1, 0, z]]).collect();
        cells.extend((0..4).map(|x| [x, 0, 3]));
        cells.extend([[2, 0, 2], [3, 0, 2]]);
        let mut s = state(&cells, d);
        let lib = s.library.clone();
        let k12 = lib.index_of(9).unwrap();
        let k14 = lib.index_of(5).unwrap();
        for z in 0..3 {
            s.apply(Placement::new(&lib, k12, 0, 0, z, 1));
        }
        s.apply(Placement::new(&lib, k14, 0, 0, 3, 1));
        let hung = Placement::new(&lib, k12, 2, 0, 2, 1);
        let m = check(&s, &hung, &Analyzer::new()).unwrap();
        assert_eq!(m.grasp, Grasp::Bottom);
        let support = m.support.expect("the upward press needs a support");
        assert_eq!((support.x, support.z), (2, 4), "{support:?}");
    }

    #[test]
    fn supports_stay_out_of_the_gripper_volume() {
        // A column of 1x2 bricks at x = 0..2 carries a 1x6 at z = 3 that
        // reaches over x = 2..6. The new 1x2 goes on the plate at x = 2..4,
        // right under the overhang: its gripper from the top fills x = 2..4 at
        // z = 1..3, so no support may sit there, although a support at
        // (2, 0, 2) would touch the 1x6 from below.
        let d = Dims::new(6, 1, 4).unwrap();
        let mut cells: Vec<[u32; 3]> = (0..3).flat_map(|z| [[0, 0, z], [1, 0, z]]).collect();
        cells.extend((0..6).map(|x| [x, 0, 3]));
        cells.extend([[2, 0, 0], [3, 0, 0]]);
        let mut s = state(&cells, d);
        let lib = s.library.clone();
        let k12 = lib.index_of(9).unwrap();
        let k16 = lib.index_of(6).unwrap();
        for z in 0..3 {
            s.apply(Placement::new(&lib, k12, 0, 0, z, 1));
        }
        s.apply(Placement::new(&lib, k16, 0, 0, 3, 1));
        let p = Placement::new(&lib, k12, 2, 0, 0, 1);
        let gripper = gripper_volume(&s, &p, Grasp::Top).unwrap();
        assert!(gripper.contains([2, 0, 2]) && !gripper.contains([4, 0, 2]));
        let supports = support_candidates(&s, &p, Grasp::Top, gripper);
        assert!(!supports.is_empty());
        for q in &supports {
            assert!(
                !q.footprint(&lib).cells().any(|c| gripper.contains(c)),
                "{q:?} sits in the gripper"
            );
        }
        assert!(supports.contains(&Placement::new(&lib, k12, 4, 0, 2, 1)));
    }
}
