//! Reports: a replayed plan's check, a structure's stability, the mask's valid and rejected actions.

use super::*;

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
