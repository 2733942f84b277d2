//! The verbs of the `brickplan` tool. Each is thin: parse, call the shared
//! crate, print. [`run`] returns the exit code instead of exiting, so tests can
//! drive it in-process.

use std::ffi::OsString;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::{BuildState, DEFAULT_MAX_STEPS};
use brickplan_shared::grid::{Dims, MAX_SIDE};
use brickplan_shared::learn::network::Policy;
use brickplan_shared::limits;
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
struct TrainArgs {
    /// The target shape, or a set folder of shapes (each episode on one drawn
    /// at random; the generalist, or the paper network on shapes of one size).
    shape: PathBuf,
    /// Write the policy here.
    #[arg(short, long, value_name = "POLICY.json")]
    output: PathBuf,
    /// Mask filtering the policy: intuitive, operable, heuristic, full, robot, or
    /// `none` (vanilla RL: a step the full mask rejects ends the episode with a penalty).
    #[arg(long, default_value = "full")]
    mask: String,
    /// Environment steps at most.
    #[arg(long, default_value_t = brickplan_shared::limits::TRAIN_STEPS_DEFAULT)]
    steps: u64,
    /// Seed of the initial weights and the sampling.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The network: `paper` (the paper's convolutional network over the
    /// workspace: one shape's size) or `generalist` (scores each candidate
    /// from its features: any shape).
    #[arg(long, default_value = crate::train::NetworkKind::NAMES[0], value_parser = crate::train::NetworkKind::NAMES)]
    network: String,
    /// Environments stepped in parallel (in lockstep on one thread per core).
    #[arg(long, default_value_t = 16)]
    envs: usize,
    /// Before PPO, imitate the search planner's plans of the shapes (under
    /// the same mask) for this many epochs (beyond the paper; 0: none).
    #[arg(long, default_value_t = 0, value_name = "EPOCHS")]
    warm_start: usize,
    /// PPO's entropy bonus coefficient (default: the paper's 0.1 for the paper
    /// network, 0.01 for the generalist).
    #[arg(long)]
    entropy: Option<f32>,
    /// Adam's learning rate (the paper's 3e-4 by default).
    #[arg(long)]
    lr: Option<f32>,
    /// Keep training after deployment first builds the shape.
    #[arg(long)]
    no_early_stop: bool,
    /// Train and deploy with the dead-end lookahead (beyond the paper's
    /// mask, which judges each step alone): every action after which some
    /// voxel can no longer be filled, or a region's last brick pressed, is
    /// masked out too. Recorded in the policy file, so `plan --planner
    /// policy` and `eval --policy` deploy with it.
    #[arg(long)]
    lookahead: bool,
    /// Extra reward for the step that completes a shape (default 0 for the
    /// paper network, as in the paper; 1 for the generalist, so that avoiding
    /// a dead end one brick before the end is worth learning).
    #[arg(long, value_name = "REWARD")]
    completion_bonus: Option<f32>,
    /// Run S on every candidate before the policy chooses (the paper's mask,
    /// an LP per candidate), instead of on the drawn action only.
    #[arg(long)]
    exact_mask: bool,
    /// Write the reward curve (one row per update) here.
    #[arg(long, value_name = "CURVE.csv")]
    curve: Option<PathBuf>,
    /// Brick library (brickplan's or StableLego's form).
    #[arg(long, value_name = "LIB.json")]
    library: Option<PathBuf>,
    /// Inventory `{"<id>": count}`; the paper's counts by default.
    #[arg(long, value_name = "INV.json")]
    inventory: Option<PathBuf>,
    /// Step limit of an episode.
    #[arg(long, default_value_t = DEFAULT_MAX_STEPS)]
    max_steps: usize,
}

#[derive(Debug, Args)]
struct ExportArgs {
    /// The plan.
    plan: PathBuf,
    /// `ldraw` (.ldr with one step per brick), `bricklink` (wanted-list XML) or `csv`.
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(ops::EXPORT_FORMATS))]
    format: String,
    /// LDraw: one `0 STEP` per instruction step of `MIN..MAX` bricks (as
    /// `instructions` groups them) instead of one per brick.
    #[arg(long, value_parser = brickplan_shared::instructions::StepSize::parse)]
    bricks_per_step: Option<brickplan_shared::instructions::StepSize>,
    /// Write here instead of stdout.
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
    /// Brick library (brickplan's or StableLego's form).
    #[arg(long, value_name = "LIB.json")]
    library: Option<PathBuf>,
}

#[derive(Debug, Args)]
struct InstructionsArgs {
    /// The plan (any plan document brickplan writes; checked with the mask
    /// and inventory it records).
    plan: PathBuf,
    /// `html`: one self-contained file (pictures inline, print CSS); `pdf`:
    /// the same pages as a PDF (vector pictures).
    #[arg(long, default_value = "html", value_parser = clap::builder::PossibleValuesParser::new(ops::INSTRUCTION_FORMATS))]
    format: String,
    /// Write the booklet here.
    #[arg(short, long, value_name = "FILE")]
    output: PathBuf,
    /// Bricks per step, `MIN..MAX` or `N` (1 to 7; 1..3 for young builders).
    #[arg(long, default_value = "1..7", value_parser = brickplan_shared::instructions::StepSize::parse)]
    bricks_per_step: brickplan_shared::instructions::StepSize,
    /// Paper size: `a4` or `letter`.
    #[arg(long, default_value = "a4", value_parser = brickplan_shared::instructions::booklet::Paper::parse)]
    page: brickplan_shared::instructions::booklet::Paper,
    /// The colours bricks are drawn in: `kind` (each kind's display colour,
    /// as the web app shows it) or `lego` (the catalogue colour the parts
    /// list names).
    #[arg(long, default_value = "kind", value_parser = brickplan_shared::instructions::picture::Palette::parse)]
    colours: brickplan_shared::instructions::picture::Palette,
    /// Brick library (brickplan's or StableLego's form).
    #[arg(long, value_name = "LIB.json")]
    library: Option<PathBuf>,
    /// Seconds the grouping of bricks into steps may take (each step's
    /// every order is checked); once spent, every brick left is a step of
    /// its own, checked by the mask's cheap rules only (no stability
    /// analysis; the cover says from which brick). Default: no limit.
    #[arg(long, value_name = "SECONDS")]
    time_limit: Option<f64>,
}

#[derive(Debug, Args)]
struct ImportArgs {
    /// An LDraw model (`.ldr`, `.mpd`), a MagicaVoxel `.vox` file or a
    /// StableLego task graph (`.json`).
    model: PathBuf,
    /// The shape file to write.
    #[arg(short, long, value_name = "SHAPE.json")]
    output: PathBuf,
    /// The shape's name (default: an LDraw model's own, else the file's stem).
    #[arg(long)]
    name: Option<String>,
    /// LDraw: also write the author's order as a plan (its colours kept).
    #[arg(long, value_name = "PLAN.json")]
    plan_out: Option<PathBuf>,
    /// LDraw: import the supported bricks and list what was left out,
    /// rather than fail listing every unsupported line.
    #[arg(long)]
    skip_unsupported: bool,
}

#[derive(Debug, Args)]
struct AuditArgs {
    /// The LDraw model (`.ldr`, `.mpd`).
    model: PathBuf,
    /// The mask to replay it with: intuitive, operable, heuristic, full or robot.
    #[arg(long, default_value = "full", value_parser = parse_mask)]
    mask: Mask,
    /// Write the proposed order as a plan.
    #[arg(short, long, value_name = "PLAN.json")]
    output: Option<PathBuf>,
    /// Write the model with its bricks and steps in the proposed order
    /// (flattened, in the author's coordinates).
    #[arg(long, value_name = "FIXED.ldr")]
    ldraw_out: Option<PathBuf>,
    /// Seconds the audit may take: the replay and the search for a proposal.
    #[arg(long, default_value_t = 10.0)]
    time_limit: f64,
    /// Import the supported bricks and audit those, listing what was left out.
    #[arg(long)]
    skip_unsupported: bool,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct ServeArgs {
    /// Address to listen on (port 0 picks a free port).
    #[arg(long, default_value = "127.0.0.1:8080")]
    addr: std::net::SocketAddr,
    /// Data folder (the SQLite database; created).
    #[arg(long, default_value = "brickplan-data", value_name = "DIR")]
    data: PathBuf,
    /// A PostgreSQL database (`postgres://user:password@host:port/name`)
    /// shared by any number of servers, in place of the SQLite file under
    /// `--data`; jobs then run on `brickplan worker`s.
    #[arg(long, env = "BRICKPLAN_DATABASE", value_name = "URL")]
    database: Option<String>,
    /// Folder of the web app bundle.
    #[arg(long, default_value = "frontend/dist", value_name = "DIR")]
    web: PathBuf,
    /// Concurrent solves (default: all cores).
    #[arg(long)]
    workers: Option<usize>,
    /// A host name the server answers to besides IP addresses and
    /// `localhost` (repeatable; `*` for any). Other `Host` headers get 403,
    /// which stops DNS rebinding.
    #[arg(long = "allow-host", value_name = "HOST")]
    allow_hosts: Vec<String>,
    /// Solves that may wait for a worker before requests get 503.
    #[arg(long, default_value_t = 128)]
    queue: usize,
}

#[derive(Debug, Args)]
struct WorkerArgs {
    /// The PostgreSQL database the servers use (`postgres://…`).
    #[arg(long, env = "BRICKPLAN_DATABASE", value_name = "URL")]
    database: String,
    /// Jobs run at once (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Seconds a job's lease lasts: a job whose worker stops renewing it
    /// (died, cut off) is taken by another worker after this long.
    #[arg(long, default_value_t = crate::server::work::LEASE.as_secs_f64(), value_name = "SECONDS")]
    lease_seconds: f64,
    /// The worker's name in the jobs it takes (default: host:pid).
    #[arg(long)]
    name: Option<String>,
}

#[derive(Debug, Args)]
struct Common {
    /// Brick library (brickplan's or StableLego's form); the standard eight kinds by default.
    #[arg(long, value_name = "LIB.json")]
    library: Option<PathBuf>,
    /// Inventory: a file `{"<id>": count}`, `paper` (the paper's counts) or
    /// `unlimited`. Default: the paper's counts for a shape at the paper's
    /// scale (the paper's bricks and 60 steps could cover it), else unlimited.
    #[arg(long, value_name = "INV.json|paper|unlimited")]
    inventory: Option<PathBuf>,
    /// Mask every step must pass: intuitive, operable, heuristic, full, or robot (full and U).
    #[arg(long, default_value = "full", value_parser = parse_mask)]
    mask: Mask,
    /// Step limit. Default: the paper's 60 for a shape at the paper's scale,
    /// else one step per voxel.
    #[arg(long)]
    max_steps: Option<usize>,
    /// Robot model for the `robot` mask (press weight, grasp sides, tool volumes).
    #[arg(long, value_name = "ROBOT.json")]
    robot: Option<PathBuf>,
}

#[derive(Debug, Args)]
struct PlanArgs {
    /// The target shape (`{"name", "size", "voxels"}` or a StableLego task graph).
    shape: PathBuf,
    /// Write the plan here instead of stdout.
    #[arg(short, long, value_name = "PLAN.json")]
    output: Option<PathBuf>,
    #[command(flatten)]
    common: Common,
    /// Seed for the planner's tie-breaking.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Give up after this many seconds.
    #[arg(long, default_value_t = 60.0, value_name = "SECONDS")]
    time_limit: f64,
    /// Planner: `search` (training-free), `mcts` (the paper's baseline) or
    /// `policy` (a trained policy, `--policy`).
    #[arg(long, default_value = "search", value_parser = ["search", "mcts", "policy"])]
    planner: String,
    /// The policy file for `--planner policy` (written by `brickplan train`).
    #[arg(long, value_name = "POLICY.json")]
    policy: Option<PathBuf>,
    /// MCTS rollouts per decision.
    #[arg(long, default_value_t = DEFAULT_ITERATIONS)]
    iterations: u32,
}

#[derive(Debug, Args)]
struct GenerateArgs {
    /// Number of shapes.
    #[arg(long)]
    count: usize,
    /// Largest number of bricks per shape (each shape draws its length in 1..=N).
    #[arg(long, default_value_t = 30)]
    max_steps: usize,
    /// Seed; shape i uses a stream derived from it.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Workspace to grow in, `X,Y,Z`.
    #[arg(long, default_value = "20,20,10", value_parser = parse_size)]
    size: [u32; 3],
    /// Name prefix of the shapes.
    #[arg(long, default_value = "gen")]
    prefix: String,
    /// Brick library (brickplan's or StableLego's form).
    #[arg(long, value_name = "LIB.json")]
    library: Option<PathBuf>,
    /// Inventory `{"<id>": count}`; the paper's counts by default.
    #[arg(long, value_name = "INV.json")]
    inventory: Option<PathBuf>,
    /// Output folder (created).
    #[arg(short, long, value_name = "DIR")]
    output: PathBuf,
}

#[derive(Debug, Args)]
struct EvalArgs {
    /// Set folders (each a folder of shape files).
    #[arg(required = true, value_name = "SET_DIR")]
    sets: Vec<PathBuf>,
    /// Planners, comma-separated: search, mcts, or rl (the paper's method:
    /// the paper network trained on each shape under each mask, then
    /// deployed) (default search, or none when `--policy` is given).
    #[arg(long, value_delimiter = ',', value_parser = parse_eval_planner)]
    planner: Vec<EvalPlanner>,
    /// `rl`: environment steps of training per shape at most (training also
    /// stops once the policy builds the shape).
    #[arg(long, default_value_t = brickplan_shared::limits::TRAIN_STEPS_DEFAULT)]
    train_steps: u64,
    /// `rl`: seconds of training per shape at most.
    #[arg(long, default_value_t = 120.0)]
    train_seconds: f64,
    /// `rl` and `--policy` rows: rollouts sampled from the policy when its
    /// most likely one fails (0: maximum likelihood only)
    #[arg(long, default_value_t = brickplan_shared::learn::rollout::DEPLOY_TRIES)]
    deploy_tries: u32,
    /// `rl` rows (training and deployment) and `--policy` rows (deployment):
    /// also mask out every action after which some voxel can no longer be
    /// filled, a voxel no brick can cover or a region whose last brick could
    /// not be pressed (the dead-end lookahead, beyond the paper's mask, which
    /// judges each step alone)
    #[arg(long, alias = "deploy-lookahead")]
    lookahead: bool,
    /// `rl`: extra reward for the step that completes the shape (default 0,
    /// the paper's reward).
    #[arg(long, value_name = "REWARD")]
    completion_bonus: Option<f32>,
    /// A trained generalist policy (from `brickplan train --network
    /// generalist`) as a row, deployed under the mask it was trained with;
    /// repeat for several.
    #[arg(long, value_name = "POLICY.json")]
    policy: Vec<PathBuf>,
    /// Masks, comma-separated (intuitive, operable, heuristic, full, robot), or
    /// `all` (the paper's four); with `--planner rl`, `none` too (vanilla RL,
    /// an rl row only).
    #[arg(long, default_value = "full")]
    mask: String,
    /// Seconds per shape and row. Default, per shape: 10 at the paper's scale
    /// (every shape of the paper's sets), else 60.
    #[arg(long, value_name = "SECONDS")]
    time_limit: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Spread the (row, shape) pairs over the workers of this PostgreSQL
    /// queue (`brickplan worker --database URL`) instead of this machine's
    /// threads; the report is the same (the times are the workers').
    #[arg(long, value_name = "URL")]
    database: Option<String>,
    /// Planner seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// MCTS rollouts per decision.
    #[arg(long, default_value_t = DEFAULT_ITERATIONS)]
    iterations: u32,
    /// MCTS: seconds per decision at most (the paper's regime is about 15;
    /// a decision ends at its `--iterations` or its seconds, whichever
    /// comes first). Without `--time-limit`, a shape's limit grows to this
    /// times its step limit.
    #[arg(long, value_name = "SECONDS")]
    step_seconds: Option<f64>,
    /// Step limit. Default, per shape: the paper's 60 at the paper's scale
    /// (every shape of the paper's sets), else one step per voxel.
    #[arg(long)]
    max_steps: Option<usize>,
    /// Brick library (brickplan's or StableLego's form).
    #[arg(long, value_name = "LIB.json")]
    library: Option<PathBuf>,
    /// Inventory: a file, `paper` or `unlimited`. Default, per shape: the
    /// paper's counts at the paper's scale, else unlimited.
    #[arg(long, value_name = "INV.json|paper|unlimited")]
    inventory: Option<PathBuf>,
    /// Robot model for the `robot` mask.
    #[arg(long, value_name = "ROBOT.json")]
    robot: Option<PathBuf>,
    /// Output folder for report.json, report.md and plans/.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

#[derive(Debug, Args)]
struct CheckArgs {
    /// The target shape.
    shape: PathBuf,
    /// The plan to check.
    plan: PathBuf,
    #[command(flatten)]
    common: Common,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct StabilityArgs {
    /// The structure (a plan document; order does not matter).
    structure: PathBuf,
    /// Brick library (brickplan's or StableLego's form).
    #[arg(long, value_name = "LIB.json")]
    library: Option<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

fn parse_mask(s: &str) -> Result<Mask, String> {
    s.parse()
}

fn parse_planner(s: &str) -> Result<PlannerKind, String> {
    s.parse()
}

/// A planner of `eval`: a planner of the shared crate, or per-shape RL.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum EvalPlanner {
    Plan(PlannerKind),
    Rl,
}

fn parse_eval_planner(s: &str) -> Result<EvalPlanner, String> {
    if s == evaluation::RL {
        return Ok(EvalPlanner::Rl);
    }
    s.parse()
        .map(EvalPlanner::Plan)
        .map_err(|e: String| format!("{e}, or rl"))
}

fn parse_size(s: &str) -> Result<[u32; 3], String> {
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
enum VerbError {
    #[error(transparent)]
    Input(#[from] InputError),
    #[error("cannot write output: {0}")]
    Io(#[from] std::io::Error),
}

fn start_state(shape: &Path, c: &Common) -> Result<BuildState, InputError> {
    let (library, lib_inv) = io::library(c.library.as_deref())?;
    let inventory = io::inventory(c.inventory.as_deref(), &library, lib_inv)?;
    let target = io::shape(shape, &library)?;
    let robot = io::robot(c.robot.as_deref())?;
    let max_steps = c
        .max_steps
        .map(|n| io::at_least_one(n, "--max-steps"))
        .transpose()?;
    let (inventory, max_steps) = limits::resolve(&target, &library, inventory, max_steps);
    let mut state = BuildState::new(library, target, inventory, max_steps);
    state.robot = robot;
    Ok(state)
}

fn plan(a: PlanArgs, out: &mut dyn Write, err: &mut dyn Write) -> Result<i32, VerbError> {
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
fn raise_hint(hit: &LimitHit) -> String {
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

fn train(a: TrainArgs, out: &mut dyn Write, err: &mut dyn Write) -> Result<i32, VerbError> {
    let mask = Mask::parse_or_vanilla(&a.mask).map_err(|e| InputError(format!("--mask: {e}")))?;
    let common = Common {
        library: a.library.clone(),
        inventory: a.inventory.clone(),
        mask: mask.unwrap_or(Mask::Full),
        max_steps: Some(a.max_steps),
        robot: None,
    };
    let (starts, name) = if a.shape.is_dir() {
        let (library, lib_inv) = io::library(common.library.as_deref())?;
        let inventory = io::inventory(common.inventory.as_deref(), &library, lib_inv)?;
        let max_steps = io::at_least_one(a.max_steps, "--max-steps")?;
        let set = evaluation::read_set(&a.shape, &library)?;
        let starts: Vec<BuildState> = set
            .shapes
            .into_iter()
            .map(|(_, shape)| {
                let (inv, steps) =
                    limits::resolve(&shape, &library, inventory.clone(), Some(max_steps));
                BuildState::new(library.clone(), shape, inv, steps)
            })
            .collect();
        (starts, set.name)
    } else {
        let start = start_state(&a.shape, &common)?;
        let name = start.target.name.clone();
        (vec![start], name)
    };
    let network = crate::train::NetworkKind::parse(&a.network)
        .ok_or_else(|| InputError(format!("--network: unknown network {:?}", a.network)))?;
    let steps = io::at_least_one(a.steps as usize, "--steps")? as u64;
    let envs = io::at_least_one(a.envs, "--envs")?;
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let completion_bonus = completion_bonus(a.completion_bonus, network)?;
    if a.warm_start > 0 && mask.is_none() {
        return Err(InputError(
            "--warm-start imitates a planner under a mask; vanilla RL (--mask none) has none"
                .into(),
        )
        .into());
    }
    if a.warm_start > 1000 {
        return Err(InputError("--warm-start: at most 1000 epochs".into()).into());
    }
    let settings = crate::train::TrainSettings {
        completion_bonus,
        warm_start_epochs: a.warm_start,
        ppo: {
            let d = brickplan_shared::learn::ppo::PpoConfig::default();
            let entropy = a.entropy.unwrap_or(network.default_entropy());
            let lr = a.lr.unwrap_or(d.lr);
            if !(entropy.is_finite() && (0.0..=10.0).contains(&entropy)) {
                return Err(InputError("--entropy: expected 0..=10".into()).into());
            }
            if !(lr.is_finite() && lr > 0.0 && lr <= 1.0) {
                return Err(InputError("--lr: expected a rate in (0, 1]".into()).into());
            }
            brickplan_shared::learn::ppo::PpoConfig {
                envs,
                entropy,
                lr,
                ..d
            }
        },
        stop_when_built: !a.no_early_stop,
        lookahead: a.lookahead,
        threads,
        mode: if a.exact_mask {
            brickplan_shared::learn::rollout::MaskMode::Exact
        } else {
            brickplan_shared::learn::rollout::MaskMode::Lazy
        },
        ..crate::train::TrainSettings::new(network, mask, steps, a.seed)
    };
    let bar = std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(steps);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} steps  {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    let trained = crate::train::train(&starts, &settings, &mut |p| {
        if let Some(b) = &bar {
            b.set_position(p.env_steps);
            b.set_message(format!(
                "update {} return {:.3} built {}/{}, deploys {}/{}",
                p.update, p.mean_return, p.completed, p.episodes, p.deployed[0], p.deployed[1]
            ));
        }
        true
    })
    .map_err(|e| InputError(format!("{}: {e}", a.shape.display())))?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let mut net = trained.net;
    let meta = settings.policy_meta(&name, &starts[0].library, trained.env_steps);
    let doc = brickplan_shared::format::policy::write_policy(&mut net, &meta);
    io::write(&a.output, &doc.to_string())?;
    if let Some(path) = &a.curve {
        let mut text = String::from(crate::train::CURVE_HEADER);
        text.push('\n');
        for p in &trained.curve {
            text.push_str(&p.csv());
            text.push('\n');
        }
        io::write(path, &text)?;
    }
    if let Some(w) = trained.warm {
        writeln!(
            out,
            "warm start: the search planner planned {} of {} shapes, {} decisions imitated; loss {:.3} → {:.3} in {:.1} s",
            w.planned[0], w.planned[1], w.demos, w.loss[0], w.loss[1], w.seconds
        )?;
    }
    let last = trained.curve.last();
    let [built, probes] = last.map_or([0, 0], |p| p.deployed);
    writeln!(
        out,
        "{}: {} updates, {} environment steps in {:.1} s; deployment {}",
        a.output.display(),
        trained.curve.len(),
        trained.env_steps,
        last.map_or(0.0, |p| p.seconds),
        if starts.len() > 1 {
            format!("builds {built} of the {probes} probe shapes")
        } else if trained.builds {
            "builds the shape".to_string()
        } else {
            "does not build the shape yet".to_string()
        }
    )?;
    // A set trains for its steps; a single shape is trained to be built.
    if !trained.builds && starts.len() == 1 {
        writeln!(
            err,
            "brickplan: the policy does not build {} yet: train longer (--steps)",
            a.shape.display()
        )?;
        return Ok(1);
    }
    Ok(0)
}

fn check(a: CheckArgs, out: &mut dyn Write) -> Result<i32, VerbError> {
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

fn stability(a: StabilityArgs, out: &mut dyn Write) -> Result<i32, VerbError> {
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

fn generate(a: GenerateArgs, out: &mut dyn Write) -> Result<i32, VerbError> {
    io::at_least_one(a.count, "--count")?;
    let max_steps = io::at_least_one(a.max_steps, "--max-steps")?;
    let (library, lib_inv) = io::library(a.library.as_deref())?;
    let inventory = io::inventory(a.inventory.as_deref(), &library, lib_inv)?
        .unwrap_or_else(|| Inventory::paper(&library));
    let dims = Dims::new(a.size[0], a.size[1], a.size[2])
        .map_err(|e| InputError(e.at("--size").to_string()))?;
    io::create_dir(&a.output)?;
    let analyzer = Analyzer::new();
    let width = a.count.saturating_sub(1).max(1).to_string().len().max(3);
    for i in 0..a.count {
        let name = format!("{}_{:0width$}", a.prefix, i);
        let generated = ops::generate_one(
            &name,
            &library,
            &inventory,
            dims,
            max_steps,
            (a.seed, i),
            &analyzer,
        )
        .map_err(|e| InputError(format!("{name}: {e}")))?;
        let shape_path = a.output.join(format!("{name}.shape.json"));
        io::write(&shape_path, &io::json_text(&generated.shape, false))?;
        let plan_path = a.output.join(format!("{name}.plan.json"));
        io::write(&plan_path, &io::json_text(&generated.plan, true))?;
    }
    writeln!(
        out,
        "generated {} shapes in {}",
        a.count,
        a.output.display()
    )?;
    Ok(0)
}

fn export(a: ExportArgs, out: &mut dyn Write) -> Result<i32, VerbError> {
    let (library, _) = io::library(a.library.as_deref())?;
    let text = match a.bricks_per_step {
        Some(size) => {
            if a.format != ops::EXPORT_FORMATS[0] {
                return Err(InputError(format!(
                    "--bricks-per-step: only with --format {}",
                    ops::EXPORT_FORMATS[0]
                ))
                .into());
            }
            let doc = io::read_json(&a.plan)?;
            ops::ldraw_instruction_steps(&doc, &library, None, size, None)
                .map_err(|e| InputError(format!("{}: {e}", a.plan.display())))?
        }
        None => {
            let plan = io::plan(&a.plan, &library)?;
            ops::export(&plan, &library, &a.format)
                .map_err(|e| InputError(format!("--format: {e}")))?
        }
    };
    match &a.output {
        Some(path) => io::write(path, &text)?,
        None => out.write_all(text.as_bytes())?,
    }
    Ok(0)
}

fn instructions(a: InstructionsArgs, out: &mut dyn Write) -> Result<i32, VerbError> {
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

fn import_ldraw(a: ImportArgs, out: &mut dyn Write) -> Result<i32, VerbError> {
    let library = Library::standard();
    let m = read_model(&a.model, &library, a.skip_unsupported, a.name.as_deref())?;
    let answer = ops::import_answer(&m, &library);
    io::write(&a.output, &io::json_text(&answer.shape, false))?;
    if let Some(p) = &a.plan_out {
        io::write(p, &io::json_text(&answer.plan, true))?;
    }
    let d = m.shape.dims();
    write!(
        out,
        "imported {} bricks in {} step{} ({} voxels, {}x{}x{}) into {}",
        m.plan.steps.len(),
        m.steps.len(),
        if m.steps.len() == 1 { "" } else { "s" },
        m.shape.voxels.len(),
        d.x,
        d.y,
        d.z,
        a.output.display()
    )?;
    match &a.plan_out {
        Some(p) => writeln!(out, "; the author's order into {}", p.display())?,
        None => writeln!(out)?,
    }
    report_dropped(out, &m.dropped)?;
    Ok(0)
}

fn audit(a: AuditArgs, out: &mut dyn Write) -> Result<i32, VerbError> {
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

fn import(a: ImportArgs, out: &mut dyn Write) -> Result<i32, VerbError> {
    if io::is_ldraw(&a.model) {
        return import_ldraw(a, out);
    }
    if a.plan_out.is_some() || a.skip_unsupported {
        return Err(InputError(format!(
            "{}: --plan-out and --skip-unsupported are for LDraw models (.ldr, .mpd)",
            a.model.display()
        ))
        .into());
    }
    let name = a.name.clone().unwrap_or_else(|| {
        a.model
            .file_stem()
            .map_or("model".into(), |s| s.to_string_lossy().into_owned())
    });
    let is_vox = a
        .model
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("vox"));
    let shape = if is_vox {
        let bytes = io::read_bytes(&a.model, io::DOCUMENT_MAX_BYTES)?;
        brickplan_shared::format::vox::read_vox(&bytes, &name)
            .map_err(|e| InputError(format!("{}: {e}", a.model.display())))?
    } else {
        let mut s = io::shape(&a.model, &Library::standard())?;
        s.name = name;
        s
    };
    let doc = brickplan_shared::format::shape::write_shape(&shape);
    io::write(&a.output, &io::json_text(&doc, false))?;
    writeln!(
        out,
        "imported {} voxels ({}x{}x{}) into {}",
        shape.voxels.len(),
        shape.dims().x,
        shape.dims().y,
        shape.dims().z,
        a.output.display()
    )?;
    Ok(0)
}

fn serve(a: ServeArgs) -> Result<i32, VerbError> {
    let workers = match a.workers {
        Some(n) => io::at_least_one(n, "--workers")?,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    if let Some(url) = &a.database {
        database_url(url, "--database")?;
    }
    crate::server::run(crate::server::ServeConfig {
        addr: a.addr,
        data: a.data,
        database: a.database,
        web: a.web,
        workers,
        queue: a.queue,
        allow_hosts: a.allow_hosts,
    })
    .map_err(|e| InputError(format!("serve: {e:#}")))?;
    Ok(0)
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

fn worker(a: WorkerArgs) -> Result<i32, VerbError> {
    database_url(&a.database, "--database")?;
    let threads = match a.threads {
        Some(n) => io::at_least_one(n, "--threads")?,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    if !(a.lease_seconds >= 1.0 && a.lease_seconds <= 3600.0) {
        return Err(InputError(format!(
            "--lease-seconds: expected 1 to 3600, got {}",
            a.lease_seconds
        ))
        .into());
    }
    crate::server::work::run_worker(crate::server::work::WorkerConfig {
        database: a.database,
        threads,
        lease: std::time::Duration::from_secs_f64(a.lease_seconds),
        name: a.name.unwrap_or_else(crate::server::work::default_name),
    })
    .map_err(|e| InputError(format!("worker: {e:#}")))?;
    Ok(0)
}

fn parse_masks(s: &str) -> Result<Vec<Mask>, InputError> {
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
fn eval_policy(path: &Path) -> Result<evaluation::EvalPolicy, InputError> {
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

fn eval(a: EvalArgs, out: &mut dyn Write) -> Result<i32, VerbError> {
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
