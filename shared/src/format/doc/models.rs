//! LDraw models: the import's and the audit's requests and answers.

use super::*;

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
