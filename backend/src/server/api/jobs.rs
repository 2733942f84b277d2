//! Jobs: training jobs (`POST /jobs`), every job's view, cancel, and its
//! Server-Sent Events.

use super::*;

/// The resource's routes (under `/api/v1`).
pub fn router() -> Router<Arc<AppState>> {
    Router::new()
        .route("/jobs", get(list_jobs).post(create_job))
        .route("/jobs/{id}", get(get_job).delete(cancel_job))
        .route("/jobs/{id}/events", get(job_events))
}

pub(super) fn job_doc(s: &AppState, id: i64) -> Result<JobDoc, ApiError> {
    let mut job =
        s.db.job(id)?
            .ok_or_else(|| ApiError::not_found("job", id))?;
    if let Some(ctl) = s.jobs.get(id) {
        let view = ctl.view.borrow();
        job.status = view.status;
        job.progress = Some(view.progress());
    }
    Ok(job)
}

/// Largest workspace a training job may ask for: the paper network's
/// layers grow with it (32·X·Y inputs to its first dense layer, a logit per
/// placement of the workspace).
pub const TRAIN_CELLS: usize = 4096;
/// Most environment steps a training job may ask for.
pub const TRAIN_STEPS_MAX: u64 = 2_000_000;

/// Starts a training job: PPO with the action mask on one shape. Its events
/// carry each update's reward-curve point; the result names the stored
/// policy (`GET /policies/{id}`) and holds the whole curve.
#[utoipa::path(post, path = "/api/v1/jobs", request_body = TrainRequest,
    responses(
        (status = 202, description = "The job; follow `/jobs/{id}/events`", body = JobDoc),
        (status = 422, description = "Invalid request", body = ErrorBody),
        (status = 503, description = "Solver queue full (Retry-After)", body = ErrorBody),
    ))]
pub async fn create_job(
    State(s): State<Arc<AppState>>,
    JsonBody(r): JsonBody<TrainRequest>,
) -> Result<Response, ApiError> {
    if r.kind != "train" {
        return Err(ApiError::invalid(
            "kind",
            format!(
                "kind: {:?} is not a job kind here; `train` is (plans: POST /api/v1/plan?async=true)",
                r.kind
            ),
        ));
    }
    let target = shape_of(&r.shape, &s.library, true)?;
    let d = target.dims();
    if d.volume() > TRAIN_CELLS {
        return Err(ApiError::invalid(
            "shape",
            format!(
                "shape: a {}×{}×{} workspace has {} cells; training takes at most {TRAIN_CELLS}",
                d.x,
                d.y,
                d.z,
                d.volume()
            ),
        ));
    }
    let mask = match r.mask.as_deref() {
        Some(Mask::VANILLA) => None,
        m => Some(mask_of(m)?),
    };
    let steps = r.steps.unwrap_or(100_000);
    if !(1..=TRAIN_STEPS_MAX).contains(&steps) {
        return Err(ApiError::invalid(
            "steps",
            format!("steps: expected 1..={TRAIN_STEPS_MAX}"),
        ));
    }
    let network = match r.network.as_deref() {
        None => crate::train::NetworkKind::Paper,
        Some(n) => crate::train::NetworkKind::parse(n).ok_or_else(|| {
            ApiError::invalid(
                "network",
                format!("network: {n:?} is not a network; `paper` or `generalist`"),
            )
        })?,
    };
    let ticket = s.pool.admit()?;
    let start = ops::start_state(
        s.library.clone(),
        target,
        Some(Inventory::paper(&s.library)),
        Some(DEFAULT_MAX_STEPS),
    );
    let request = json!({ "kind": "train", "shape": r.shape, "mask": Mask::name_or_vanilla(mask),
        "steps": steps, "seed": r.seed.unwrap_or(0),
        "network": network.name() });
    let settings = crate::train::TrainSettings::new(network, mask, steps, r.seed.unwrap_or(0));
    run_job(&s, ticket, "train", &request, move |ctl, state, id| {
        run_training(&start, &settings, ctl, &state.db, id)
            .map(|r| serde_json::to_value(r).unwrap_or(Value::Null))
            .map_err(|e| ErrorBody::new("training failed", e).value())
    })
}

/// Records a job's end (status, result, error) in the database and tells its
/// watchers; the job leaves the live registry.
/// The one job runner, for plan and training jobs: stores the job (`kind`,
/// `request`), runs `work` on the pool (the job is `running` once a worker
/// takes it), and records how it ended: `done` with the result, `failed`
/// with the error body, or `cancelled` when a client asked (with the partial
/// result, if the work left one). Answers `202 Accepted` with the job.
pub(super) fn run_job<F>(
    s: &Arc<AppState>,
    ticket: crate::server::jobs::Ticket,
    kind: &str,
    request: &Value,
    work: F,
) -> Result<Response, ApiError>
where
    F: FnOnce(&Arc<crate::server::jobs::JobCtl>, &AppState, i64) -> Result<Value, Value>
        + Send
        + 'static,
{
    let id = s.db.create_job(kind, request)?;
    let ctl = s.jobs.start(id);
    let state = s.clone();
    tokio::spawn(async move {
        let (ctl2, worker_state) = (ctl.clone(), state.clone());
        let out = state
            .pool
            .run(ticket, move || {
                ctl2.view.send_modify(|v| v.status = JobStatus::Running);
                work(&ctl2, &worker_state, id)
            })
            .await;
        let cancelled = ctl.cancel.load(Ordering::Relaxed);
        let cancel_body = || ErrorBody::new("cancelled", "cancelled by a client").value();
        let (status, result, error) = match out {
            Ok(Ok(doc)) if cancelled => (JobStatus::Cancelled, Some(doc), Some(cancel_body())),
            Ok(Err(_)) if cancelled => (JobStatus::Cancelled, None, Some(cancel_body())),
            Ok(Ok(doc)) => (JobStatus::Done, Some(doc), None),
            Ok(Err(e)) => (JobStatus::Failed, None, Some(e)),
            Err(e) => (JobStatus::Failed, None, Some(e.body().value())),
        };
        finish_job(&state, &ctl, id, status, result, error);
    });
    accepted(s, id)
}

fn finish_job(
    state: &AppState,
    ctl: &crate::server::jobs::JobCtl,
    id: i64,
    status: JobStatus,
    result: Option<Value>,
    error: Option<Value>,
) {
    if let Err(e) = state
        .db
        .set_job(id, status, result.as_ref(), error.as_ref())
    {
        tracing::error!("job {id}: cannot store its end: {e}");
    }
    ctl.view.send_modify(|v| {
        v.status = status;
        v.outcome = if status == JobStatus::Done {
            result
        } else {
            error
        };
    });
    state.jobs.end(id);
    tracing::info!("job {id} {}", status.name());
}

/// `202 Accepted` with the job row and its location.
pub(super) fn accepted(s: &AppState, id: i64) -> Result<Response, ApiError> {
    let row =
        s.db.job(id)?
            .ok_or_else(|| ApiError::internal("job vanished"))?;
    Ok((
        StatusCode::ACCEPTED,
        [(header::LOCATION, format!("/api/v1/jobs/{id}"))],
        Json(row),
    )
        .into_response())
}

/// Trains on the calling (blocking) thread, publishing each curve point;
/// stores the policy and returns what it made.
pub(super) fn run_training(
    start: &BuildState,
    settings: &crate::train::TrainSettings,
    ctl: &crate::server::jobs::JobCtl,
    db: &crate::server::db::Db,
    job: i64,
) -> Result<TrainResult, String> {
    let began = std::time::Instant::now();
    let trained = crate::train::train(std::slice::from_ref(start), settings, &mut |p| {
        ctl.view.send_modify(|v| {
            v.elapsed_s = began.elapsed().as_secs_f64();
            v.nodes = p.env_steps;
            v.point = Some(p.doc());
            v.curve.push(p.doc());
        });
        !ctl.cancel.load(Ordering::Relaxed)
    })
    .map_err(|e| e.to_string())?;
    let mut net = trained.net;
    let mask = Mask::name_or_vanilla(settings.mask);
    let meta = settings.policy_meta(&start.target.name, &start.library, trained.env_steps);
    let doc = brickplan_shared::format::policy::write_policy(&mut net, &meta);
    let policy_id = db
        .create_policy(
            Some(job),
            &start.target.name,
            mask,
            trained.env_steps,
            trained.builds,
            &doc,
        )
        .map_err(|e| format!("cannot store the policy: {e}"))?;
    Ok(TrainResult {
        policy_id,
        builds: trained.builds,
        env_steps: trained.env_steps,
        updates: trained.curve.len(),
        curve: trained.curve.iter().map(|p| p.doc()).collect(),
    })
}

/// Every job, newest first (without results).
#[utoipa::path(get, path = "/api/v1/jobs", responses((status = 200, description = "Every job, newest first (`result` left out)", body = Vec<JobDoc>)))]
pub async fn list_jobs(State(s): State<Arc<AppState>>) -> Result<Json<Vec<JobDoc>>, ApiError> {
    Ok(Json(s.db.jobs()?))
}

/// One job, with its result when done and its progress while running.
#[utoipa::path(get, path = "/api/v1/jobs/{id}", params(("id" = i64, Path, description = "Job id")),
    responses((status = 200, description = "The job", body = JobDoc), (status = 404, body = ErrorBody)))]
pub async fn get_job(
    State(s): State<Arc<AppState>>,
    Path(id): Path<i64>,
) -> Result<Json<JobDoc>, ApiError> {
    job_doc(&s, id).map(Json)
}

/// Cancels a queued or running job.
#[utoipa::path(delete, path = "/api/v1/jobs/{id}", params(("id" = i64, Path, description = "Job id")),
    responses((status = 202, description = "Cancellation requested", body = JobDoc), (status = 404, body = ErrorBody), (status = 409, description = "The job has ended", body = ErrorBody)))]
pub async fn cancel_job(
    State(s): State<Arc<AppState>>,
    Path(id): Path<i64>,
) -> Result<Response, ApiError> {
    let row =
        s.db.job(id)?
            .ok_or_else(|| ApiError::not_found("job", id))?;
    match s.jobs.get(id) {
        Some(ctl) => {
            ctl.cancel.store(true, Ordering::Relaxed);
            Ok((StatusCode::ACCEPTED, Json(job_doc(&s, id)?)).into_response())
        }
        None => Err(ApiError::conflict(
            "the job has ended",
            json!({ "id": id, "status": row.status }),
        )),
    }
}

/// Server-Sent Events of a job: `progress` (nodes, seconds, and the partial
/// result: voxels the best partial build covers) while it runs,
/// then one of `done` (with the result), `failed` or `cancelled`; the stream
/// ends there.
#[utoipa::path(get, path = "/api/v1/jobs/{id}/events", params(("id" = i64, Path, description = "Job id")),
    responses((status = 200, description = "text/event-stream: events `progress`, `done`, `failed`, `cancelled`, each with a `JobEvent` as data", content_type = "text/event-stream", body = JobEvent), (status = 404, body = ErrorBody)))]
pub async fn job_events(
    State(s): State<Arc<AppState>>,
    Path(id): Path<i64>,
) -> Result<Sse<impl Stream<Item = Result<Event, std::convert::Infallible>>>, ApiError> {
    let row =
        s.db.job(id)?
            .ok_or_else(|| ApiError::not_found("job", id))?;
    let rx = s.jobs.get(id).map(|c| c.view.subscribe());
    // A job that has ended answers its last state once.
    let last = JobView {
        status: match row.status {
            JobStatus::Done | JobStatus::Cancelled => row.status,
            _ => JobStatus::Failed,
        },
        nodes: 0,
        elapsed_s: 0.0,
        covered: (0, 0),
        steps: 0,
        outcome: row.result.clone().or(row.error.clone()),
        point: None,
        curve: Vec::new(),
    };
    let shutdown = s.shutdown.subscribe();
    // State: the live job's receiver (or its stored end), whether an event
    // was sent already, whether the stream is over.
    let stream = stream::unfold(
        (rx, last, false, false, shutdown),
        |(rx, last, sent, ended, mut shutdown)| async move {
            if ended {
                return None;
            }
            let Some(mut rx) = rx else {
                return Some((Ok(sse_event(&last)), (None, last, true, true, shutdown)));
            };
            if sent {
                tokio::select! {
                    changed = rx.changed() => {
                        if changed.is_err() {
                            // The sender is gone; its last state stays readable.
                            let view = rx.borrow().clone();
                            return Some((Ok(sse_event(&view)), (None, last, true, true, shutdown)));
                        }
                    }
                    _ = shutdown.changed() => return None,
                }
            }
            let view = rx.borrow_and_update().clone();
            let ended = view.finished();
            Some((
                Ok(sse_event(&view)),
                (Some(rx), last, true, ended, shutdown),
            ))
        },
    );
    Ok(Sse::new(stream).keep_alive(KeepAlive::default()))
}

fn sse_event(view: &JobView) -> Event {
    let (name, data) = view.event();
    Event::default()
        .event(name)
        .data(serde_json::to_string(&data).unwrap_or_default())
}
