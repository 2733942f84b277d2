//! The action mask `M = T ∧ C ∧ I ∧ O ∧ S`, one module per constraint, and
//! its presets.
//!
//! - `intuitive` = T ∧ C ∧ I
//! - `operable`  = T ∧ C ∧ I ∧ O
//! - `heuristic` = T ∧ C ∧ I ∧ O ∧ path-to-ground (in place of S)
//! - `full`      = T ∧ C ∧ I ∧ O ∧ S
//! - `robot`     = T ∧ C ∧ I ∧ O ∧ S ∧ U (the robot's gripper has room and the
//!   structure survives its press, with a support where needed)
//!
//! Cheap constraints run first and S only on survivors. Every rejection says
//! which constraint failed and why ([`Rejection`]).

pub mod collision;
pub mod connectivity;
pub mod inventory;
pub mod operability;
pub mod robot;
pub mod stability;
pub mod task;

use std::fmt;
use std::str::FromStr;

use crate::brick::KindIx;
use crate::env::BuildState;
use crate::grid::{Cell, VoxelSet};
use crate::placement::Placement;
use crate::stability::{Analysis, Analyzer, Failure};

/// A preset of constraints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Mask {
    /// T ∧ C ∧ I.
    Intuitive,
    /// T ∧ C ∧ I ∧ O.
    Operable,
    /// T ∧ C ∧ I ∧ O ∧ path to ground.
    Heuristic,
    /// T ∧ C ∧ I ∧ O ∧ S.
    Full,
    /// T ∧ C ∧ I ∧ O ∧ S ∧ U.
    Robot,
}

impl Mask {
    /// The paper's four presets, weakest first (what `--mask all` means).
    pub const ALL: [Mask; 4] = [Mask::Intuitive, Mask::Operable, Mask::Heuristic, Mask::Full];

    /// Every preset, the robot's last.
    pub const PRESETS: [Mask; 5] = [
        Mask::Intuitive,
        Mask::Operable,
        Mask::Heuristic,
        Mask::Full,
        Mask::Robot,
    ];

    /// The preset's name.
    pub fn name(self) -> &'static str {
        match self {
            Mask::Intuitive => "intuitive",
            Mask::Operable => "operable",
            Mask::Heuristic => "heuristic",
            Mask::Full => "full",
            Mask::Robot => "robot",
        }
    }

    /// How documents write "no mask" where a policy is trained or deployed
    /// without one (vanilla RL): policy files, training requests, the page.
    pub const VANILLA: &'static str = "none";

    /// The name of a training mask, [`Mask::VANILLA`] for none.
    pub fn name_or_vanilla(mask: Option<Mask>) -> &'static str {
        mask.map_or(Self::VANILLA, Mask::name)
    }

    /// Reads a training mask: a preset's name, or [`Mask::VANILLA`] (`None`).
    pub fn parse_or_vanilla(s: &str) -> Result<Option<Mask>, String> {
        if s == Self::VANILLA {
            Ok(None)
        } else {
            s.parse()
                .map(Some)
                .map_err(|e: String| format!("{e}, or {:?} for vanilla RL", Self::VANILLA))
        }
    }

    /// Whether the preset runs S (the stability analysis).
    pub fn runs_stability(self) -> bool {
        matches!(self, Mask::Full | Mask::Robot)
    }

    /// Whether the preset runs U (the robot's gripper and press).
    pub fn runs_robot(self) -> bool {
        self == Mask::Robot
    }

    /// Whether every brick must be linked to the plate: the heuristic
    /// preset checks it in place of S, and S implies it (a floating part
    /// cannot balance).
    pub fn needs_path_to_plate(self) -> bool {
        self == Mask::Heuristic || self.runs_stability()
    }

    /// The cheap constraints a planner filters candidates with before the
    /// costly ones ([`check_costly`]): the preset's own, and for presets with
    /// S also the path to the plate, which spares a floating brick its LP
    /// and names the reason.
    pub fn cheap_stage(self) -> Mask {
        if self.runs_stability() {
            Mask::Heuristic
        } else {
            self
        }
    }

    fn operable(self) -> bool {
        self != Mask::Intuitive
    }

    /// The part of the preset's cheap stage whose rejections are for good:
    /// T, C, I and O. Bricks are only added (a taken cell stays taken, a
    /// blocked layer stays blocked) and stock only shrinks, so a placement
    /// they reject now stays rejected for the rest of the build. The path to
    /// the plate is not such a rule (a floating placement may be linked
    /// later), nor are S and U.
    pub fn permanent_stage(self) -> Mask {
        if self.operable() {
            Mask::Operable
        } else {
            Mask::Intuitive
        }
    }

    /// The constraints the preset checks, in the paper's order (from the
    /// same rules the checks follow: [`check_cheap`], [`check_costly`]).
    pub fn constraints(self) -> Vec<Constraint> {
        let mut c = vec![
            Constraint::Task,
            Constraint::Collision,
            Constraint::Inventory,
        ];
        if self.operable() {
            c.push(Constraint::Operability);
        }
        if self == Mask::Heuristic {
            c.push(Constraint::Connectivity);
        }
        if self.runs_stability() {
            c.push(Constraint::Stability);
        }
        if self.runs_robot() {
            c.push(Constraint::Robot);
        }
        c
    }

    /// What the preset checks, in a line: its letters and what they mean
    /// (tooltips, help).
    pub fn describe(self) -> String {
        let parts: Vec<String> = self
            .constraints()
            .iter()
            .map(|c| match c {
                Constraint::Connectivity => "a path to the plate".to_string(),
                c => format!("{} ({})", c.letter(), c.meaning()),
            })
            .collect();
        format!("{}: {}", self.name(), parts.join(", "))
    }
}

/// One constraint of the mask.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Constraint {
    /// T: inside the target.
    Task,
    /// C: inside the workspace and collision-free.
    Collision,
    /// I: in stock.
    Inventory,
    /// O: pressable from above or below.
    Operability,
    /// The path to the plate: the heuristic preset's stand-in for S, and
    /// S's cheap pre-check elsewhere.
    Connectivity,
    /// S: stable under StableLego's force model.
    Stability,
    /// U: the robot can perform the step.
    Robot,
}

impl Constraint {
    /// The constraint's letter in the paper's terms. The path to the plate
    /// is S's (a brick without one cannot balance).
    pub fn letter(self) -> char {
        match self {
            Constraint::Task => 'T',
            Constraint::Collision => 'C',
            Constraint::Inventory => 'I',
            Constraint::Operability => 'O',
            Constraint::Connectivity | Constraint::Stability => 'S',
            Constraint::Robot => 'U',
        }
    }

    /// What the constraint asks of a step, in a few words.
    pub fn meaning(self) -> &'static str {
        match self {
            Constraint::Task => "inside the target",
            Constraint::Collision => "collision-free",
            Constraint::Inventory => "in stock",
            Constraint::Operability => "pressable from above or below",
            Constraint::Connectivity => "linked to the plate",
            Constraint::Stability => "stable under StableLego's force model",
            Constraint::Robot => "the robot's gripper fits and the structure survives the press",
        }
    }

    /// The constraint's name, as reports and the API spell it.
    pub fn name(self) -> &'static str {
        match self {
            Constraint::Task => "task",
            Constraint::Collision => "collision",
            Constraint::Inventory => "inventory",
            Constraint::Operability => "operability",
            Constraint::Connectivity => "connectivity",
            Constraint::Stability => "stability",
            Constraint::Robot => "robot",
        }
    }
}

impl fmt::Display for Constraint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl fmt::Display for Mask {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Mask {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Mask::PRESETS
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                format!(
                    "unknown mask {s:?} (expected intuitive, operable, heuristic, full or robot)"
                )
            })
    }
}

/// Which constraint rejected an action, and why.
#[derive(Debug, Clone, PartialEq)]
pub enum Rejection {
    /// T: this cell of the brick is not a target voxel.
    Task {
        /// The offending cell.
        cell: Cell,
    },
    /// C: the brick leaves the workspace.
    OutsideWorkspace,
    /// C: the brick overlaps a built brick.
    Collision {
        /// A shared cell.
        cell: Cell,
        /// The built brick (step index).
        brick: usize,
    },
    /// I: no brick of this kind is left.
    Inventory {
        /// The kind's id.
        brick_id: u32,
    },
    /// O: both the layer above and the layer below the footprint are blocked.
    Operability,
    /// Path to ground: the brick would not be linked to the base plate.
    Floating,
    /// S: after the step this brick scores above the threshold.
    Stability {
        /// The weakest brick (step index).
        brick: usize,
        /// Its score.
        score: f64,
        /// Why it fails.
        failure: Option<Failure>,
    },
    /// U: the robot cannot perform the step.
    Robot {
        /// Why not.
        fault: robot::RobotFault,
    },
}

impl Rejection {
    /// The constraint that rejected the action.
    pub fn constraint(&self) -> Constraint {
        match self {
            Rejection::Task { .. } => Constraint::Task,
            Rejection::OutsideWorkspace | Rejection::Collision { .. } => Constraint::Collision,
            Rejection::Inventory { .. } => Constraint::Inventory,
            Rejection::Operability => Constraint::Operability,
            Rejection::Floating => Constraint::Connectivity,
            Rejection::Stability { .. } => Constraint::Stability,
            Rejection::Robot { .. } => Constraint::Robot,
        }
    }

    /// Whether this is no verdict at all: the time limit cut a stability
    /// analysis (S, or U's press) short (see [`crate::stability::Interrupt`]).
    pub fn cut_short(&self) -> bool {
        matches!(
            self,
            Rejection::Stability {
                failure: Some(crate::stability::Failure::TimeLimit),
                ..
            } | Rejection::Robot {
                fault: robot::RobotFault::TimeLimit
            }
        )
    }
}

impl fmt::Display for Rejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Rejection::Task { cell } => write!(f, "task: cell {cell:?} is not part of the target"),
            Rejection::OutsideWorkspace => write!(f, "collision: the brick leaves the workspace"),
            Rejection::Collision { cell, brick } => {
                write!(
                    f,
                    "collision: cell {cell:?} is taken by the brick of step {brick}"
                )
            }
            Rejection::Inventory { brick_id } => {
                write!(f, "inventory: no brick of id {brick_id} is left")
            }
            Rejection::Operability => write!(
                f,
                "operability: the layers above and below the footprint are both blocked"
            ),
            Rejection::Floating => write!(
                f,
                "connectivity: the brick would not be linked to the base plate"
            ),
            Rejection::Stability {
                brick,
                score,
                failure,
            } => {
                write!(f, "stability: the brick of step {brick} scores {score:.4}")?;
                if let Some(why) = failure {
                    write!(f, " ({why})")?;
                }
                Ok(())
            }
            Rejection::Robot { fault } => write!(f, "robot: {fault}"),
        }
    }
}

/// Checks the cheap constraints of `mask` (everything but S).
pub fn check_cheap(state: &BuildState, p: &Placement, mask: Mask) -> Result<(), Rejection> {
    inventory::check(state, p)?;
    collision::check(state, p)?;
    task::check(state, p)?;
    if mask.operable() {
        operability::check(state, p)?;
    }
    if mask == Mask::Heuristic {
        connectivity::check(state, p)?;
    }
    Ok(())
}

/// What a step that passes the mask carries: the stability analysis when S
/// ran, and how the robot performs it when U ran.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// The analysis of the component the brick joins (masks with S).
    pub analysis: Option<Analysis>,
    /// Grasp side and support (mask `robot`).
    pub manipulation: Option<robot::Manipulation>,
}

/// Checks every constraint of `mask`: the cheap ones, then the costly ones.
/// This is the final arbiter (`check_plan`); planners filter with
/// [`Mask::cheap_stage`] and then call [`check_costly`], which accepts
/// exactly the same steps.
pub fn check_step(
    state: &mut BuildState,
    p: &Placement,
    mask: Mask,
    analyzer: &Analyzer,
) -> Result<Verdict, Rejection> {
    check_cheap(state, p, mask)?;
    check_costly(state, p, mask, analyzer, None)
}

/// The costly constraints of `mask` — S, then U for the robot — on a
/// placement that passed its cheap ones; S goes through `memo` when one is
/// given (the same answers, fewer LPs).
pub fn check_costly(
    state: &mut BuildState,
    p: &Placement,
    mask: Mask,
    analyzer: &Analyzer,
    memo: Option<&mut stability::StabilityCache>,
) -> Result<Verdict, Rejection> {
    let analysis = if mask.runs_stability() {
        Some(match memo {
            Some(m) => m.check(state, p, analyzer)?,
            None => stability::check(state, p, analyzer)?,
        })
    } else {
        None
    };
    let manipulation = if mask.runs_robot() {
        Some(robot::check(state, p, analyzer)?)
    } else {
        None
    };
    Ok(Verdict {
        analysis,
        manipulation,
    })
}

/// Checks every constraint of `mask`; returns the stability analysis when S ran.
pub fn check(
    state: &mut BuildState,
    p: &Placement,
    mask: Mask,
    analyzer: &Analyzer,
) -> Result<Option<Analysis>, Rejection> {
    check_step(state, p, mask, analyzer).map(|v| v.analysis)
}

/// Every kind left in the inventory with each of its distinct orientations
/// (square kinds once) and the extent `(dx, dy)` it covers in that orientation.
pub fn stocked_orientations(
    state: &BuildState,
) -> impl Iterator<Item = (KindIx, u8, (u32, u32))> + '_ {
    state
        .library
        .bricks
        .iter()
        .enumerate()
        .filter(|&(k, _)| state.inventory.count(k) > 0)
        .flat_map(|(k, kind)| {
            (0..if kind.is_square() { 1 } else { 2 }).map(move |ori| (k, ori, kind.extent(ori)))
        })
}

/// Every placement (any kind left, any orientation) whose footprint contains
/// `cell` and lies in the workspace. Square kinds appear once.
pub fn placements_covering(state: &BuildState, cell: Cell) -> Vec<Placement> {
    let dims = state.target.dims();
    let mut out = Vec::new();
    for (kind, ori, (dx, dy)) in stocked_orientations(state) {
        for ox in 0..dx {
            for oy in 0..dy {
                if cell[0] < ox || cell[1] < oy {
                    continue;
                }
                let (x, y) = (cell[0] - ox, cell[1] - oy);
                if x + dx > dims.x || y + dy > dims.y {
                    continue;
                }
                out.push(Placement {
                    kind,
                    x,
                    y,
                    z: cell[2],
                    ori,
                });
            }
        }
    }
    out
}

/// The actions that pass the cheap constraints of `mask` (everything but S),
/// in flat-index order.
pub fn cheap_actions(state: &BuildState, mask: Mask) -> Vec<Placement> {
    let dims = state.target.dims();
    // Voxels in cell-index order (z, then y, then x), so that walking them
    // per kind and orientation yields the placements in flat-index order.
    let open: Vec<Cell> = state
        .target
        .voxels
        .iter()
        .filter(|&c| !state.built.contains(c))
        .collect();
    let mut cheap = Vec::new();
    for (kind, ori, (dx, dy)) in stocked_orientations(state) {
        // Each placement is generated once, from its lowest corner cell.
        for c in &open {
            if c[0] + dx > dims.x || c[1] + dy > dims.y {
                continue;
            }
            let p = Placement {
                kind,
                x: c[0],
                y: c[1],
                z: c[2],
                ori,
            };
            if check_cheap(state, &p, mask).is_ok() {
                cheap.push(p);
            }
        }
    }
    debug_assert!(cheap.is_sorted_by_key(|p| p.action_index(dims)));
    cheap
}

/// A target voxel still open that no step under `mask` can ever fill, where
/// `permanent` are the placements that pass its [`Mask::permanent_stage`]
/// now: none of them covers it or, for a preset that wants a path to the
/// plate, none that could ever be linked to the plate does
/// ([`connectivity::groundable`]). The target can then no longer be
/// completed, however many valid actions are left: a dead end the mask
/// cannot see one step ahead, such as a cell shut in between two built
/// layers.
pub fn unfillable_voxel(state: &BuildState, mask: Mask, permanent: &[Placement]) -> Option<Cell> {
    let covered = if mask.needs_path_to_plate() {
        let slot = connectivity::voxel_slots(state);
        connectivity::groundable(state, permanent, &slot).1
    } else {
        let mut covered = VoxelSet::new(state.target.dims());
        for p in permanent {
            for c in p.footprint(&state.library).cells() {
                covered.insert(c);
            }
        }
        covered
    };
    state
        .target
        .voxels
        .iter()
        .find(|&c| !state.built.contains(c) && !covered.contains(c))
}

/// A voxel of an open region that can never be finished, for presets with
/// O; `None` when every region can still be. A region is a set of open target
/// voxels linked face to face. Whatever order fills it, its last brick lies
/// in it, and by then every target cell above and below that brick is taken
/// (the region's own cells are filled, and an open cell next to the region
/// would be in it, so a target cell next to it is built already), while a
/// cell outside the target stays empty for good. So that last brick can be
/// pressed only if the layer above its footprint lies wholly outside the
/// target (or above the workspace), or, off the plate, the layer below does.
/// A region with no such placement of a kind in stock is sealed: a column of
/// a leg left open under a built seat, a gap between two built bricks. This
/// sees dead ends [`unfillable_voxel`] does not, where each voxel alone can
/// still be filled but not all of them.
pub fn sealed_region(state: &BuildState) -> Option<Cell> {
    const NONE: u32 = u32::MAX;
    let dims = state.target.dims();
    let target = &state.target.voxels;
    let open = |c: Cell| target.contains(c) && !state.built.contains(c);
    // The regions: a flood fill over the open cells.
    let mut region = vec![NONE; dims.volume()];
    let mut firsts: Vec<Cell> = Vec::new();
    let mut stack = Vec::new();
    let cells: Vec<Cell> = target.iter().filter(|&c| open(c)).collect();
    for &c in &cells {
        if region[dims.index(c)] != NONE {
            continue;
        }
        let id = firsts.len() as u32;
        firsts.push(c);
        region[dims.index(c)] = id;
        stack.push(c);
        while let Some([x, y, z]) = stack.pop() {
            let near = [
                x.checked_sub(1).map(|x| [x, y, z]),
                Some([x + 1, y, z]),
                y.checked_sub(1).map(|y| [x, y, z]),
                Some([x, y + 1, z]),
                z.checked_sub(1).map(|z| [x, y, z]),
                Some([x, y, z + 1]),
            ];
            for n in near.into_iter().flatten() {
                if open(n) && region[dims.index(n)] == NONE {
                    region[dims.index(n)] = id;
                    stack.push(n);
                }
            }
        }
    }
    // Whether a cell can be a last brick's from above (nothing of the target
    // over it) or from below (nothing under it, and not on the plate).
    let up = |[x, y, z]: Cell| !target.contains([x, y, z + 1]);
    let down = |[x, y, z]: Cell| z > 0 && !target.contains([x, y, z - 1]);
    let mut finishable = vec![false; firsts.len()];
    let mut left = firsts.len();
    for (kind, ori, (dx, dy)) in stocked_orientations(state) {
        // Top down: a region's top cells are the likeliest to finish it.
        for &c in cells.iter().rev() {
            let r = region[dims.index(c)] as usize;
            if finishable[r] || c[0] + dx > dims.x || c[1] + dy > dims.y {
                continue;
            }
            let p = Placement {
                kind,
                x: c[0],
                y: c[1],
                z: c[2],
                ori,
            };
            let f = p.footprint(&state.library);
            if f.cells().all(open) && (f.cells().all(up) || f.cells().all(down)) {
                finishable[r] = true;
                left -= 1;
                if left == 0 {
                    return None;
                }
            }
        }
    }
    finishable.iter().position(|&f| !f).map(|r| firsts[r])
}

/// The actions that pass the cheap constraints of `stage` ([`check_cheap`];
/// planners pass a preset's [`Mask::cheap_stage`]), in flat-index order, or,
/// where the build can no longer be completed, the voxel that no step can
/// fill ([`unfillable_voxel`]) or, with O, a voxel of a region that can never
/// be finished ([`sealed_region`]). One pass over the placements serves the
/// actions and the first.
pub fn cheap_actions_or_dead_end(state: &BuildState, stage: Mask) -> Result<Vec<Placement>, Cell> {
    let mut actions = cheap_actions(state, stage.permanent_stage());
    if let Some(c) = unfillable_voxel(state, stage, &actions) {
        return Err(c);
    }
    if stage.operable() {
        if let Some(c) = sealed_region(state) {
            return Err(c);
        }
    }
    // Of the cheap constraints, only the heuristic preset's path to the
    // plate is not permanent.
    if stage == Mask::Heuristic {
        actions.retain(|p| connectivity::check(state, p).is_ok());
    }
    Ok(actions)
}

/// All valid actions of a state under `mask`, in flat-index order: the cheap
/// constraints filter every candidate, S runs only on the survivors.
pub fn valid_actions(state: &mut BuildState, mask: Mask, analyzer: &Analyzer) -> Vec<Placement> {
    let mut cheap = cheap_actions(state, mask.cheap_stage());
    if mask.runs_stability() || mask.runs_robot() {
        cheap.retain(|p| check_costly(state, p, mask, analyzer, None).is_ok());
    }
    cheap
}

/// A step of a checked plan.
#[derive(Debug, Clone, PartialEq)]
pub struct StepCheck {
    /// The step's index.
    pub step: usize,
    /// The weakest brick's score after the step (when S ran), else `None`.
    pub max_score: Option<f64>,
    /// How the robot performs the step (mask `robot`).
    pub manipulation: Option<robot::Manipulation>,
}

/// Why a plan is invalid.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanFault {
    /// Step `step` breaks a constraint.
    Step {
        /// Index of the step.
        step: usize,
        /// The rejection.
        rejection: Rejection,
    },
    /// The plan is longer than the step limit.
    TooManySteps {
        /// Steps in the plan.
        steps: usize,
        /// The limit.
        max_steps: usize,
    },
    /// Every step is valid but the target is not complete.
    Incomplete {
        /// Target voxels left uncovered.
        uncovered: usize,
    },
}

impl fmt::Display for PlanFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlanFault::Step { step, rejection } => write!(f, "step {step}: {rejection}"),
            PlanFault::TooManySteps { steps, max_steps } => {
                write!(
                    f,
                    "the plan has {steps} steps, over the limit of {max_steps}"
                )
            }
            PlanFault::Incomplete { uncovered } => {
                write!(
                    f,
                    "every step is valid, but {uncovered} target voxels stay uncovered"
                )
            }
        }
    }
}

/// The outcome of replaying a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanCheck {
    /// The steps that passed, in order.
    pub steps: Vec<StepCheck>,
    /// The first fault, if any.
    pub fault: Option<PlanFault>,
}

/// Replays `steps` from an empty build of `state`'s target and checks every
/// step against `mask`, then that the target is complete.
pub fn check_plan(
    mut state: BuildState,
    steps: &[Placement],
    mask: Mask,
    analyzer: &Analyzer,
) -> PlanCheck {
    let mut out = PlanCheck {
        steps: Vec::new(),
        fault: None,
    };
    if steps.len() > state.max_steps {
        out.fault = Some(PlanFault::TooManySteps {
            steps: steps.len(),
            max_steps: state.max_steps,
        });
        return out;
    }
    let mut board = ScoreBoard::default();
    for (i, p) in steps.iter().enumerate() {
        match check_step(&mut state, p, mask, analyzer) {
            Ok(v) => {
                let max_score = v.analysis.map(|a| {
                    board.record(i, &a);
                    board.max()
                });
                out.steps.push(StepCheck {
                    step: i,
                    max_score,
                    manipulation: v.manipulation,
                });
                state.apply(*p);
            }
            Err(rejection) => {
                out.fault = Some(PlanFault::Step { step: i, rejection });
                return out;
            }
        }
    }
    if !state.done() {
        out.fault = Some(PlanFault::Incomplete {
            uncovered: state.remaining(),
        });
    }
    out
}

/// The latest score of every brick, kept up to date from the per-component
/// analyses that S runs, so that the weakest brick of the whole structure is
/// known after each step.
#[derive(Debug, Clone, Default)]
pub struct ScoreBoard {
    scores: Vec<f64>,
    undo: Vec<Vec<(usize, f64)>>,
}

impl ScoreBoard {
    /// Records the analysis of the step that added brick `new` (the last one).
    pub fn record(&mut self, new: usize, a: &Analysis) {
        if self.scores.len() <= new {
            self.scores.resize(new + 1, 0.0);
        }
        let mut old = Vec::with_capacity(a.bricks.len());
        for (&b, &s) in a.bricks.iter().zip(&a.scores) {
            old.push((b, self.scores[b]));
            self.scores[b] = s;
        }
        self.undo.push(old);
    }

    /// Takes back the last record.
    pub fn undo(&mut self) {
        if let Some(old) = self.undo.pop() {
            for (b, s) in old {
                self.scores[b] = s;
            }
            self.scores.pop();
        }
    }

    /// The latest score of every brick, by step.
    pub fn scores(&self) -> &[f64] {
        &self.scores
    }

    /// The largest score of the structure.
    pub fn max(&self) -> f64 {
        self.scores.iter().copied().fold(0.0, f64::max)
    }
}

/// A stool in a 4×1×3 workspace, nothing built: two 1×1 legs two layers
/// high under a four-stud seat (the tests of the dead-end rules).
#[cfg(test)]
pub(crate) fn stool() -> BuildState {
    use crate::brick::{Inventory, Library};
    use crate::grid::{Dims, Shape};
    let lib = Library::standard();
    let d = Dims::new(4, 1, 3).expect("a small workspace");
    let cells = [[0, 0, 0], [0, 0, 1], [3, 0, 0], [3, 0, 1]]
        .into_iter()
        .chain((0..4).map(|x| [x, 0, 2]))
        .collect::<Vec<_>>();
    let shape = Shape::new("stool", d, &cells).expect("cells inside the workspace");
    BuildState::new(lib.clone(), shape, Inventory::paper(&lib), 20)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_preset_says_which_constraints_it_checks() {
        let letters = |m: Mask| -> String {
            m.constraints()
                .iter()
                .filter(|c| **c != Constraint::Connectivity)
                .map(|c| c.letter())
                .collect()
        };
        assert_eq!(letters(Mask::Intuitive), "TCI");
        assert_eq!(letters(Mask::Operable), "TCIO");
        assert_eq!(letters(Mask::Heuristic), "TCIO");
        assert_eq!(letters(Mask::Full), "TCIOS");
        assert_eq!(letters(Mask::Robot), "TCIOSU");
        for m in Mask::PRESETS {
            let c = m.constraints();
            assert_eq!(c.contains(&Constraint::Stability), m.runs_stability());
            assert_eq!(c.contains(&Constraint::Robot), m.runs_robot());
            assert_eq!(
                c.contains(&Constraint::Connectivity) || m.runs_stability(),
                m.needs_path_to_plate()
            );
        }
        assert!(Mask::Full.describe().contains("S (stable under StableLego"));
        assert!(Mask::Heuristic.describe().contains("a path to the plate"));
    }

    use crate::brick::{Inventory, Library};
    use crate::grid::{Dims, Shape};

    /// A 1×1 column three layers high.
    fn column() -> (BuildState, KindIx) {
        let lib = Library::standard();
        let k11 = lib.index_of(10).unwrap();
        let d = Dims::new(1, 1, 3).unwrap();
        let shape = Shape::new("column", d, &[[0, 0, 0], [0, 0, 1], [0, 0, 2]]).unwrap();
        let inv = Inventory::paper(&lib);
        (BuildState::new(lib, shape, inv, 10), k11)
    }

    #[test]
    fn a_cell_shut_in_between_two_layers_can_no_longer_be_filled() {
        let (mut s, k11) = column();
        s.apply(Placement::new(&s.library, k11, 0, 0, 0, 0));
        // The middle cell still has its brick (pressed from above); the top
        // one floats, which only the path to the plate rejects.
        assert_eq!(cheap_actions_or_dead_end(&s, Mask::Full).unwrap().len(), 2);
        let staged = cheap_actions_or_dead_end(&s, Mask::Full.cheap_stage()).unwrap();
        assert_eq!(staged.len(), 1);
        assert_eq!(staged[0].z, 1);
        // A brick on top (floating, so no mask but the intuitive one takes
        // it) shuts the middle cell in: O rejects every brick there for good.
        s.apply(Placement::new(&s.library, k11, 0, 0, 2, 0));
        for m in [Mask::Operable, Mask::Heuristic, Mask::Full, Mask::Robot] {
            assert_eq!(cheap_actions_or_dead_end(&s, m), Err([0, 0, 1]), "{m}");
            assert_eq!(
                cheap_actions_or_dead_end(&s, m.cheap_stage()),
                Err([0, 0, 1])
            );
        }
        // Without O the cell can still be filled (slid in from the side).
        let open = cheap_actions_or_dead_end(&s, Mask::Intuitive).unwrap();
        assert_eq!(open, cheap_actions(&s, Mask::Intuitive));
        assert_eq!(open.len(), 1);
    }

    #[test]
    fn a_leg_left_open_under_a_built_seat_is_sealed() {
        // Two 1×1 legs two layers high under a 1×4 seat: with the first leg
        // built, the seat stands on it, and each cell of the second leg can
        // still take a brick (pressed from above, or from below under the
        // seat) but not both: the last one is shut in between the plate, the
        // other and the seat.
        let mut s = stool();
        let lib = s.library.clone();
        let (k11, k14) = (lib.index_of(10).unwrap(), lib.index_of(5).unwrap());
        s.apply(Placement::new(&lib, k11, 0, 0, 0, 0));
        s.apply(Placement::new(&lib, k11, 0, 0, 1, 0));
        assert_eq!(sealed_region(&s), None);
        assert!(cheap_actions_or_dead_end(&s, Mask::Full).is_ok());
        s.apply(Placement::new(&lib, k14, 0, 0, 2, 1));
        assert_eq!(
            unfillable_voxel(&s, Mask::Operable, &cheap_actions(&s, Mask::Operable)),
            None
        );
        assert_eq!(sealed_region(&s), Some([3, 0, 0]));
        for m in [Mask::Operable, Mask::Heuristic, Mask::Full, Mask::Robot] {
            assert_eq!(cheap_actions_or_dead_end(&s, m), Err([3, 0, 0]), "{m}");
        }
        // Without O nothing is sealed (a brick slides in from the side).
        assert!(cheap_actions_or_dead_end(&s, Mask::Intuitive).is_ok());
        // Built leg first, the seat last: nothing is sealed on the way.
        s.undo();
        s.apply(Placement::new(&lib, k11, 3, 0, 0, 0));
        s.apply(Placement::new(&lib, k11, 3, 0, 1, 0));
        assert_eq!(sealed_region(&s), None);
    }

    /// Whether T, C, I and O can still finish `s` (every order, memoised by
    /// the built cells, which are all a state of these constraints is with
    /// an unlimited stock).
    fn finishable(
        s: &mut BuildState,
        memo: &mut std::collections::HashMap<Vec<Cell>, bool>,
    ) -> bool {
        if s.done() {
            return true;
        }
        let key: Vec<Cell> = s.built.iter().collect();
        if let Some(&f) = memo.get(&key) {
            return f;
        }
        let mut f = false;
        for p in cheap_actions(s, Mask::Operable) {
            s.apply(p);
            f = finishable(s, memo);
            s.undo();
            if f {
                break;
            }
        }
        memo.insert(key, f);
        f
    }

    /// Counts of the states [`visit`] saw.
    #[derive(Default)]
    struct Seen {
        states: std::collections::HashSet<Vec<Cell>>,
        sealed: usize,
        dead: usize,
    }

    /// Every state T, C, I and O reach from `s`, each checked: one called
    /// sealed has no way to the finished target.
    fn visit(
        s: &mut BuildState,
        memo: &mut std::collections::HashMap<Vec<Cell>, bool>,
        seen: &mut Seen,
    ) {
        if !seen.states.insert(s.built.iter().collect()) {
            return;
        }
        let f = finishable(s, memo);
        seen.dead += usize::from(!f);
        if let Some(c) = sealed_region(s) {
            seen.sealed += 1;
            let built = s.assembly.placements();
            assert!(
                !f,
                "{}: sealed at {c:?} after {built:?}, yet it can be finished",
                s.target.name
            );
            return;
        }
        for p in cheap_actions(s, Mask::Operable) {
            s.apply(p);
            visit(s, memo, seen);
            s.undo();
        }
    }

    #[test]
    fn a_sealed_region_is_never_finished_and_sealed_ones_are_found() {
        // Random small targets, every state T, C, I and O reach from the
        // empty build: none called sealed can be finished (the rule is
        // sound), and the rule does see dead ends.
        let lib = Library::standard();
        let d = Dims::new(3, 2, 3).unwrap();
        let mut rng = crate::rng::Rng::new(11);
        let mut seen = Seen::default();
        let mut states = 0;
        for t in 0..60 {
            let cells: Vec<Cell> = (0..d.volume())
                .map(|i| d.cell(i))
                .filter(|_| rng.unit() < 0.55)
                .collect();
            if cells.is_empty() {
                continue;
            }
            let shape = Shape::new(format!("t{t}"), d, &cells).unwrap();
            let mut s = BuildState::new(lib.clone(), shape, Inventory::unlimited(&lib), 64);
            seen.states.clear();
            visit(&mut s, &mut std::collections::HashMap::new(), &mut seen);
            states += seen.states.len();
        }
        assert!(states > 1000, "{states} states");
        assert!(seen.sealed > 0, "none sealed of {} dead ends", seen.dead);
    }

    #[test]
    fn a_voxel_no_brick_could_ever_link_to_the_plate_cannot_be_filled() {
        // The top cell of the column, with the middle one not in the target:
        // a brick there would float for good.
        let lib = Library::standard();
        let d = Dims::new(1, 1, 3).unwrap();
        let shape = Shape::new("gap", d, &[[0, 0, 0], [0, 0, 2]]).unwrap();
        let s = BuildState::new(lib.clone(), shape, Inventory::paper(&lib), 10);
        for m in [Mask::Heuristic, Mask::Full, Mask::Robot] {
            assert_eq!(cheap_actions_or_dead_end(&s, m), Err([0, 0, 2]), "{m}");
        }
        // Without a path to the plate it is a voxel like any other.
        for m in [Mask::Intuitive, Mask::Operable] {
            assert_eq!(cheap_actions_or_dead_end(&s, m).unwrap().len(), 2, "{m}");
        }
    }

    #[test]
    fn without_a_dead_end_the_actions_are_the_cheap_stage() {
        // A 4×2×2 block, part-built: no voxel is shut in, and the answer is
        // the cheap constraints' of the preset, or of its cheap stage
        // (floating placements left out where it wants a path to the plate).
        let lib = Library::standard();
        let d = Dims::new(4, 2, 2).unwrap();
        let cells: Vec<Cell> = (0..2)
            .flat_map(|z| (0..2).flat_map(move |y| (0..4).map(move |x| [x, y, z])))
            .collect();
        let shape = Shape::new("block", d, &cells).unwrap();
        let mut s = BuildState::new(lib.clone(), shape, Inventory::paper(&lib), 10);
        let k12 = lib.index_of(9).unwrap();
        s.apply(Placement::new(&lib, k12, 0, 0, 0, 0));
        for m in Mask::PRESETS {
            let own = cheap_actions_or_dead_end(&s, m).unwrap();
            assert_eq!(own, cheap_actions(&s, m), "{m}");
            let staged = cheap_actions_or_dead_end(&s, m.cheap_stage()).unwrap();
            assert_eq!(staged, cheap_actions(&s, m.cheap_stage()), "{m}");
            assert!(!staged.is_empty());
        }
        assert!(
            cheap_actions(&s, Mask::Operable).len() > cheap_actions(&s, Mask::Heuristic).len(),
            "some placements float"
        );
    }
}
