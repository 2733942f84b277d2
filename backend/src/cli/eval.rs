//! `brickplan eval`: benchmark sets under planners and masks, the success table.

use super::*;

#[derive(Debug, Args)]
pub(super) struct EvalArgs {
    /// Set folders (each a folder of shape files).
    #[arg(required = true, value_name = "SET_DIR")]
    pub(super) sets: Vec<PathBuf>,
    /// Planners, comma-separated: search, mcts, or rl (the paper's method:
    /// the paper network trained on each shape under each mask, then
    /// deployed) (default search, or none when `--policy` is given).
    #[arg(long, value_delimiter = ',', value_parser = parse_eval_planner)]
    pub(super) planner: Vec<EvalPlanner>,
    /// `rl`: environment steps of training per shape at most (training also
    /// stops once the policy builds the shape).
    #[arg(long, default_value_t = brickplan_shared::limits::TRAIN_STEPS_DEFAULT)]
    pub(super) train_steps: u64,
    /// `rl`: seconds of training per shape at most.
    #[arg(long, default_value_t = 120.0)]
    pub(super) train_seconds: f64,
    /// `rl` and `--policy` rows: rollouts sampled from the policy when its
    /// most likely one fails (0: maximum likelihood only)
    #[arg(long, default_value_t = brickplan_shared::learn::rollout::DEPLOY_TRIES)]
    pub(super) deploy_tries: u32,
    /// `rl` rows (training and deployment) and `--policy` rows (deployment):
    /// also mask out every action after which some voxel can no longer be
    /// filled, a voxel no brick can cover or a region whose last brick could
    /// not be pressed (the dead-end lookahead, beyond the paper's mask, which
    /// judges each step alone)
    #[arg(long, alias = "deploy-lookahead")]
    pub(super) lookahead: bool,
    /// `rl`: extra reward for the step that completes the shape (default 0,
    /// the paper's reward).
    #[arg(long, value_name = "REWARD")]
    pub(super) completion_bonus: Option<f32>,
    /// A trained generalist policy (from `brickplan train --network
    /// generalist`) as a row, deployed under the mask it was trained with;
    /// repeat for several.
    #[arg(long, value_name = "POLICY.json")]
    pub(super) policy: Vec<PathBuf>,
    /// Masks, comma-separated (intuitive, operable, heuristic, full, robot), or
    /// `all` (the paper's four); with `--planner rl`, `none` too (vanilla RL,
    /// an rl row only).
    #[arg(long, default_value = "full")]
    pub(super) mask: String,
    /// Seconds per shape and row. Default, per shape: 10 at the paper's scale
    /// (every shape of the paper's sets), else 60.
    #[arg(long, value_name = "SECONDS")]
    pub(super) time_limit: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub(super) jobs: Option<usize>,
    /// Spread the (row, shape) pairs over the workers of this PostgreSQL
    /// queue (`brickplan worker --database URL`) instead of this machine's
    /// threads; the report is the same (the times are the workers').
    #[arg(long, value_name = "URL")]
    pub(super) database: Option<String>,
    /// Planner seed.
    #[arg(long, default_value_t = 0)]
    pub(super) seed: u64,
    /// MCTS rollouts per decision.
    #[arg(long, default_value_t = DEFAULT_ITERATIONS)]
    pub(super) iterations: u32,
    /// MCTS: seconds per decision at most (the paper's regime is about 15;
    /// a decision ends at its `--iterations` or its seconds, whichever
    /// comes first). Without `--time-limit`, a shape's limit grows to this
    /// times its step limit.
    #[arg(long, value_name = "SECONDS")]
    pub(super) step_seconds: Option<f64>,
    /// Step limit. Default, per shape: the paper's 60 at the paper's scale
    /// (every shape of the paper's sets), else one step per voxel.
    #[arg(long)]
    pub(super) max_steps: Option<usize>,
    /// Brick library (brickplan's or StableLego's form).
    #[arg(long, value_name = "LIB.json")]
    pub(super) library: Option<PathBuf>,
    /// Inventory: a file, `paper` or `unlimited`. Default, per shape: the
    /// paper's counts at the paper's scale, else unlimited.
    #[arg(long, value_name = "INV.json|paper|unlimited")]
    pub(super) inventory: Option<PathBuf>,
    /// Robot model for the `robot` mask.
    #[arg(long, value_name = "ROBOT.json")]
    pub(super) robot: Option<PathBuf>,
    /// Output folder for report.json, report.md and plans/.
    #[arg(long, value_name = "DIR")]
    pub(super) out: PathBuf,
}

/// A planner of `eval`: a planner of the shared crate, or per-shape RL.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum EvalPlanner {
    Plan(PlannerKind),
    Rl,
}

pub(super) fn parse_eval_planner(s: &str) -> Result<EvalPlanner, String> {
    if s == evaluation::RL {
        return Ok(EvalPlanner::Rl);
    }
    s.parse()
        .map(EvalPlanner::Plan)
        .map_err(|e: String| format!("{e}, or rl"))
}

pub(super) fn parse_masks(s: &str) -> Result<Vec<Mask>, InputError> {
    if s == "all" {
        return Ok(Mask::ALL.to_vec());
    }
    let mut masks = Vec::new();
    for m in s.split(',') {
        let m: Mask = m
            .trim()
            .parse()
            .map_err(|e| InputError(format!("--mask: {e}")))?;
        if !masks.contains(&m) {
            masks.push(m);
        }
    }
    Ok(masks)
}

/// A policy file as a row of `eval`: a generalist, named after its file.
pub(super) fn eval_policy(path: &Path) -> Result<evaluation::EvalPolicy, InputError> {
    let at = |e: String| InputError(format!("{}: {e}", path.display()));
    let (policy, meta) = io::policy_file(path)?;
    if !matches!(policy, Policy::Generalist(_)) {
        return Err(at(
            "a paper-network policy serves the one workspace it was trained on; eval takes \
             generalist policies (brickplan train --network generalist), or plan the shape with \
             plan --planner policy"
                .into(),
        ));
    }
    let mask = meta.mask;
    let stem = path
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("policy")
        .trim_end_matches(".json")
        .trim_end_matches(".policy")
        .to_string();
    Ok(evaluation::EvalPolicy {
        name: format!("policy:{stem}"),
        policy,
        mask,
        lookahead: meta.lookahead,
    })
}

pub(super) fn eval(a: EvalArgs, out: &mut dyn Write) -> Result<i32, VerbError> {
    let time_limit = a.time_limit.map(io::time_limit).transpose()?;
    let step_seconds = a
        .step_seconds
        .map(|s| io::duration(s, "--step-seconds"))
        .transpose()?;
    let max_steps = a
        .max_steps
        .map(|n| io::at_least_one(n, "--max-steps"))
        .transpose()?;
    let jobs = match a.jobs {
        Some(n) => io::at_least_one(n, "--jobs")?,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    // `none` (vanilla RL) is a mask of the rl rows only.
    let vanilla = a.mask.split(',').any(|m| m.trim() == "none");
    let named: Vec<&str> = a.mask.split(',').filter(|m| m.trim() != "none").collect();
    let masks = if named.is_empty() {
        Vec::new()
    } else {
        parse_masks(&named.join(","))?
    };
    let rl_wanted = a.planner.contains(&EvalPlanner::Rl);
    if vanilla && !rl_wanted {
        return Err(InputError("--mask none (vanilla RL) needs --planner rl".into()).into());
    }
    if !(a.train_seconds > 0.0 && a.train_seconds.is_finite()) {
        return Err(InputError(format!(
            "--train-seconds: expected a positive number, got {}",
            a.train_seconds
        ))
        .into());
    }
    let train_steps = io::at_least_one(a.train_steps as usize, "--train-steps")? as u64;
    let (library, lib_inv) = io::library(a.library.as_deref())?;
    let inventory = io::inventory(a.inventory.as_deref(), &library, lib_inv)?;
    let mut sets = Vec::new();
    for dir in &a.sets {
        let set = evaluation::read_set(dir, &library)?;
        if sets
            .iter()
            .any(|s: &evaluation::BenchSet| s.name == set.name)
        {
            return Err(InputError(format!(
                "{}: two sets are named {:?}",
                dir.display(),
                set.name
            ))
            .into());
        }
        sets.push(set);
    }
    let mut planners: Vec<PlannerKind> = a
        .planner
        .iter()
        .filter_map(|p| match p {
            EvalPlanner::Plan(k) => Some(*k),
            EvalPlanner::Rl => None,
        })
        .collect();
    planners.dedup();
    if planners.is_empty() && a.policy.is_empty() && !rl_wanted {
        planners.push(PlannerKind::Search);
    }
    if !planners.is_empty() && masks.is_empty() {
        return Err(
            InputError("--mask: search and mcts need a mask other than none".into()).into(),
        );
    }
    let rl: Vec<Option<Mask>> = if rl_wanted {
        masks
            .iter()
            .map(|&m| Some(m))
            .chain(vanilla.then_some(None))
            .collect()
    } else {
        Vec::new()
    };
    let mut policies = Vec::new();
    for path in &a.policy {
        let mut p = eval_policy(path)?;
        // Two files of one name (in different folders) get distinct rows.
        let base = p.name.clone();
        let mut k = 2;
        while policies
            .iter()
            .any(|q: &evaluation::EvalPolicy| q.name == p.name)
        {
            p.name = format!("{base}-{k}");
            k += 1;
        }
        policies.push(p);
    }
    let masks = if planners.is_empty() {
        Vec::new()
    } else {
        masks
    };
    let cfg = EvalConfig {
        planners,
        masks,
        policies,
        rl,
        rl_settings: evaluation::RlSettings {
            steps: train_steps,
            seconds: a.train_seconds,
            deploy_tries: a.deploy_tries,
            lookahead: a.lookahead,
            completion_bonus: completion_bonus(
                a.completion_bonus,
                crate::train::NetworkKind::Paper,
            )?,
        },
        time_limit,
        jobs,
        seed: a.seed,
        iterations: io::at_least_one(a.iterations as usize, "--iterations")? as u32,
        step_seconds,
        max_steps,
        library,
        inventory,
        robot: io::robot(a.robot.as_deref())?,
    };
    let total = cfg.row_count() * sets.iter().map(|s| s.shapes.len()).sum::<usize>();
    let bar = indicatif::ProgressBar::new(total as u64);
    if !std::io::stderr().is_terminal() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} shapes {elapsed} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let shown = |r: &evaluation::ShapeResult| {
        bar.set_message(format!("{}/{} {}+{}", r.set, r.shape, r.planner, r.mask));
        bar.inc(1);
    };
    let results = match &a.database {
        None => evaluation::evaluate(&sets, &cfg, &shown),
        Some(url) => {
            database_url(url, "--database")?;
            crate::server::eval_queue::evaluate_queued(&sets, &cfg, url, &shown)
                .map_err(|e| InputError(format!("eval --database: {e}")))?
        }
    };
    bar.finish_and_clear();
    let md = evaluation::write_outputs(&a.out, &sets, &cfg, &results)?;
    write!(out, "{md}")?;
    Ok(0)
}
