//! Plans: placements, steps, a plan and its answer, why there is none, and the plan request.

use super::*;

/// One placement: `{"brick_id", "x", "y", "z", "ori"}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct PlacementDoc {
    /// The brick kind's id in the library.
    pub brick_id: u32,
    /// Lowest stud x.
    pub x: u32,
    /// Lowest stud y.
    pub y: u32,
    /// Layer.
    pub z: u32,
    /// Orientation: 0 along x, 1 along y (0 for square kinds).
    #[serde(default)]
    pub ori: u8,
}

impl PlacementDoc {
    /// `p` with its kind written as the library's id.
    pub fn of(p: &Placement, library: &Library) -> PlacementDoc {
        PlacementDoc {
            brick_id: library.kind(p.kind).id,
            x: p.x,
            y: p.y,
            z: p.z,
            ori: p.ori,
        }
    }
}

/// How the robot performs a step (mask `robot`): the grasp and the placed
/// brick that holds the structure during the press (`None`: none needed).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ManipulationDoc {
    /// `top` or `bottom`.
    pub grasp: Grasp,
    /// The support tool's brick, if the press needs one.
    pub support: Option<PlacementDoc>,
}

impl ManipulationDoc {
    /// `m` in wire form.
    pub fn of(m: &Manipulation, library: &Library) -> ManipulationDoc {
        ManipulationDoc {
            grasp: m.grasp,
            support: m.support.map(|s| PlacementDoc::of(&s, library)),
        }
    }
}

/// A step of a plan: the placement, the weakest brick's score after it, and
/// (mask `robot`) how the robot performs it. The fields are flat on the wire
/// (no `#[serde(flatten)]`, which would lose a wrong field's path).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct StepDoc {
    /// The brick kind's id in the library.
    pub brick_id: u32,
    /// Lowest stud x.
    pub x: u32,
    /// Lowest stud y.
    pub y: u32,
    /// Layer.
    pub z: u32,
    /// Orientation: 0 along x, 1 along y (0 for square kinds).
    #[serde(default)]
    pub ori: u8,
    /// The weakest brick's StableLego score after the step (rounded to 1e-6;
    /// absent where the mask runs no S).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_score: Option<f64>,
    /// The brick's LEGO colour, an LDraw colour code (absent: unpainted,
    /// bought in its kind's colour).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colour: Option<u32>,
    /// Mask `robot`: the grasp.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grasp: Option<Grasp>,
    /// Mask `robot`: the support tool's brick (`null`: none needed).
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    #[cfg_attr(feature = "openapi", schema(value_type = Option<PlacementDoc>))]
    pub support: Option<Option<PlacementDoc>>,
}

impl StepDoc {
    /// A step at `p` with its score and manipulation.
    pub fn new(p: PlacementDoc, max_score: Option<f64>, robot: Option<ManipulationDoc>) -> StepDoc {
        StepDoc {
            brick_id: p.brick_id,
            x: p.x,
            y: p.y,
            z: p.z,
            ori: p.ori,
            max_score,
            colour: None,
            grasp: robot.map(|m| m.grasp),
            support: robot.map(|m| m.support),
        }
    }

    /// Where the brick goes.
    pub fn placement(&self) -> PlacementDoc {
        PlacementDoc {
            brick_id: self.brick_id,
            x: self.x,
            y: self.y,
            z: self.z,
            ori: self.ori,
        }
    }

    /// How the robot performs it (mask `robot`).
    pub fn robot(&self) -> Option<ManipulationDoc> {
        self.grasp.map(|grasp| ManipulationDoc {
            grasp,
            support: self.support.flatten(),
        })
    }
}

/// What a solve cost.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct PlanStats {
    /// Search nodes (or policy decisions) expanded.
    pub nodes: u64,
    /// Stability LPs solved.
    pub lp_solves: u64,
    /// Wall time of the solve, milliseconds.
    pub plan_ms: f64,
}

/// A plan document: the steps in build order with what makes them checkable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct PlanDoc {
    /// Name of the shape it builds.
    #[serde(default)]
    pub shape: String,
    /// The mask every step passed.
    pub mask: String,
    /// The planner that found it.
    pub planner: String,
    /// The planner's seed.
    pub seed: u64,
    /// The inventory at the start.
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub inventory: InventoryDoc,
    /// The steps, in build order.
    pub steps: Vec<StepDoc>,
    /// What the solve cost (absent in a plan written by hand).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stats: Option<PlanStats>,
}

/// `POST /plan`'s answer: the plan and what it cost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct PlanAnswer {
    /// The plan document.
    pub plan: PlanDoc,
    /// What the solve cost (as `plan.stats`).
    pub stats: PlanStats,
}

/// Why a planner found no plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum NoPlanKind {
    /// The time limit ran out first.
    TimeLimit,
    /// No plan exists (a voxel no brick can cover, too few steps or bricks).
    Impossible,
    /// The search tried everything it may.
    Exhausted,
    /// A policy reached a state where it could not go on.
    PolicyStuck,
}

/// A limit of the request that a failed plan ran into, by the request field
/// that raises it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct LimitDoc {
    /// `max_steps` or `inventory`.
    pub field: String,
    /// The step limit (`max_steps`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value: Option<usize>,
    /// Steps the shape needs at least (`max_steps`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub needed: Option<usize>,
    /// Brick ids the plan ran out of (`inventory`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ran_out: Option<Vec<u32>>,
    /// In words.
    pub reason: String,
}

/// The detail of a `no plan` error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct NoPlanDetail {
    /// Why, in one word.
    pub kind: NoPlanKind,
    /// Why, in words (the voxel, the constraint, the limit).
    pub reason: String,
    /// Time limit: voxels the best partial build covered.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub best_covered: Option<usize>,
    /// Time limit: the target's voxels.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<usize>,
    /// The request's limits it ran into.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub limits: Vec<LimitDoc>,
}

/// A plan request: the body of `POST /plan`, and what the page hands its
/// in-page planner. `shape` is either form `read_shape` reads (brickplan's,
/// or a StableLego task graph) and `inventory` is read against the library,
/// so both stay values here and their readers name the wrong field.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct PlanRequest {
    /// The target shape `{name, size, voxels}` (or a StableLego task graph).
    #[cfg_attr(feature = "openapi", schema(value_type = ShapeDoc))]
    pub shape: Value,
    /// `intuitive`, `operable`, `heuristic`, `full` (default) or `robot`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mask: Option<String>,
    /// `search` (default), `mcts`, or `policy` (a stored policy, `policy_id`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planner: Option<String>,
    /// With planner `policy`: the stored policy (`GET /api/v1/policies`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy_id: Option<i64>,
    /// Inventory `{"<id>": count}` (a count of `null`: unlimited); by default
    /// the paper's counts for a shape at the paper's scale, else unlimited.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(value_type = Option<std::collections::HashMap<String, Option<u32>>>))]
    pub inventory: Option<Value>,
    /// Step limit; by default 60 (the paper's) for a shape at the paper's
    /// scale, else one step per voxel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_steps: Option<usize>,
    /// Planner seed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Seconds (default 10; at most 60, or 600 for a job).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_limit_s: Option<f64>,
    /// MCTS rollouts per decision.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iterations: Option<u32>,
    /// Robot model for the `robot` mask (defaults for fields left out).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<RobotModel>,
}
