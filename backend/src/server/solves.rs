//! The work a job does, below HTTP: a plan request checked into what to
//! solve (the stored policy looked up) and solved, a training request
//! checked into its settings and trained. The handlers (synchronous solves,
//! submissions) and the worker (`work::execute`) both call these; neither
//! calls the other.

use std::sync::Arc;
use std::time::Duration;

use brickplan_shared::brick::Library;
use brickplan_shared::env::{BuildState, DEFAULT_MAX_STEPS};
use brickplan_shared::format::doc::{
    JobKind, LimitDoc, NoPlanDetail, NoPlanKind, PlanAnswer, PlanRequest, PlanStats, TrainRequest,
    TrainResult,
};
use brickplan_shared::format::policy::read_policy;
use brickplan_shared::grid::Shape;
use brickplan_shared::mask::Mask;
use brickplan_shared::plan::deploy::PolicyPlanner;
use brickplan_shared::plan::explain::{limits_hit, why_no_plan, LimitHit};
use brickplan_shared::plan::{PlanError, PlannerKind};
use brickplan_shared::service::plan::{mask_of, plan_spec, shape_of, PlannerChoice};
use brickplan_shared::stability::Analyzer;
use serde::Serialize;
use serde_json::{json, Value};
use utoipa::ToSchema;

use super::db::NewPolicy;
use super::error::ApiError;
use super::jobs::SolveBudget;
use crate::budget::explaining;
use crate::ops::{self, PlanSettings};

/// A parsed plan request.
pub(crate) struct PlanJob {
    state: BuildState,
    settings: PlanSettings,
    limit: Duration,
    /// Planner `policy`: the stored policy as a planner.
    policy: Option<PolicyPlanner>,
}

/// The stored policy `id` as a planner for `target` under `mask` (a
/// vanilla-RL policy deploys unmasked).
async fn stored_policy(
    db: &crate::server::db::Db,
    id: i64,
    target: &Shape,
    library: &Library,
    mask: Mask,
) -> Result<PolicyPlanner, ApiError> {
    let doc = db
        .policy(id)
        .await?
        .ok_or_else(|| ApiError::not_found("policy", id))?;
    let (net, meta) =
        read_policy(&doc).map_err(|e| ApiError::internal(format!("stored policy {id}: {e}")))?;
    ops::policy_planner(net, &meta, target, library, mask)
        .map_err(|e| ApiError::invalid("policy_id", format!("policy_id: policy {id} was {e}")))
}

/// Checks a plan request (the service's rules); what to solve, the stored
/// policy looked up when it names one.
pub(crate) async fn plan_job_of(
    r: &PlanRequest,
    library: &Library,
    db: &crate::server::db::Db,
    max_limit: f64,
) -> Result<PlanJob, ApiError> {
    let spec = plan_spec(r, library, max_limit)?;
    let (planner, policy) = match spec.planner {
        PlannerChoice::Kind(k) => (k, None),
        PlannerChoice::Policy(id) => (
            PlannerKind::Search,
            Some(stored_policy(db, id, &spec.state.target, library, spec.mask).await?),
        ),
    };
    Ok(PlanJob {
        state: spec.state,
        settings: PlanSettings {
            mask: spec.mask,
            planner,
            seed: spec.seed,
            iterations: spec.iterations,
        },
        limit: Duration::from_secs_f64(spec.time_limit_s),
        policy,
    })
}

/// The error body of a failed plan: `no plan` with why.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct NoPlanBody {
    /// `no plan`.
    pub error: String,
    /// Why, and the limits it ran into.
    pub detail: NoPlanDetail,
}

/// A failed plan as an error body: the reason in words and its kind.
fn no_plan(e: &PlanError, start: &BuildState, mask: Mask) -> NoPlanBody {
    let kind = match e {
        PlanError::TimeLimit { .. } => NoPlanKind::TimeLimit,
        PlanError::Impossible(_) => NoPlanKind::Impossible,
        PlanError::Exhausted { .. } => NoPlanKind::Exhausted,
        PlanError::PolicyStuck { .. } => NoPlanKind::PolicyStuck,
    };
    let (best_covered, target) = match e {
        PlanError::TimeLimit {
            best_covered,
            target,
            ..
        } => (Some(*best_covered), Some(*target)),
        _ => (None, None),
    };
    // The limits it ran into, by the request field that raises each.
    let limits = limits_hit(start, e)
        .iter()
        .map(|hit| match hit {
            LimitHit::Steps { limit, needed } => LimitDoc {
                field: "max_steps".into(),
                value: Some(*limit),
                needed: *needed,
                ran_out: None,
                reason: hit.to_string(),
            },
            LimitHit::Inventory { ran_out, .. } => LimitDoc {
                field: "inventory".into(),
                value: None,
                needed: None,
                ran_out: Some(ran_out.clone()),
                reason: hit.to_string(),
            },
        })
        .collect();
    NoPlanBody {
        error: "no plan".into(),
        detail: NoPlanDetail {
            kind,
            reason: why_no_plan(start, e, mask, &explaining(&Analyzer::new())),
            best_covered,
            target,
            limits,
        },
    }
}

/// Solves a checked plan request on the calling (blocking) thread,
/// publishing progress to `ctl` when given.
pub(crate) fn solve_plan(
    job: PlanJob,
    ctl: Option<Arc<crate::server::jobs::JobCtl>>,
) -> Result<PlanAnswer, NoPlanBody> {
    let mut budget = SolveBudget::new(job.limit, ctl);
    let mask = job.settings.mask;
    let out = match job.policy {
        Some(mut p) => ops::plan_with(
            job.state,
            &mut p,
            "policy",
            mask,
            job.settings.seed,
            &mut budget,
        ),
        None => ops::plan(job.state, job.settings, &mut budget),
    };
    match out {
        Ok(plan) => {
            let stats = plan.stats.unwrap_or(PlanStats {
                nodes: 0,
                lp_solves: 0,
                plan_ms: 0.0,
            });
            Ok(PlanAnswer { plan, stats })
        }
        Err(no) => Err(no_plan(&no.error, &no.start, mask)),
    }
}

/// Largest workspace a training job may ask for: the paper network's
/// layers grow with it (32·X·Y inputs to its first dense layer, a logit per
/// placement of the workspace).
pub const TRAIN_CELLS: usize = 4096;
use brickplan_shared::limits::{TRAIN_STEPS_DEFAULT, TRAIN_STEPS_MAX};

/// A validated training request: what to train, and the request as it is
/// stored (every default filled in, so a worker runs what was accepted).
pub(crate) struct TrainJob {
    /// The start state.
    pub start: BuildState,
    /// The settings.
    pub settings: crate::train::TrainSettings,
    /// The stored request.
    pub request: Value,
}

/// Checks a training request and fills in its defaults.
pub(crate) fn train_job_of(r: &TrainRequest, library: &Library) -> Result<TrainJob, ApiError> {
    if r.kind != JobKind::Train {
        return Err(ApiError::invalid(
            "kind",
            format!(
                "kind: {:?} is not a job kind here; `train` is (plans: POST /api/v1/plan?async=true)",
                r.kind
            ),
        ));
    }
    let target = shape_of(&r.shape, library, true)?;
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
    let steps = r.steps.unwrap_or(TRAIN_STEPS_DEFAULT);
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
    let seed = r.seed.unwrap_or(0);
    let lookahead = r.lookahead.unwrap_or(false);
    // The inventory `brickplan train` gives with its default flags: the
    // paper's at the paper's scale, else unlimited (`limits::resolve`).
    let start = BuildState::with_limits(library.clone(), target, None, Some(DEFAULT_MAX_STEPS));
    let request = json!({ "kind": JobKind::Train, "shape": r.shape, "mask": Mask::name_or_vanilla(mask),
        "steps": steps, "seed": seed, "network": network.name(), "lookahead": lookahead });
    Ok(TrainJob {
        start,
        settings: crate::train::TrainSettings {
            lookahead,
            ..crate::train::TrainSettings::new(network, mask, steps, seed)
        },
        request,
    })
}

/// Seconds between a training job's checkpoints (when it writes them).
pub const CHECKPOINT_S: f64 = 5.0;

/// Trains on the calling (blocking) thread, publishing each curve point
/// (and, for a worker of the shared queue, a checkpoint every
/// [`CHECKPOINT_S`]); resumes from `checkpoint` (a policy document an
/// earlier attempt stored) when given. Returns the policy to store and the
/// result without its id.
pub(crate) fn run_training(
    job: TrainJob,
    ctl: &crate::server::jobs::JobCtl,
    checkpoint: Option<&Value>,
) -> Result<(NewPolicy, TrainResult), String> {
    let TrainJob {
        start, settings, ..
    } = job;
    let resume = match checkpoint {
        None => None,
        Some(doc) => {
            let (net, meta) = read_policy(doc).map_err(|e| format!("the checkpoint: {e}"))?;
            tracing::info!(
                "resuming training from its checkpoint at {} steps",
                meta.trained_steps
            );
            Some(crate::train::Resume {
                net,
                env_steps: meta.trained_steps,
            })
        }
    };
    let began = std::time::Instant::now();
    let mut last_checkpoint = 0.0;
    let trained = crate::train::train_from(
        std::slice::from_ref(&start),
        &settings,
        resume,
        &mut |p, net| {
            let elapsed = began.elapsed().as_secs_f64();
            ctl.view.send_modify(|v| {
                v.elapsed_s = elapsed;
                v.nodes = p.env_steps;
                v.point = Some(p.doc());
                v.curve.push(p.doc());
            });
            if ctl.checkpoints && elapsed - last_checkpoint >= CHECKPOINT_S {
                last_checkpoint = elapsed;
                let meta = settings.policy_meta(&start.target.name, &start.library, p.env_steps);
                let doc = brickplan_shared::format::policy::write_policy(net, &meta);
                *ctl.checkpoint.lock().unwrap_or_else(|e| e.into_inner()) = Some(doc);
                ctl.view
                    .send_modify(|v| v.checkpoint_steps = Some(p.env_steps));
            }
            !ctl.cancelled()
        },
    )
    .map_err(|e| e.to_string())?;
    let mut net = trained.net;
    let mask = Mask::name_or_vanilla(settings.mask);
    let meta = settings.policy_meta(&start.target.name, &start.library, trained.env_steps);
    let doc = brickplan_shared::format::policy::write_policy(&mut net, &meta);
    Ok((
        NewPolicy {
            shape: start.target.name.clone(),
            mask: mask.to_string(),
            trained_steps: trained.env_steps,
            builds: trained.builds,
            doc,
        },
        TrainResult {
            policy_id: 0,
            builds: trained.builds,
            env_steps: trained.env_steps,
            updates: trained.curve.len(),
            curve: trained.curve.iter().map(|p| p.doc()).collect(),
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_training_request_without_steps_gets_the_one_default() {
        let lib = Library::standard();
        let r: TrainRequest = serde_json::from_value(json!({ "kind": "train",
            "shape": { "name": "pillar", "size": [2, 1, 2],
                "voxels": [[0, 0, 0], [1, 0, 0], [0, 0, 1], [1, 0, 1]] } }))
        .unwrap();
        let job = train_job_of(&r, &lib).unwrap_or_else(|_| panic!("a valid request"));
        assert_eq!(job.settings.max_steps, TRAIN_STEPS_DEFAULT);
        // Stored with the default filled in, so a worker runs what was accepted.
        assert_eq!(job.request["steps"], TRAIN_STEPS_DEFAULT);
        assert_eq!(job.request["lookahead"], false);
        assert!(!job.settings.lookahead);
        // The inventory and step limit `brickplan train` gives by default.
        let (inv, steps) = brickplan_shared::limits::resolve(
            &job.start.target,
            &lib,
            None,
            Some(DEFAULT_MAX_STEPS),
        );
        assert_eq!((&job.start.inventory, job.start.max_steps), (&inv, steps));
        let ahead = TrainRequest {
            lookahead: Some(true),
            ..r.clone()
        };
        let job = train_job_of(&ahead, &lib).unwrap_or_else(|_| panic!("a valid request"));
        assert!(job.settings.lookahead);
        assert_eq!(job.request["lookahead"], true);
        // Its policy records it, so it deploys with it.
        let meta = job.settings.policy_meta("pillar", &lib, 0);
        assert!(meta.lookahead);
        let over = TrainRequest {
            steps: Some(TRAIN_STEPS_MAX + 1),
            ..r
        };
        assert!(train_job_of(&over, &lib).is_err());
    }
}
