//! `brickplan eval --database`: an evaluation spread over the workers of
//! the shared queue, one job per (row, shape), put in through the queue's
//! limit and read back as the local run would make each result. The
//! workers run the jobs with [`crate::eval::run_job`]; the evaluation's
//! configuration and results stay in [`crate::eval`], which knows no store.

use std::time::Duration;

use brickplan_shared::format::doc::{JobKind, JobStatus};
use brickplan_shared::mask::robot::Manipulation;
use brickplan_shared::metrics::complexity;
use serde_json::Value;

use super::db::Db;
use crate::eval::{BenchSet, EvalAnswer, EvalConfig, EvalJob, ShapeResult, Status};

/// Puts one eval job in the shared queue through its limit
/// ([`super::db::QUEUE_MAX`] waiting jobs), as the API's
/// submissions go: while the queue is full, waits for the workers to take
/// jobs from it.
async fn enqueue_waiting(db: &Db, request: &Value) -> Result<i64, String> {
    loop {
        match db
            .enqueue(JobKind::Eval, request)
            .await
            .map_err(|e| e.to_string())?
        {
            Some(id) => return Ok(id),
            None => tokio::time::sleep(std::time::Duration::from_millis(500)).await,
        }
    }
}

/// [`crate::eval::evaluate`] spread over the workers of the shared queue at `url`: one
/// job per (row, shape), the results in the same order, each shape's result
/// as [`crate::eval::evaluate`] makes it here (the same plans and table; the times are
/// the workers').
pub fn evaluate_queued(
    sets: &[BenchSet],
    cfg: &EvalConfig,
    url: &str,
    progress: &(dyn Fn(&ShapeResult) + Sync),
) -> Result<Vec<ShapeResult>, String> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| e.to_string())?;
    rt.block_on(async {
        let db = Db::connect(url)
            .await
            .map_err(|e| format!("{}: {e}", super::redacted(url)))?;
        let rows = cfg.rows();
        let mut pending = Vec::new();
        for (row, r) in rows.iter().enumerate() {
            for set in sets {
                for (name, shape) in &set.shapes {
                    let job = EvalJob::new(cfg, row, &set.name, name, shape);
                    let request = serde_json::to_value(&job).map_err(|e| e.to_string())?;
                    let id = enqueue_waiting(&db, &request).await?;
                    pending.push((id, row, *r, set.name.clone(), name.clone(), shape));
                }
            }
        }
        let mut results: Vec<Option<ShapeResult>> = vec![None; pending.len()];
        let mut left = pending.len();
        while left > 0 {
            for (i, (id, row, r, set, name, shape)) in pending.iter().enumerate() {
                if results[i].is_some() {
                    continue;
                }
                let Some(doc) = db.job(*id).await.map_err(|e| e.to_string())? else {
                    return Err(format!("eval job {id} vanished from the queue"));
                };
                if !doc.status.finished() {
                    continue;
                }
                let answer: EvalAnswer = match (doc.status, doc.result) {
                    (JobStatus::Done, Some(v)) => {
                        serde_json::from_value(v).map_err(|e| format!("eval job {id}: {e}"))?
                    }
                    (status, _) => {
                        return Err(format!(
                            "eval job {id} ({set}/{name}) {}: {}",
                            status.name(),
                            doc.error.unwrap_or(Value::Null)
                        ))
                    }
                };
                let (inventory, _) = cfg.limits(shape);
                let status = Status::of(&answer.status, answer.detail).ok_or_else(|| {
                    format!(
                        "eval job {id} ({set}/{name}): an unknown status {:?}",
                        answer.status
                    )
                })?;
                let result = ShapeResult {
                    set: set.clone(),
                    shape: name.clone(),
                    row: *row,
                    planner: r.planner(),
                    mask: r.mask(),
                    complexity: complexity(shape),
                    status,
                    ms: answer.ms,
                    steps: answer.steps,
                    step_scores: answer.step_scores,
                    manipulations: answer
                        .manipulations
                        .into_iter()
                        .map(|m| m.map(|(grasp, support)| Manipulation { grasp, support }))
                        .collect(),
                    inventory,
                    trained_ms: answer.trained_ms,
                };
                progress(&result);
                results[i] = Some(result);
                left -= 1;
            }
            if left > 0 {
                tokio::time::sleep(Duration::from_millis(200)).await;
            }
        }
        Ok(results.into_iter().flatten().collect())
    })
}
