//! Criterion benchmarks of learning on a 10-step generated shape
//! (`selfsup_045`, a 9×7×6 workspace): environment steps with the full mask
//! (S on the drawn action only, and S on every candidate), and one PPO
//! update of the paper network on a 256-step rollout; the same for the
//! generalist network. Throughput is in environment steps, on one core (the
//! trainer runs a batch of environments per core).

use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::{BuildState, DEFAULT_MAX_STEPS};
use brickplan_shared::format::{parse, shape::read_shape};
use brickplan_shared::learn::network::GeneralistNet;
use brickplan_shared::learn::nn::Adam;
use brickplan_shared::learn::paper_net::PaperNet;
use brickplan_shared::learn::ppo::{update, PpoConfig};
use brickplan_shared::learn::rollout::{collect_batch, Env, MaskMode};
use brickplan_shared::mask::Mask;
use brickplan_shared::placement::Placement;
use brickplan_shared::rng::Rng;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn bench(c: &mut Criterion) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../assets/benchmarks/selfsup/selfsup_045.shape.json"
    );
    let lib = Library::standard();
    let shape = read_shape(
        &parse(&std::fs::read_to_string(path).unwrap()).unwrap(),
        &lib,
    )
    .unwrap();
    let start = BuildState::new(
        lib.clone(),
        shape,
        Inventory::paper(&lib),
        DEFAULT_MAX_STEPS,
    );
    let dims = start.target.dims();
    let net = PaperNet::new(dims, Placement::action_count(&lib, dims), 1);
    let steps = 256;
    let mut g = c.benchmark_group("learn_selfsup_045");
    g.sample_size(10);
    g.throughput(Throughput::Elements(steps as u64));
    for (name, mode) in [
        ("env_steps_full_mask_lazy_s", MaskMode::Lazy),
        ("env_steps_full_mask_exact_s", MaskMode::Exact),
    ] {
        let mut env = Env::with_mode(start.clone(), Some(Mask::Full), mode);
        let mut rng = Rng::new(2);
        g.bench_function(name, |b| b.iter(|| env.collect(&net, steps, &mut rng)));
    }
    // What the trainer does on each core: 8 environments in lockstep, one
    // batched forward pass per step (32 steps each = 256 steps).
    let mut envs: Vec<Env> = (0..8)
        .map(|_| Env::new(start.clone(), Some(Mask::Full)))
        .collect();
    Env::share_memo(&mut envs);
    let mut rng = Rng::new(5);
    g.bench_function("env_steps_full_mask_lazy_s_8_envs_batched", |b| {
        b.iter(|| collect_batch(&mut envs, &net, steps / 8, &mut rng))
    });
    let mut env = Env::new(start.clone(), Some(Mask::Full));
    let rollout = vec![env.collect(&net, steps, &mut Rng::new(3))];
    let cfg = PpoConfig::default();
    let mut trained = net.clone();
    let mut opt = Adam::new(cfg.lr);
    let mut rng = Rng::new(4);
    g.bench_function("ppo_update_256_steps_4_epochs", |b| {
        b.iter(|| update(&mut trained, &mut opt, &cfg, &rollout, &mut rng))
    });
    // The generalist: features of every candidate, a shared scoring MLP.
    let general = GeneralistNet::new(1);
    let mut envs: Vec<Env> = (0..8)
        .map(|_| Env::new(start.clone(), Some(Mask::Full)))
        .collect();
    Env::share_memo(&mut envs);
    let mut rng = Rng::new(6);
    g.bench_function(
        "generalist_env_steps_full_mask_lazy_s_8_envs_batched",
        |b| b.iter(|| collect_batch(&mut envs, &general, steps / 8, &mut rng)),
    );
    let mut env = Env::new(start.clone(), Some(Mask::Full));
    let rollout = vec![env.collect(&general, steps, &mut Rng::new(3))];
    let mut trained = general.clone();
    let mut opt = Adam::new(cfg.lr);
    let mut rng = Rng::new(4);
    g.bench_function("generalist_ppo_update_256_steps_4_epochs", |b| {
        b.iter(|| update(&mut trained, &mut opt, &cfg, &rollout, &mut rng))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
