//! The typed documents that cross an edge: what the CLI prints with `--json`,
//! what the REST API answers, what the page reads back. Each is a serde type
//! whose field names are the wire names of `docs/formats.md`; with the
//! `openapi` feature each is also a `utoipa` schema, so the server's OpenAPI
//! document shows these types rather than prose.
//!
//! The inputs with two accepted forms (a shape as voxels or as a StableLego
//! task graph, a plan as `{"steps"}` or as a StableLego dictionary) keep their
//! path-tracking readers in [`super::shape`] and [`super::plan`]; the
//! documents here are what brickplan itself writes, in one form, and
//! [`decode`] reads any of them back with the path of a wrong field.

use std::collections::BTreeMap;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::brick::{Inventory, Library};
use crate::error::{Error, Result};
use crate::grid::Cell;
use crate::mask::robot::Manipulation;
use crate::placement::Placement;
use crate::robot::{Grasp, RobotModel};
use serde_json::Value;

#[cfg(feature = "openapi")]
use utoipa::ToSchema;

/// Decodes a typed document from a parsed value; an error names the path of
/// the field that is wrong (`plan.steps[3].x: invalid type: ...`).
pub fn decode<T: DeserializeOwned>(v: serde_json::Value) -> Result<T> {
    serde_path_to_error::deserialize(v).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." { "$".to_string() } else { path };
        Error::format(path, e.into_inner().to_string())
    })
}

/// An inventory on the wire: `{"<brick id>": count}`, `null` for an
/// unlimited supply.
pub type InventoryDoc = BTreeMap<u32, Option<u32>>;

/// `inv` as an [`InventoryDoc`] (every kind of `library`).
pub fn inventory_doc(inv: &Inventory, library: &Library) -> InventoryDoc {
    library
        .bricks
        .iter()
        .enumerate()
        .map(|(k, b)| {
            let c = inv.count(k);
            (b.id, (c != u32::MAX).then_some(c))
        })
        .collect()
}

/// A brick library in brickplan's form: `{"bricks": [kind, …]}` (`GET
/// /library`, and what `read_library` reads besides StableLego's form).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct LibraryAnswer {
    /// The brick kinds.
    pub bricks: Vec<crate::brick::BrickKind>,
}

/// A shape in brickplan's form: `{"name", "size": [X, Y, Z], "voxels"}`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct ShapeDoc {
    /// Its name (`shape` when left out).
    #[serde(default = "default_shape_name")]
    pub name: String,
    /// The workspace `[X, Y, Z]`: studs along x and y, layers along z.
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<u32>, min_items = 3, max_items = 3))]
    pub size: [u32; 3],
    /// The target voxels `[x, y, z]`, sorted.
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<Vec<u32>>))]
    pub voxels: Vec<Cell>,
    /// LEGO colours painted on voxels, one entry per colour (absent: none
    /// painted; a voxel left out is unpainted).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub paint: Vec<PaintDoc>,
}

/// Voxels painted one LEGO colour.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct PaintDoc {
    /// The LDraw colour code (one of the catalogue's, `docs/formats.md`).
    pub colour: u32,
    /// The voxels `[x, y, z]` of this colour, sorted; each a voxel of the
    /// shape, each painted once.
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<Vec<u32>>))]
    pub voxels: Vec<Cell>,
}

impl PaintDoc {
    /// `paint` as documents: one per colour, by code.
    pub fn of(paint: &crate::grid::Paint) -> Vec<PaintDoc> {
        paint
            .groups()
            .into_iter()
            .map(|(colour, voxels)| PaintDoc { colour, voxels })
            .collect()
    }

    /// Paints `shape` with `docs`; errors name `paint[i].colour` or
    /// `paint[i].voxels[j]`.
    pub fn apply(docs: &[PaintDoc], shape: &mut crate::grid::Shape) -> Result<()> {
        for (i, d) in docs.iter().enumerate() {
            // Checked even with no voxels: a document names only colours
            // brickplan knows.
            crate::colour::require(d.colour, &format!("paint[{i}].colour"))?;
            for (j, &cell) in d.voxels.iter().enumerate() {
                shape.paint_cell(
                    cell,
                    d.colour,
                    &format!("paint[{i}].colour"),
                    &format!("paint[{i}].voxels[{j}]"),
                )?;
            }
        }
        Ok(())
    }
}

impl ShapeDoc {
    /// The shape this document describes (as `read_shape` checks it: each
    /// side in range, every voxel inside, none twice, paint on voxels in
    /// catalogue colours).
    pub fn shape(&self) -> Result<crate::grid::Shape> {
        let [x, y, z] = self.size;
        let dims = crate::grid::Dims::new(x, y, z).map_err(|e| e.at("size"))?;
        let mut shape = crate::grid::Shape::new(self.name.clone(), dims, &self.voxels)?;
        PaintDoc::apply(&self.paint, &mut shape)?;
        Ok(shape)
    }
}

fn default_shape_name() -> String {
    "shape".into()
}

/// A generated shape and its witness plan (`POST /generate`, `brickplan
/// generate`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct GeneratedDoc {
    /// The shape.
    pub shape: ShapeDoc,
    /// A plan that builds it under the full mask.
    pub plan: PlanDoc,
}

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

/// `support`: absent (no robot step), `null` (no support needed), or a
/// placement; serde reads a present `null` as `Some(None)` through this.
fn present<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<Option<Option<PlacementDoc>>, D::Error> {
    Option::<PlacementDoc>::deserialize(d).map(Some)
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

/// A step that passed a check.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct CheckedStep {
    /// Its index.
    pub step: usize,
    /// The weakest brick's score after it (`null` where S did not run).
    pub max_score: Option<f64>,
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

impl CheckedStep {
    /// Step `step` with its score and manipulation.
    pub fn new(step: usize, max_score: Option<f64>, robot: Option<ManipulationDoc>) -> CheckedStep {
        CheckedStep {
            step,
            max_score,
            grasp: robot.map(|m| m.grasp),
            support: robot.map(|m| m.support),
        }
    }
}

/// The first fault of a plan that does not check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct FaultDoc {
    /// In words.
    pub message: String,
    /// The failing step's index (absent for a plan-level fault: too many
    /// steps, an incomplete build).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<usize>,
    /// The constraint it breaks: `task`, `collision`, `inventory`,
    /// `operability`, `connectivity`, `stability`, `robot`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub constraint: Option<String>,
    /// The failing step's placement.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub placement: Option<PlacementDoc>,
    /// The brick involved (a step index): the one overlapped, or the weakest.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub brick: Option<usize>,
    /// Stability: the weakest brick's score.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub score: Option<f64>,
    /// The cell involved `[x, y, z]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Vec<u32>>))]
    pub cell: Option<Cell>,
}

/// `check`'s report: whether every step passes the mask and the build is
/// complete.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct CheckReport {
    /// Whether the plan checks.
    pub valid: bool,
    /// The mask it was checked under.
    pub mask: String,
    /// The steps that passed, in order.
    pub steps: Vec<CheckedStep>,
    /// The first fault (`null` when valid).
    pub fault: Option<FaultDoc>,
}

/// `stability`'s report: StableLego's force model on a structure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct StabilityReport {
    /// Per brick (in the structure's order), its score in `[0, 1]` (1: fails).
    pub scores: Vec<f64>,
    /// Whether every brick holds.
    pub stable: bool,
    /// Whether every score is below the mask's threshold.
    pub passes_mask: bool,
    /// The weakest brick's score.
    pub max_score: f64,
    /// The weakest brick's index.
    pub weakest: Option<usize>,
    /// Why the weakest brick fails (if it does).
    pub weakest_reason: Option<String>,
    /// Per brick, why it fails (`null`: it holds).
    pub failures: Vec<Option<String>>,
    /// Whether the analysis converged.
    pub converged: bool,
    /// Whether the ties rule chose among equally cheap force distributions.
    pub ties_broken: bool,
    /// Linear programs solved.
    pub lp_solves: usize,
    /// Wall time, milliseconds.
    pub solve_ms: f64,
}

/// A candidate placement the mask rejects, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct RejectedDoc {
    /// The candidate.
    pub placement: PlacementDoc,
    /// The constraint that rejects it (`task`, `collision`, ...).
    pub constraint: String,
    /// In words.
    pub reason: String,
}

/// `mask`'s answer: the valid actions after a partial build.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct MaskAnswer {
    /// The mask.
    pub mask: String,
    /// Steps replayed before enumerating.
    pub steps_so_far: usize,
    /// Every placement the mask allows next.
    pub valid: Vec<PlacementDoc>,
    /// With `reasons`: every rejected candidate covering an uncovered voxel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rejected: Option<Vec<RejectedDoc>>,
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

/// A training job: the body of `POST /jobs`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct TrainRequest {
    /// `train` (plans run as jobs through `POST /plan?async=true`).
    pub kind: JobKind,
    /// The shape to train on.
    #[cfg_attr(feature = "openapi", schema(value_type = ShapeDoc))]
    pub shape: Value,
    /// The mask filtering the policy (default `full`), or `none` for vanilla RL.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mask: Option<String>,
    /// Environment steps at most (default 200000, at most 2000000).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps: Option<u64>,
    /// Seed (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// `paper` (default: the paper's network for this shape's workspace) or
    /// `generalist` (scores candidates from their features; serves any shape).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub network: Option<String>,
    /// Train and deploy with the dead-end lookahead (default `false`;
    /// recorded in the stored policy, which then deploys with it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lookahead: Option<bool>,
}

/// `POST /designs` body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct DesignRequest {
    /// A name for people.
    pub name: String,
    /// The shape.
    #[cfg_attr(feature = "openapi", schema(value_type = ShapeDoc))]
    pub shape: Value,
    /// Free text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub notes: Option<String>,
}

/// A stored design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct Design {
    /// Id.
    pub id: i64,
    /// A name for people.
    pub name: String,
    /// The shape (absent in the list of designs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape: Option<ShapeDoc>,
    /// Free text.
    pub notes: String,
    /// RFC 3339.
    pub created: String,
    /// RFC 3339.
    pub updated: String,
}

/// Where a job is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
#[serde(rename_all = "lowercase")]
pub enum JobStatus {
    /// Waiting for a worker.
    Queued,
    /// Solving or training.
    Running,
    /// Finished with a result.
    Done,
    /// Finished with an error.
    Failed,
    /// Cancelled by its client.
    Cancelled,
    /// The server stopped while the job was queued or running.
    Interrupted,
}

impl JobStatus {
    /// Every status, in order.
    pub const ALL: [JobStatus; 6] = [
        JobStatus::Queued,
        JobStatus::Running,
        JobStatus::Done,
        JobStatus::Failed,
        JobStatus::Cancelled,
        JobStatus::Interrupted,
    ];

    /// The wire name.
    pub fn name(self) -> &'static str {
        match self {
            JobStatus::Queued => "queued",
            JobStatus::Running => "running",
            JobStatus::Done => "done",
            JobStatus::Failed => "failed",
            JobStatus::Cancelled => "cancelled",
            JobStatus::Interrupted => "interrupted",
        }
    }

    /// The status named `s`.
    pub fn parse(s: &str) -> Option<JobStatus> {
        JobStatus::ALL.into_iter().find(|j| j.name() == s)
    }

    /// Whether the job has ended.
    pub fn finished(self) -> bool {
        !matches!(self, JobStatus::Queued | JobStatus::Running)
    }
}

/// What a job does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
#[serde(rename_all = "lowercase")]
pub enum JobKind {
    /// A plan (`POST /api/v1/plan?async=true`).
    Plan,
    /// A training run (`POST /api/v1/jobs`).
    Train,
    /// One shape of one row of `brickplan eval --database`.
    Eval,
}

impl JobKind {
    /// Every kind.
    pub const ALL: [JobKind; 3] = [JobKind::Plan, JobKind::Train, JobKind::Eval];

    /// The wire name (and the stores' column).
    pub fn name(self) -> &'static str {
        match self {
            JobKind::Plan => "plan",
            JobKind::Train => "train",
            JobKind::Eval => "eval",
        }
    }

    /// The kind named `s`.
    pub fn parse(s: &str) -> Option<JobKind> {
        JobKind::ALL.into_iter().find(|k| k.name() == s)
    }
}

impl std::fmt::Display for JobKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A job: as stored, and while it runs, its progress.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct JobDoc {
    /// Id.
    pub id: i64,
    /// What it does.
    pub kind: JobKind,
    /// Where it is.
    pub status: JobStatus,
    /// The result (`done`; a cancelled job's partial result): a
    /// [`PlanAnswer`] or a [`TrainResult`].
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Object>))]
    pub result: Option<Value>,
    /// The error body (`failed`, `cancelled`, `interrupted`).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Object>))]
    pub error: Option<Value>,
    /// RFC 3339.
    pub created: String,
    /// RFC 3339.
    pub updated: String,
    /// While it runs: how far it is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub progress: Option<JobProgress>,
    /// How many times a worker took it (more than 1: a worker that ran it
    /// died or lost its lease, and another took it again).
    #[serde(default)]
    pub attempts: u32,
    /// The worker that took it last (`null` while queued; the server's own
    /// pool on the embedded SQLite store).
    #[serde(default)]
    pub worker: Option<String>,
}

/// A running job's progress.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct JobProgress {
    /// Search nodes (or environment steps) so far.
    pub nodes: u64,
    /// Seconds since it started.
    pub elapsed_s: f64,
    /// Voxels the best partial build covers.
    pub best_covered: usize,
    /// The target's voxels.
    pub target: usize,
    /// A training job's reward curve so far (its result holds all of it).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub curve: Vec<CurvePointDoc>,
    /// A training job on a worker of the shared queue: the environment
    /// steps of its latest stored checkpoint (where another worker resumes
    /// it if this one dies).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checkpoint_steps: Option<u64>,
}

/// The data of a job's Server-Sent Event: `progress` while it runs, then one
/// of `done` (with `result`), `failed` or `cancelled` (with `error`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct JobEvent {
    /// Where the job is.
    pub status: JobStatus,
    /// Search nodes (or environment steps) so far.
    pub nodes: u64,
    /// Seconds since the solve started.
    pub elapsed_s: f64,
    /// Voxels the best partial build covers.
    pub best_covered: usize,
    /// The target's voxels.
    pub target: usize,
    /// Steps of the best partial build.
    pub steps: usize,
    /// Training jobs: the latest point of the reward curve.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<CurvePointDoc>,
    /// `done`: the result.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Object>))]
    pub result: Option<Value>,
    /// `failed`, `cancelled`: the error body.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Object>))]
    pub error: Option<Value>,
}

/// A training job's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct TrainResult {
    /// The stored policy (`GET /policies/{id}`).
    pub policy_id: i64,
    /// Whether deployment (the most likely rollout, then sampled ones)
    /// builds the shape.
    pub builds: bool,
    /// Environment steps trained.
    pub env_steps: u64,
    /// PPO updates.
    pub updates: usize,
    /// The reward curve, a point per update.
    pub curve: Vec<CurvePointDoc>,
}

/// An error answer: `{"error", "detail"}`. The detail is a line of text, or
/// an object (a failed plan's [`NoPlanDetail`], a limit, a fault).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct ErrorBody {
    /// What went wrong, in one line.
    pub error: String,
    /// The field, reason or limit: a line of text, or an object.
    #[serde(default)]
    pub detail: Value,
}

impl ErrorBody {
    /// An error body; the detail is text or a value.
    pub fn new(error: impl Into<String>, detail: impl Into<Value>) -> ErrorBody {
        ErrorBody {
            error: error.into(),
            detail: detail.into(),
        }
    }

    /// The body as a value (what a job stores as its error).
    pub fn value(&self) -> Value {
        serde_json::to_value(self).unwrap_or(Value::Null)
    }

    /// `error: detail` in one line; an object detail says it by its
    /// `reason` or `message`.
    pub fn line(&self) -> String {
        let detail = match &self.detail {
            Value::String(d) => d.clone(),
            d @ Value::Object(_) => d
                .get("reason")
                .or_else(|| d.get("message"))
                .and_then(Value::as_str)
                .map_or_else(|| d.to_string(), str::to_string),
            _ => String::new(),
        };
        if detail.is_empty() {
            self.error.clone()
        } else {
            format!("{}: {detail}", self.error)
        }
    }
}

/// One point of a training job's reward curve (one PPO update).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct CurvePointDoc {
    /// Updates so far.
    pub update: u32,
    /// Environment steps so far.
    pub env_steps: u64,
    /// Seconds since training began.
    pub seconds: f64,
    /// Mean return of the episodes that ended during the update's rollout.
    pub mean_return: f32,
    /// Episodes that ended during the rollout.
    pub episodes: u32,
    /// Of those, episodes that built the whole shape.
    pub completed: u32,
    /// PPO's clipped policy loss.
    pub policy_loss: f32,
    /// The value loss.
    pub value_loss: f32,
    /// The policy's entropy.
    pub entropy: f32,
    /// Whether deployment (the most likely rollout, then sampled ones)
    /// builds every probe shape after the update.
    pub deploys: bool,
    /// Probe shapes deployment builds.
    pub deployed: u32,
    /// Probe shapes.
    pub probes: u32,
}

/// A run of consecutive bricks of a plan: `{"start", "end"}`, brick
/// indices from 0, `end` excluded (an LDraw model's `STEP`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct StepRangeDoc {
    /// Its first brick.
    pub start: usize,
    /// One past its last brick.
    pub end: usize,
}

impl StepRangeDoc {
    /// The ranges as documents.
    pub fn all(ranges: &[std::ops::Range<usize>]) -> Vec<StepRangeDoc> {
        ranges
            .iter()
            .map(|r| StepRangeDoc {
                start: r.start,
                end: r.end,
            })
            .collect()
    }
}

/// A line of an LDraw model the import does not take.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct UnsupportedLineDoc {
    /// Its line number, from 1.
    pub line: usize,
    /// The part or sub-model it names, where it names one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub part: Option<String>,
    /// Why it is not imported.
    pub reason: String,
}

/// An imported LDraw model (`POST /import`, `brickplan import --json`):
/// the shape its bricks fill and the author's order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct ImportAnswer {
    /// The shape, painted with the bricks' colours.
    pub shape: ShapeDoc,
    /// The bricks in the author's order (mask `none`: nothing checked
    /// them; `POST /audit` does), each with its colour.
    pub plan: PlanDoc,
    /// The author's steps.
    pub steps: Vec<StepRangeDoc>,
    /// Each brick's line in the model, from 1.
    pub lines: Vec<usize>,
    /// Lines left out (`skip_unsupported`).
    pub dropped: Vec<UnsupportedLineDoc>,
    /// LDraw position (LDU) of stud corner (0, 0) on the plate's top, in
    /// the author's coordinates: `[X, Y, Z]`.
    pub frame: [i64; 3],
}

/// A step of the author's order that the mask rejects.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct AuditFaultDoc {
    /// The brick's index in the author's order, from 0.
    pub brick: usize,
    /// Its line in the model, from 1.
    pub line: usize,
    /// The author's step it belongs to, from 0.
    pub step: usize,
    /// The brick.
    pub placement: PlacementDoc,
    /// The constraint that rejects it: `operability`, `connectivity`,
    /// `stability`, `robot` (or `task`, `collision`, `inventory`).
    pub constraint: String,
    /// In words.
    pub message: String,
    /// Stability: the weakest brick (index in the author's order).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weakest: Option<usize>,
    /// Stability: its score.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub score: Option<f64>,
    /// Stability: the weakest brick failed at an earlier step already (its
    /// index): this step may add no failure of its own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub follows: Option<usize>,
}

/// A brick the proposal moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct MovedDoc {
    /// Its index in the author's order, from 0.
    pub brick: usize,
    /// Its line in the model, from 1.
    pub line: usize,
    /// Its index in the proposal.
    pub to: usize,
}

/// An order of the model's bricks that passes the mask.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct ProposalDoc {
    /// The bricks in the proposed order (checked under the audit's mask).
    pub plan: PlanDoc,
    /// The author's brick indices in that order.
    pub order: Vec<usize>,
    /// Its steps: the author's, split where a moved brick comes in.
    pub steps: Vec<StepRangeDoc>,
    /// The fewest bricks that, moved, turn the author's order into it.
    pub moved: Vec<MovedDoc>,
    /// The author's steps (from 0) that lose a moved brick.
    pub changed_steps: Vec<usize>,
}

/// The audit of an LDraw model's order (`POST /audit`, `brickplan audit
/// --json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct AuditAnswer {
    /// Whether the author's order passes the mask.
    pub valid: bool,
    /// The mask.
    pub mask: String,
    /// The model's bricks.
    pub bricks: usize,
    /// Bricks the replay checked (fewer than `bricks` when the time limit
    /// ran out first: then `valid` is false and `no_proposal` says so).
    pub replayed: usize,
    /// The author's steps.
    pub steps: usize,
    /// Every step of the author's order the mask rejects, in order.
    pub faults: Vec<AuditFaultDoc>,
    /// Where some step fails: the proposed order.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub proposal: Option<ProposalDoc>,
    /// Where some step fails and no order was found: why.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub no_proposal: Option<String>,
    /// Lines left out (`skip_unsupported`).
    pub dropped: Vec<UnsupportedLineDoc>,
}

/// `POST /import`'s body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct ImportRequest {
    /// The model: the text of an `.ldr` or `.mpd` file.
    pub ldraw: String,
    /// The shape's name (default: the model's `0 Name:`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Import the supported bricks and list the rest as `dropped`, rather
    /// than fail (422) listing them.
    #[serde(default)]
    pub skip_unsupported: bool,
}

/// `POST /audit`'s body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct AuditRequest {
    /// The model: the text of an `.ldr` or `.mpd` file.
    pub ldraw: String,
    /// The mask to replay it with (default `full`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mask: Option<String>,
    /// As for `POST /import`.
    #[serde(default)]
    pub skip_unsupported: bool,
    /// Seconds the audit may take, the replay and the search for a
    /// proposal together (default 10, at most 60).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_limit_s: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn a_step_writes_its_optional_parts_only_when_present() {
        let at = PlacementDoc {
            brick_id: 2,
            x: 1,
            y: 0,
            z: 0,
            ori: 1,
        };
        let plain = StepDoc::new(at, None, None);
        assert_eq!(
            serde_json::to_value(plain).unwrap(),
            json!({"brick_id": 2, "x": 1, "y": 0, "z": 0, "ori": 1})
        );
        for support in [None, Some(at)] {
            let m = ManipulationDoc {
                grasp: Grasp::Bottom,
                support,
            };
            let robot = StepDoc::new(at, Some(0.25), Some(m));
            let v = serde_json::to_value(robot).unwrap();
            assert_eq!(v["grasp"], "bottom");
            assert_eq!(v["support"], serde_json::to_value(support).unwrap());
            assert_eq!(v["max_score"], 0.25);
            let back = decode::<StepDoc>(v).unwrap();
            assert_eq!((back, back.robot()), (robot, Some(m)));
            assert_eq!(back.placement(), at);
        }
        assert_eq!(
            decode::<StepDoc>(json!({"brick_id": 2, "x": 1, "y": 0, "z": 0, "ori": 1}))
                .unwrap()
                .robot(),
            None
        );
    }

    #[test]
    fn decoding_names_the_path_of_the_wrong_field() {
        let v = json!({"plan": {"mask": "full", "planner": "search", "seed": 0, "inventory": {},
            "steps": [{"brick_id": 2, "x": 0, "y": 0, "z": 0}, {"brick_id": 2, "x": "a", "y": 0, "z": 0}]},
            "stats": {"nodes": 1, "lp_solves": 1, "plan_ms": 1.0}});
        let e = decode::<PlanAnswer>(v).unwrap_err().to_string();
        assert!(
            e.starts_with("plan.steps[1].x: invalid type: string \"a\""),
            "{e}"
        );
        let e = decode::<CheckReport>(json!({"valid": true, "mask": "full", "fault": null}))
            .unwrap_err()
            .to_string();
        assert_eq!(e, "$: missing field `steps`");
        let e = decode::<JobStatus>(json!("paused"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("$: unknown variant `paused`"), "{e}");
    }

    #[test]
    fn a_shape_document_is_checked_like_the_shape_reader_checks_it() {
        let d = crate::grid::Dims::new(2, 1, 2).unwrap();
        let s = crate::grid::Shape::new("p", d, &[[0, 0, 0], [1, 0, 1]]).unwrap();
        assert_eq!(crate::format::shape::write_shape(&s).shape().unwrap(), s);
        let outside = ShapeDoc {
            name: "o".into(),
            size: [1, 1, 1],
            voxels: vec![[0, 0, 3]],
            paint: Vec::new(),
        };
        assert!(outside.shape().unwrap_err().to_string().contains("outside"));
        let too_big = ShapeDoc {
            size: [1, 1, 999],
            ..outside
        };
        assert!(too_big
            .shape()
            .unwrap_err()
            .to_string()
            .starts_with("size[2]"));
    }

    #[test]
    fn job_status_names_round_trip() {
        for s in JobStatus::ALL {
            assert_eq!(JobStatus::parse(s.name()), Some(s));
            assert_eq!(serde_json::to_value(s).unwrap(), json!(s.name()));
        }
        assert_eq!(
            JobStatus::ALL.iter().filter(|s| s.finished()).count(),
            4,
            "done, failed, cancelled and interrupted end a job"
        );
    }

    #[test]
    fn job_kind_names_round_trip() {
        for k in JobKind::ALL {
            assert_eq!(JobKind::parse(k.name()), Some(k));
            assert_eq!(serde_json::to_value(k).unwrap(), json!(k.name()));
            assert_eq!(
                serde_json::from_value::<JobKind>(json!(k.name())).unwrap(),
                k
            );
        }
        assert_eq!(JobKind::parse("mcts"), None);
        assert!(serde_json::from_value::<JobKind>(json!("Plan")).is_err());
    }

    #[test]
    fn an_unlimited_count_is_null_and_keys_are_ids() {
        let lib = Library::standard();
        let mut inv = Inventory::unlimited(&lib);
        inv.counts[0] = 3;
        let v = serde_json::to_value(inventory_doc(&inv, &lib)).unwrap();
        let id = lib.bricks[0].id.to_string();
        assert_eq!(v[&id], 3);
        let other = lib.bricks[1].id.to_string();
        assert_eq!(v[&other], serde_json::Value::Null);
    }

    /// Decoding `sample` with any one field replaced by a value of the wrong
    /// type fails with an error that starts with that field's path; the
    /// fields in `any` take any value (a shape or inventory read later by its
    /// own reader, a result or error body).
    fn each_wrong_field_is_named<T>(sample: &T, any: &[&str])
    where
        T: Serialize + DeserializeOwned + PartialEq + std::fmt::Debug,
    {
        let v = serde_json::to_value(sample).unwrap();
        assert_eq!(&decode::<T>(v.clone()).unwrap(), sample, "round trip");
        let keys: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
        assert!(!keys.is_empty());
        for key in keys {
            if any.contains(&key.as_str()) {
                continue;
            }
            let mut bad = v.clone();
            bad[&key] = json!({"wrong": [1]});
            let e = decode::<T>(bad).unwrap_err().to_string();
            let named = e.starts_with(&format!("{key}:"))
                || e.starts_with(&format!("{key}."))
                || e.starts_with(&format!("{key}["));
            assert!(named, "{}: {key}: {e}", std::any::type_name::<T>());
        }
    }

    #[test]
    fn every_typed_document_names_a_wrong_field_by_its_path() {
        let at = PlacementDoc {
            brick_id: 2,
            x: 1,
            y: 2,
            z: 0,
            ori: 1,
        };
        let robot = ManipulationDoc {
            grasp: Grasp::Top,
            support: Some(at),
        };
        let step = StepDoc::new(at, Some(0.5), Some(robot));
        let stats = PlanStats {
            nodes: 3,
            lp_solves: 2,
            plan_ms: 1.5,
        };
        let shape = ShapeDoc {
            name: "s".into(),
            size: [2, 4, 1],
            voxels: vec![[0, 0, 0]],
            paint: Vec::new(),
        };
        let plan = PlanDoc {
            shape: "s".into(),
            mask: "full".into(),
            planner: "search".into(),
            seed: 1,
            inventory: [(2, Some(3)), (10, None)].into_iter().collect(),
            steps: vec![step],
            stats: Some(stats),
        };
        let point = CurvePointDoc {
            update: 1,
            env_steps: 64,
            seconds: 0.5,
            mean_return: 0.25,
            episodes: 2,
            completed: 1,
            policy_loss: 0.1,
            value_loss: 0.2,
            entropy: 0.3,
            deploys: true,
            deployed: 1,
            probes: 1,
        };
        each_wrong_field_is_named(&at, &[]);
        each_wrong_field_is_named(&step, &[]);
        each_wrong_field_is_named(&stats, &[]);
        each_wrong_field_is_named(&shape, &[]);
        each_wrong_field_is_named(&plan, &[]);
        each_wrong_field_is_named(
            &GeneratedDoc {
                shape: shape.clone(),
                plan: plan.clone(),
            },
            &[],
        );
        each_wrong_field_is_named(
            &PlanAnswer {
                plan: plan.clone(),
                stats,
            },
            &[],
        );
        let limit = LimitDoc {
            field: "inventory".into(),
            value: Some(3),
            needed: Some(4),
            ran_out: Some(vec![2]),
            reason: "r".into(),
        };
        each_wrong_field_is_named(&limit, &[]);
        each_wrong_field_is_named(
            &NoPlanDetail {
                kind: NoPlanKind::TimeLimit,
                reason: "r".into(),
                best_covered: Some(1),
                target: Some(2),
                limits: vec![limit],
            },
            &[],
        );
        let fault = FaultDoc {
            message: "m".into(),
            step: Some(1),
            constraint: Some("task".into()),
            placement: Some(at),
            brick: Some(0),
            score: Some(1.0),
            cell: Some([1, 2, 3]),
        };
        each_wrong_field_is_named(&fault, &[]);
        let checked = CheckedStep {
            step: 0,
            max_score: Some(0.1),
            grasp: Some(Grasp::Bottom),
            support: Some(None),
        };
        each_wrong_field_is_named(&checked, &[]);
        each_wrong_field_is_named(
            &CheckReport {
                valid: false,
                mask: "full".into(),
                steps: vec![checked],
                fault: Some(fault),
            },
            &[],
        );
        each_wrong_field_is_named(
            &StabilityReport {
                scores: vec![0.1],
                stable: true,
                passes_mask: true,
                max_score: 0.1,
                weakest: Some(0),
                weakest_reason: Some("w".into()),
                failures: vec![Some("f".into())],
                converged: true,
                ties_broken: false,
                lp_solves: 1,
                solve_ms: 0.2,
            },
            &[],
        );
        let rejected = RejectedDoc {
            placement: at,
            constraint: "collision".into(),
            reason: "r".into(),
        };
        each_wrong_field_is_named(&rejected, &[]);
        each_wrong_field_is_named(
            &MaskAnswer {
                mask: "full".into(),
                steps_so_far: 1,
                valid: vec![at],
                rejected: Some(vec![rejected]),
            },
            &[],
        );
        each_wrong_field_is_named(
            &PlanRequest {
                shape: json!({}),
                mask: Some("full".into()),
                planner: Some("search".into()),
                policy_id: Some(1),
                inventory: Some(json!({})),
                max_steps: Some(9),
                seed: Some(2),
                time_limit_s: Some(1.0),
                iterations: Some(8),
                robot: Some(RobotModel::default()),
            },
            &["shape", "inventory"],
        );
        each_wrong_field_is_named(
            &TrainRequest {
                kind: JobKind::Train,
                shape: json!({}),
                mask: Some("none".into()),
                steps: Some(64),
                seed: Some(0),
                network: Some("paper".into()),
                lookahead: None,
            },
            &["shape"],
        );
        each_wrong_field_is_named(
            &DesignRequest {
                name: "d".into(),
                shape: json!({}),
                notes: Some("n".into()),
            },
            &["shape"],
        );
        each_wrong_field_is_named(
            &Design {
                id: 1,
                name: "d".into(),
                shape: Some(shape),
                notes: "n".into(),
                created: "t".into(),
                updated: "t".into(),
            },
            &[],
        );
        each_wrong_field_is_named(
            &JobDoc {
                id: 1,
                kind: JobKind::Plan,
                status: JobStatus::Running,
                result: Some(json!({})),
                error: Some(json!({})),
                created: "t".into(),
                updated: "t".into(),
                progress: Some(JobProgress {
                    nodes: 1,
                    elapsed_s: 0.1,
                    best_covered: 1,
                    target: 2,
                    curve: vec![point],
                    checkpoint_steps: Some(256),
                }),
                attempts: 1,
                worker: Some("w".into()),
            },
            &["result", "error"],
        );
        each_wrong_field_is_named(
            &JobEvent {
                status: JobStatus::Done,
                nodes: 1,
                elapsed_s: 0.1,
                best_covered: 1,
                target: 2,
                steps: 1,
                point: Some(point),
                result: Some(json!({})),
                error: Some(json!({})),
            },
            &["result", "error"],
        );
        each_wrong_field_is_named(
            &TrainResult {
                policy_id: 1,
                builds: true,
                env_steps: 64,
                updates: 1,
                curve: vec![point],
            },
            &[],
        );
        each_wrong_field_is_named(&point, &[]);
        each_wrong_field_is_named(
            &ErrorBody {
                error: "e".into(),
                detail: json!("d"),
            },
            &["detail"],
        );
    }
}
