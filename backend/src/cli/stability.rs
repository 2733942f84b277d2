//! `brickplan stability`: StableLego's force model on a structure.

use super::*;

#[derive(Debug, Args)]
pub(super) struct StabilityArgs {
    /// The structure (a plan document; order does not matter).
    pub(super) structure: PathBuf,
    /// Brick library (brickplan's or StableLego's form).
    #[arg(long, value_name = "LIB.json")]
    pub(super) library: Option<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    pub(super) json: bool,
}

pub(super) fn stability(a: StabilityArgs, out: &mut dyn Write) -> Result<i32, VerbError> {
    let (library, _) = io::library(a.library.as_deref())?;
    let plan = io::plan(&a.structure, &library)?;
    let doc = ops::stability(&plan, &library)
        .map_err(|e| InputError(format!("{}: {e}", a.structure.display())))?;
    if a.json {
        writeln!(out, "{}", io::json_text(&doc, true).trim_end())?;
        return Ok(0);
    }
    for (i, s) in doc.scores.iter().enumerate() {
        let why = doc.failures[i]
            .as_deref()
            .map(|f| format!("  {f}"))
            .unwrap_or_default();
        writeln!(
            out,
            "brick {i:>3} ({}): {s:.6}{why}",
            library.kind(plan.steps[i].kind).name,
        )?;
    }
    let verdict = if doc.stable { "stable" } else { "unstable" };
    let solve_ms = doc.solve_ms;
    match doc.weakest {
        Some(b) => writeln!(
            out,
            "{verdict}: weakest brick {b} scores {:.6} ({solve_ms:.2} ms)",
            doc.max_score
        )?,
        None => writeln!(out, "{verdict}")?,
    }
    Ok(0)
}
