//! Jobs: training jobs (`POST /jobs`), every job's view, cancel, and its
//! Server-Sent Events.

use super::*;
use crate::server::db::Db;
use crate::server::solves::train_job_of;

/// The resource's routes (under `/api/v1`).
pub fn router() -> Router<Arc<AppState>> {
    Router::new()
        .route("/jobs", get(list_jobs).post(create_job))
        .route("/jobs/{id}", get(get_job).delete(cancel_job))
        .route("/jobs/{id}/events", get(job_events))
}

pub(super) async fn job_doc(s: &AppState, id: i64) -> Result<JobDoc, ApiError> {
    let mut job =
        s.db.job(id)
            .await?
            .ok_or_else(|| ApiError::not_found("job", id))?;
    if let Some(ctl) = s.jobs.get(id) {
        let view = ctl.view.borrow();
        job.status = view.status;
        job.progress = Some(view.progress());
    } else if job.status == JobStatus::Running {
        // A worker of the shared queue runs it: the progress it published.
        if let Some(view) = published(s, id).await? {
            job.progress = Some(view.progress());
        }
    }
    Ok(job)
}

/// The progress job `id`'s worker published (PostgreSQL store).
async fn published(s: &AppState, id: i64) -> Result<Option<JobView>, ApiError> {
    Ok(s.db
        .job_progress(id)
        .await?
        .and_then(|v| serde_json::from_value::<JobView>(v).ok()))
}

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
    let job = train_job_of(&r, &s.library)?;
    submit(&s, JobKind::Train, job.request).await
}

pub use crate::server::db::QUEUE_MAX;
/// The worker name the embedded server's own pool records.
pub const LOCAL_WORKER: &str = "server";

/// The one way a job starts, plan or training: the job is stored with its
/// `request` (as accepted, defaults filled in) and answered `202 Accepted`.
/// On the PostgreSQL store it waits in the shared queue for a worker
/// (`brickplan worker`); on the embedded SQLite store this server's pool
/// runs it. Either way [`crate::server::work::execute`] runs it and
/// [`crate::server::db::Db::finish_job`] records how it ended.
pub(super) async fn submit(
    s: &Arc<AppState>,
    kind: JobKind,
    request: Value,
) -> Result<Response, ApiError> {
    if s.db.queued() {
        let id =
            s.db.enqueue(kind, &request)
                .await?
                .ok_or(ApiError::busy(QUEUE_MAX as usize))?;
        return accepted(s, id).await;
    }
    let ticket = s.pool.admit()?;
    let id = s.db.create_job(kind, &request).await?;
    let ctl = s.jobs.start(id);
    let state = s.clone();
    tokio::spawn(async move {
        let st = state.clone();
        let c = ctl.clone();
        let out = state
            .pool
            .run_async(ticket, async move {
                // Running once a place in the pool is free (its attempt
                // fences its end).
                let Db::Sqlite(lite) = &st.db else {
                    return Err(ApiError::internal(
                        "the server's own pool runs jobs of the SQLite store only",
                    ));
                };
                let attempt = lite.start_job(id, LOCAL_WORKER)?;
                c.view.send_modify(|v| v.status = JobStatus::Running);
                let ran =
                    crate::server::work::execute(&st.library, &st.db, kind, &request, &c, None)
                        .await;
                Ok::<_, ApiError>((attempt, ran))
            })
            .await;
        let (attempt, ran) = match out.and_then(|r| r) {
            Ok(x) => x,
            Err(e) => (1, crate::server::work::Ran::failed(e.body().value())),
        };
        let status = ran.end.status;
        if let Err(e) = state
            .db
            .finish_job(id, attempt, &ran.end, ran.policy.as_ref())
            .await
        {
            tracing::error!("job {id}: cannot store its end: {e}");
        }
        let stored = state.db.job(id).await.ok().flatten();
        // Out of the registry before its watchers hear the end: a client
        // that heard it finds the job ended (a cancel then answers 409).
        state.jobs.end(id);
        ctl.view.send_modify(|v| {
            v.status = status;
            v.outcome = stored.and_then(|j| {
                if status == JobStatus::Done {
                    j.result
                } else {
                    j.error
                }
            });
        });
        tracing::info!("job {id} {}", status.name());
    });
    accepted(s, id).await
}

/// `202 Accepted` with the job row and its location.
pub(super) async fn accepted(s: &AppState, id: i64) -> Result<Response, ApiError> {
    let row =
        s.db.job(id)
            .await?
            .ok_or_else(|| ApiError::internal("job vanished"))?;
    Ok((
        StatusCode::ACCEPTED,
        [(header::LOCATION, format!("/api/v1/jobs/{id}"))],
        Json(row),
    )
        .into_response())
}

/// Every job, newest first (without results).
#[utoipa::path(get, path = "/api/v1/jobs", responses((status = 200, description = "Every job, newest first (`result` left out)", body = Vec<JobDoc>)))]
pub async fn list_jobs(State(s): State<Arc<AppState>>) -> Result<Json<Vec<JobDoc>>, ApiError> {
    Ok(Json(s.db.jobs().await?))
}

/// One job, with its result when done and its progress while running.
#[utoipa::path(get, path = "/api/v1/jobs/{id}", params(("id" = i64, Path, description = "Job id")),
    responses((status = 200, description = "The job", body = JobDoc), (status = 404, body = ErrorBody)))]
pub async fn get_job(
    State(s): State<Arc<AppState>>,
    Path(id): Path<i64>,
) -> Result<Json<JobDoc>, ApiError> {
    job_doc(&s, id).await.map(Json)
}

/// Cancels a queued or running job.
#[utoipa::path(delete, path = "/api/v1/jobs/{id}", params(("id" = i64, Path, description = "Job id")),
    responses((status = 202, description = "Cancellation requested", body = JobDoc), (status = 404, body = ErrorBody), (status = 409, description = "The job has ended", body = ErrorBody)))]
pub async fn cancel_job(
    State(s): State<Arc<AppState>>,
    Path(id): Path<i64>,
) -> Result<Response, ApiError> {
    use crate::server::db::CancelOutcome;
    let ended = |status: JobStatus| {
        ApiError::conflict("the job has ended", json!({ "id": id, "status": status }))
    };
    if let Db::Postgres(pg) = &s.db {
        return match pg.cancel_job(id).await? {
            CancelOutcome::Cancelled | CancelOutcome::Requested => {
                Ok((StatusCode::ACCEPTED, Json(job_doc(&s, id).await?)).into_response())
            }
            CancelOutcome::Ended(status) => Err(ended(status)),
            CancelOutcome::Missing => Err(ApiError::not_found("job", id)),
        };
    }
    let row =
        s.db.job(id)
            .await?
            .ok_or_else(|| ApiError::not_found("job", id))?;
    match s.jobs.get(id) {
        Some(ctl) => {
            ctl.cancel.store(true, Ordering::Relaxed);
            Ok((StatusCode::ACCEPTED, Json(job_doc(&s, id).await?)).into_response())
        }
        None => Err(ended(row.status)),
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
        s.db.job(id)
            .await?
            .ok_or_else(|| ApiError::not_found("job", id))?;
    let source = match s.jobs.get(id) {
        Some(c) => Source::Live(c.view.subscribe(), true),
        None if s.db.queued() && !row.status.finished() => Source::Stored(s.clone(), None),
        // A job that has ended answers its last state once.
        None => {
            let mut view = stored_view(&row, None);
            if !view.finished() {
                // On the embedded store a job nobody runs any more ended
                // with this server.
                view.status = JobStatus::Failed;
            }
            Source::Ended(view)
        }
    };
    let shutdown = s.shutdown.subscribe();
    let stream = stream::unfold(
        (source, shutdown),
        move |(source, mut shutdown)| async move {
            match source {
                Source::Done => None,
                Source::Ended(view) => Some((Ok(sse_event(&view)), (Source::Done, shutdown))),
                Source::Live(mut rx, first) => {
                    // The first event at once, then one per change.
                    if !first {
                        tokio::select! {
                            changed = rx.changed() => {
                                if changed.is_err() {
                                    // The sender is gone; its last state stays readable.
                                    let view = rx.borrow().clone();
                                    return Some((Ok(sse_event(&view)), (Source::Done, shutdown)));
                                }
                            }
                            _ = shutdown.changed() => return None,
                        }
                    }
                    let view = rx.borrow_and_update().clone();
                    let next = if view.finished() {
                        Source::Done
                    } else {
                        Source::Live(rx, false)
                    };
                    Some((Ok(sse_event(&view)), (next, shutdown)))
                }
                Source::Stored(state, last) => {
                    // The shared queue: the job's row, read again until it
                    // changes (any server streams any worker's job).
                    let mut first = last.is_none();
                    loop {
                        if !first {
                            tokio::select! {
                                _ = tokio::time::sleep(POLL) => {}
                                _ = shutdown.changed() => return None,
                            }
                        }
                        first = false;
                        let row = match state.db.job(id).await {
                            Ok(Some(row)) => row,
                            Ok(None) => return None,
                            Err(e) => {
                                tracing::warn!("job {id}: events: {e}");
                                continue;
                            }
                        };
                        let progress = if row.status.finished() {
                            None
                        } else {
                            published(&state, id).await.ok().flatten()
                        };
                        let view = stored_view(&row, progress);
                        if last.as_ref() == Some(&view) {
                            continue;
                        }
                        let next = if view.finished() {
                            Source::Done
                        } else {
                            Source::Stored(state, Some(view.clone()))
                        };
                        return Some((Ok(sse_event(&view)), (next, shutdown)));
                    }
                }
            }
        },
    );
    Ok(Sse::new(stream).keep_alive(KeepAlive::default()))
}

/// How often a stream of a job in the shared queue reads its row.
const POLL: Duration = Duration::from_millis(200);

/// Where a job's events come from.
enum Source {
    /// This server runs it; `true` before its first event (due at once),
    /// then each change is.
    Live(tokio::sync::watch::Receiver<JobView>, bool),
    /// A worker of the shared queue runs it: its row, and the last state sent.
    Stored(Arc<AppState>, Option<JobView>),
    /// It has ended: this last state, once.
    Ended(JobView),
    /// The stream is over.
    Done,
}

/// A job's state from its stored row (and the progress its worker
/// published): a queued or running job as it is, an ended one with its
/// result or error (an interrupted one as failed).
fn stored_view(row: &JobDoc, progress: Option<JobView>) -> JobView {
    let mut view = progress.unwrap_or_else(JobView::queued);
    view.status = match row.status {
        JobStatus::Interrupted => JobStatus::Failed,
        s => s,
    };
    view.outcome = match row.status {
        JobStatus::Done => row.result.clone(),
        s if s.finished() => row.error.clone().or(row.result.clone()),
        _ => None,
    };
    view
}

fn sse_event(view: &JobView) -> Event {
    let (name, data) = view.event();
    Event::default()
        .event(name)
        .data(serde_json::to_string(&data).unwrap_or_default())
}
