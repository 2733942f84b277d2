//! The typed documents that cross an edge: what the CLI prints with `--json`,
//! what the REST API answers, what the page reads back. Each is a serde type
//! whose field names are the wire names of `docs/formats.md`; with the
//! `openapi` feature each is also a `utoipa` schema, so the server's OpenAPI
//! document shows these types rather than prose.
//!
//! The inputs with two accepted forms (a shape as voxels or as a StableLego
//! task graph, a plan as `{"steps"}` or as a StableLego dictionary) keep their
//! path-tracking readers in [`crate::format::shape`] and [`crate::format::plan`]; the
//! documents here are what brickplan itself writes, in one form, and
//! [`decode`] reads any of them back with the path of a wrong field.

use std::collections::BTreeMap;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::brick::{Inventory, Library};
use crate::error::{Error, Result};
use crate::grid::Cell;
use crate::mask::robot::Manipulation;
use crate::placement::Placement;
use crate::robot::{Grasp, RobotModel};
use serde_json::Value;

#[cfg(feature = "openapi")]
use utoipa::ToSchema;

mod designs;
mod jobs;
mod models;
mod plans;
mod reports;
mod shapes;

pub use designs::*;
pub use jobs::*;
pub use models::*;
pub use plans::*;
pub use reports::*;
pub use shapes::*;

/// Decodes a typed document from a parsed value; an error names the path of
/// the field that is wrong (`plan.steps[3].x: invalid type: ...`).
pub fn decode<T: DeserializeOwned>(v: serde_json::Value) -> Result<T> {
    serde_path_to_error::deserialize(v).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." { "$".to_string() } else { path };
        Error::format(path, e.into_inner().to_string())
    })
}

/// An error answer: `{"error", "detail"}`. The detail is a line of text, or
/// an object (a failed plan's [`NoPlanDetail`], a limit, a fault).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct ErrorBody {
    /// What went wrong, in one line.
    pub error: String,
    /// The field, reason or limit: a line of text, or an object.
    #[serde(default)]
    pub detail: Value,
}

impl ErrorBody {
    /// An error body; the detail is text or a value.
    pub fn new(error: impl Into<String>, detail: impl Into<Value>) -> ErrorBody {
        ErrorBody {
            error: error.into(),
            detail: detail.into(),
        }
    }

    /// The body as a value (what a job stores as its error).
    pub fn value(&self) -> Value {
        serde_json::to_value(self).unwrap_or(Value::Null)
    }

    /// `error: detail` in one line; an object detail says it by its
    /// `reason` or `message`.
    pub fn line(&self) -> String {
        let detail = match &self.detail {
            Value::String(d) => d.clone(),
            d @ Value::Object(_) => d
                .get("reason")
                .or_else(|| d.get("message"))
                .and_then(Value::as_str)
                .map_or_else(|| d.to_string(), str::to_string),
            _ => String::new(),
        };
        if detail.is_empty() {
            self.error.clone()
        } else {
            format!("{}: {detail}", self.error)
        }
    }
}

/// `support`: absent (no robot step), `null` (no support needed), or a
/// placement; serde reads a present `null` as `Some(None)` through this.
fn present<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<Option<Option<PlacementDoc>>, D::Error> {
    Option::<PlacementDoc>::deserialize(d).map(Some)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn a_step_writes_its_optional_parts_only_when_present() {
        let at = PlacementDoc {
            brick_id: 2,
            x: 1,
            y: 0,
            z: 0,
            ori: 1,
        };
        let plain = StepDoc::new(at, None, None);
        assert_eq!(
            serde_json::to_value(plain).unwrap(),
            json!({"brick_id": 2, "x": 1, "y": 0, "z": 0, "ori": 1})
        );
        for support in [None, Some(at)] {
            let m = ManipulationDoc {
                grasp: Grasp::Bottom,
                support,
            };
            let robot = StepDoc::new(at, Some(0.25), Some(m));
            let v = serde_json::to_value(robot).unwrap();
            assert_eq!(v["grasp"], "bottom");
            assert_eq!(v["support"], serde_json::to_value(support).unwrap());
            assert_eq!(v["max_score"], 0.25);
            let back = decode::<StepDoc>(v).unwrap();
            assert_eq!((back, back.robot()), (robot, Some(m)));
            assert_eq!(back.placement(), at);
        }
        assert_eq!(
            decode::<StepDoc>(json!({"brick_id": 2, "x": 1, "y": 0, "z": 0, "ori": 1}))
                .unwrap()
                .robot(),
            None
        );
    }

    #[test]
    fn decoding_names_the_path_of_the_wrong_field() {
        let v = json!({"plan": {"mask": "full", "planner": "search", "seed": 0, "inventory": {},
            "steps": [{"brick_id": 2, "x": 0, "y": 0, "z": 0}, {"brick_id": 2, "x": "a", "y": 0, "z": 0}]},
            "stats": {"nodes": 1, "lp_solves": 1, "plan_ms": 1.0}});
        let e = decode::<PlanAnswer>(v).unwrap_err().to_string();
        assert!(
            e.starts_with("plan.steps[1].x: invalid type: string \"a\""),
            "{e}"
        );
        let e = decode::<CheckReport>(json!({"valid": true, "mask": "full", "fault": null}))
            .unwrap_err()
            .to_string();
        assert_eq!(e, "$: missing field `steps`");
        let e = decode::<JobStatus>(json!("paused"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("$: unknown variant `paused`"), "{e}");
    }

    #[test]
    fn a_shape_document_is_checked_like_the_shape_reader_checks_it() {
        let d = crate::grid::Dims::new(2, 1, 2).unwrap();
        let s = crate::grid::Shape::new("p", d, &[[0, 0, 0], [1, 0, 1]]).unwrap();
        assert_eq!(crate::format::shape::write_shape(&s).shape().unwrap(), s);
        let outside = ShapeDoc {
            name: "o".into(),
            size: [1, 1, 1],
            voxels: vec![[0, 0, 3]],
            paint: Vec::new(),
        };
        assert!(outside.shape().unwrap_err().to_string().contains("outside"));
        let too_big = ShapeDoc {
            size: [1, 1, 999],
            ..outside
        };
        assert!(too_big
            .shape()
            .unwrap_err()
            .to_string()
            .starts_with("size[2]"));
    }

    #[test]
    fn job_status_names_round_trip() {
        for s in JobStatus::ALL {
            assert_eq!(JobStatus::parse(s.name()), Some(s));
            assert_eq!(serde_json::to_value(s).unwrap(), json!(s.name()));
        }
        assert_eq!(
            JobStatus::ALL.iter().filter(|s| s.finished()).count(),
            4,
            "done, failed, cancelled and interrupted end a job"
        );
    }

    #[test]
    fn job_kind_names_round_trip() {
        for k in JobKind::ALL {
            assert_eq!(JobKind::parse(k.name()), Some(k));
            assert_eq!(serde_json::to_value(k).unwrap(), json!(k.name()));
            assert_eq!(
                serde_json::from_value::<JobKind>(json!(k.name())).unwrap(),
                k
            );
        }
        assert_eq!(JobKind::parse("mcts"), None);
        assert!(serde_json::from_value::<JobKind>(json!("Plan")).is_err());
    }

    #[test]
    fn an_unlimited_count_is_null_and_keys_are_ids() {
        let lib = Library::standard();
        let mut inv = Inventory::unlimited(&lib);
        inv.counts[0] = 3;
        let v = serde_json::to_value(inventory_doc(&inv, &lib)).unwrap();
        let id = lib.bricks[0].id.to_string();
        assert_eq!(v[&id], 3);
        let other = lib.bricks[1].id.to_string();
        assert_eq!(v[&other], serde_json::Value::Null);
    }

    /// Decoding `sample` with any one field replaced by a value of the wrong
    /// type fails with an error that starts with that field's path; the
    /// fields in `any` take any value (a shape or inventory read later by its
    /// own reader, a result or error body).
    fn each_wrong_field_is_named<T>(sample: &T, any: &[&str])
    where
        T: Serialize + DeserializeOwned + PartialEq + std::fmt::Debug,
    {
        let v = serde_json::to_value(sample).unwrap();
        assert_eq!(&decode::<T>(v.clone()).unwrap(), sample, "round trip");
        let keys: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
        assert!(!keys.is_empty());
        for key in keys {
            if any.contains(&key.as_str()) {
                continue;
            }
            let mut bad = v.clone();
            bad[&key] = json!({"wrong": [1]});
            let e = decode::<T>(bad).unwrap_err().to_string();
            let named = e.starts_with(&format!("{key}:"))
                || e.starts_with(&format!("{key}."))
                || e.starts_with(&format!("{key}["));
            assert!(named, "{}: {key}: {e}", std::any::type_name::<T>());
        }
    }

    #[test]
    fn every_typed_document_names_a_wrong_field_by_its_path() {
        let at = PlacementDoc {
            brick_id: 2,
            x: 1,
            y: 2,
            z: 0,
            ori: 1,
        };
        let robot = ManipulationDoc {
            grasp: Grasp::Top,
            support: Some(at),
        };
        let step = StepDoc::new(at, Some(0.5), Some(robot));
        let stats = PlanStats {
            nodes: 3,
            lp_solves: 2,
            plan_ms: 1.5,
        };
        let shape = ShapeDoc {
            name: "s".into(),
            size: [2, 4, 1],
            voxels: vec![[0, 0, 0]],
            paint: Vec::new(),
        };
        let plan = PlanDoc {
            shape: "s".into(),
            mask: "full".into(),
            planner: "search".into(),
            seed: 1,
            inventory: [(2, Some(3)), (10, None)].into_iter().collect(),
            steps: vec![step],
            stats: Some(stats),
        };
        let point = CurvePointDoc {
            update: 1,
            env_steps: 64,
            seconds: 0.5,
            mean_return: 0.25,
            episodes: 2,
            completed: 1,
            policy_loss: 0.1,
            value_loss: 0.2,
            entropy: 0.3,
            deploys: true,
            deployed: 1,
            probes: 1,
        };
        each_wrong_field_is_named(&at, &[]);
        each_wrong_field_is_named(&step, &[]);
        each_wrong_field_is_named(&stats, &[]);
        each_wrong_field_is_named(&shape, &[]);
        each_wrong_field_is_named(&plan, &[]);
        each_wrong_field_is_named(
            &GeneratedDoc {
                shape: shape.clone(),
                plan: plan.clone(),
            },
            &[],
        );
        each_wrong_field_is_named(
            &PlanAnswer {
                plan: plan.clone(),
                stats,
            },
            &[],
        );
        let limit = LimitDoc {
            field: "inventory".into(),
            value: Some(3),
            needed: Some(4),
            ran_out: Some(vec![2]),
            reason: "r".into(),
        };
        each_wrong_field_is_named(&limit, &[]);
        each_wrong_field_is_named(
            &NoPlanDetail {
                kind: NoPlanKind::TimeLimit,
                reason: "r".into(),
                best_covered: Some(1),
                target: Some(2),
                limits: vec![limit],
            },
            &[],
        );
        let fault = FaultDoc {
            message: "m".into(),
            step: Some(1),
            constraint: Some("task".into()),
            placement: Some(at),
            brick: Some(0),
            score: Some(1.0),
            cell: Some([1, 2, 3]),
        };
        each_wrong_field_is_named(&fault, &[]);
        let checked = CheckedStep {
            step: 0,
            max_score: Some(0.1),
            grasp: Some(Grasp::Bottom),
            support: Some(None),
        };
        each_wrong_field_is_named(&checked, &[]);
        each_wrong_field_is_named(
            &CheckReport {
                valid: false,
                mask: "full".into(),
                steps: vec![checked],
                fault: Some(fault),
            },
            &[],
        );
        each_wrong_field_is_named(
            &StabilityReport {
                scores: vec![0.1],
                stable: true,
                passes_mask: true,
                max_score: 0.1,
                weakest: Some(0),
                weakest_reason: Some("w".into()),
                failures: vec![Some("f".into())],
                converged: true,
                ties_broken: false,
                lp_solves: 1,
                solve_ms: 0.2,
            },
            &[],
        );
        let rejected = RejectedDoc {
            placement: at,
            constraint: "collision".into(),
            reason: "r".into(),
        };
        each_wrong_field_is_named(&rejected, &[]);
        each_wrong_field_is_named(
            &MaskAnswer {
                mask: "full".into(),
                steps_so_far: 1,
                valid: vec![at],
                rejected: Some(vec![rejected]),
            },
            &[],
        );
        each_wrong_field_is_named(
            &PlanRequest {
                shape: json!({}),
                mask: Some("full".into()),
                planner: Some("search".into()),
                policy_id: Some(1),
                inventory: Some(json!({})),
                max_steps: Some(9),
                seed: Some(2),
                time_limit_s: Some(1.0),
                iterations: Some(8),
                robot: Some(RobotModel::default()),
            },
            &["shape", "inventory"],
        );
        each_wrong_field_is_named(
            &TrainRequest {
                kind: JobKind::Train,
                shape: json!({}),
                mask: Some("none".into()),
                steps: Some(64),
                seed: Some(0),
                network: Some("paper".into()),
                lookahead: None,
            },
            &["shape"],
        );
        each_wrong_field_is_named(
            &DesignRequest {
                name: "d".into(),
                shape: json!({}),
                notes: Some("n".into()),
            },
            &["shape"],
        );
        each_wrong_field_is_named(
            &Design {
                id: 1,
                name: "d".into(),
                shape: Some(shape),
                notes: "n".into(),
                created: "t".into(),
                updated: "t".into(),
            },
            &[],
        );
        each_wrong_field_is_named(
            &JobDoc {
                id: 1,
                kind: JobKind::Plan,
                status: JobStatus::Running,
                result: Some(json!({})),
                error: Some(json!({})),
                created: "t".into(),
                updated: "t".into(),
                progress: Some(JobProgress {
                    nodes: 1,
                    elapsed_s: 0.1,
                    best_covered: 1,
                    target: 2,
                    curve: vec![point],
                    checkpoint_steps: Some(256),
                }),
                attempts: 1,
                worker: Some("w".into()),
            },
            &["result", "error"],
        );
        each_wrong_field_is_named(
            &JobEvent {
                status: JobStatus::Done,
                nodes: 1,
                elapsed_s: 0.1,
                best_covered: 1,
                target: 2,
                steps: 1,
                point: Some(point),
                result: Some(json!({})),
                error: Some(json!({})),
            },
            &["result", "error"],
        );
        each_wrong_field_is_named(
            &TrainResult {
                policy_id: 1,
                builds: true,
                env_steps: 64,
                updates: 1,
                curve: vec![point],
            },
            &[],
        );
        each_wrong_field_is_named(&point, &[]);
        each_wrong_field_is_named(
            &ErrorBody {
                error: "e".into(),
                detail: json!("d"),
            },
            &["detail"],
        );
    }
}
