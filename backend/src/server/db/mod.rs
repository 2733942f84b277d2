//! Persistence behind one interface: designs, their plans, policies and
//! jobs, in the embedded SQLite file (the default: one file under the data
//! folder, nothing to install) or in a PostgreSQL database shared by any
//! number of servers and workers (`--database postgres://…`). Both run the
//! same migrations ([`MIGRATIONS`], written once with a few dialect
//! placeholders) and give the same answers; documents are stored as JSON
//! text and times as RFC 3339 text in both.
//!
//! On PostgreSQL the `jobs` table is also the durable queue ([`Claim`]):
//! workers take rows with `FOR UPDATE SKIP LOCKED` under a lease they renew,
//! every write of a running job is fenced by its attempt number, so a job
//! whose worker died is taken again once its lease runs out and ends exactly
//! once.

pub mod postgres;
pub mod sqlite;

use std::path::Path;

use brickplan_shared::format::doc::{Design, JobDoc, JobKind, JobStatus, ShapeDoc};
use serde::Serialize;
use serde_json::Value;
use utoipa::ToSchema;

pub use self::postgres::Pg;
pub use self::sqlite::Sqlite;

/// Schema migrations; entry `i` takes the schema from version `i` to
/// `i + 1`. `{id}` is the dialect's auto-increment primary key, `{int}` its
/// 64-bit integer.
pub const MIGRATIONS: &[&str] = &[
    "CREATE TABLE designs (
        id {id},
        name TEXT NOT NULL,
        shape TEXT NOT NULL,
        notes TEXT NOT NULL DEFAULT '',
        created TEXT NOT NULL,
        updated TEXT NOT NULL
    );
    CREATE TABLE plans (
        id {id},
        design_id {int} NOT NULL REFERENCES designs(id) ON DELETE CASCADE,
        plan TEXT NOT NULL,
        created TEXT NOT NULL
    );
    CREATE INDEX plans_by_design ON plans(design_id);
    CREATE TABLE jobs (
        id {id},
        kind TEXT NOT NULL,
        status TEXT NOT NULL,
        request TEXT NOT NULL,
        result TEXT,
        error TEXT,
        created TEXT NOT NULL,
        updated TEXT NOT NULL
    );",
    "CREATE TABLE policies (
        id {id},
        job_id {int},
        shape TEXT NOT NULL,
        mask TEXT NOT NULL,
        trained_steps {int} NOT NULL,
        builds {int} NOT NULL,
        doc TEXT NOT NULL,
        created TEXT NOT NULL
    );",
    // The queue: how many times a worker took the job and which one last,
    // its lease (milliseconds since the epoch, by the database's clock), a
    // client's cancel request, the progress a worker publishes and a
    // training job's last checkpoint. A job stores at most one policy.
    "ALTER TABLE jobs ADD COLUMN attempts {int} NOT NULL DEFAULT 0;
    ALTER TABLE jobs ADD COLUMN worker TEXT;
    ALTER TABLE jobs ADD COLUMN lease_until {int};
    ALTER TABLE jobs ADD COLUMN cancel {int} NOT NULL DEFAULT 0;
    ALTER TABLE jobs ADD COLUMN progress TEXT;
    ALTER TABLE jobs ADD COLUMN checkpoint TEXT;
    CREATE INDEX jobs_by_status ON jobs(status, id);
    CREATE UNIQUE INDEX policies_by_job ON policies(job_id);",
];

/// The SQL dialects the migrations are written for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dialect {
    /// SQLite.
    Sqlite,
    /// PostgreSQL.
    Postgres,
}

/// Migration `sql` in `dialect`.
pub fn migration(sql: &str, dialect: Dialect) -> String {
    let (id, int) = match dialect {
        Dialect::Sqlite => ("INTEGER PRIMARY KEY AUTOINCREMENT", "INTEGER"),
        Dialect::Postgres => ("BIGSERIAL PRIMARY KEY", "BIGINT"),
    };
    sql.replace("{id}", id).replace("{int}", int)
}

/// Why storage failed.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// SQLite.
    #[error("{0}")]
    Sqlite(#[from] rusqlite::Error),
    /// PostgreSQL.
    #[error("{0}")]
    Postgres(#[from] tokio_postgres::Error),
    /// No connection from the pool.
    #[error("no database connection: {0}")]
    Pool(String),
    /// A stored value that does not read back.
    #[error("{0}")]
    Damaged(String),
}

/// Now as RFC 3339 UTC, to the millisecond.
pub fn now() -> String {
    const FORMAT: &[time::format_description::FormatItem<'static>] = time::macros::format_description!(
        "[year]-[month]-[day]T[hour]:[minute]:[second].[subsecond digits:3]Z"
    );
    time::OffsetDateTime::now_utc()
        .format(FORMAT)
        .unwrap_or_default()
}

/// A plan stored with a design.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct StoredPlan {
    /// Id.
    pub id: i64,
    /// The design it builds.
    pub design_id: i64,
    /// RFC 3339.
    pub created: String,
    /// The plan document as it was posted (brickplan's form or StableLego's).
    #[schema(value_type = Object)]
    pub plan: Value,
}

/// A stored policy, without its weights.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct PolicySummary {
    /// Id.
    pub id: i64,
    /// The training job that made it (`null`: imported).
    pub job_id: Option<i64>,
    /// The shape it was trained on.
    pub shape: String,
    /// The mask it learnt under (`none`: vanilla RL).
    pub mask: String,
    /// Environment steps it was trained for.
    pub trained_steps: i64,
    /// Whether deployment built the shape.
    pub builds: bool,
    /// RFC 3339.
    pub created: String,
}

/// A policy to store with the end of the training job that made it.
#[derive(Debug, Clone)]
pub struct NewPolicy {
    /// The shape it was trained on.
    pub shape: String,
    /// The mask it learnt under.
    pub mask: String,
    /// Environment steps.
    pub trained_steps: u64,
    /// Whether deployment built the shape.
    pub builds: bool,
    /// The policy document.
    pub doc: Value,
}

/// Makes a training job's result from its new policy's id.
pub type ResultOf = Box<dyn Fn(i64) -> Value + Send + Sync>;

/// How a job ended, as it is stored.
#[derive(Debug, Clone)]
pub struct JobEnd {
    /// `done`, `failed` or `cancelled`.
    pub status: JobStatus,
    /// The result (a cancelled job's partial one).
    pub result: Option<Value>,
    /// The error body.
    pub error: Option<Value>,
}

/// A job a worker took from the queue.
#[derive(Debug, Clone)]
pub struct Claim {
    /// Id.
    pub id: i64,
    /// What it does.
    pub kind: JobKind,
    /// The request as the server accepted it.
    pub request: Value,
    /// This attempt's number: every later write of the job names it, and is
    /// refused once another worker has taken the job.
    pub attempt: i64,
    /// A training job's last checkpoint (a policy document), when an
    /// earlier attempt left one.
    pub checkpoint: Option<Value>,
}

/// What a worker's lease renewal found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lease {
    /// Still ours; `cancel`: a client asked to stop it.
    Held {
        /// A client asked to cancel.
        cancel: bool,
    },
    /// Another worker has taken it (our lease ran out), or it ended.
    Lost,
}

/// What `DELETE /jobs/{id}` did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CancelOutcome {
    /// Queued: cancelled at once.
    Cancelled,
    /// Running: its worker stops it at its next lease renewal.
    Requested,
    /// It had ended already, with this status.
    Ended(JobStatus),
    /// No such job.
    Missing,
}

/// Most jobs that may wait in the shared queue (PostgreSQL): past it a
/// submission answers 503 with Retry-After, and `eval --database` waits for
/// room.
pub const QUEUE_MAX: i64 = 10_000;

/// The store.
pub enum Db {
    /// The embedded SQLite file.
    Sqlite(Sqlite),
    /// A shared PostgreSQL database (and the job queue).
    Postgres(Pg),
}

impl Db {
    /// Opens the SQLite file at `path` (created and migrated).
    pub fn open_sqlite(path: &Path) -> Result<Db, StoreError> {
        Ok(Db::Sqlite(Sqlite::open(path)?))
    }

    /// Connects to PostgreSQL at `url` and migrates it.
    pub async fn connect(url: &str) -> Result<Db, StoreError> {
        Ok(Db::Postgres(Pg::connect(url).await?))
    }

    /// Whether jobs go to the shared queue (PostgreSQL) rather than this
    /// process's pool.
    pub fn queued(&self) -> bool {
        matches!(self, Db::Postgres(_))
    }

    /// Stores a design; returns it.
    pub async fn create_design(
        &self,
        name: &str,
        shape: &ShapeDoc,
        notes: &str,
    ) -> Result<Option<Design>, StoreError> {
        match self {
            Db::Sqlite(d) => Ok(d.create_design(name, shape, notes)?),
            Db::Postgres(p) => p.create_design(name, shape, notes).await,
        }
    }

    /// One design, with its shape.
    pub async fn design(&self, id: i64) -> Result<Option<Design>, StoreError> {
        match self {
            Db::Sqlite(d) => Ok(d.design(id)?),
            Db::Postgres(p) => p.design(id).await,
        }
    }

    /// Every design, without shapes, oldest first.
    pub async fn designs(&self) -> Result<Vec<Design>, StoreError> {
        match self {
            Db::Sqlite(d) => Ok(d.designs()?),
            Db::Postgres(p) => p.designs().await,
        }
    }

    /// Updates the given fields of a design; `false` when it does not
    /// exist. A new shape (other voxels) drops the design's plans.
    pub async fn update_design(
        &self,
        id: i64,
        name: Option<&str>,
        shape: Option<&ShapeDoc>,
        notes: Option<&str>,
    ) -> Result<bool, StoreError> {
        match self {
            Db::Sqlite(d) => Ok(d.update_design(id, name, shape, notes)?),
            Db::Postgres(p) => p.update_design(id, name, shape, notes).await,
        }
    }

    /// Deletes a design and its plans; `false` when it does not exist.
    pub async fn delete_design(&self, id: i64) -> Result<bool, StoreError> {
        match self {
            Db::Sqlite(d) => Ok(d.delete_design(id)?),
            Db::Postgres(p) => p.delete_design(id).await,
        }
    }

    /// Stores a plan of a design; returns it.
    pub async fn create_plan(&self, design: i64, plan: &Value) -> Result<StoredPlan, StoreError> {
        match self {
            Db::Sqlite(d) => Ok(d.create_plan(design, plan)?),
            Db::Postgres(p) => p.create_plan(design, plan).await,
        }
    }

    /// The plans of a design, oldest first.
    pub async fn plans(&self, design: i64) -> Result<Vec<StoredPlan>, StoreError> {
        match self {
            Db::Sqlite(d) => Ok(d.plans(design)?),
            Db::Postgres(p) => p.plans(design).await,
        }
    }

    /// One plan of a design.
    pub async fn plan(&self, design: i64, id: i64) -> Result<Option<Value>, StoreError> {
        match self {
            Db::Sqlite(d) => Ok(d.plan(design, id)?),
            Db::Postgres(p) => p.plan(design, id).await,
        }
    }

    /// Every policy, newest first, without its weights.
    pub async fn policies(&self) -> Result<Vec<PolicySummary>, StoreError> {
        match self {
            Db::Sqlite(d) => Ok(d.policies()?),
            Db::Postgres(p) => p.policies().await,
        }
    }

    /// One policy's document.
    pub async fn policy(&self, id: i64) -> Result<Option<Value>, StoreError> {
        match self {
            Db::Sqlite(d) => Ok(d.policy(id)?),
            Db::Postgres(p) => p.policy(id).await,
        }
    }

    /// Records a new job as queued; returns its id.
    /// Queues a job unless the shared queue (PostgreSQL) holds
    /// [`QUEUE_MAX`] waiting jobs (`None`: full). The embedded store has no
    /// shared queue: its server's pool admits jobs as they run.
    pub async fn enqueue(&self, kind: JobKind, request: &Value) -> Result<Option<i64>, StoreError> {
        match self {
            Db::Sqlite(d) => Ok(Some(d.create_job(kind, request)?)),
            Db::Postgres(p) => p.enqueue(kind, request, QUEUE_MAX).await,
        }
    }

    /// Stores a job, queued.
    pub async fn create_job(&self, kind: JobKind, request: &Value) -> Result<i64, StoreError> {
        match self {
            Db::Sqlite(d) => Ok(d.create_job(kind, request)?),
            Db::Postgres(p) => p.create_job(kind, request).await,
        }
    }

    /// One job (on PostgreSQL with the progress its worker published).
    pub async fn job(&self, id: i64) -> Result<Option<JobDoc>, StoreError> {
        match self {
            Db::Sqlite(d) => Ok(d.job(id)?),
            Db::Postgres(p) => p.job(id).await,
        }
    }

    /// A running job's published progress (PostgreSQL; `None` otherwise).
    pub async fn job_progress(&self, id: i64) -> Result<Option<Value>, StoreError> {
        match self {
            Db::Sqlite(_) => Ok(None),
            Db::Postgres(p) => p.job_progress(id).await,
        }
    }

    /// Every job, newest first (without results).
    pub async fn jobs(&self) -> Result<Vec<JobDoc>, StoreError> {
        match self {
            Db::Sqlite(d) => Ok(d.jobs()?),
            Db::Postgres(p) => p.jobs().await,
        }
    }

    /// Stores how attempt `attempt` of job `id` ended, with the policy a
    /// training job made (in one transaction: both or neither; `result_of`
    /// makes the result from the new policy's id). `false`: the attempt
    /// no longer holds the job (another worker took it), nothing stored.
    pub async fn finish_job(
        &self,
        id: i64,
        attempt: i64,
        end: &JobEnd,
        policy: Option<&(NewPolicy, ResultOf)>,
    ) -> Result<bool, StoreError> {
        match self {
            Db::Sqlite(d) => Ok(d.finish_job(id, attempt, end, policy)?),
            Db::Postgres(p) => p.finish_job(id, attempt, end, policy).await,
        }
    }
}

/// The error body of a cancelled job.
pub fn cancelled_body() -> Value {
    brickplan_shared::format::doc::ErrorBody::new("cancelled", "cancelled by a client").value()
}

/// The JSON text of `doc`.
pub(crate) fn json_text<T: Serialize>(doc: &T) -> String {
    serde_json::to_string(doc).unwrap_or_default()
}

/// Whether `shape`'s new text builds what `old` did (same size and voxels;
/// a new name or paint leaves the plans valid).
pub(crate) fn same_build(new: &str, old: &str) -> bool {
    let built = |text: &str| {
        serde_json::from_str::<ShapeDoc>(text)
            .ok()
            .map(|d| (d.size, d.voxels))
    };
    let new = built(new);
    new.is_some() && new == built(old)
}
