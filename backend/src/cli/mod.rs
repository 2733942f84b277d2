//! The verbs of the `brickplan` tool, a file each (its flags and what it
//! does); here the command line, the flags several verbs share (`Common`)
//! and their readers. Each verb is thin: parse, call the shared crate,
//! print. [`run`] returns the exit code instead of exiting, so tests can
//! drive it in-process.

use std::ffi::OsString;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::{BuildState, DEFAULT_MAX_STEPS};
use brickplan_shared::grid::{Dims, MAX_SIDE};
use brickplan_shared::learn::network::Policy;
use brickplan_shared::mask::Mask;
use brickplan_shared::plan::explain::{limits_hit, why_no_plan, LimitHit};
use brickplan_shared::plan::mcts::DEFAULT_ITERATIONS;
use brickplan_shared::plan::PlannerKind;
use brickplan_shared::stability::Analyzer;
use clap::{Args, Parser, Subcommand};

use crate::budget::{explaining, Clock};
use crate::eval::{self as evaluation, EvalConfig};
use crate::io::{self, InputError};
use crate::ops;

mod audit;
mod check;
mod eval;
mod export;
mod generate;
mod import;
mod instructions;
mod plan;
mod serve;
mod stability;
mod train;

use self::audit::{audit, AuditArgs};
use self::check::{check, CheckArgs};
use self::eval::{eval, EvalArgs};
use self::export::{export, ExportArgs};
use self::generate::{generate, GenerateArgs};
use self::import::{import, ImportArgs};
use self::instructions::{instructions, InstructionsArgs};
use self::plan::{plan, PlanArgs};
use self::serve::{serve, worker, ServeArgs, WorkerArgs};
use self::stability::{stability, StabilityArgs};
use self::train::{train, TrainArgs};

/// Plans physically executable LEGO assembly sequences.
#[derive(Debug, Parser)]
#[command(name = "brickplan", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Plan an assembly sequence for a shape.
    Plan(PlanArgs),
    /// Replay a plan and check every step against the mask.
    Check(CheckArgs),
    /// Analyse the stability of a structure (StableLego's force model).
    Stability(StabilityArgs),
    /// Generate random buildable shapes with witness plans (self-supervised).
    Generate(GenerateArgs),
    /// Plan and check every shape of benchmark sets; write the success table.
    Eval(EvalArgs),
    /// Serve the REST API and the web app.
    Serve(ServeArgs),
    /// Run jobs from the shared PostgreSQL queue (plan and training jobs any
    /// `serve --database` accepted); start one or more per machine.
    Worker(WorkerArgs),
    /// Export a plan: LDraw build steps, BrickLink wanted list, or CSV bill of materials.
    Export(ExportArgs),
    /// Building instructions from a plan: steps of a few bricks, each checked
    /// in any order a person may place them, with pictures (a booklet).
    Instructions(InstructionsArgs),
    /// Import an LDraw model (.ldr, .mpd: the shape and the author's order),
    /// a MagicaVoxel .vox model or a StableLego task graph as a shape.
    Import(ImportArgs),
    /// Replay an LDraw model's own build order with the mask: every step
    /// that fails, and an order that passes, as close to the author's as the
    /// search keeps it. Exit 0 when the author's order is valid, 1 otherwise.
    Audit(AuditArgs),
    /// Train a policy with PPO and the action mask on a shape or a set of shapes.
    Train(TrainArgs),
}

#[derive(Debug, Args)]
pub(super) struct Common {
    /// Brick library (brickplan's or StableLego's form); the standard eight kinds by default.
    #[arg(long, value_name = "LIB.json")]
    pub(super) library: Option<PathBuf>,
    /// Inventory: a file `{"<id>": count}`, `paper` (the paper's counts) or
    /// `unlimited`. Default: the paper's counts for a shape at the paper's
    /// scale (the paper's bricks and 60 steps could cover it), else unlimited.
    #[arg(long, value_name = "INV.json|paper|unlimited")]
    pub(super) inventory: Option<PathBuf>,
    /// Mask every step must pass: intuitive, operable, heuristic, full, or robot (full and U).
    #[arg(long, default_value = "full", value_parser = parse_mask)]
    pub(super) mask: Mask,
    /// Step limit. Default: the paper's 60 for a shape at the paper's scale,
    /// else one step per voxel.
    #[arg(long)]
    pub(super) max_steps: Option<usize>,
    /// Robot model for the `robot` mask (press weight, grasp sides, tool volumes).
    #[arg(long, value_name = "ROBOT.json")]
    pub(super) robot: Option<PathBuf>,
}

pub(super) fn parse_mask(s: &str) -> Result<Mask, String> {
    s.parse()
}

pub(super) fn parse_planner(s: &str) -> Result<PlannerKind, String> {
    s.parse()
}

pub(super) fn parse_size(s: &str) -> Result<[u32; 3], String> {
    let parts: Vec<&str> = s.split(',').collect();
    let bad = || format!("expected X,Y,Z with each side in 1..={MAX_SIDE}, got {s:?}");
    if parts.len() != 3 {
        return Err(bad());
    }
    let mut out = [0u32; 3];
    for (o, p) in out.iter_mut().zip(parts) {
        *o = p.trim().parse().map_err(|_| bad())?;
        if *o == 0 || *o > MAX_SIDE {
            return Err(bad());
        }
    }
    Ok(out)
}

/// Runs the tool on `args` (program name first); returns the exit code.
pub fn run(args: Vec<OsString>, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) if !e.use_stderr() => {
            // --help and --version.
            let _ = write!(out, "{}", e.render());
            return 0;
        }
        Err(e) => {
            // Usage errors: one line, like every other bad input.
            let text = e.render().to_string();
            let first = text.lines().next().unwrap_or("invalid arguments");
            let _ = writeln!(err, "brickplan: {}", first.trim_start_matches("error: "));
            return 2;
        }
    };
    let result = match cli.command {
        Command::Plan(a) => plan(a, out, err),
        Command::Check(a) => check(a, out),
        Command::Stability(a) => stability(a, out),
        Command::Generate(a) => generate(a, out),
        Command::Eval(a) => eval(a, out),
        Command::Serve(a) => serve(a),
        Command::Worker(a) => worker(a),
        Command::Export(a) => export(a, out),
        Command::Instructions(a) => instructions(a, out),
        Command::Import(a) => import(a, out),
        Command::Audit(a) => audit(a, out),
        Command::Train(a) => train(a, out, err),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            let _ = writeln!(err, "brickplan: {e}");
            2
        }
    }
}

/// Errors of a verb: bad input (exit 2) or a failure to write output.
#[derive(Debug, thiserror::Error)]
pub(super) enum VerbError {
    #[error(transparent)]
    Input(#[from] InputError),
    #[error("cannot write output: {0}")]
    Io(#[from] std::io::Error),
}

pub(super) fn start_state(shape: &Path, c: &Common) -> Result<BuildState, InputError> {
    let (library, lib_inv) = io::library(c.library.as_deref())?;
    let inventory = io::inventory(c.inventory.as_deref(), &library, lib_inv)?;
    let target = io::shape(shape, &library)?;
    let robot = io::robot(c.robot.as_deref())?;
    let max_steps = c
        .max_steps
        .map(|n| io::at_least_one(n, "--max-steps"))
        .transpose()?;
    let mut state = BuildState::with_limits(library, target, inventory, max_steps);
    state.robot = robot;
    Ok(state)
}

/// Reads an LDraw model named on the command line: any import error is
/// bad input, every unsupported line listed.
fn read_model(
    path: &Path,
    library: &Library,
    skip_unsupported: bool,
    name: Option<&str>,
) -> Result<brickplan_shared::format::ldraw::Model, InputError> {
    let text = io::ldraw_text(path)?;
    ops::import_ldraw(&text, library, skip_unsupported, name).map_err(|e| {
        let hint = if matches!(
            e,
            brickplan_shared::format::ldraw::ImportError::Unsupported(_)
        ) {
            " (--skip-unsupported imports the rest)"
        } else {
            ""
        };
        InputError(format!("{}: {e}{hint}", path.display()))
    })
}

/// Says what an import left out.
fn report_dropped(
    out: &mut dyn Write,
    dropped: &[brickplan_shared::format::ldraw::Unsupported],
) -> std::io::Result<()> {
    if !dropped.is_empty() {
        writeln!(out, "left out {} unsupported lines:", dropped.len())?;
        for u in dropped {
            writeln!(out, "  {u}")?;
        }
    }
    Ok(())
}

/// `--completion-bonus`, checked (0..=100), or the network's default.
fn completion_bonus(
    given: Option<f32>,
    network: crate::train::NetworkKind,
) -> Result<f32, InputError> {
    match given {
        Some(b) if !b.is_finite() || !(0.0..=100.0).contains(&b) => {
            Err(InputError("--completion-bonus: expected 0..=100".into()))
        }
        Some(b) => Ok(b),
        None => Ok(network.default_completion_bonus()),
    }
}

/// A PostgreSQL URL, or a clear error.
fn database_url(url: &str, flag: &str) -> Result<(), InputError> {
    if url.starts_with("postgres://") || url.starts_with("postgresql://") {
        Ok(())
    } else {
        Err(InputError(format!(
            "{flag}: {:?} is not a PostgreSQL URL (postgres://user:password@host:port/name); without it the server keeps its SQLite file under --data",
            crate::server::redacted(url)
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn training_takes_the_one_default_of_steps() {
        let cli = Cli::try_parse_from(["brickplan", "train", "s.json", "-o", "p.json"]).unwrap();
        let Command::Train(a) = cli.command else {
            panic!("a train command");
        };
        assert_eq!(a.steps, brickplan_shared::limits::TRAIN_STEPS_DEFAULT);
        let cli = Cli::try_parse_from(["brickplan", "eval", "sets", "--out", "o"]).unwrap();
        let Command::Eval(a) = cli.command else {
            panic!("an eval command");
        };
        assert_eq!(a.train_steps, brickplan_shared::limits::TRAIN_STEPS_DEFAULT);
    }
}
