//! Jobs: the training request, a job and its status, kind, progress and events, a training result and its curve.

use super::*;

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
