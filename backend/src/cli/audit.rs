//! `brickplan audit`: an LDraw model's own order under the mask, and an order that passes.

use super::*;

#[derive(Debug, Args)]
pub(super) struct AuditArgs {
    /// The LDraw model (`.ldr`, `.mpd`).
    pub(super) model: PathBuf,
    /// The mask to replay it with: intuitive, operable, heuristic, full or robot.
    #[arg(long, default_value = "full", value_parser = parse_mask)]
    pub(super) mask: Mask,
    /// Write the proposed order as a plan.
    #[arg(short, long, value_name = "PLAN.json")]
    pub(super) output: Option<PathBuf>,
    /// Write the model with its bricks and steps in the proposed order
    /// (flattened, in the author's coordinates).
    #[arg(long, value_name = "FIXED.ldr")]
    pub(super) ldraw_out: Option<PathBuf>,
    /// Seconds the audit may take: the replay and the search for a proposal.
    #[arg(long, default_value_t = 10.0)]
    pub(super) time_limit: f64,
    /// Import the supported bricks and audit those, listing what was left out.
    #[arg(long)]
    pub(super) skip_unsupported: bool,
    /// Print the report as JSON.
    #[arg(long)]
    pub(super) json: bool,
}

pub(super) fn audit(a: AuditArgs, out: &mut dyn Write) -> Result<i32, VerbError> {
    let library = Library::standard();
    let limit = io::time_limit(a.time_limit)?;
    let m = read_model(&a.model, &library, a.skip_unsupported, None)?;
    let mut clock = Clock::new(limit, None);
    let (doc, audit) = ops::audit_model(&m, &library, a.mask, &mut clock);
    if let (Some(path), Some(p)) = (&a.output, &doc.proposal) {
        io::write(path, &io::json_text(&p.plan, true))?;
    }
    if let (Some(path), Some(Ok(p))) = (&a.ldraw_out, &audit.proposal) {
        let text = brickplan_shared::audit::proposal_ldraw(&m, &library, p);
        io::write(path, &text)?;
    }
    if a.json {
        writeln!(out, "{}", io::json_text(&doc, true).trim_end())?;
        return Ok(if doc.valid { 0 } else { 1 });
    }
    report_dropped(out, &m.dropped)?;
    if doc.valid {
        writeln!(
            out,
            "valid: the author's order of {} bricks in {} steps passes the {} mask",
            doc.bricks, doc.steps, doc.mask
        )?;
        return Ok(0);
    }
    if doc.replayed < doc.bricks {
        writeln!(
            out,
            "incomplete: the time limit ran out after replaying {} of the {} bricks; {} of them fail the {} mask",
            doc.replayed,
            doc.bricks,
            doc.faults.len(),
            doc.mask
        )?;
    } else {
        writeln!(
            out,
            "invalid: {} of the {} bricks fail the {} mask in the author's order:",
            doc.faults.len(),
            doc.bricks,
            doc.mask
        )?;
    }
    const SHOWN: usize = 20;
    // The failures of their own first; steps where only an earlier
    // failure persists are counted.
    let (own, persisting): (Vec<_>, Vec<_>) = doc.faults.iter().partition(|f| f.follows.is_none());
    for f in own.iter().take(SHOWN) {
        writeln!(out, "  {}", f.message)?;
    }
    if own.len() > SHOWN {
        writeln!(out, "  and {} more (--json lists all)", own.len() - SHOWN)?;
    }
    if !persisting.is_empty() {
        writeln!(
            out,
            "  and {} more steps where a brick that failed before still fails (--json lists them)",
            persisting.len()
        )?;
    }
    match (&doc.proposal, &doc.no_proposal) {
        (Some(p), _) => {
            let steps: Vec<String> = p
                .changed_steps
                .iter()
                .map(|s| (s + 1).to_string())
                .collect();
            writeln!(
                out,
                "proposed order: {} of {} bricks moved (steps {} changed); it passes the {} mask",
                p.moved.len(),
                doc.bricks,
                steps.join(", "),
                doc.mask
            )?;
            for mv in p.moved.iter().take(SHOWN) {
                writeln!(
                    out,
                    "  brick {} (line {}) goes {}",
                    mv.brick + 1,
                    mv.line,
                    match mv.to {
                        0 => "first".to_string(),
                        to => format!("after brick {}", p.order[to - 1] + 1),
                    }
                )?;
            }
            if p.moved.len() > SHOWN {
                writeln!(out, "  and {} more", p.moved.len() - SHOWN)?;
            }
            for (flag, path) in [("plan", &a.output), ("model", &a.ldraw_out)] {
                if let Some(path) = path {
                    writeln!(out, "{flag} written to {}", path.display())?;
                }
            }
        }
        (None, Some(why)) => writeln!(out, "no order proposed: {why}")?,
        (None, None) => {}
    }
    Ok(1)
}
