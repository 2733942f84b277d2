//! `brickplan check`: a plan replayed under the mask, step by step.

use super::*;

#[derive(Debug, Args)]
pub(super) struct CheckArgs {
    /// The target shape.
    pub(super) shape: PathBuf,
    /// The plan to check.
    pub(super) plan: PathBuf,
    #[command(flatten)]
    pub(super) common: Common,
    /// Print the report as JSON.
    #[arg(long)]
    pub(super) json: bool,
}

pub(super) fn check(a: CheckArgs, out: &mut dyn Write) -> Result<i32, VerbError> {
    let state = start_state(&a.shape, &a.common)?;
    let plan = io::plan(&a.plan, &state.library)?;
    let doc = ops::check(state, &plan, a.common.mask);
    let valid = doc.valid;
    if a.json {
        writeln!(out, "{}", io::json_text(&doc, true).trim_end())?;
    } else if let Some(fault) = &doc.fault {
        writeln!(out, "invalid: {}", fault.message)?;
    } else {
        let steps = doc.steps.len();
        write!(out, "valid: {steps} steps pass the {} mask", a.common.mask)?;
        let worst = doc
            .steps
            .iter()
            .filter_map(|s| s.max_score)
            .reduce(f64::max);
        if let Some(worst) = worst {
            write!(out, " (weakest brick at any step scores {worst:.4})")?;
        }
        writeln!(out)?;
    }
    Ok(if valid { 0 } else { 1 })
}
