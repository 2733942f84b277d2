//! `brickplan export`: a plan as LDraw, a BrickLink wanted list or a bill of materials.

use super::*;
use brickplan_shared::format::export::ExportFormat;
use clap::builder::TypedValueParser as _;

#[derive(Debug, Args)]
pub(super) struct ExportArgs {
    /// The plan.
    pub(super) plan: PathBuf,
    /// `ldraw` (.ldr with one step per brick), `bricklink` (wanted-list XML) or `csv`.
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(ExportFormat::NAMES)
        .try_map(|s| s.parse::<ExportFormat>()))]
    pub(super) format: ExportFormat,
    /// LDraw: one `0 STEP` per instruction step of `MIN..MAX` bricks (as
    /// `instructions` groups them) instead of one per brick.
    #[arg(long, value_parser = brickplan_shared::instructions::StepSize::parse)]
    pub(super) bricks_per_step: Option<brickplan_shared::instructions::StepSize>,
    /// Write here instead of stdout.
    #[arg(short, long, value_name = "FILE")]
    pub(super) output: Option<PathBuf>,
    /// Brick library (brickplan's or StableLego's form).
    #[arg(long, value_name = "LIB.json")]
    pub(super) library: Option<PathBuf>,
}

pub(super) fn export(a: ExportArgs, out: &mut dyn Write) -> Result<i32, VerbError> {
    let (library, _) = io::library(a.library.as_deref())?;
    let text = match a.bricks_per_step {
        Some(size) => {
            if a.format != ExportFormat::Ldraw {
                return Err(InputError(format!(
                    "--bricks-per-step: only with --format {}",
                    ExportFormat::Ldraw
                ))
                .into());
            }
            let doc = io::read_json(&a.plan)?;
            ops::ldraw_instruction_steps(&doc, &library, None, size, None)
                .map_err(|e| InputError(format!("{}: {e}", a.plan.display())))?
        }
        None => {
            let plan = io::plan(&a.plan, &library)?;
            a.format.write(&plan, &library)
        }
    };
    match &a.output {
        Some(path) => io::write(path, &text)?,
        None => out.write_all(text.as_bytes())?,
    }
    Ok(0)
}
