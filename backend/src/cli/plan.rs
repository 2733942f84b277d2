//! `brickplan plan`: a plan for a shape, or why there is none and which limit to raise.

use super::*;

#[derive(Debug, Args)]
pub(super) struct PlanArgs {
    /// The target shape (`{"name", "size", "voxels"}` or a StableLego task graph).
    pub(super) shape: PathBuf,
    /// Write the plan here instead of stdout.
    #[arg(short, long, value_name = "PLAN.json")]
    pub(super) output: Option<PathBuf>,
    #[command(flatten)]
    pub(super) common: Common,
    /// Seed for the planner's tie-breaking.
    #[arg(long, default_value_t = 0)]
    pub(super) seed: u64,
    /// Give up after this many seconds.
    #[arg(long, default_value_t = 60.0, value_name = "SECONDS")]
    pub(super) time_limit: f64,
    /// Planner: `search` (training-free), `mcts` (the paper's baseline) or
    /// `policy` (a trained policy, `--policy`).
    #[arg(long, default_value = "search", value_parser = ["search", "mcts", "policy"])]
    pub(super) planner: String,
    /// The policy file for `--planner policy` (written by `brickplan train`).
    #[arg(long, value_name = "POLICY.json")]
    pub(super) policy: Option<PathBuf>,
    /// MCTS rollouts per decision.
    #[arg(long, default_value_t = DEFAULT_ITERATIONS)]
    pub(super) iterations: u32,
}

pub(super) fn plan(
    a: PlanArgs,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<i32, VerbError> {
    let limit = io::time_limit(a.time_limit)?;
    let state = start_state(&a.shape, &a.common)?;
    let bar = std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new_spinner();
        b.set_message("planning");
        b
    });
    let mut clock = Clock::new(limit, bar);
    let result = if a.planner == "policy" {
        let path = a.policy.as_deref().ok_or_else(|| {
            InputError("--planner policy needs --policy POLICY.json (from brickplan train)".into())
        })?;
        let (net, meta) = io::policy_file(path)?;
        let mut planner =
            ops::policy_planner(net, &meta, &state.target, &state.library, a.common.mask)
                .map_err(|e| InputError(format!("{}: {e}", path.display())))?;
        ops::plan_with(
            state,
            &mut planner,
            "policy",
            a.common.mask,
            a.seed,
            &mut clock,
        )
    } else {
        let settings = ops::PlanSettings {
            mask: a.common.mask,
            planner: parse_planner(&a.planner).map_err(InputError)?,
            seed: a.seed,
            iterations: io::at_least_one(a.iterations as usize, "--iterations")? as u32,
        };
        ops::plan(state, settings, &mut clock)
    };
    let doc = match result {
        Ok(doc) => {
            if let Some(b) = clock.bar() {
                b.finish_and_clear();
            }
            doc
        }
        Err(no) => {
            if let Some(b) = clock.bar() {
                b.set_message("explaining");
            }
            let why = why_no_plan(
                &no.start,
                &no.error,
                a.common.mask,
                &explaining(&Analyzer::new()),
            );
            if let Some(b) = clock.bar() {
                b.finish_and_clear();
            }
            writeln!(err, "brickplan: no plan for {}: {why}", a.shape.display())?;
            for hit in limits_hit(&no.start, &no.error) {
                writeln!(err, "brickplan: {hit}: {}", raise_hint(&hit))?;
            }
            return Ok(1);
        }
    };
    let text = io::json_text(&doc, true);
    match &a.output {
        Some(path) => io::write(path, &text)?,
        None => out.write_all(text.as_bytes())?,
    }
    Ok(0)
}

/// How to raise a limit from the command line.
pub(super) fn raise_hint(hit: &LimitHit) -> String {
    match hit {
        LimitHit::Steps {
            needed: Some(n), ..
        } => format!("raise it with --max-steps {n} or more"),
        LimitHit::Steps { .. } => "raise it with --max-steps".into(),
        LimitHit::Inventory { .. } => {
            "raise the counts with --inventory INV.json, or use --inventory unlimited".into()
        }
    }
}
