//! Running jobs, wherever they run: [`execute`] is what a plan, training or
//! evaluation job does with its stored request, on this server's pool (the embedded
//! SQLite store) or on a `brickplan worker` that takes jobs from the shared
//! queue (PostgreSQL; [`run_worker`]).
//!
//! A worker runs `--threads` jobs at once. For each it renews the job's
//! lease every [`TICK`] (publishing the job's progress for any server's
//! event stream, and a training job's latest checkpoint), stops the job
//! when a client cancels it or when another worker has taken it (its lease
//! ran out), and stores its end fenced by the attempt's number, so a job
//! ends exactly once. On SIGTERM or Ctrl+C it takes no new job and hands
//! the running ones back to the queue, where another worker resumes them.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use brickplan_shared::brick::Library;
use brickplan_shared::format::doc::{ErrorBody, JobKind, JobStatus, PlanRequest, TrainRequest};
use serde_json::Value;

use super::db::{cancelled_body, Claim, Db, JobEnd, Lease, NewPolicy, Pg, ResultOf};
use super::jobs::JobCtl;
use super::solves;
use brickplan_shared::limits::ASYNC_LIMIT_S;

/// How a job ended, ready to store: its end, and the policy a training job
/// made (with the function that writes the result once its id is known).
pub struct Ran {
    /// Status, result, error.
    pub end: JobEnd,
    /// A training job's policy.
    pub policy: Option<(NewPolicy, ResultOf)>,
}

impl Ran {
    /// A job that failed with `error` (an error body).
    pub fn failed(error: Value) -> Ran {
        Ran {
            end: JobEnd {
                status: JobStatus::Failed,
                result: None,
                error: Some(error),
            },
            policy: None,
        }
    }

    /// How work that answered `out` (a result, or an error body) ended:
    /// `cancelled` (keeping a partial result) when a client asked, else
    /// `done` or `failed`.
    fn ended(cancelled: bool, out: Result<Option<Value>, Value>) -> Ran {
        let (status, result, error) = match out {
            Ok(result) if cancelled => (JobStatus::Cancelled, result, Some(cancelled_body())),
            Err(_) if cancelled => (JobStatus::Cancelled, None, Some(cancelled_body())),
            Ok(result) => (JobStatus::Done, result, None),
            Err(error) => (JobStatus::Failed, None, Some(error)),
        };
        Ran {
            end: JobEnd {
                status,
                result,
                error,
            },
            policy: None,
        }
    }
}

/// Runs job `kind` with `request` (as the server stored it): the request is
/// read and checked again, the work runs on a blocking thread under `ctl`
/// (its cancel flag, its published progress), and the outcome says how the
/// job ended: `done`, `failed` with the error body, or `cancelled` when a
/// client asked (with the partial result, if the work left one). A training
/// job resumes from `checkpoint` when given.
pub async fn execute(
    library: &Library,
    db: &Db,
    kind: JobKind,
    request: &Value,
    ctl: &Arc<JobCtl>,
    checkpoint: Option<Value>,
) -> Ran {
    let stored = |e: serde_json::Error| {
        Ran::failed(ErrorBody::new("invalid stored request", format!("{kind} job: {e}")).value())
    };
    let thread = |e: tokio::task::JoinError| {
        Ran::failed(ErrorBody::new("internal error", format!("solver thread: {e}")).value())
    };
    match kind {
        JobKind::Plan => {
            let r: PlanRequest = match serde_json::from_value(request.clone()) {
                Ok(r) => r,
                Err(e) => return stored(e),
            };
            let job = match solves::plan_job_of(&r, library, db, ASYNC_LIMIT_S).await {
                Ok(job) => job,
                Err(e) => return Ran::failed(e.body().value()),
            };
            let c = ctl.clone();
            let out = tokio::task::spawn_blocking(move || solves::solve_plan(job, Some(c))).await;
            match out {
                Ok(out) => Ran::ended(
                    ctl.cancelled(),
                    out.map(|answer| Some(serde_json::to_value(answer).unwrap_or(Value::Null)))
                        .map_err(|body| serde_json::to_value(body).unwrap_or(Value::Null)),
                ),
                Err(e) => thread(e),
            }
        }
        JobKind::Train => {
            let r: TrainRequest = match serde_json::from_value(request.clone()) {
                Ok(r) => r,
                Err(e) => return stored(e),
            };
            let job = match solves::train_job_of(&r, library) {
                Ok(job) => job,
                Err(e) => return Ran::failed(e.body().value()),
            };
            let c = ctl.clone();
            let out = tokio::task::spawn_blocking(move || {
                solves::run_training(job, &c, checkpoint.as_ref())
            })
            .await;
            match out {
                // The result comes with the policy, once its id is known.
                Ok(Ok((policy, result))) => Ran {
                    policy: Some((
                        policy,
                        Box::new(move |id| {
                            let mut result = result.clone();
                            result.policy_id = id;
                            serde_json::to_value(result).unwrap_or(Value::Null)
                        }),
                    )),
                    ..Ran::ended(ctl.cancelled(), Ok(None))
                },
                Ok(Err(e)) => Ran::ended(
                    ctl.cancelled(),
                    Err(ErrorBody::new("training failed", e).value()),
                ),
                Err(e) => thread(e),
            }
        }
        JobKind::Eval => {
            // One (row, shape) of `brickplan eval --database`.
            let request = request.clone();
            match tokio::task::spawn_blocking(move || crate::eval::run_job(&request)).await {
                Ok(Ok(answer)) => Ran::ended(false, Ok(Some(answer))),
                Ok(Err(e)) => Ran::failed(ErrorBody::new("evaluation failed", e).value()),
                Err(e) => thread(e),
            }
        }
    }
}

/// How often a worker renews a running job's lease and publishes its
/// progress.
pub const TICK: Duration = Duration::from_millis(500);
/// How long a worker waits before asking again when the queue is empty.
pub const IDLE: Duration = Duration::from_millis(250);
/// The lease a worker takes by default: a job whose worker stops renewing
/// it for this long is taken by another.
pub const LEASE: Duration = Duration::from_secs(30);

/// How to run a worker.
#[derive(Debug, Clone)]
pub struct WorkerConfig {
    /// The PostgreSQL URL.
    pub database: String,
    /// Jobs at once.
    pub threads: usize,
    /// The lease on each job.
    pub lease: Duration,
    /// The worker's name in the jobs it takes (host and process id by
    /// default).
    pub name: String,
}

/// This machine's name and the process id: `host:pid`.
pub fn default_name() -> String {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "worker".into());
    format!("{host}:{}", std::process::id())
}

/// Runs a worker until SIGTERM or Ctrl+C.
pub fn run_worker(cfg: WorkerConfig) -> anyhow::Result<()> {
    super::init_logging();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    rt.block_on(worker(cfg))
}

async fn worker(cfg: WorkerConfig) -> anyhow::Result<()> {
    let db = Arc::new(
        Db::connect(&cfg.database)
            .await
            .map_err(|e| anyhow::anyhow!("{}: {e}", super::redacted(&cfg.database)))?,
    );
    let library = Library::standard();
    let stopping = Arc::new(AtomicBool::new(false));
    let signalled = super::shutdown_signal();
    println!(
        "brickplan worker {} taking jobs from {} ({} at once, lease {} s)",
        cfg.name,
        super::redacted(&cfg.database),
        cfg.threads,
        cfg.lease.as_secs_f64()
    );
    let slots: Vec<_> = (0..cfg.threads.max(1))
        .map(|i| {
            let (db, library, stopping, cfg) =
                (db.clone(), library.clone(), stopping.clone(), cfg.clone());
            tokio::spawn(async move {
                let name = format!("{}/{i}", cfg.name);
                slot(&db, &library, &name, cfg.lease, &stopping).await
            })
        })
        .collect();
    signalled.await;
    tracing::info!("stopping: running jobs go back to the queue");
    stopping.store(true, Ordering::Relaxed);
    for s in slots {
        let _ = s.await;
    }
    Ok(())
}

/// One of a worker's slots: takes a job, runs it, stores its end; again.
async fn slot(db: &Arc<Db>, library: &Library, name: &str, lease: Duration, stopping: &AtomicBool) {
    let Db::Postgres(pg) = &**db else { return };
    while !stopping.load(Ordering::Relaxed) {
        match pg.claim(name, lease).await {
            Ok(Some(claim)) => run_claim(db, pg, library, claim, lease, stopping).await,
            Ok(None) => tokio::time::sleep(IDLE).await,
            Err(e) => {
                tracing::warn!("{name}: cannot take a job: {e}");
                tokio::time::sleep(IDLE * 4).await;
            }
        }
    }
}

async fn run_claim(
    db: &Arc<Db>,
    pg: &Pg,
    library: &Library,
    claim: Claim,
    lease: Duration,
    stopping: &AtomicBool,
) {
    let (id, attempt) = (claim.id, claim.attempt);
    tracing::info!("job {id} ({}), attempt {attempt}", claim.kind);
    let ctl = JobCtl::new(true);
    ctl.view.send_modify(|v| v.status = JobStatus::Running);
    let beat = {
        let (db, ctl) = (db.clone(), ctl.clone());
        tokio::spawn(async move { renew_until_done(&db, id, attempt, lease, &ctl).await })
    };
    let work = execute(
        library,
        db,
        claim.kind,
        &claim.request,
        &ctl,
        claim.checkpoint,
    );
    // A stop of the worker stops the job too (it goes back to the queue).
    let ran = tokio::select! {
        ran = work => ran,
        _ = wait_for(stopping) => {
            ctl.cancel.store(true, Ordering::Relaxed);
            beat.abort();
            if let Err(e) = pg.release(id, attempt).await {
                tracing::warn!("job {id}: cannot hand it back ({e}); it is taken again once its lease runs out");
            }
            return;
        }
    };
    beat.abort();
    // A job this worker lost (its lease ran out, another took it) is not
    // ours to end: the fenced finish stores nothing and says so.
    let status = ran.end.status;
    for i in 0..5u32 {
        match pg
            .finish_job(id, attempt, &ran.end, ran.policy.as_ref())
            .await
        {
            Ok(true) => {
                tracing::info!("job {id} {}", status.name());
                return;
            }
            Ok(false) => {
                tracing::warn!(
                    "job {id}: another worker took it (this one's lease ran out); its end here is dropped"
                );
                return;
            }
            Err(e) => {
                tracing::warn!("job {id}: cannot store its end ({e}); trying again");
                tokio::time::sleep(IDLE * 2u32.pow(i)).await;
            }
        }
    }
    tracing::error!(
        "job {id}: its end could not be stored; another worker takes it once the lease runs out"
    );
}

async fn wait_for(flag: &AtomicBool) {
    while !flag.load(Ordering::Relaxed) {
        tokio::time::sleep(IDLE).await;
    }
}

/// Renews attempt `attempt`'s lease on job `id` every [`TICK`] with the
/// job's progress and latest checkpoint; stops the job when a client
/// cancels it, or when the lease is lost.
async fn renew_until_done(db: &Db, id: i64, attempt: i64, lease: Duration, ctl: &JobCtl) {
    let Db::Postgres(pg) = db else { return };
    loop {
        tokio::time::sleep(TICK).await;
        let progress = serde_json::to_value(&*ctl.view.borrow()).ok();
        let checkpoint = ctl
            .checkpoint
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take();
        match pg
            .renew(id, attempt, lease, progress.as_ref(), checkpoint.as_ref())
            .await
        {
            Ok(Lease::Held { cancel }) => {
                if cancel {
                    ctl.cancel.store(true, Ordering::Relaxed);
                }
            }
            Ok(Lease::Lost) => {
                ctl.cancel.store(true, Ordering::Relaxed);
                return;
            }
            Err(e) => {
                tracing::warn!("job {id}: cannot renew its lease: {e}");
                if let Some(c) = checkpoint {
                    ctl.checkpoint
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .get_or_insert(c);
                }
            }
        }
    }
}
