//! `brickplan train`: PPO with the action mask on a shape or a set of shapes.

use super::*;

#[derive(Debug, Args)]
pub(super) struct TrainArgs {
    /// The target shape, or a set folder of shapes (each episode on one drawn
    /// at random; the generalist, or the paper network on shapes of one size).
    pub(super) shape: PathBuf,
    /// Write the policy here.
    #[arg(short, long, value_name = "POLICY.json")]
    pub(super) output: PathBuf,
    /// Mask filtering the policy: intuitive, operable, heuristic, full, robot, or
    /// `none` (vanilla RL: a step the full mask rejects ends the episode with a penalty).
    #[arg(long, default_value = "full")]
    pub(super) mask: String,
    /// Environment steps at most.
    #[arg(long, default_value_t = brickplan_shared::limits::TRAIN_STEPS_DEFAULT)]
    pub(super) steps: u64,
    /// Seed of the initial weights and the sampling.
    #[arg(long, default_value_t = 0)]
    pub(super) seed: u64,
    /// The network: `paper` (the paper's convolutional network over the
    /// workspace: one shape's size) or `generalist` (scores each candidate
    /// from its features: any shape).
    #[arg(long, default_value = crate::train::NetworkKind::NAMES[0], value_parser = crate::train::NetworkKind::NAMES)]
    pub(super) network: String,
    /// Environments stepped in parallel (in lockstep on one thread per core).
    #[arg(long, default_value_t = 16)]
    pub(super) envs: usize,
    /// Before PPO, imitate the search planner's plans of the shapes (under
    /// the same mask) for this many epochs (beyond the paper; 0: none).
    #[arg(long, default_value_t = 0, value_name = "EPOCHS")]
    pub(super) warm_start: usize,
    /// PPO's entropy bonus coefficient (default: the paper's 0.1 for the paper
    /// network, 0.01 for the generalist).
    #[arg(long)]
    pub(super) entropy: Option<f32>,
    /// Adam's learning rate (the paper's 3e-4 by default).
    #[arg(long)]
    pub(super) lr: Option<f32>,
    /// Keep training after deployment first builds the shape.
    #[arg(long)]
    pub(super) no_early_stop: bool,
    /// Train and deploy with the dead-end lookahead (beyond the paper's
    /// mask, which judges each step alone): every action after which some
    /// voxel can no longer be filled, or a region's last brick pressed, is
    /// masked out too. Recorded in the policy file, so `plan --planner
    /// policy` and `eval --policy` deploy with it.
    #[arg(long)]
    pub(super) lookahead: bool,
    /// Extra reward for the step that completes a shape (default 0 for the
    /// paper network, as in the paper; 1 for the generalist, so that avoiding
    /// a dead end one brick before the end is worth learning).
    #[arg(long, value_name = "REWARD")]
    pub(super) completion_bonus: Option<f32>,
    /// Run S on every candidate before the policy chooses (the paper's mask,
    /// an LP per candidate), instead of on the drawn action only.
    #[arg(long)]
    pub(super) exact_mask: bool,
    /// Write the reward curve (one row per update) here.
    #[arg(long, value_name = "CURVE.csv")]
    pub(super) curve: Option<PathBuf>,
    /// Brick library (brickplan's or StableLego's form).
    #[arg(long, value_name = "LIB.json")]
    pub(super) library: Option<PathBuf>,
    /// Inventory `{"<id>": count}`; the paper's counts by default.
    #[arg(long, value_name = "INV.json")]
    pub(super) inventory: Option<PathBuf>,
    /// Step limit of an episode.
    #[arg(long, default_value_t = DEFAULT_MAX_STEPS)]
    pub(super) max_steps: usize,
}

pub(super) fn train(
    a: TrainArgs,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<i32, VerbError> {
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
                BuildState::with_limits(library.clone(), shape, inventory.clone(), Some(max_steps))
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
