//! The shared store: a PostgreSQL database that any number of servers and
//! workers use at once, and the durable job queue. Schema versions in the
//! table `schema_version`; the migrations run under an advisory lock, so
//! servers that start together migrate once.
//!
//! The queue is the `jobs` table: a worker takes the oldest job that is
//! queued, or running under a lease that ran out (its worker died), with
//! `FOR UPDATE SKIP LOCKED`, which counts the attempt; it renews its lease
//! while it works (publishing progress, checkpoints, and hearing cancel
//! requests); every write of a running job names the attempt, so a worker
//! whose lease another has taken writes nothing. Leases are measured by the
//! database's clock, so the machines' clocks need not agree.

use std::time::Duration;

use brickplan_shared::format::doc::{Design, JobDoc, JobStatus, ShapeDoc};
use deadpool_postgres::{Manager, ManagerConfig, Object, Pool, RecyclingMethod, Runtime};
use serde_json::Value;
use tokio_postgres::{NoTls, Row};

use super::{
    cancelled_body, json_text, migration, now, same_build, CancelOutcome, Claim, Dialect, JobEnd,
    Lease, NewPolicy, PolicySummary, ResultOf, StoreError, StoredPlan, MIGRATIONS,
};

/// The database's clock, milliseconds since the epoch.
const NOW_MS: &str = "(extract(epoch from clock_timestamp()) * 1000)::bigint";
/// The advisory lock the migrations run under.
const MIGRATION_LOCK: i64 = 0x6272_6963_6b70;
/// Connections per process at most.
const POOL_SIZE: usize = 16;
/// How long a request waits for a connection (or to make one).
const CONNECT_TIMEOUT: Duration = Duration::from_secs(10);

/// The PostgreSQL store.
pub struct Pg {
    pool: Pool,
}

/// Column `col` of `row` as JSON text parsed into `T`; text that does not
/// parse is an error naming the column.
fn json_col<T: serde::de::DeserializeOwned>(row: &Row, col: &str) -> Result<T, StoreError> {
    let text: String = row.try_get(col)?;
    serde_json::from_str(&text)
        .map_err(|e| StoreError::Damaged(format!("damaged column {col}: {e}")))
}

fn json_opt<T: serde::de::DeserializeOwned>(row: &Row, col: &str) -> Result<Option<T>, StoreError> {
    match row.try_get::<_, Option<String>>(col)? {
        None => Ok(None),
        Some(text) => serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| StoreError::Damaged(format!("damaged column {col}: {e}"))),
    }
}

/// The rows of a list that read; one that does not is left out with a
/// warning (as the SQLite store does).
fn readable<T>(what: &str, rows: Vec<Row>, f: impl Fn(&Row) -> Result<T, StoreError>) -> Vec<T> {
    rows.iter()
        .filter_map(|r| match f(r) {
            Ok(t) => Some(t),
            Err(e) => {
                tracing::warn!("a stored {what} does not read and is left out of the list: {e}");
                None
            }
        })
        .collect()
}

fn job_row(r: &Row) -> Result<JobDoc, StoreError> {
    let status: String = r.try_get("status")?;
    Ok(JobDoc {
        id: r.try_get("id")?,
        kind: r.try_get("kind")?,
        status: JobStatus::parse(&status).ok_or_else(|| {
            StoreError::Damaged(format!(
                "damaged column status: unknown job status {status:?}"
            ))
        })?,
        result: json_opt(r, "result")?,
        error: json_opt(r, "error")?,
        created: r.try_get("created")?,
        updated: r.try_get("updated")?,
        progress: None,
        attempts: r.try_get::<_, i64>("attempts")?.clamp(0, u32::MAX as i64) as u32,
        worker: r.try_get("worker")?,
    })
}

const JOB_COLUMNS: &str = "id, kind, status, result, error, created, updated, attempts, worker";

impl Pg {
    /// Connects to `url` (`postgres://user@host:port/db`) and migrates.
    pub async fn connect(url: &str) -> Result<Pg, StoreError> {
        let cfg: tokio_postgres::Config = url.parse()?;
        let mgr = Manager::from_config(
            cfg,
            NoTls,
            ManagerConfig {
                recycling_method: RecyclingMethod::Fast,
            },
        );
        let pool = Pool::builder(mgr)
            .max_size(POOL_SIZE)
            .runtime(Runtime::Tokio1)
            .wait_timeout(Some(CONNECT_TIMEOUT))
            .create_timeout(Some(CONNECT_TIMEOUT))
            .build()
            .map_err(|e| StoreError::Pool(e.to_string()))?;
        let pg = Pg { pool };
        pg.migrate().await?;
        Ok(pg)
    }

    async fn client(&self) -> Result<Object, StoreError> {
        self.pool
            .get()
            .await
            .map_err(|e| StoreError::Pool(e.to_string()))
    }

    async fn migrate(&self) -> Result<(), StoreError> {
        let mut c = self.client().await?;
        let tx = c.transaction().await?;
        tx.execute("SELECT pg_advisory_xact_lock($1)", &[&MIGRATION_LOCK])
            .await?;
        let exists: bool = tx
            .query_one("SELECT to_regclass('schema_version') IS NOT NULL", &[])
            .await?
            .try_get(0)?;
        if !exists {
            tx.batch_execute("CREATE TABLE schema_version (version BIGINT NOT NULL)")
                .await?;
        }
        let version: i64 = match tx
            .query_opt("SELECT version FROM schema_version", &[])
            .await?
        {
            Some(r) => r.try_get(0)?,
            None => {
                tx.execute("INSERT INTO schema_version (version) VALUES (0)", &[])
                    .await?;
                0
            }
        };
        for (i, m) in MIGRATIONS.iter().enumerate().skip(version.max(0) as usize) {
            tx.batch_execute(&migration(m, Dialect::Postgres)).await?;
            tx.execute(
                "UPDATE schema_version SET version = $1",
                &[&((i + 1) as i64)],
            )
            .await?;
        }
        tx.commit().await?;
        Ok(())
    }

    /// Stores a design; returns it.
    pub async fn create_design(
        &self,
        name: &str,
        shape: &ShapeDoc,
        notes: &str,
    ) -> Result<Option<Design>, StoreError> {
        let t = now();
        let id: i64 = self
            .client()
            .await?
            .query_one(
                "INSERT INTO designs (name, shape, notes, created, updated) VALUES ($1, $2, $3, $4, $4) RETURNING id",
                &[&name, &json_text(shape), &notes, &t],
            )
            .await?
            .try_get(0)?;
        self.design(id).await
    }

    /// One design, with its shape.
    pub async fn design(&self, id: i64) -> Result<Option<Design>, StoreError> {
        let row = self
            .client()
            .await?
            .query_opt(
                "SELECT id, name, shape, notes, created, updated FROM designs WHERE id = $1",
                &[&id],
            )
            .await?;
        row.map(|r| {
            Ok(Design {
                id: r.try_get("id")?,
                name: r.try_get("name")?,
                shape: Some(json_col(&r, "shape")?),
                notes: r.try_get("notes")?,
                created: r.try_get("created")?,
                updated: r.try_get("updated")?,
            })
        })
        .transpose()
    }

    /// Every design, without shapes, oldest first.
    pub async fn designs(&self) -> Result<Vec<Design>, StoreError> {
        let rows = self
            .client()
            .await?
            .query(
                "SELECT id, name, notes, created, updated FROM designs ORDER BY id",
                &[],
            )
            .await?;
        Ok(readable("design", rows, |r| {
            Ok(Design {
                id: r.try_get("id")?,
                name: r.try_get("name")?,
                shape: None,
                notes: r.try_get("notes")?,
                created: r.try_get("created")?,
                updated: r.try_get("updated")?,
            })
        }))
    }

    /// Updates the given fields of a design; `false` when it does not exist.
    pub async fn update_design(
        &self,
        id: i64,
        name: Option<&str>,
        shape: Option<&ShapeDoc>,
        notes: Option<&str>,
    ) -> Result<bool, StoreError> {
        let shape = shape.map(json_text);
        let mut c = self.client().await?;
        let tx = c.transaction().await?;
        let Some(old) = tx
            .query_opt("SELECT shape FROM designs WHERE id = $1 FOR UPDATE", &[&id])
            .await?
        else {
            return Ok(false);
        };
        let old: String = old.try_get(0)?;
        tx.execute(
            "UPDATE designs SET name = COALESCE($2, name), shape = COALESCE($3, shape),
             notes = COALESCE($4, notes), updated = $5 WHERE id = $1",
            &[&id, &name, &shape, &notes, &now()],
        )
        .await?;
        if shape.as_deref().is_some_and(|new| !same_build(new, &old)) {
            tx.execute("DELETE FROM plans WHERE design_id = $1", &[&id])
                .await?;
        }
        tx.commit().await?;
        Ok(true)
    }

    /// Deletes a design and its plans; `false` when it does not exist.
    pub async fn delete_design(&self, id: i64) -> Result<bool, StoreError> {
        let n = self
            .client()
            .await?
            .execute("DELETE FROM designs WHERE id = $1", &[&id])
            .await?;
        Ok(n > 0)
    }

    /// Stores a plan of a design; returns it.
    pub async fn create_plan(&self, design: i64, plan: &Value) -> Result<StoredPlan, StoreError> {
        let t = now();
        let id: i64 = self
            .client()
            .await?
            .query_one(
                "INSERT INTO plans (design_id, plan, created) VALUES ($1, $2, $3) RETURNING id",
                &[&design, &plan.to_string(), &t],
            )
            .await?
            .try_get(0)?;
        Ok(StoredPlan {
            id,
            design_id: design,
            created: t,
            plan: plan.clone(),
        })
    }

    /// The plans of a design, oldest first.
    pub async fn plans(&self, design: i64) -> Result<Vec<StoredPlan>, StoreError> {
        let rows = self
            .client()
            .await?
            .query(
                "SELECT id, plan, created FROM plans WHERE design_id = $1 ORDER BY id",
                &[&design],
            )
            .await?;
        Ok(readable("plan", rows, |r| {
            Ok(StoredPlan {
                id: r.try_get("id")?,
                design_id: design,
                plan: json_col(r, "plan")?,
                created: r.try_get("created")?,
            })
        }))
    }

    /// One plan of a design.
    pub async fn plan(&self, design: i64, id: i64) -> Result<Option<Value>, StoreError> {
        let row = self
            .client()
            .await?
            .query_opt(
                "SELECT plan FROM plans WHERE design_id = $1 AND id = $2",
                &[&design, &id],
            )
            .await?;
        row.map(|r| json_col(&r, "plan")).transpose()
    }

    /// Every policy, newest first, without its weights.
    pub async fn policies(&self) -> Result<Vec<PolicySummary>, StoreError> {
        let rows = self
            .client()
            .await?
            .query(
                "SELECT id, job_id, shape, mask, trained_steps, builds, created FROM policies ORDER BY id DESC",
                &[],
            )
            .await?;
        Ok(readable("policy", rows, |r| {
            Ok(PolicySummary {
                id: r.try_get("id")?,
                job_id: r.try_get("job_id")?,
                shape: r.try_get("shape")?,
                mask: r.try_get("mask")?,
                trained_steps: r.try_get("trained_steps")?,
                builds: r.try_get::<_, i64>("builds")? != 0,
                created: r.try_get("created")?,
            })
        }))
    }

    /// One policy's document.
    pub async fn policy(&self, id: i64) -> Result<Option<Value>, StoreError> {
        let row = self
            .client()
            .await?
            .query_opt("SELECT doc FROM policies WHERE id = $1", &[&id])
            .await?;
        row.map(|r| json_col(&r, "doc")).transpose()
    }

    /// Records a new job as queued; returns its id.
    pub async fn create_job(&self, kind: &str, request: &Value) -> Result<i64, StoreError> {
        let t = now();
        Ok(self
            .client()
            .await?
            .query_one(
                "INSERT INTO jobs (kind, status, request, created, updated) VALUES ($1, 'queued', $2, $3, $3) RETURNING id",
                &[&kind, &request.to_string(), &t],
            )
            .await?
            .try_get(0)?)
    }

    /// One job.
    pub async fn job(&self, id: i64) -> Result<Option<JobDoc>, StoreError> {
        let row = self
            .client()
            .await?
            .query_opt(
                &format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = $1"),
                &[&id],
            )
            .await?;
        row.map(|r| job_row(&r)).transpose()
    }

    /// The progress job `id`'s worker published last.
    pub async fn job_progress(&self, id: i64) -> Result<Option<Value>, StoreError> {
        let row = self
            .client()
            .await?
            .query_opt("SELECT progress FROM jobs WHERE id = $1", &[&id])
            .await?;
        Ok(match row {
            Some(r) => json_opt(&r, "progress")?,
            None => None,
        })
    }

    /// Every job, newest first (without results).
    pub async fn jobs(&self) -> Result<Vec<JobDoc>, StoreError> {
        let rows = self
            .client()
            .await?
            .query(
                "SELECT id, kind, status, NULL::text AS result, error, created, updated, attempts, worker
                 FROM jobs ORDER BY id DESC",
                &[],
            )
            .await?;
        Ok(readable("job", rows, job_row))
    }

    /// Takes the oldest job that is queued, or running under a lease that
    /// ran out, for `worker` with a lease of `lease`.
    pub async fn claim(&self, worker: &str, lease: Duration) -> Result<Option<Claim>, StoreError> {
        let lease_ms = lease.as_millis() as i64;
        let row = self
            .client()
            .await?
            .query_opt(
                &format!(
                    "UPDATE jobs SET status = 'running', attempts = attempts + 1, worker = $1,
                     lease_until = {NOW_MS} + $2, updated = $3
                     WHERE id = (SELECT id FROM jobs
                                 WHERE status = 'queued'
                                    OR (status = 'running' AND lease_until < {NOW_MS})
                                 ORDER BY id FOR UPDATE SKIP LOCKED LIMIT 1)
                     RETURNING id, kind, request, attempts, checkpoint, cancel"
                ),
                &[&worker, &lease_ms, &now()],
            )
            .await?;
        let Some(r) = row else { return Ok(None) };
        let claim = Claim {
            id: r.try_get("id")?,
            kind: r.try_get("kind")?,
            request: json_col(&r, "request")?,
            attempt: r.try_get("attempts")?,
            checkpoint: json_opt(&r, "checkpoint")?,
        };
        // A job a client cancelled while its worker was dying ends here.
        if r.try_get::<_, i64>("cancel")? != 0 {
            self.finish_job(
                claim.id,
                claim.attempt,
                &JobEnd {
                    status: JobStatus::Cancelled,
                    result: None,
                    error: Some(cancelled_body()),
                },
                None,
            )
            .await?;
            return Ok(None);
        }
        Ok(Some(claim))
    }

    /// Renews attempt `attempt`'s lease on job `id`, publishing `progress`
    /// and `checkpoint` when given.
    pub async fn renew(
        &self,
        id: i64,
        attempt: i64,
        lease: Duration,
        progress: Option<&Value>,
        checkpoint: Option<&Value>,
    ) -> Result<Lease, StoreError> {
        let lease_ms = lease.as_millis() as i64;
        let progress = progress.map(Value::to_string);
        let checkpoint = checkpoint.map(Value::to_string);
        let row = self
            .client()
            .await?
            .query_opt(
                &format!(
                    "UPDATE jobs SET lease_until = {NOW_MS} + $3,
                     progress = COALESCE($4, progress), checkpoint = COALESCE($5, checkpoint)
                     WHERE id = $1 AND attempts = $2 AND status = 'running'
                     RETURNING cancel"
                ),
                &[&id, &attempt, &lease_ms, &progress, &checkpoint],
            )
            .await?;
        Ok(match row {
            Some(r) => Lease::Held {
                cancel: r.try_get::<_, i64>(0)? != 0,
            },
            None => Lease::Lost,
        })
    }

    /// Stores how attempt `attempt` of job `id` ended, with a training
    /// job's policy, in one transaction; `false` when the attempt no longer
    /// holds the job (nothing is stored).
    pub async fn finish_job(
        &self,
        id: i64,
        attempt: i64,
        end: &JobEnd,
        policy: Option<&(NewPolicy, ResultOf)>,
    ) -> Result<bool, StoreError> {
        let mut c = self.client().await?;
        let tx = c.transaction().await?;
        let t = now();
        // The fenced end first: an attempt that no longer holds the job (or
        // a job that has ended) stores nothing.
        let n = tx
            .execute(
                "UPDATE jobs SET status = $3, result = COALESCE($4, result),
                 error = COALESCE($5, error), updated = $6, lease_until = NULL
                 WHERE id = $1 AND attempts = $2 AND status IN ('queued', 'running')",
                &[
                    &id,
                    &attempt,
                    &end.status.name(),
                    &end.result.as_ref().map(Value::to_string),
                    &end.error.as_ref().map(Value::to_string),
                    &t,
                ],
            )
            .await?;
        if n == 0 {
            return Ok(false);
        }
        if let Some((p, result_of)) = policy {
            let pid: i64 = tx
                .query_one(
                    "INSERT INTO policies (job_id, shape, mask, trained_steps, builds, doc, created)
                     VALUES ($1, $2, $3, $4, $5, $6, $7) RETURNING id",
                    &[
                        &id,
                        &p.shape,
                        &p.mask,
                        &(p.trained_steps as i64),
                        &(p.builds as i64),
                        &p.doc.to_string(),
                        &t,
                    ],
                )
                .await?
                .try_get(0)?;
            tx.execute(
                "UPDATE jobs SET result = $2 WHERE id = $1",
                &[&id, &result_of(pid).to_string()],
            )
            .await?;
        }
        tx.commit().await?;
        Ok(true)
    }

    /// Cancels job `id`: at once when queued, else by asking its worker.
    pub async fn cancel_job(&self, id: i64) -> Result<CancelOutcome, StoreError> {
        let c = self.client().await?;
        let n = c
            .execute(
                "UPDATE jobs SET status = 'cancelled', error = $2, updated = $3
                 WHERE id = $1 AND status = 'queued'",
                &[&id, &cancelled_body().to_string(), &now()],
            )
            .await?;
        if n > 0 {
            return Ok(CancelOutcome::Cancelled);
        }
        let n = c
            .execute(
                "UPDATE jobs SET cancel = 1 WHERE id = $1 AND status = 'running'",
                &[&id],
            )
            .await?;
        if n > 0 {
            return Ok(CancelOutcome::Requested);
        }
        let row = c
            .query_opt("SELECT status FROM jobs WHERE id = $1", &[&id])
            .await?;
        Ok(match row {
            None => CancelOutcome::Missing,
            Some(r) => {
                let s: String = r.try_get(0)?;
                CancelOutcome::Ended(JobStatus::parse(&s).unwrap_or(JobStatus::Failed))
            }
        })
    }

    /// Hands attempt `attempt` of job `id` back to the queue (its worker is
    /// stopping): another worker takes it at once.
    pub async fn release(&self, id: i64, attempt: i64) -> Result<bool, StoreError> {
        let n = self
            .client()
            .await?
            .execute(
                "UPDATE jobs SET status = 'queued', lease_until = NULL, updated = $3
                 WHERE id = $1 AND attempts = $2 AND status = 'running'",
                &[&id, &attempt, &now()],
            )
            .await?;
        Ok(n > 0)
    }

    /// Jobs waiting for a worker.
    pub async fn queued(&self) -> Result<i64, StoreError> {
        Ok(self
            .client()
            .await?
            .query_one("SELECT count(*) FROM jobs WHERE status = 'queued'", &[])
            .await?
            .try_get(0)?)
    }
}
