//! `brickplan eval`: the paper's success table.
//!
//! Every shape of every set is planned by every chosen planner × mask (per-
//! shape RL trains the paper network on the shape first, then deploys it),
//! and
//! every plan is replayed under the **full** mask (the paper's "executes in
//! real"): a plan counts as a success only if every step passes T∧C∧I∧O∧S and
//! the target is complete. Shapes run in parallel on worker threads, each with
//! its own wall-clock budget. Results leave as `report.json`, `report.md` and
//! one plan file per shape and row.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::BuildState;
use brickplan_shared::format::plan::{write_plan, Plan, PlanReport};
use brickplan_shared::grid::Shape;
use brickplan_shared::learn::network::Policy;
use brickplan_shared::mask::robot::{Manipulation, RobotModel};
use brickplan_shared::mask::{check_plan, Mask};
use brickplan_shared::metrics::{complexity, mean_std, Complexity};
use brickplan_shared::placement::Placement;
use brickplan_shared::plan::deploy::PolicyPlanner;
use brickplan_shared::plan::explain::why_no_plan;
use brickplan_shared::plan::{Planner, PlannerKind};
use brickplan_shared::stability::Analyzer;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use brickplan_shared::limits;

use crate::budget::{explaining, Clock};
use crate::io::{self, InputError};

/// A benchmark set: a folder of shape files.
#[derive(Debug, Clone)]
pub struct BenchSet {
    /// The folder's name.
    pub name: String,
    /// Its shapes, by file name order: (name, shape).
    pub shapes: Vec<(String, Shape)>,
}

/// Reads a set folder: every `*.json` file except `*.plan.json` (witnesses)
/// is a shape; its name is the file name without `.json` and `.shape`.
pub fn read_set(dir: &Path, library: &Library) -> Result<BenchSet, InputError> {
    let entries = std::fs::read_dir(dir).map_err(|e| {
        InputError(format!(
            "{}: cannot read the set folder: {e}",
            dir.display()
        ))
    })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let n = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            p.is_file() && n.ends_with(".json") && !n.ends_with(".plan.json")
        })
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(InputError(format!(
            "{}: the set folder has no shape files (*.json)",
            dir.display()
        )));
    }
    let mut shapes = Vec::with_capacity(files.len());
    for f in files {
        let file = f.file_name().and_then(|n| n.to_str()).unwrap_or("shape");
        let name = file
            .trim_end_matches(".json")
            .trim_end_matches(".shape")
            .to_string();
        shapes.push((name, io::shape(&f, library)?));
    }
    let name = dir
        .canonicalize()
        .ok()
        .and_then(|d| d.file_name().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_else(|| dir.display().to_string());
    Ok(BenchSet { name, shapes })
}

/// A trained policy as a row of the table: deployed under the mask it was
/// trained with (`None`: vanilla RL, unmasked).
#[derive(Debug, Clone)]
pub struct EvalPolicy {
    /// The row's name (`policy:` and the file's stem).
    pub name: String,
    /// The network (a generalist: it serves every shape).
    pub policy: Policy,
    /// Its training mask.
    pub mask: Option<Mask>,
    /// Trained with the dead-end lookahead: it deploys with it (as every
    /// row does with `--lookahead`).
    pub lookahead: bool,
}

/// One row of the table.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Row<'a> {
    /// A planner under a mask.
    Plan(PlannerKind, Mask),
    /// A trained policy.
    Policy(&'a EvalPolicy),
    /// The paper's method: the paper network trained on each shape under
    /// the mask (`None`: vanilla RL), then deployed.
    Rl(Option<Mask>),
}

/// The row name of per-shape RL.
pub const RL: &str = "rl";

impl Row<'_> {
    pub(crate) fn planner(&self) -> String {
        match self {
            Row::Plan(p, _) => p.name().to_string(),
            Row::Policy(p) => p.name.clone(),
            Row::Rl(_) => RL.to_string(),
        }
    }

    pub(crate) fn mask(&self) -> &'static str {
        match self {
            Row::Plan(_, m) => m.name(),
            Row::Policy(p) => Mask::name_or_vanilla(p.mask),
            Row::Rl(m) => Mask::name_or_vanilla(*m),
        }
    }
}

/// Per-shape RL's training budget and settings (`eval --planner rl`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RlSettings {
    /// Environment steps per shape at most.
    pub steps: u64,
    /// Wall-clock seconds of training per shape at most.
    pub seconds: f64,
    /// Sampled rollouts deployment tries after the most likely one fails
    /// (policy rows too; 0: maximum likelihood only).
    pub deploy_tries: u32,
    /// The dead-end lookahead (beyond the paper): `rl` rows train and deploy,
    /// policy rows deploy, passing by every action after which some voxel
    /// can no longer be filled (`TrainSettings::lookahead`).
    pub lookahead: bool,
    /// Extra reward for completing the shape (0: the paper's reward).
    pub completion_bonus: f32,
}

/// What to evaluate.
#[derive(Debug, Clone)]
pub struct EvalConfig {
    /// Planners (rows, outer).
    pub planners: Vec<PlannerKind>,
    /// Masks (rows, inner).
    pub masks: Vec<Mask>,
    /// Trained policies (rows after the planners').
    pub policies: Vec<EvalPolicy>,
    /// Per-shape RL rows: a mask each (`None`: vanilla RL), after the
    /// policies.
    pub rl: Vec<Option<Mask>>,
    /// Per-shape RL's training budget.
    pub rl_settings: RlSettings,
    /// Wall-clock limit per shape and row; `None`: per shape, as
    /// `limits::default_eval_seconds` says.
    pub time_limit: Option<Duration>,
    /// Worker threads.
    pub jobs: usize,
    /// Planner seed.
    pub seed: u64,
    /// MCTS rollouts per decision.
    pub iterations: u32,
    /// MCTS: time per decision at most (`None`: `iterations` alone). Without
    /// `time_limit`, a shape's limit grows to this times its step limit.
    pub step_seconds: Option<Duration>,
    /// Step limit; `None`: per shape, as `limits::default_max_steps` says.
    pub max_steps: Option<usize>,
    /// Brick library.
    pub library: Library,
    /// Inventory at the start of every shape; `None`: per shape, as
    /// `limits::default_inventory` says.
    pub inventory: Option<Inventory>,
    /// The robot (mask `robot`).
    pub robot: RobotModel,
}

impl EvalConfig {
    /// The inventory and step limit of `shape`.
    pub(crate) fn limits(&self, shape: &Shape) -> (Inventory, usize) {
        limits::resolve(shape, &self.library, self.inventory.clone(), self.max_steps)
    }

    pub(crate) fn rows(&self) -> Vec<Row<'_>> {
        let mut rows = Vec::new();
        for &p in &self.planners {
            for &m in &self.masks {
                rows.push(Row::Plan(p, m));
            }
        }
        rows.extend(self.policies.iter().map(Row::Policy));
        rows.extend(self.rl.iter().map(|&m| Row::Rl(m)));
        rows
    }

    /// Number of rows.
    pub fn row_count(&self) -> usize {
        self.planners.len() * self.masks.len() + self.policies.len() + self.rl.len()
    }
}

/// How one shape went under one row.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    /// The plan passes the full mask and completes the target.
    Valid,
    /// The planner finished under its own mask, but the full check fails.
    FailsFullCheck(String),
    /// The planner returned no plan.
    NoPlan(String),
}

impl Status {
    /// The status's name in reports and the queue's answers.
    pub fn name(&self) -> &'static str {
        match self {
            Status::Valid => "valid",
            Status::FailsFullCheck(_) => "fails_full_check",
            Status::NoPlan(_) => "no_plan",
        }
    }

    /// Why it is not valid.
    pub fn detail(&self) -> Option<&str> {
        match self {
            Status::Valid => None,
            Status::FailsFullCheck(d) | Status::NoPlan(d) => Some(d),
        }
    }

    /// The status named `name` with `detail` (none: empty); `None` for
    /// another name.
    pub fn of(name: &str, detail: Option<String>) -> Option<Status> {
        let d = detail.unwrap_or_default();
        match name {
            "valid" => Some(Status::Valid),
            "fails_full_check" => Some(Status::FailsFullCheck(d)),
            "no_plan" => Some(Status::NoPlan(d)),
            _ => None,
        }
    }
}

/// The result of one shape under one row.
#[derive(Debug, Clone)]
pub struct ShapeResult {
    /// Set name.
    pub set: String,
    /// Shape name.
    pub shape: String,
    /// The row (position in the table).
    pub row: usize,
    /// Planner (or policy) name.
    pub planner: String,
    /// Mask the planner used (`none` for vanilla RL).
    pub mask: &'static str,
    /// C_v and C_s of the shape.
    pub complexity: Complexity,
    /// Outcome.
    pub status: Status,
    /// Wall time of the planner, ms.
    pub ms: f64,
    /// The plan, when one was returned.
    pub steps: Vec<Placement>,
    /// Weakest score per step, when the planner's mask ran S.
    pub step_scores: Vec<Option<f64>>,
    /// Grasp side and support per step (mask `robot`).
    pub manipulations: Vec<Option<Manipulation>>,
    /// The inventory the shape started from.
    pub inventory: Inventory,
    /// Per-shape RL: milliseconds of training (included in `ms`).
    pub trained_ms: Option<f64>,
}

/// Plans and checks every (row, shape) pair on `cfg.jobs` threads; calls
/// `progress` after each pair. Results come back in row, set, shape order.
pub fn evaluate(
    sets: &[BenchSet],
    cfg: &EvalConfig,
    progress: &(dyn Fn(&ShapeResult) + Sync),
) -> Vec<ShapeResult> {
    let mut work = Vec::new();
    for (row, r) in cfg.rows().into_iter().enumerate() {
        for set in sets {
            for (name, shape) in &set.shapes {
                work.push((row, r, set.name.as_str(), name.as_str(), shape));
            }
        }
    }
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<ShapeResult>>> = Mutex::new(vec![None; work.len()]);
    std::thread::scope(|scope| {
        for _ in 0..cfg.jobs.max(1).min(work.len().max(1)) {
            scope.spawn(|| {
                let analyzer = Analyzer::new();
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&(row, r, set, name, shape)) = work.get(i) else {
                        break;
                    };
                    let r = run_one(cfg, &analyzer, (row, r), set, name, shape);
                    progress(&r);
                    if let Ok(mut all) = results.lock() {
                        all[i] = Some(r);
                    }
                }
            });
        }
    });
    results
        .into_inner()
        .unwrap_or_default()
        .into_iter()
        .flatten()
        .collect()
}

fn run_one(
    cfg: &EvalConfig,
    analyzer: &Analyzer,
    (row, r): (usize, Row<'_>),
    set: &str,
    name: &str,
    shape: &Shape,
) -> ShapeResult {
    let (inventory, max_steps) = cfg.limits(shape);
    let state = BuildState::new(
        cfg.library.clone(),
        shape.clone(),
        inventory.clone(),
        max_steps,
    );
    let mut state = state;
    state.robot = cfg.robot.clone();
    let started = Instant::now();
    let mut trained_ms = None;
    let (mut p, mask): (Box<dyn Planner>, Mask) = match r {
        Row::Plan(planner, mask) => (planner.build(mask, cfg.seed, cfg.iterations), mask),
        Row::Policy(p) => (
            Box::new(PolicyPlanner {
                tries: cfg.rl_settings.deploy_tries,
                lookahead: cfg.rl_settings.lookahead || p.lookahead,
                ..PolicyPlanner::new(p.policy.clone(), p.mask)
            }),
            p.mask.unwrap_or(Mask::Full),
        ),
        Row::Rl(mask) => {
            let (net, ms) = train_on(cfg, &state, mask);
            trained_ms = Some(ms);
            (
                Box::new(PolicyPlanner {
                    tries: cfg.rl_settings.deploy_tries,
                    lookahead: cfg.rl_settings.lookahead,
                    ..PolicyPlanner::new(net, mask)
                }),
                mask.unwrap_or(Mask::Full),
            )
        }
    };
    let limit = cfg.time_limit.unwrap_or_else(|| {
        let default =
            Duration::from_secs_f64(limits::default_eval_seconds(&state.target, &state.library));
        let steps = u32::try_from(state.max_steps).unwrap_or(u32::MAX);
        cfg.step_seconds
            .map_or(default, |s| default.max(s.saturating_mul(steps)))
    });
    let mut clock = Clock::new(limit, None);
    if let Some(s) = cfg.step_seconds {
        clock = clock.with_step_limit(s);
    }
    let outcome = p.plan(state.clone(), &mut clock);
    let ms = started.elapsed().as_secs_f64() * 1e3;
    let (status, steps, step_scores, manipulations) = match outcome {
        Err(e) => (
            Status::NoPlan(why_no_plan(&state, &e, mask, &explaining(analyzer))),
            Vec::new(),
            Vec::new(),
            Vec::new(),
        ),
        Ok(o) => {
            let report = check_plan(state, &o.steps, Mask::Full, analyzer);
            let status = match report.fault {
                None => Status::Valid,
                Some(f) => Status::FailsFullCheck(f.to_string()),
            };
            (status, o.steps, o.step_scores, o.manipulations)
        }
    };
    ShapeResult {
        set: set.to_string(),
        shape: name.to_string(),
        row,
        planner: r.planner(),
        mask: r.mask(),
        complexity: complexity(shape),
        status,
        ms,
        steps,
        step_scores,
        manipulations,
        inventory,
        trained_ms,
    }
}

/// The paper network trained on `state`'s shape under `mask` (`None`:
/// vanilla RL) within `cfg.rl_settings`, on one thread (the evaluation runs a
/// shape per core); the policy and the training's milliseconds.
fn train_on(cfg: &EvalConfig, state: &BuildState, mask: Option<Mask>) -> (Policy, f64) {
    use crate::train::{train, NetworkKind, TrainSettings};
    let settings = TrainSettings {
        threads: 1,
        deploy_tries: cfg.rl_settings.deploy_tries,
        lookahead: cfg.rl_settings.lookahead,
        completion_bonus: cfg.rl_settings.completion_bonus,
        ..TrainSettings::new(NetworkKind::Paper, mask, cfg.rl_settings.steps, cfg.seed)
    };
    let began = Instant::now();
    let limit = cfg.rl_settings.seconds;
    let trained = train(std::slice::from_ref(state), &settings, &mut |_| {
        began.elapsed().as_secs_f64() < limit
    });
    let ms = began.elapsed().as_secs_f64() * 1e3;
    // Training fails only without shapes or on shapes of mixed workspaces.
    let trained = trained.expect("one shape always trains");
    (trained.net, ms)
}

/// One cell of the table: a row on a set.
#[derive(Debug, Clone, Copy, Default)]
struct Cell {
    total: usize,
    valid: usize,
    finished: usize,
    median_ms: f64,
    max_ms: f64,
}

/// The cells of each row, keyed by the row's position, with the row's
/// planner and mask names.
type Table = BTreeMap<usize, (String, &'static str, Vec<Cell>)>;

fn cells(sets: &[BenchSet], results: &[ShapeResult]) -> Table {
    let mut rows: BTreeMap<usize, (String, &'static str, Vec<Vec<&ShapeResult>>)> = BTreeMap::new();
    for r in results {
        let (_, _, row) = rows
            .entry(r.row)
            .or_insert_with(|| (r.planner.clone(), r.mask, vec![Vec::new(); sets.len()]));
        if let Some(s) = sets.iter().position(|s| s.name == r.set) {
            row[s].push(r);
        }
    }
    rows.into_iter()
        .map(|(k, (planner, mask, per_set))| {
            let cells = per_set
                .into_iter()
                .map(|rs| {
                    let mut ms: Vec<f64> = rs.iter().map(|r| r.ms).collect();
                    ms.sort_by(f64::total_cmp);
                    Cell {
                        total: rs.len(),
                        valid: rs.iter().filter(|r| r.status == Status::Valid).count(),
                        finished: rs
                            .iter()
                            .filter(|r| !matches!(r.status, Status::NoPlan(_)))
                            .count(),
                        median_ms: median(&ms),
                        max_ms: ms.last().copied().unwrap_or(0.0),
                    }
                })
                .collect();
            (k, (planner, mask, cells))
        })
        .collect()
}

fn median(sorted: &[f64]) -> f64 {
    match sorted.len() {
        0 => 0.0,
        n if n % 2 == 1 => sorted[n / 2],
        n => (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0,
    }
}

fn pct(a: usize, b: usize) -> f64 {
    if b == 0 {
        0.0
    } else {
        100.0 * a as f64 / b as f64
    }
}

fn set_complexity(set: &BenchSet) -> ((f64, f64), (f64, f64)) {
    let cs: Vec<Complexity> = set.shapes.iter().map(|s| complexity(&s.1)).collect();
    let v: Vec<f64> = cs.iter().map(|c| c.voxels as f64).collect();
    let s: Vec<f64> = cs.iter().map(|c| c.unsupported_share).collect();
    (mean_std(&v), mean_std(&s))
}

/// The report as JSON: sets with C_v and C_s, rows with per-set cells, and every shape's result.
pub fn report_json(sets: &[BenchSet], cfg: &EvalConfig, results: &[ShapeResult]) -> Value {
    let set_docs: Vec<Value> = sets
        .iter()
        .map(|s| {
            let ((vm, vs), (sm, ss)) = set_complexity(s);
            json!({ "name": s.name, "shapes": s.shapes.len(),
                    "c_v": {"mean": vm, "std": vs}, "c_s": {"mean": sm, "std": ss} })
        })
        .collect();
    let rows: Vec<Value> = cells(sets, results)
        .into_iter()
        .map(|(_, (planner, mask, cells))| {
            let per_set: serde_json::Map<String, Value> = sets
                .iter()
                .zip(&cells)
                .map(|(s, c)| {
                    (
                        s.name.clone(),
                        json!({ "shapes": c.total, "valid": c.valid, "finished_own_mask": c.finished,
                                "success_pct": pct(c.valid, c.total),
                                "finished_pct": pct(c.finished, c.total),
                                "median_ms": c.median_ms, "max_ms": c.max_ms }),
                    )
                })
                .collect();
            json!({ "planner": planner, "mask": mask, "sets": per_set })
        })
        .collect();
    let shapes: Vec<Value> = results
        .iter()
        .map(|r| {
            let (status, detail) = (r.status.name(), r.status.detail());
            json!({ "set": r.set, "shape": r.shape, "planner": r.planner, "mask": r.mask,
                    "c_v": r.complexity.voxels, "c_s": r.complexity.unsupported_share,
                    "status": status, "detail": detail, "steps": r.steps.len(), "ms": r.ms,
                    "trained_ms": r.trained_ms })
        })
        .collect();
    json!({
        "config": { "time_limit_s": cfg.time_limit.map_or(json!("per shape"), |t| json!(t.as_secs_f64())), "jobs": cfg.jobs, "seed": cfg.seed,
                    "mcts_iterations": cfg.iterations,
                    "mcts_step_seconds": cfg.step_seconds.map(|s| s.as_secs_f64()),
                    "rl_train_steps": cfg.rl_settings.steps, "rl_train_seconds": cfg.rl_settings.seconds, "deploy_tries": cfg.rl_settings.deploy_tries, "lookahead": cfg.rl_settings.lookahead, "rl_completion_bonus": cfg.rl_settings.completion_bonus,
                    "max_steps": cfg.max_steps.map_or(json!("per shape"), |n| json!(n)),
                    "success": "the plan passes the full mask (T, C, I, O, S) at every step and completes the target" },
        "sets": set_docs,
        "rows": rows,
        "shapes": shapes,
    })
}

/// The report as Markdown: complexity per set, the success table, times, failures.
pub fn report_md(sets: &[BenchSet], cfg: &EvalConfig, results: &[ShapeResult]) -> String {
    use std::fmt::Write;
    let mut md = String::new();
    let _ = writeln!(md, "# brickplan eval\n");
    let _ = writeln!(
        md,
        "Success = the plan passes the **full** mask (T∧C∧I∧O∧S) at every step and completes the \
         target. In parentheses: share of shapes where the planner finished under its own mask. \
         Time limit {} per shape; {} worker threads; seed {}.\n",
        cfg.time_limit.map_or_else(
            || format!(
                "{} s at the paper's scale, {} s beyond",
                limits::PAPER_EVAL_SECONDS,
                limits::LARGE_EVAL_SECONDS
            ),
            |t| format!("{:.1} s", t.as_secs_f64())
        ),
        cfg.jobs,
        cfg.seed
    );
    if cfg.planners.contains(&PlannerKind::Mcts) {
        let _ = writeln!(
            md,
            "MCTS: {} random rollouts per decision (at most 100 steps each){}, within the time \
             limit.\n",
            cfg.iterations,
            cfg.step_seconds.map_or(String::new(), |s| format!(
                " or {} s per decision, whichever ends first (a shape's limit without \
                 `--time-limit`: at least that times its step limit)",
                s.as_secs_f64()
            ))
        );
    }
    if !cfg.rl.is_empty() {
        let _ = writeln!(
            md,
            "rl: the paper network trained on each shape under the row's mask (PPO with the \
             paper's hyper-parameters, over the shape's bounding box, one thread per shape) for at \
             most {} environment steps or {:.0} s, stopping once deployment builds the shape; \
             deployed by maximum likelihood, then (while that fails) by up to {} rollouts \
             sampled from the policy{}. Its times include the training.\n",
            cfg.rl_settings.steps,
            cfg.rl_settings.seconds,
            cfg.rl_settings.deploy_tries,
            if cfg.rl_settings.lookahead {
                "; in training and deployment alike, every action after which some voxel can no \
                 longer be filled is masked out too (the dead-end lookahead, beyond the paper: \
                 a voxel no brick can cover, or a region whose last brick could not be pressed)"
            } else {
                ""
            }
        );
    }
    let header = |md: &mut String, first: &str| {
        let _ = write!(md, "| {first} |");
        for s in sets {
            let _ = write!(md, " {} |", s.name);
        }
        let _ = write!(md, "\n|---|");
        for _ in sets {
            let _ = write!(md, "---|");
        }
        let _ = writeln!(md);
    };
    header(&mut md, "");
    let _ = write!(md, "| shapes |");
    for s in sets {
        let _ = write!(md, " {} |", s.shapes.len());
    }
    let _ = write!(md, "\n| C_v |");
    for s in sets {
        let ((m, sd), _) = set_complexity(s);
        let _ = write!(md, " {m:.1} ± {sd:.1} |");
    }
    let _ = write!(md, "\n| C_s |");
    for s in sets {
        let (_, (m, sd)) = set_complexity(s);
        let _ = write!(md, " {m:.2} ± {sd:.2} |");
    }
    let _ = writeln!(md, "\n\n## Success (%)\n");
    let table = cells(sets, results);
    header(&mut md, "planner + mask");
    for (planner, mask, cs) in table.values() {
        let _ = write!(md, "| {planner} + {mask} |");
        for c in cs {
            let _ = write!(
                md,
                " {:.1} ({:.1}) |",
                pct(c.valid, c.total),
                pct(c.finished, c.total)
            );
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(md, "\n## Time per shape (median / max, ms)\n");
    header(&mut md, "planner + mask");
    for (planner, mask, cs) in table.values() {
        let _ = write!(md, "| {planner} + {mask} |");
        for c in cs {
            let _ = write!(md, " {:.1} / {:.1} |", c.median_ms, c.max_ms);
        }
        let _ = writeln!(md);
    }
    let failures: Vec<&ShapeResult> = results
        .iter()
        .filter(|r| r.status != Status::Valid)
        .collect();
    if !failures.is_empty() {
        let _ = writeln!(md, "\n## Failures ({})\n", failures.len());
        let _ = writeln!(
            md,
            "| set | shape | planner + mask | why |\n|---|---|---|---|"
        );
        for r in failures.iter().take(200) {
            let why = match &r.status {
                Status::FailsFullCheck(d) => format!("full check: {d}"),
                Status::NoPlan(d) => format!("no plan: {d}"),
                Status::Valid => String::new(),
            };
            let _ = writeln!(
                md,
                "| {} | {} | {} + {} | {} |",
                r.set,
                r.shape,
                r.planner,
                r.mask,
                why.replace('|', "/")
            );
        }
        if failures.len() > 200 {
            let _ = writeln!(md, "\n({} more in report.json)", failures.len() - 200);
        }
    }
    md
}

/// Writes `report.json`, `report.md` and the plans under `out`. With one row,
/// a plan goes to `plans/SET/NAME.plan.json`; with several, to
/// `plans/SET/NAME.PLANNER-MASK.plan.json`.
pub fn write_outputs(
    out: &Path,
    sets: &[BenchSet],
    cfg: &EvalConfig,
    results: &[ShapeResult],
) -> Result<String, InputError> {
    io::create_dir(out)?;
    let single_row = cfg.row_count() == 1;
    for r in results {
        if r.steps.is_empty() {
            continue;
        }
        let dir = out.join("plans").join(&r.set);
        io::create_dir(&dir)?;
        let file = if single_row {
            format!("{}.plan.json", r.shape)
        } else {
            format!(
                "{}.{}-{}.plan.json",
                r.shape,
                r.planner.replace(':', "_"),
                r.mask
            )
        };
        let plan = Plan::new(r.shape.clone(), r.steps.clone());
        let doc = write_plan(
            &PlanReport {
                plan: &plan,
                mask: r.mask,
                planner: &r.planner,
                seed: cfg.seed,
                inventory: &r.inventory,
                step_scores: &r.step_scores,
                manipulations: &r.manipulations,
            },
            &cfg.library,
        );
        let mut doc = serde_json::to_value(doc).unwrap_or_default();
        doc["eval"] = json!({
            "valid_under_full_mask": r.status == Status::Valid,
            "fault": match &r.status { Status::FailsFullCheck(d) => Some(d.clone()), _ => None },
            "ms": r.ms,
        });
        io::write(&dir.join(file), &io::json_text(&doc, true))?;
    }
    let doc = report_json(sets, cfg, results);
    io::write(&out.join("report.json"), &io::json_text(&doc, true))?;
    let md = report_md(sets, cfg, results);
    io::write(&out.join("report.md"), &md)?;
    Ok(md)
}

/// One (row, shape) pair of an evaluation as a job of the shared queue
/// (`eval --database`): the whole configuration travels with it (the
/// policies' networks, the library, inventory and robot), so any worker runs
/// it exactly as [`evaluate`] would here.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EvalJob {
    planners: Vec<String>,
    masks: Vec<String>,
    /// `(name, mask or "none", policy document)`.
    policies: Vec<(String, String, Value)>,
    rl: Vec<String>,
    rl_settings: RlSettings,
    time_limit_s: Option<f64>,
    seed: u64,
    iterations: u32,
    step_seconds: Option<f64>,
    max_steps: Option<usize>,
    library: Library,
    inventory: Option<Vec<u32>>,
    robot: RobotModel,
    row: usize,
    set: String,
    name: String,
    shape: Value,
}

/// What a worker sends back for an [`EvalJob`]: the part of a
/// [`ShapeResult`] the coordinator cannot recompute from the shape.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct EvalAnswer {
    /// `valid`, `fails_full_check` or `no_plan`.
    pub(crate) status: String,
    pub(crate) detail: Option<String>,
    pub(crate) ms: f64,
    pub(crate) steps: Vec<Placement>,
    pub(crate) step_scores: Vec<Option<f64>>,
    pub(crate) manipulations: Vec<Option<(brickplan_shared::robot::Grasp, Option<Placement>)>>,
    pub(crate) trained_ms: Option<f64>,
}

impl EvalJob {
    /// Row `row` of `cfg` on shape `name` of set `set`.
    pub(crate) fn new(
        cfg: &EvalConfig,
        row: usize,
        set: &str,
        name: &str,
        shape: &Shape,
    ) -> EvalJob {
        let ids: Vec<u32> = cfg.library.bricks.iter().map(|b| b.id).collect();
        EvalJob {
            planners: cfg.planners.iter().map(|p| p.name().to_string()).collect(),
            masks: cfg.masks.iter().map(|m| m.name().to_string()).collect(),
            policies: cfg
                .policies
                .iter()
                .map(|p| {
                    let meta = brickplan_shared::format::policy::PolicyMeta {
                        shape: p.name.clone(),
                        library: ids.clone(),
                        mask: p.mask,
                        trained_steps: 0,
                        lookahead: p.lookahead,
                    };
                    let doc = brickplan_shared::format::policy::write_policy(
                        &mut p.policy.clone(),
                        &meta,
                    );
                    (
                        p.name.clone(),
                        Mask::name_or_vanilla(p.mask).to_string(),
                        doc,
                    )
                })
                .collect(),
            rl: cfg
                .rl
                .iter()
                .map(|m| Mask::name_or_vanilla(*m).to_string())
                .collect(),
            rl_settings: cfg.rl_settings,
            time_limit_s: cfg.time_limit.map(|t| t.as_secs_f64()),
            seed: cfg.seed,
            iterations: cfg.iterations,
            step_seconds: cfg.step_seconds.map(|s| s.as_secs_f64()),
            max_steps: cfg.max_steps,
            library: cfg.library.clone(),
            inventory: cfg.inventory.as_ref().map(|i| i.counts.clone()),
            robot: cfg.robot.clone(),
            row,
            set: set.to_string(),
            name: name.to_string(),
            shape: serde_json::to_value(brickplan_shared::format::shape::write_shape(shape))
                .unwrap_or(Value::Null),
        }
    }

    /// The configuration and the shape back.
    fn config(&self) -> Result<(EvalConfig, Shape), String> {
        let mask = |m: &str| m.parse::<Mask>().map_err(|e| format!("mask: {e}"));
        let vanilla = |m: &str| Mask::parse_or_vanilla(m).map_err(|e| format!("mask: {e}"));
        let policies = self
            .policies
            .iter()
            .map(|(name, m, doc)| {
                let (policy, meta) = brickplan_shared::format::policy::read_policy(doc)
                    .map_err(|e| format!("policy {name}: {e}"))?;
                Ok(EvalPolicy {
                    name: name.clone(),
                    policy,
                    mask: vanilla(m)?,
                    lookahead: meta.lookahead,
                })
            })
            .collect::<Result<Vec<_>, String>>()?;
        let cfg = EvalConfig {
            planners: self
                .planners
                .iter()
                .map(|p| p.parse::<PlannerKind>())
                .collect::<Result<_, _>>()?,
            masks: self
                .masks
                .iter()
                .map(|m| mask(m))
                .collect::<Result<_, _>>()?,
            policies,
            rl: self
                .rl
                .iter()
                .map(|m| vanilla(m))
                .collect::<Result<_, _>>()?,
            rl_settings: self.rl_settings,
            time_limit: self
                .time_limit_s
                .map(Duration::try_from_secs_f64)
                .transpose()
                .map_err(|e| format!("time_limit_s: {e}"))?,
            jobs: 1,
            seed: self.seed,
            iterations: self.iterations,
            step_seconds: self
                .step_seconds
                .map(Duration::try_from_secs_f64)
                .transpose()
                .map_err(|e| format!("step_seconds: {e}"))?,
            max_steps: self.max_steps,
            library: self.library.clone(),
            inventory: self.inventory.clone().map(|counts| Inventory { counts }),
            robot: self.robot.clone(),
        };
        if self.row >= cfg.row_count() {
            return Err(format!("row {} of {}", self.row, cfg.row_count()));
        }
        let shape = brickplan_shared::format::shape::read_shape(&self.shape, &cfg.library)
            .map_err(|e| format!("shape: {e}"))?;
        Ok((cfg, shape))
    }
}

/// Runs one [`EvalJob`] (a worker of the shared queue): its answer.
pub fn run_job(request: &Value) -> Result<Value, String> {
    let job: EvalJob = serde_json::from_value(request.clone()).map_err(|e| e.to_string())?;
    let (cfg, shape) = job.config()?;
    let rows = cfg.rows();
    let r = run_one(
        &cfg,
        &Analyzer::new(),
        (job.row, rows[job.row]),
        &job.set,
        &job.name,
        &shape,
    );
    serde_json::to_value(EvalAnswer {
        status: r.status.name().to_string(),
        detail: r.status.detail().map(str::to_string),
        ms: r.ms,
        steps: r.steps,
        step_scores: r.step_scores,
        manipulations: r
            .manipulations
            .iter()
            .map(|m| m.map(|m| (m.grasp, m.support)))
            .collect(),
        trained_ms: r.trained_ms,
    })
    .map_err(|e| e.to_string())
}
