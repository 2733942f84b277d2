//! Training a policy on the server from the page: the job request, the
//! reward curve as the job's polls bring it, the result, and the plot's
//! geometry. Toolkit-free: `app.rs` draws, `web.rs` talks to the server.

use brickplan_shared::format::doc::{
    decode, CurvePointDoc, ErrorBody, PlanRequest, TrainRequest, TrainResult,
};
use brickplan_shared::format::parse;
use brickplan_shared::mask::Mask;
use serde_json::Value;

/// The networks a training job may ask for.
pub const NETWORKS: [&str; 2] = brickplan_shared::learn::network::NetworkKind::NAMES;

/// The body of `POST /api/v1/jobs` that trains on `shape_json`.
pub fn train_request(
    shape_json: &str,
    mask: Option<Mask>,
    steps: u64,
    network: &str,
) -> Result<String, String> {
    let shape: Value =
        serde_json::from_str(shape_json).map_err(|e| format!("the design as JSON: {e}"))?;
    let r = TrainRequest {
        kind: brickplan_shared::format::doc::JobKind::Train,
        shape,
        mask: Some(Mask::name_or_vanilla(mask).to_string()),
        steps: Some(steps),
        seed: None,
        network: Some(network.to_string()),
        lookahead: None,
    };
    serde_json::to_string(&r).map_err(|e| e.to_string())
}

/// A plan request (see [`crate::request::request`]) turned into one for the
/// server's planner `policy` with the stored policy `policy_id`.
pub fn with_policy(plan_request: &str, policy_id: i64) -> Result<String, String> {
    let v = parse(plan_request).map_err(|e| format!("the plan request: {e}"))?;
    let r: PlanRequest = decode(v).map_err(|e| format!("the plan request: {e}"))?;
    let r = PlanRequest {
        planner: Some("policy".into()),
        policy_id: Some(policy_id),
        ..r
    };
    serde_json::to_string(&r).map_err(|e| e.to_string())
}

/// One point of the reward curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// Environment steps so far.
    pub env_steps: f64,
    /// Mean return of the update's finished episodes.
    pub mean_return: f64,
    /// Whether deployment built the shape after the update.
    pub deploys: bool,
}

/// The reward curve of a training job.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Curve {
    /// Points in update order.
    pub points: Vec<Point>,
}

impl Point {
    /// The plotted part of a curve point.
    pub fn of(p: &CurvePointDoc) -> Point {
        Point {
            env_steps: p.env_steps as f64,
            mean_return: f64::from(p.mean_return),
            deploys: p.deploys,
        }
    }
}

impl Curve {
    /// The curve of a job's result (or its `progress.curve`).
    pub fn read(points: &[CurvePointDoc]) -> Curve {
        Curve {
            points: points.iter().map(Point::of).collect(),
        }
    }

    /// Adds the point a job's `progress` event carries, unless it is not
    /// past the last one (an event repeats the latest point until the next
    /// update).
    pub fn push(&mut self, p: &CurvePointDoc) {
        let point = Point::of(p);
        if self
            .points
            .last()
            .is_none_or(|last| point.env_steps > last.env_steps)
        {
            self.points.push(point);
        }
    }

    /// The steps axis (0 to the last point) and the return axis (covering
    /// every point and 0).
    pub fn ranges(&self) -> ([f64; 2], [f64; 2]) {
        let x1 = self.points.last().map_or(1.0, |p| p.env_steps).max(1.0);
        let lo = self
            .points
            .iter()
            .map(|p| p.mean_return)
            .fold(0.0f64, f64::min);
        let hi = self
            .points
            .iter()
            .map(|p| p.mean_return)
            .fold(lo + 1e-9, f64::max);
        ([0.0, x1], [lo, hi.max(lo + 0.1)])
    }

    /// Every point in a `w`×`h` plot, y down (the top is the highest return).
    pub fn screen(&self, w: f32, h: f32) -> Vec<[f32; 2]> {
        let ([x0, x1], [y0, y1]) = self.ranges();
        self.points
            .iter()
            .map(|p| {
                [
                    ((p.env_steps - x0) / (x1 - x0)) as f32 * w,
                    h - ((p.mean_return - y0) / (y1 - y0)) as f32 * h,
                ]
            })
            .collect()
    }

    /// The first point after which deployment built the shape.
    pub fn first_deploy(&self) -> Option<usize> {
        self.points.iter().position(|p| p.deploys)
    }
}

/// Where a training job stands.
#[derive(Debug, Clone, PartialEq)]
pub enum TrainStatus {
    /// None started.
    Idle,
    /// Queued or running.
    Running,
    /// Ended: the stored policy and whether deployment builds the shape.
    Done {
        /// The policy's id (`GET /api/v1/policies/{id}`).
        policy_id: i64,
        /// Whether deployment builds the shape.
        builds: bool,
        /// Environment steps trained.
        env_steps: u64,
    },
    /// Failed, cancelled or refused, and why.
    Failed(String),
}

/// The status a job's end reports: its result, or an error body.
pub fn read_end(answer: &str) -> (TrainStatus, Curve) {
    let failed = |why: String| (TrainStatus::Failed(why), Curve::default());
    let v = match parse(answer) {
        Ok(v) => v,
        Err(e) => return failed(format!("unreadable answer: {e}")),
    };
    if v.get("error").is_some() {
        return match decode::<ErrorBody>(v) {
            Ok(e) => failed(e.line()),
            Err(e) => failed(format!("unreadable error: {e}")),
        };
    }
    match decode::<TrainResult>(v) {
        Ok(r) => (
            TrainStatus::Done {
                policy_id: r.policy_id,
                builds: r.builds,
                env_steps: r.env_steps,
            },
            Curve::read(&r.curve),
        ),
        Err(e) => failed(format!("the server answered no policy ({e})")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn point(update: u32, env_steps: u64, mean_return: f32, deploys: bool) -> CurvePointDoc {
        CurvePointDoc {
            update,
            env_steps,
            seconds: 0.0,
            mean_return,
            episodes: 1,
            completed: 0,
            policy_loss: 0.0,
            value_loss: 0.0,
            entropy: 0.0,
            deploys,
            deployed: 0,
            probes: 1,
        }
    }

    #[test]
    fn a_request_names_the_shape_mask_steps_and_network() {
        let r =
            train_request(r#"{"size":[1,1,1],"voxels":[[0,0,0]]}"#, None, 500, "paper").unwrap();
        let v: Value = serde_json::from_str(&r).unwrap();
        assert_eq!(v["kind"], "train");
        assert_eq!(v["mask"], "none");
        assert_eq!(v["steps"], 500);
        assert_eq!(v["shape"]["voxels"][0][2], 0);
        assert!(train_request("{", Some(Mask::Full), 1, "paper").is_err());
    }

    #[test]
    fn a_plan_request_names_the_stored_policy() {
        let r = with_policy(r#"{"shape":{"size":[1,1,1]},"mask":"full","seed":4}"#, 7).unwrap();
        let v: Value = serde_json::from_str(&r).unwrap();
        assert_eq!(
            (v["planner"].as_str(), v["policy_id"].as_i64()),
            (Some("policy"), Some(7))
        );
        assert_eq!(
            (&v["mask"], &v["seed"]),
            (&json!("full"), &json!(4)),
            "the rest is kept"
        );
        assert!(with_policy("nope", 1).is_err());
        let e = with_policy(r#"{"shape":{},"seed":"four"}"#, 1).unwrap_err();
        assert!(e.contains("seed: invalid type"), "{e}");
    }

    #[test]
    fn the_curve_maps_onto_the_plot_with_the_best_return_on_top() {
        let mut c = Curve::read(&[point(1, 256, 0.2, false), point(2, 512, 0.8, false)]);
        c.push(&point(2, 512, 0.8, false));
        c.push(&point(3, 768, 1.0, true));
        assert_eq!(c.points.len(), 3, "a repeated point is not added twice");
        assert_eq!(c.first_deploy(), Some(2));
        let s = c.screen(300.0, 100.0);
        assert!(
            (s[2][0] - 300.0).abs() < 1e-3,
            "the last point at the right edge"
        );
        assert!(s[2][1].abs() < 1e-3, "the highest return on top");
        assert!(s[0][1] > s[1][1], "a lower return lies lower");
        assert!((s[0][0] - 100.0).abs() < 1e-3);
        let (x, y) = c.ranges();
        assert_eq!(x, [0.0, 768.0]);
        assert_eq!(y[0], 0.0);
    }

    #[test]
    fn the_end_of_a_job_reads_as_a_policy_or_a_reason() {
        let result = TrainResult {
            policy_id: 3,
            builds: true,
            env_steps: 1024,
            updates: 1,
            curve: vec![point(1, 1024, 1.0, true)],
        };
        let (s, c) = read_end(&serde_json::to_string(&result).unwrap());
        assert_eq!(
            s,
            TrainStatus::Done {
                policy_id: 3,
                builds: true,
                env_steps: 1024
            }
        );
        assert_eq!(c.points.len(), 1);
        let (s, _) = read_end(&json!({"error": "cancelled", "detail": "by a client"}).to_string());
        assert!(matches!(s, TrainStatus::Failed(w) if w.contains("cancelled")));
        let (s, _) = read_end(r#"{"policy_id": "3"}"#);
        assert!(matches!(s, TrainStatus::Failed(w) if w.contains("policy_id: invalid type")));
    }
}
