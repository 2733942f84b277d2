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

use brickplan_shared::format::doc::{Design, ErrorBody, JobDoc, JobKind, JobStatus, ShapeDoc};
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
/// Times a job is taken at most: a job whose workers die on it this many
/// times fails (a job that crashes its worker does not take the queue down).
pub const MAX_ATTEMPTS: i64 = 10;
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

/// A design row; its shape when `shape` (the list leaves shapes out).
fn design_row(r: &Row, shape: bool) -> Result<Design, StoreError> {
    Ok(Design {
        id: r.try_get("id")?,
        name: r.try_get("name")?,
        shape: if shape {
            Some(json_col(r, "shape")?)
        } else {
            None
        },
        notes: r.try_get("notes")?,
        created: r.try_get("created")?,
        updated: r.try_get("updated")?,
    })
}

/// The row's `kind` column.
fn job_kind(r: &Row) -> Result<JobKind, StoreError> {
    let kind: String = r.try_get("kind")?;
    JobKind::parse(&kind).ok_or_else(|| {
        StoreError::Damaged(format!("damaged column kind: unknown job kind {kind:?}"))
    })
}

fn job_row(r: &Row) -> Result<JobDoc, StoreError> {
    let status: String = r.try_get("status")?;
    Ok(JobDoc {
        id: r.try_get("id")?,
        kind: job_kind(r)?,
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

    async fn query(
        &self,
        sql: &str,
        params: &[&(dyn tokio_postgres::types::ToSql + Sync)],
    ) -> Result<Vec<Row>, StoreError> {
        Ok(self.client().await?.query(sql, params).await?)
    }

    async fn query_opt(
        &self,
        sql: &str,
        params: &[&(dyn tokio_postgres::types::ToSql + Sync)],
    ) -> Result<Option<Row>, StoreError> {
        Ok(self.client().await?.query_opt(sql, params).await?)
    }

    async fn query_one(
        &self,
        sql: &str,
        params: &[&(dyn tokio_postgres::types::ToSql + Sync)],
    ) -> Result<Row, StoreError> {
        Ok(self.client().await?.query_one(sql, params).await?)
    }

    async fn execute(
        &self,
        sql: &str,
        params: &[&(dyn tokio_postgres::types::ToSql + Sync)],
    ) -> Result<u64, StoreError> {
        Ok(self.client().await?.execute(sql, params).await?)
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
            .query_opt(
                "SELECT id, name, shape, notes, created, updated FROM designs WHERE id = $1",
                &[&id],
            )
            .await?;
        row.map(|r| design_row(&r, true)).transpose()
    }

    /// Every design, without shapes, oldest first.
    pub async fn designs(&self) -> Result<Vec<Design>, StoreError> {
        let rows = self
            .query(
                "SELECT id, name, notes, created, updated FROM designs ORDER BY id",
                &[],
            )
            .await?;
        Ok(readable("design", rows, |r| design_row(r, false)))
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
            .execute("DELETE FROM designs WHERE id = $1", &[&id])
            .await?;
        Ok(n > 0)
    }

    /// Stores a plan of a design; returns it.
    pub async fn create_plan(&self, design: i64, plan: &Value) -> Result<StoredPlan, StoreError> {
        let t = now();
        let id: i64 = self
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
            .query_opt("SELECT doc FROM policies WHERE id = $1", &[&id])
            .await?;
        row.map(|r| json_col(&r, "doc")).transpose()
    }

    /// Records a new job as queued; returns its id.
    pub async fn create_job(&self, kind: JobKind, request: &Value) -> Result<i64, StoreError> {
        let t = now();
        Ok(self
            .query_one(
                "INSERT INTO jobs (kind, status, request, created, updated) VALUES ($1, 'queued', $2, $3, $3) RETURNING id",
                &[&kind.name(), &request.to_string(), &t],
            )
            .await?
            .try_get(0)?)
    }

    /// Queues a job unless `limit` jobs wait already (`None`: the queue is
    /// full). One statement, so that submitters racing for the last place
    /// do not both see room and go past the limit by more than each other.
    pub async fn enqueue(
        &self,
        kind: JobKind,
        request: &Value,
        limit: i64,
    ) -> Result<Option<i64>, StoreError> {
        let t = now();
        Ok(self
            .query_opt(
                "INSERT INTO jobs (kind, status, request, created, updated) \
                 SELECT $1, 'queued', $2, $3, $3 \
                 WHERE (SELECT count(*) FROM jobs WHERE status = 'queued') < $4 RETURNING id",
                &[&kind.name(), &request.to_string(), &t, &limit],
            )
            .await?
            .map(|r| r.try_get(0))
            .transpose()?)
    }

    /// One job.
    pub async fn job(&self, id: i64) -> Result<Option<JobDoc>, StoreError> {
        let row = self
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
    ///
    /// A job taken [`MAX_ATTEMPTS`] times whose lease ran out again (its
    /// workers keep dying on it) fails instead of being taken once more.
    pub async fn claim(&self, worker: &str, lease: Duration) -> Result<Option<Claim>, StoreError> {
        let lease_ms = lease.as_millis() as i64;
        let c = self.client().await?;
        let poisoned = ErrorBody::new(
            "worker died",
            format!("the job was taken {MAX_ATTEMPTS} times and its worker stopped each time before it ended"),
        )
        .value()
        .to_string();
        c.execute(
            &format!(
                "UPDATE jobs SET status = 'failed', error = $1, updated = $2, lease_until = NULL
                 WHERE status = 'running' AND lease_until < {NOW_MS} AND attempts >= $3"
            ),
            &[&poisoned, &now(), &MAX_ATTEMPTS],
        )
        .await?;
        let row = c
            .query_opt(
                &format!(
                    "UPDATE jobs SET status = 'running', attempts = attempts + 1, worker = $1,
                     lease_until = {NOW_MS} + $2, updated = $3
                     WHERE id = (SELECT id FROM jobs
                                 WHERE status = 'queued'
                                    OR (status = 'running' AND lease_until < {NOW_MS}
                                        AND attempts < $4)
                                 ORDER BY id FOR UPDATE SKIP LOCKED LIMIT 1)
                     RETURNING id, kind, request, attempts, checkpoint, cancel"
                ),
                &[&worker, &lease_ms, &now(), &MAX_ATTEMPTS],
            )
            .await?;
        let Some(r) = row else { return Ok(None) };
        let claim = Claim {
            id: r.try_get("id")?,
            kind: job_kind(&r)?,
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
            .query_one("SELECT count(*) FROM jobs WHERE status = 'queued'", &[])
            .await?
            .try_get(0)?)
    }
}

#[cfg(test)]
mod tests {
    //! Against a real PostgreSQL: `BRICKPLAN_TEST_DATABASE` (the gate starts
    //! a private server and sets it). Each test works in a database of its
    //! own, so tests running at once do not take each other's jobs.

    use super::*;
    use serde_json::json;

    /// A fresh database on the test server, or `None` (with a note) when
    /// no server is given.
    async fn fresh(name: &str) -> Option<Pg> {
        let Ok(url) = std::env::var("BRICKPLAN_TEST_DATABASE") else {
            eprintln!("BRICKPLAN_TEST_DATABASE is not set: the PostgreSQL store test {name} did not run (./check.sh sets it)");
            return None;
        };
        let cfg: tokio_postgres::Config = url.parse().expect("a PostgreSQL URL");
        let (admin, conn) = cfg.connect(NoTls).await.expect("the test server");
        tokio::spawn(conn);
        let db = format!("bp_test_{name}_{}", std::process::id());
        for sql in [
            format!("DROP DATABASE IF EXISTS {db}"),
            format!("CREATE DATABASE {db}"),
        ] {
            admin.batch_execute(&sql).await.expect("a test database");
        }
        let mut cfg = cfg;
        cfg.dbname(&db);
        let mgr = Manager::from_config(
            cfg,
            NoTls,
            ManagerConfig {
                recycling_method: RecyclingMethod::Fast,
            },
        );
        let pool = Pool::builder(mgr)
            .max_size(4)
            .runtime(Runtime::Tokio1)
            .build()
            .expect("a pool");
        let pg = Pg { pool };
        pg.migrate().await.expect("migrations");
        // A second migration run finds nothing to do.
        pg.migrate().await.expect("migrations again");
        Some(pg)
    }

    fn done() -> JobEnd {
        JobEnd {
            status: JobStatus::Done,
            result: Some(json!({"ok": true})),
            error: None,
        }
    }

    #[tokio::test]
    async fn a_full_queue_takes_no_more_jobs_until_one_is_claimed() {
        let Some(pg) = fresh("enqueue").await else {
            return;
        };
        let a = pg
            .enqueue(JobKind::Eval, &json!({"n": 1}), 2)
            .await
            .unwrap();
        let b = pg
            .enqueue(JobKind::Eval, &json!({"n": 2}), 2)
            .await
            .unwrap();
        assert!(a.is_some() && b.is_some() && a != b);
        assert_eq!(
            pg.enqueue(JobKind::Eval, &json!({"n": 3}), 2)
                .await
                .unwrap(),
            None
        );
        assert_eq!(pg.queued().await.unwrap(), 2);
        // A claimed job is no longer waiting: room for one more.
        let short = Duration::from_millis(300);
        pg.claim("w", short).await.unwrap().expect("a queued job");
        let c = pg
            .enqueue(JobKind::Eval, &json!({"n": 3}), 2)
            .await
            .unwrap();
        let c = c.expect("room again");
        let doc = pg.job(c).await.unwrap().expect("the job");
        assert_eq!(doc.kind, JobKind::Eval);
    }

    #[tokio::test]
    async fn a_lapsed_lease_passes_the_job_on_and_fences_the_first_worker_out() {
        let Some(pg) = fresh("lease").await else {
            return;
        };
        let id = pg
            .create_job(JobKind::Plan, &json!({"n": 1}))
            .await
            .unwrap();
        let short = Duration::from_millis(300);
        let a = pg.claim("a", short).await.unwrap().expect("the queued job");
        assert_eq!(
            (a.id, a.attempt, a.request.clone()),
            (id, 1, json!({"n": 1}))
        );
        assert!(pg.claim("b", short).await.unwrap().is_none(), "it is a's");
        assert_eq!(
            pg.renew(id, 1, short, Some(&json!({"nodes": 5})), None)
                .await
                .unwrap(),
            Lease::Held { cancel: false }
        );
        assert_eq!(
            pg.job_progress(id).await.unwrap(),
            Some(json!({"nodes": 5}))
        );
        tokio::time::sleep(Duration::from_millis(450)).await;
        let b = pg
            .claim("b", short)
            .await
            .unwrap()
            .expect("a's lease ran out");
        assert_eq!((b.id, b.attempt), (id, 2));
        assert_eq!(
            pg.renew(id, 1, short, None, None).await.unwrap(),
            Lease::Lost
        );
        assert!(
            !pg.finish_job(id, 1, &done(), None).await.unwrap(),
            "a is fenced out"
        );
        assert!(pg.finish_job(id, 2, &done(), None).await.unwrap());
        assert!(
            !pg.finish_job(id, 2, &done(), None).await.unwrap(),
            "it ended once"
        );
        let job = pg.job(id).await.unwrap().unwrap();
        assert_eq!(job.status, JobStatus::Done);
        assert_eq!((job.attempts, job.worker.as_deref()), (2, Some("b")));
        assert_eq!(job.result, Some(json!({"ok": true})));
    }

    #[tokio::test]
    async fn cancel_ends_a_queued_job_at_once_and_asks_a_running_ones_worker() {
        let Some(pg) = fresh("cancel").await else {
            return;
        };
        let queued = pg.create_job(JobKind::Plan, &json!({})).await.unwrap();
        assert_eq!(
            pg.cancel_job(queued).await.unwrap(),
            CancelOutcome::Cancelled
        );
        assert_eq!(
            pg.cancel_job(queued).await.unwrap(),
            CancelOutcome::Ended(JobStatus::Cancelled)
        );
        assert!(
            pg.claim("a", LEASE_TEST).await.unwrap().is_none(),
            "nothing left to take"
        );
        let running = pg.create_job(JobKind::Train, &json!({})).await.unwrap();
        let c = pg.claim("a", LEASE_TEST).await.unwrap().unwrap();
        assert_eq!(
            pg.cancel_job(running).await.unwrap(),
            CancelOutcome::Requested
        );
        assert_eq!(
            pg.renew(running, c.attempt, LEASE_TEST, None, None)
                .await
                .unwrap(),
            Lease::Held { cancel: true }
        );
        assert_eq!(
            pg.cancel_job(999_999).await.unwrap(),
            CancelOutcome::Missing
        );
        // Handed back by a stopping worker, it is taken again at once.
        assert!(pg.release(running, c.attempt).await.unwrap());
        let again = pg.claim("b", LEASE_TEST).await.unwrap();
        assert_eq!(
            again.map(|c| c.id),
            None,
            "a cancelled job's next taker ends it"
        );
        assert_eq!(
            pg.job(running).await.unwrap().unwrap().status,
            JobStatus::Cancelled
        );
    }

    const LEASE_TEST: Duration = Duration::from_secs(30);

    #[tokio::test]
    async fn a_job_its_workers_keep_dying_on_fails_after_max_attempts() {
        let Some(pg) = fresh("poison").await else {
            return;
        };
        let id = pg.create_job(JobKind::Plan, &json!({})).await.unwrap();
        let short = Duration::from_millis(1);
        for attempt in 1..=MAX_ATTEMPTS {
            let c = pg.claim("w", short).await.unwrap().expect("taken again");
            assert_eq!(c.attempt, attempt);
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
        assert!(pg.claim("w", short).await.unwrap().is_none());
        let job = pg.job(id).await.unwrap().unwrap();
        assert_eq!(job.status, JobStatus::Failed);
        assert_eq!(job.error.unwrap()["error"], "worker died");
    }

    #[tokio::test]
    async fn a_training_jobs_policy_is_stored_with_its_end_once() {
        let Some(pg) = fresh("policy").await else {
            return;
        };
        let id = pg.create_job(JobKind::Train, &json!({})).await.unwrap();
        let c = pg.claim("a", LEASE_TEST).await.unwrap().unwrap();
        assert!(
            pg.renew(
                id,
                c.attempt,
                LEASE_TEST,
                None,
                Some(&json!({"weights": 1}))
            )
            .await
            .unwrap()
                == Lease::Held { cancel: false }
        );
        let policy = (
            NewPolicy {
                shape: "s".into(),
                mask: "full".into(),
                trained_steps: 7,
                builds: false,
                doc: json!({"weights": 2}),
            },
            Box::new(|pid| json!({ "policy_id": pid })) as ResultOf,
        );
        assert!(pg
            .finish_job(id, c.attempt, &done(), Some(&policy))
            .await
            .unwrap());
        assert!(!pg
            .finish_job(id, c.attempt, &done(), Some(&policy))
            .await
            .unwrap());
        let policies = pg.policies().await.unwrap();
        assert_eq!(policies.len(), 1);
        assert_eq!(
            (policies[0].job_id, policies[0].trained_steps),
            (Some(id), 7)
        );
        assert_eq!(
            pg.job(id).await.unwrap().unwrap().result,
            Some(json!({ "policy_id": policies[0].id }))
        );
        assert_eq!(
            pg.policy(policies[0].id).await.unwrap(),
            Some(json!({"weights": 2}))
        );
    }
}
