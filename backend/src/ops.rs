//! The reports both edges answer with: the CLI prints them (`--json`) and the
//! REST API returns them. Parsed documents enter, the typed documents of
//! `format::doc` leave; nothing here reads files or clocks except the
//! planning time it reports.

use std::time::Instant;

use brickplan_shared::audit;
use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::BuildState;
use brickplan_shared::format::doc::{
    AuditAnswer, AuditFaultDoc, CheckReport, CheckedStep, FaultDoc, GeneratedDoc, ImportAnswer,
    ManipulationDoc, MovedDoc, PlacementDoc, PlanDoc, ProposalDoc, StabilityReport, StepRangeDoc,
    UnsupportedLineDoc,
};
use brickplan_shared::format::ldraw::{self, ImportError, Model, Unsupported};
use brickplan_shared::format::plan::{
    structure_assembly, write_outcome, write_plan, Plan, PlanReport,
};
use brickplan_shared::format::policy::PolicyMeta;
use brickplan_shared::grid::Shape;
use brickplan_shared::learn::network::Policy;
use brickplan_shared::mask::{check_plan, Mask, PlanFault, Rejection};
use brickplan_shared::placement::Placement;
use brickplan_shared::plan::deploy::PolicyPlanner;
use brickplan_shared::plan::{Budget, PlanError, Planner, PlannerKind};
use brickplan_shared::stability::Analyzer;

/// How a plan was asked for.
#[derive(Debug, Clone, Copy)]
pub struct PlanSettings {
    /// The mask every step must pass.
    pub mask: Mask,
    /// The planner.
    pub planner: PlannerKind,
    /// Its seed.
    pub seed: u64,
    /// MCTS rollouts per decision.
    pub iterations: u32,
}

/// A trained policy as the planner of `target`: a paper-network policy must
/// have been trained with `library` on the shape's workspace or on a box the
/// shape's bounding box fits in (a generalist serves any shape); it deploys
/// under `mask`, or unmasked when it learnt without one (vanilla RL). The error says what does not fit.
pub fn policy_planner(
    net: Policy,
    meta: &PolicyMeta,
    target: &Shape,
    library: &Library,
    mask: Mask,
) -> Result<PolicyPlanner, String> {
    if let Policy::Paper(n) = &net {
        let d = target.dims();
        // Its workspace, or (trained on a target's box) a box the shape's
        // bounding box fits in.
        let fits = n.dims == d
            || (brickplan_shared::learn::crop::croppable(meta.mask)
                && brickplan_shared::learn::crop::Crop::fitting(target, n.dims).is_some());
        if !fits {
            let b = brickplan_shared::learn::crop::Crop::around(target).dims;
            return Err(format!(
                "trained on a {}×{}×{} workspace ({}), the shape's bounding box is {}×{}×{} in a \
                 {}×{}×{} workspace (the paper network serves the shapes that fit its workspace; \
                 train the generalist for any shape)",
                n.dims.x, n.dims.y, n.dims.z, meta.shape, b.x, b.y, b.z, d.x, d.y, d.z
            ));
        }
        let ids: Vec<u32> = library.bricks.iter().map(|b| b.id).collect();
        if meta.library != ids || n.actions != Placement::action_count(library, n.dims) {
            return Err(format!(
                "trained for the brick ids {:?}, the library has {ids:?}",
                meta.library
            ));
        }
    }
    Ok(PolicyPlanner {
        lookahead: meta.lookahead,
        ..PolicyPlanner::new(net, meta.mask.is_some().then_some(mask))
    })
}

/// A planner's failure with the state it started from (to explain it).
#[derive(Debug)]
pub struct NoPlan {
    /// Why.
    pub error: PlanError,
    /// Where the planner began.
    pub start: BuildState,
}

/// Plans from `state` within `budget`: the plan document (with `stats`), or
/// the planner's error.
pub fn plan(
    state: BuildState,
    settings: PlanSettings,
    budget: &mut dyn Budget,
) -> Result<PlanDoc, Box<NoPlan>> {
    let mut planner = settings
        .planner
        .build(settings.mask, settings.seed, settings.iterations);
    plan_with(
        state,
        planner.as_mut(),
        settings.planner.name(),
        settings.mask,
        settings.seed,
        budget,
    )
}

/// Plans from `state` with `planner` (named `name` in the document).
pub fn plan_with(
    state: BuildState,
    planner: &mut dyn Planner,
    name: &str,
    mask: Mask,
    seed: u64,
    budget: &mut dyn Budget,
) -> Result<PlanDoc, Box<NoPlan>> {
    let started = Instant::now();
    match planner.plan(state.clone(), budget) {
        Ok(outcome) => Ok(write_outcome(
            &state,
            &outcome,
            mask.name(),
            name,
            seed,
            started.elapsed().as_secs_f64() * 1e3,
        )),
        Err(error) => Err(Box::new(NoPlan {
            error,
            start: state,
        })),
    }
}

/// Replays `plan` on `state` under `mask`: the report (`valid`, `mask`,
/// per-step scores and manipulations, `fault`).
pub fn check(state: BuildState, plan: &Plan, mask: Mask) -> CheckReport {
    let library = state.library.clone();
    let report = check_plan(state, &plan.steps, mask, &Analyzer::new());
    let fault = report.fault.as_ref().map(|f| {
        let mut doc = FaultDoc {
            message: f.to_string(),
            step: None,
            constraint: None,
            placement: None,
            brick: None,
            score: None,
            cell: None,
        };
        if let PlanFault::Step { step, rejection } = f {
            doc.step = Some(*step);
            doc.constraint = Some(rejection.constraint().name().to_string());
            doc.placement = Some(PlacementDoc::of(&plan.steps[*step], &library));
            match rejection {
                Rejection::Stability { brick, score, .. } => {
                    doc.brick = Some(*brick);
                    doc.score = Some(*score);
                }
                Rejection::Collision { brick, cell } => {
                    doc.brick = Some(*brick);
                    doc.cell = Some(*cell);
                }
                Rejection::Task { cell } => doc.cell = Some(*cell),
                _ => {}
            }
        }
        doc
    });
    let steps = report
        .steps
        .iter()
        .map(|s| {
            CheckedStep::new(
                s.step,
                s.max_score,
                s.manipulation
                    .as_ref()
                    .map(|m| ManipulationDoc::of(m, &library)),
            )
        })
        .collect();
    CheckReport {
        valid: fault.is_none(),
        mask: mask.name().to_string(),
        steps,
        fault,
    }
}

/// The stability analysis of a structure (every brick of `plan`, order
/// irrelevant): per-brick scores, the verdict, the weakest brick and why.
/// `Err` when the bricks cannot stand together (overlap, outside the grid) or
/// there are none.
pub fn stability(plan: &Plan, library: &Library) -> Result<StabilityReport, String> {
    if plan.steps.is_empty() {
        return Err("steps: the structure has no bricks".into());
    }
    let most = brickplan_shared::limits::STRUCTURE_BRICKS_MAX;
    if plan.steps.len() > most {
        return Err(format!(
            "steps: {} bricks; a stability analysis takes at most {most}",
            plan.steps.len()
        ));
    }
    let asm = structure_assembly(plan, library).map_err(|e| e.to_string())?;
    let started = Instant::now();
    let analysis = Analyzer::new().analyse(&asm);
    let solve_ms = started.elapsed().as_secs_f64() * 1e3;
    let weakest = analysis.weakest();
    Ok(StabilityReport {
        scores: analysis.scores.clone(),
        stable: analysis.stable(),
        passes_mask: analysis.passes(),
        max_score: analysis.max_score(),
        weakest: weakest.map(|w| w.0),
        weakest_reason: weakest
            .and_then(|w| analysis.failure_of(w.0))
            .map(|f| f.to_string()),
        failures: analysis
            .failures
            .iter()
            .map(|f| f.map(|f| f.to_string()))
            .collect(),
        converged: analysis.converged,
        ties_broken: analysis.ties_broken,
        lp_solves: analysis.lp_solves,
        solve_ms,
    })
}

/// Shape `i` of a generated set (seeded by `seed` and `i`): the shape
/// document and its witness plan document.
pub fn generate_one(
    name: &str,
    library: &Library,
    inventory: &Inventory,
    dims: brickplan_shared::grid::Dims,
    max_steps: usize,
    (seed, i): (u64, usize),
    analyzer: &Analyzer,
) -> brickplan_shared::error::Result<GeneratedDoc> {
    use brickplan_shared::rng::{mix, Rng};
    let mut rng = Rng::new(mix(seed ^ mix(i as u64)));
    let g = brickplan_shared::generate::generate(
        name, library, inventory, dims, max_steps, &mut rng, analyzer,
    )?;
    let shape = brickplan_shared::format::shape::write_shape(&g.shape);
    let plan = Plan::new(name, g.steps);
    let doc = write_plan(
        &PlanReport {
            plan: &plan,
            mask: "full",
            planner: "generate",
            seed,
            inventory,
            step_scores: &g.step_scores,
            manipulations: &[],
        },
        library,
    );
    Ok(GeneratedDoc { shape, plan: doc })
}

/// The booklet formats, by name (`brickplan instructions --format`, the
/// API's `?format=`).
pub const INSTRUCTION_FORMATS: [&str; 2] = ["html", "pdf"];

/// A booklet format's media type and file extension.
pub fn instruction_media(format: &str) -> (&'static str, &'static str) {
    match format {
        "pdf" => ("application/pdf", "pdf"),
        _ => ("text/html; charset=utf-8", "html"),
    }
}

/// A plan document's instruction steps: its placements grouped into steps
/// of `size` bricks, each step checked under the mask the document records
/// (`full` when it records none, or `none`) with the inventory it records
/// (unlimited when none). `target` is the shape it builds (by default the
/// cells its bricks fill). An error says why (exit 2, 422).
pub fn instruction_steps(
    doc: &serde_json::Value,
    library: &Library,
    target: Option<Shape>,
    size: brickplan_shared::instructions::StepSize,
    time_limit: Option<std::time::Duration>,
) -> Result<InstructionSteps, String> {
    let mut plan =
        brickplan_shared::format::plan::read_plan(doc, library).map_err(|e| e.to_string())?;
    if plan.steps.is_empty() {
        return Err("steps: the plan has no steps".into());
    }
    let mask = match doc.get("mask").and_then(serde_json::Value::as_str) {
        Some(m) => Mask::parse_or_vanilla(m)?.unwrap_or(Mask::Full),
        None => Mask::Full,
    };
    let inventory = match doc.get("inventory") {
        Some(v) => brickplan_shared::format::library::read_inventory(v, library)
            .map_err(|e| e.under("inventory").to_string())?,
        None => Inventory::unlimited(library),
    };
    let target = match target {
        Some(t) => t,
        None => {
            let cells: Vec<[u32; 3]> = plan
                .steps
                .iter()
                .flat_map(|p| p.footprint(library).cells().collect::<Vec<_>>())
                .collect();
            let side = |k: usize| cells.iter().map(|c| c[k] + 1).max().unwrap_or(1);
            let dims = brickplan_shared::grid::Dims::new(side(0), side(1), side(2))
                .map_err(|e| format!("steps: the bricks reach {e}"))?;
            Shape::new(plan.shape.clone(), dims, &cells).map_err(|e| format!("steps: {e}"))?
        }
    };
    plan.repaint(&target.paint, library);
    let title = if plan.shape.is_empty() {
        target.name.clone()
    } else {
        plan.shape.clone()
    };
    let start = BuildState::new(library.clone(), target, inventory, plan.steps.len());
    let mut unlimited = brickplan_shared::plan::NodeBudget(u64::MAX);
    let mut clock;
    let budget: &mut dyn brickplan_shared::plan::Budget = match time_limit {
        Some(limit) => {
            clock = crate::budget::Clock::new(limit, None);
            &mut clock
        }
        None => &mut unlimited,
    };
    let grouping = brickplan_shared::instructions::group_steps_within(
        &start,
        &plan.steps,
        mask,
        size,
        &Analyzer::new(),
        budget,
    )
    .map_err(|e| e.to_string())?;
    Ok(InstructionSteps {
        plan,
        steps: grouping.steps,
        cut_at: grouping.cut_at,
        mask,
        title,
    })
}

/// A plan cut into instruction steps ([`instruction_steps`]).
pub struct InstructionSteps {
    /// The plan, one brick per placement.
    pub plan: Plan,
    /// Its steps: runs of the plan.
    pub steps: Vec<std::ops::Range<usize>>,
    /// Where the time limit cut the grouping short: from this brick on,
    /// one brick a step.
    pub cut_at: Option<usize>,
    /// The mask each step was checked with.
    pub mask: Mask,
    /// The model's name.
    pub title: String,
}

/// How a booklet is made: its format (one of [`INSTRUCTION_FORMATS`]),
/// step size, paper and colours.
#[derive(Debug, Clone)]
pub struct BookletOptions {
    /// `html` or `pdf`.
    pub format: String,
    /// Bricks per step.
    pub size: brickplan_shared::instructions::StepSize,
    /// Paper size.
    pub paper: brickplan_shared::instructions::booklet::Paper,
    /// The colours the pictures draw bricks in.
    pub palette: brickplan_shared::instructions::picture::Palette,
    /// How long the grouping into steps may take (then one brick a step).
    pub time_limit: Option<std::time::Duration>,
}

/// A booklet ([`instructions`]).
pub struct Booklet {
    /// The file's bytes.
    pub bytes: Vec<u8>,
    /// Its steps.
    pub steps: usize,
    /// Where the time limit cut the grouping short (see
    /// [`InstructionSteps::cut_at`]).
    pub cut_at: Option<usize>,
}

/// The instruction booklet of a plan document ([`instruction_steps`]) as
/// `options` say, and its number of steps.
pub fn instructions(
    doc: &serde_json::Value,
    library: &Library,
    target: Option<Shape>,
    options: &BookletOptions,
) -> Result<Booklet, String> {
    use brickplan_shared::instructions::{booklet, pdf};
    let format = options.format.as_str();
    if !INSTRUCTION_FORMATS.contains(&format) {
        return Err(format!(
            "format: expected {}, got {format:?}",
            INSTRUCTION_FORMATS.join(", ")
        ));
    }
    let s = instruction_steps(doc, library, target, options.size, options.time_limit)?;
    let b = booklet::Booklet {
        title: &s.title,
        library,
        plan: &s.plan.steps,
        colours: &s.plan.colours,
        steps: &s.steps,
        mask: s.mask,
        cut_at: s.cut_at,
        paper: options.paper,
        palette: options.palette,
    };
    let bytes = match format {
        "pdf" => pdf::pdf(&b),
        _ => booklet::html(&b).into_bytes(),
    };
    Ok(Booklet {
        bytes,
        steps: s.steps.len(),
        cut_at: s.cut_at,
    })
}

/// A plan document as LDraw with one `0 STEP` per instruction step
/// ([`instruction_steps`] of `size` bricks) instead of one per brick.
pub fn ldraw_instruction_steps(
    doc: &serde_json::Value,
    library: &Library,
    target: Option<Shape>,
    size: brickplan_shared::instructions::StepSize,
    time_limit: Option<std::time::Duration>,
) -> Result<String, String> {
    let s = instruction_steps(doc, library, target, size, time_limit)?;
    Ok(brickplan_shared::format::export::ldraw_steps(
        &s.plan,
        library,
        Some(&s.steps),
    ))
}

/// The lines an import left out (or refused), as documents.
pub fn unsupported_docs(lines: &[Unsupported]) -> Vec<UnsupportedLineDoc> {
    lines
        .iter()
        .map(|u| UnsupportedLineDoc {
            line: u.line,
            part: u.part.clone(),
            reason: u.reason.clone(),
        })
        .collect()
}

/// Reads an LDraw model; `name` replaces its own.
pub fn import_ldraw(
    text: &str,
    library: &Library,
    skip_unsupported: bool,
    name: Option<&str>,
) -> Result<Model, ImportError> {
    let mut m = ldraw::import(text, library, skip_unsupported)?;
    if let Some(n) = name {
        m.name = n.to_string();
        m.shape.name = n.to_string();
        m.plan.shape = n.to_string();
    }
    Ok(m)
}

/// A plan document of `plan` whose bricks are the model's stock.
fn model_plan_doc(
    model: &Model,
    plan: &Plan,
    library: &Library,
    mask: &str,
    planner: &str,
    scores: &[Option<f64>],
) -> PlanDoc {
    let inventory = Inventory::counting(library, model.plan.steps.iter().map(|p| p.kind));
    write_plan(
        &PlanReport {
            plan,
            mask,
            planner,
            seed: 0,
            inventory: &inventory,
            step_scores: scores,
            manipulations: &[],
        },
        library,
    )
}

/// The import's answer: shape, the author's order, steps, lines, what was
/// left out, the frame.
pub fn import_answer(model: &Model, library: &Library) -> ImportAnswer {
    ImportAnswer {
        shape: brickplan_shared::format::shape::write_shape(&model.shape),
        plan: model_plan_doc(model, &model.plan, library, Mask::VANILLA, "author", &[]),
        steps: StepRangeDoc::all(&model.steps),
        lines: model.lines.clone(),
        dropped: unsupported_docs(&model.dropped),
        frame: [model.frame.x, model.frame.y, model.frame.z],
    }
}

/// Audits the author's order of `model` under `mask` within `budget`: the
/// report, and the audit itself (its proposal for
/// [`audit::proposal_ldraw`]).
pub fn audit_model(
    model: &Model,
    library: &Library,
    mask: Mask,
    budget: &mut dyn Budget,
) -> (AuditAnswer, audit::Audit) {
    let a = audit::audit(model, library, mask, &Analyzer::new(), budget);
    let faults = a
        .faults
        .iter()
        .map(|f| {
            let (weakest, score) = match f.rejection {
                Rejection::Stability { brick, score, .. } => (Some(brick), Some(score)),
                _ => (None, None),
            };
            AuditFaultDoc {
                brick: f.brick,
                line: model.lines[f.brick],
                step: f.step,
                placement: PlacementDoc::of(&model.plan.steps[f.brick], library),
                constraint: f.rejection.constraint().name().to_string(),
                message: audit::describe(model, library, f),
                weakest,
                score,
                follows: f.follows,
            }
        })
        .collect();
    let (proposal, no_proposal) = match &a.proposal {
        None if a.replayed < a.bricks => (
            None,
            Some(format!(
                "the time limit ran out during the replay, after {} of {} bricks (raise the time limit)",
                a.replayed, a.bricks
            )),
        ),
        None => (None, None),
        Some(Err(e)) => (None, Some(e.to_string())),
        Some(Ok(p)) => {
            let doc = ProposalDoc {
                plan: model_plan_doc(model, &p.plan, library, mask.name(), "audit", &p.max_scores),
                order: p.order.clone(),
                steps: StepRangeDoc::all(&p.steps),
                moved: p
                    .moved
                    .iter()
                    .map(|m| MovedDoc {
                        brick: m.brick,
                        line: model.lines[m.brick],
                        to: m.to,
                    })
                    .collect(),
                changed_steps: p.changed_steps.clone(),
            };
            (Some(doc), None)
        }
    };
    (
        AuditAnswer {
            valid: a.valid(),
            mask: mask.name().to_string(),
            bricks: model.plan.steps.len(),
            replayed: a.replayed,
            steps: model.steps.len(),
            faults,
            proposal,
            no_proposal,
            dropped: unsupported_docs(&model.dropped),
        },
        a,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use brickplan_shared::grid::Dims;
    use brickplan_shared::learn::network::GeneralistNet;

    #[test]
    fn a_policy_deploys_with_the_lookahead_it_was_trained_with() {
        let lib = Library::standard();
        let shape = Shape::new("p", Dims::new(2, 1, 1).unwrap(), &[[0, 0, 0], [1, 0, 0]]).unwrap();
        for lookahead in [false, true] {
            let meta = PolicyMeta {
                shape: "p".into(),
                library: lib.bricks.iter().map(|b| b.id).collect(),
                mask: Some(Mask::Full),
                trained_steps: 0,
                lookahead,
            };
            let net = Policy::Generalist(GeneralistNet::new(1));
            let p = policy_planner(net, &meta, &shape, &lib, Mask::Full).unwrap();
            assert_eq!(p.lookahead, lookahead);
        }
    }
}
