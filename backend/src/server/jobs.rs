//! Solves off the async runtime: a worker pool sized to the cores with a
//! bounded queue, the budget every solve runs under (deadline, cancel flag,
//! progress), and the registry of asynchronous jobs whose state the SSE
//! endpoint streams.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use brickplan_shared::format::doc::{CurvePointDoc, JobEvent, JobProgress, JobStatus};
use brickplan_shared::plan::Budget;
use brickplan_shared::stability::Interrupt;
use serde_json::Value;
use tokio::sync::{watch, OwnedSemaphorePermit, Semaphore};

use super::error::ApiError;

/// The solver pool: `workers` solves run at once on blocking threads; up to
/// `queue` more wait; beyond that requests get 503.
pub struct Pool {
    admit: Arc<Semaphore>,
    run: Arc<Semaphore>,
    /// Concurrent solves.
    pub workers: usize,
    /// Waiting solves allowed.
    pub queue: usize,
}

/// A place in the pool, held from admission until the solve ends.
pub struct Ticket(#[allow(dead_code)] OwnedSemaphorePermit);

impl Pool {
    /// A pool of `workers` with a queue of `queue`.
    pub fn new(workers: usize, queue: usize) -> Pool {
        Pool {
            admit: Arc::new(Semaphore::new(workers + queue)),
            run: Arc::new(Semaphore::new(workers)),
            workers,
            queue,
        }
    }

    /// A place in the pool, or 503 when it is full.
    pub fn admit(&self) -> Result<Ticket, ApiError> {
        self.admit
            .clone()
            .try_acquire_owned()
            .map(Ticket)
            .map_err(|_| ApiError::busy(self.queue))
    }

    /// Solves in flight or waiting.
    pub fn load(&self) -> usize {
        self.workers + self.queue - self.admit.available_permits()
    }

    /// Runs `work` once a worker is free (it does its heavy part on a
    /// blocking thread).
    pub async fn run_async<T>(
        &self,
        _ticket: Ticket,
        work: impl std::future::Future<Output = T>,
    ) -> Result<T, ApiError> {
        let _worker = self
            .run
            .clone()
            .acquire_owned()
            .await
            .map_err(ApiError::internal)?;
        Ok(work.await)
    }

    /// Runs `f` on a blocking thread once a worker is free.
    pub async fn run<T: Send + 'static>(
        &self,
        ticket: Ticket,
        f: impl FnOnce() -> T + Send + 'static,
    ) -> Result<T, ApiError> {
        self.run_async(ticket, tokio::task::spawn_blocking(f))
            .await?
            .map_err(|e| ApiError::internal(format!("solver thread: {e}")))
    }
}

/// What a job's watchers see (on the PostgreSQL store, the progress a
/// worker publishes in the job's row, which any server streams).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JobView {
    /// Where the job is.
    pub status: JobStatus,
    /// Search nodes so far.
    pub nodes: u64,
    /// Seconds since the solve started.
    pub elapsed_s: f64,
    /// The best partial build so far: voxels covered, of the target's.
    pub covered: (usize, usize),
    /// Steps of the best partial build.
    pub steps: usize,
    /// The result (`done`) or error body (`failed`, `cancelled`).
    pub outcome: Option<Value>,
    /// Training jobs: the latest point of the reward curve.
    pub point: Option<CurvePointDoc>,
    /// Training jobs: every point of the reward curve so far.
    pub curve: Vec<CurvePointDoc>,
    /// Training jobs: the environment steps of the latest checkpoint.
    #[serde(default)]
    pub checkpoint_steps: Option<u64>,
}

impl JobView {
    /// A job nobody has taken yet.
    pub fn queued() -> JobView {
        JobView {
            status: JobStatus::Queued,
            nodes: 0,
            elapsed_s: 0.0,
            covered: (0, 0),
            steps: 0,
            outcome: None,
            point: None,
            curve: Vec::new(),
            checkpoint_steps: None,
        }
    }

    /// Whether the job has ended.
    pub fn finished(&self) -> bool {
        self.status.finished()
    }

    /// How far the job is, as `GET /jobs/{id}` shows it.
    pub fn progress(&self) -> JobProgress {
        JobProgress {
            nodes: self.nodes,
            elapsed_s: self.elapsed_s,
            best_covered: self.covered.0,
            target: self.covered.1,
            curve: self.curve.clone(),
            checkpoint_steps: self.checkpoint_steps,
        }
    }

    /// The SSE event name (`progress`, `done`, `failed`, `cancelled`) and
    /// data for this state.
    pub fn event(&self) -> (&'static str, JobEvent) {
        let name = match self.status {
            JobStatus::Queued | JobStatus::Running => EVENT_NAMES[0],
            JobStatus::Done => EVENT_NAMES[1],
            JobStatus::Failed | JobStatus::Interrupted => EVENT_NAMES[2],
            JobStatus::Cancelled => EVENT_NAMES[3],
        };
        let done = self.status == JobStatus::Done;
        let data = JobEvent {
            status: self.status,
            nodes: self.nodes,
            elapsed_s: self.elapsed_s,
            best_covered: self.covered.0,
            target: self.covered.1,
            steps: self.steps,
            point: self.point,
            result: self.outcome.clone().filter(|_| done),
            error: self.outcome.clone().filter(|_| !done),
        };
        (name, data)
    }
}

/// The names of a job's Server-Sent Events: progress while it runs, then
/// how it ended (an interrupted job's stream says `failed`).
pub const EVENT_NAMES: [&str; 4] = ["progress", "done", "failed", "cancelled"];

/// A live job: its cancel flag and the state it publishes.
pub struct JobCtl {
    /// Set by `DELETE /jobs/{id}` (on the PostgreSQL store, by the worker
    /// when its lease renewal hears of a cancel request, or loses the job).
    pub cancel: AtomicBool,
    /// The latest state.
    pub view: watch::Sender<JobView>,
    /// Whether a training job writes checkpoints (a worker of the shared
    /// queue stores them; the embedded server has no one to resume).
    pub checkpoints: bool,
    /// A training job's latest checkpoint not yet stored.
    pub checkpoint: Mutex<Option<Value>>,
}

impl JobCtl {
    /// A queued job's control, outside any registry (a worker's).
    pub fn new(checkpoints: bool) -> Arc<JobCtl> {
        let (view, _) = watch::channel(JobView::queued());
        Arc::new(JobCtl {
            cancel: AtomicBool::new(false),
            view,
            checkpoints,
            checkpoint: Mutex::new(None),
        })
    }

    /// Whether a client asked to stop the job.
    pub fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

/// Live jobs by id (finished ones leave; the database keeps them).
#[derive(Default)]
pub struct Jobs {
    live: Mutex<HashMap<i64, Arc<JobCtl>>>,
}

impl Jobs {
    /// Registers job `id` as queued.
    pub fn start(&self, id: i64) -> Arc<JobCtl> {
        let ctl = JobCtl::new(false);
        self.lock().insert(id, ctl.clone());
        ctl
    }

    /// The live job `id`.
    pub fn get(&self, id: i64) -> Option<Arc<JobCtl>> {
        self.lock().get(&id).cloned()
    }

    /// Forgets job `id` (it finished).
    pub fn end(&self, id: i64) {
        self.lock().remove(&id);
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<i64, Arc<JobCtl>>> {
        self.live.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// The budget of a server solve: a deadline, an optional cancel flag, and an
/// optional job whose progress it publishes (every 100 ms at most).
pub struct SolveBudget {
    deadline: Instant,
    started: Instant,
    nodes: u64,
    job: Option<Arc<JobCtl>>,
    last: Instant,
}

impl SolveBudget {
    /// A budget of `limit` from now.
    pub fn new(limit: Duration, job: Option<Arc<JobCtl>>) -> Self {
        let now = Instant::now();
        SolveBudget {
            deadline: now + limit,
            started: now,
            nodes: 0,
            job,
            last: now,
        }
    }
}

impl Budget for SolveBudget {
    fn exhausted(&mut self) -> bool {
        self.nodes += 1;
        let now = Instant::now();
        if let Some(job) = &self.job {
            if job.cancel.load(Ordering::Relaxed) {
                return true;
            }
            if now.duration_since(self.last) >= Duration::from_millis(100) {
                self.last = now;
                let (nodes, elapsed_s) =
                    (self.nodes, now.duration_since(self.started).as_secs_f64());
                job.view.send_modify(|v| {
                    v.status = JobStatus::Running;
                    v.nodes = nodes;
                    v.elapsed_s = elapsed_s;
                });
            }
        }
        now >= self.deadline
    }

    fn progress(&mut self, covered: usize, target: usize, steps: usize) {
        if let Some(job) = &self.job {
            job.view.send_modify(|v| {
                v.covered = (covered, target);
                v.steps = steps;
            });
        }
    }

    fn interrupt(&self) -> Interrupt {
        let deadline = self.deadline;
        let job = self.job.clone();
        Interrupt::when(move || {
            job.as_ref()
                .is_some_and(|j| j.cancel.load(Ordering::Relaxed))
                || Instant::now() >= deadline
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cancelled_job_exhausts_its_budget_at_once() {
        let jobs = Jobs::default();
        let ctl = jobs.start(7);
        let mut b = SolveBudget::new(Duration::from_secs(60), Some(ctl.clone()));
        assert!(!b.exhausted());
        ctl.cancel.store(true, Ordering::Relaxed);
        assert!(b.exhausted());
        jobs.end(7);
        assert!(jobs.get(7).is_none());
    }

    #[tokio::test]
    async fn a_full_pool_answers_busy() {
        let pool = Pool::new(1, 1);
        let a = pool.admit().unwrap();
        let _b = pool.admit().unwrap();
        assert_eq!(pool.load(), 2);
        let e = pool.admit().err().unwrap();
        assert_eq!(e.status, axum::http::StatusCode::SERVICE_UNAVAILABLE);
        assert_eq!(e.retry_after, Some(1));
        assert_eq!(pool.run(a, || 41 + 1).await.unwrap(), 42);
        assert!(pool.admit().is_ok(), "the finished solve freed its place");
    }
}
