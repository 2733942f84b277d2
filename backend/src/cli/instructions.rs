//! `brickplan instructions`: the booklet of a plan.

use super::*;

#[derive(Debug, Args)]
pub(super) struct InstructionsArgs {
    /// The plan (any plan document brickplan writes; checked with the mask
    /// and inventory it records).
    pub(super) plan: PathBuf,
    /// `html`: one self-contained file (pictures inline, print CSS); `pdf`:
    /// the same pages as a PDF (vector pictures).
    #[arg(long, default_value = "html", value_parser = clap::builder::PossibleValuesParser::new(ops::INSTRUCTION_FORMATS))]
    pub(super) format: String,
    /// Write the booklet here.
    #[arg(short, long, value_name = "FILE")]
    pub(super) output: PathBuf,
    /// Bricks per step, `MIN..MAX` or `N` (1 to 7; 1..3 for young builders).
    #[arg(long, default_value = "1..7", value_parser = brickplan_shared::instructions::StepSize::parse)]
    pub(super) bricks_per_step: brickplan_shared::instructions::StepSize,
    /// Paper size: `a4` or `letter`.
    #[arg(long, default_value = "a4", value_parser = brickplan_shared::instructions::booklet::Paper::parse)]
    pub(super) page: brickplan_shared::instructions::booklet::Paper,
    /// The colours bricks are drawn in: `kind` (each kind's display colour,
    /// as the web app shows it) or `lego` (the catalogue colour the parts
    /// list names).
    #[arg(long, default_value = "kind", value_parser = brickplan_shared::instructions::picture::Palette::parse)]
    pub(super) colours: brickplan_shared::instructions::picture::Palette,
    /// Brick library (brickplan's or StableLego's form).
    #[arg(long, value_name = "LIB.json")]
    pub(super) library: Option<PathBuf>,
    /// Seconds the grouping of bricks into steps may take (each step's
    /// every order is checked); once spent, every brick left is a step of
    /// its own, checked by the mask's cheap rules only (no stability
    /// analysis; the cover says from which brick). Default: no limit.
    #[arg(long, value_name = "SECONDS")]
    pub(super) time_limit: Option<f64>,
}

pub(super) fn instructions(a: InstructionsArgs, out: &mut dyn Write) -> Result<i32, VerbError> {
    let (library, _) = io::library(a.library.as_deref())?;
    let time_limit = a.time_limit.map(io::time_limit).transpose()?;
    let doc = io::read_json(&a.plan)?;
    let options = ops::BookletOptions {
        format: a.format.clone(),
        size: a.bricks_per_step,
        paper: a.page,
        palette: a.colours,
        time_limit,
    };
    let made = ops::instructions(&doc, &library, None, &options)
        .map_err(|e| InputError(format!("{}: {e}", a.plan.display())))?;
    io::write_bytes(&a.output, &made.bytes)?;
    writeln!(
        out,
        "{} steps written to {}",
        made.steps,
        a.output.display()
    )?;
    if let Some(i) = made.cut_at {
        writeln!(
            out,
            "the time limit ran out while grouping: from brick {} on, one brick a step, not analysed (--time-limit raises it)",
            i + 1
        )?;
    }
    Ok(0)
}
