//! The scale-out scenario against a real PostgreSQL: `brickplan serve
//! --database` twice and `brickplan worker` three times, as real processes;
//! 200 plan jobs and a few training jobs through both servers; `kill -9` of
//! a worker in the middle of a training job and of another during the plan
//! burst, and of a server in the middle of an event stream, then restarts.
//! It passes when every job ended exactly once with its result: each plan
//! checks against its shape, each training job stored exactly one policy,
//! the queue holds no job it was not given, and a job's events streamed
//! through a server other than the one that took it, across the kill.
//!
//! `cargo run -p brickplan-e2e --bin scale` (the gate runs it); without
//! `--database` it starts a private server with `tests/scripts/postgres.sh`
//! in a temporary folder. `--throughput 1,2,4` measures instead: 200 small
//! plan jobs through one server with that many worker processes.

use std::collections::{HashMap, HashSet};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use clap::Parser;
use serde_json::{json, Value};

#[derive(Debug, Parser)]
#[command(about = "brickplan's scale-out scenario against a real PostgreSQL")]
struct Args {
    /// The `brickplan` binary (default: the one beside this program).
    #[arg(long)]
    binary: Option<PathBuf>,
    /// A PostgreSQL URL to use (default: a private server, started and
    /// stopped here).
    #[arg(long, env = "BRICKPLAN_TEST_DATABASE")]
    database: Option<String>,
    /// Plan jobs.
    #[arg(long, default_value_t = 200)]
    plans: usize,
    /// Training jobs.
    #[arg(long, default_value_t = 3)]
    trainings: usize,
    /// Measure the throughput of the plan jobs with these numbers of worker
    /// processes (comma-separated) instead of running the scenario.
    #[arg(long, value_delimiter = ',')]
    throughput: Vec<usize>,
    /// `--throughput`: plan this shape file in every job (default: small
    /// walls of a few milliseconds each, which measures the queue's own cost).
    #[arg(long, value_name = "SHAPE.json")]
    shape: Option<PathBuf>,
}

/// The lease the scenario's workers take: short, so a killed worker's job
/// is taken again within seconds.
const LEASE_S: &str = "3";

fn main() {
    let args = Args::parse();
    let binary = args.binary.clone().unwrap_or_else(|| {
        let exe = std::env::current_exe().unwrap_or_default();
        exe.with_file_name(format!("brickplan{}", std::env::consts::EXE_SUFFIX))
    });
    if !binary.exists() {
        eprintln!(
            "scale: {} is missing: run `cargo build -p brickplan-backend` or pass --binary",
            binary.display()
        );
        std::process::exit(2);
    }
    let dir = std::env::temp_dir().join(format!("brickplan-scale-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    let private = args.database.is_none();
    let url = match &args.database {
        Some(u) => u.clone(),
        None => match start_postgres(&dir.join("pg")) {
            Ok(u) => u,
            Err(e) => {
                eprintln!("scale: {e}");
                std::process::exit(1);
            }
        },
    };
    let outcome = if args.throughput.is_empty() {
        scenario(&args, &binary, &url, &dir)
    } else {
        throughput(&args, &binary, &url, &dir)
    };
    if private {
        stop_postgres(&dir.join("pg"));
    }
    match outcome {
        Ok(report) => {
            print!("{report}");
            let _ = std::fs::remove_dir_all(&dir);
        }
        Err(e) => {
            eprintln!("scale: FAILED: {e}\n(logs in {})", dir.display());
            std::process::exit(1);
        }
    }
}

fn script() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scripts/postgres.sh")
}

fn start_postgres(dir: &Path) -> Result<String, String> {
    let out = Command::new("bash")
        .arg(script())
        .arg("start")
        .arg(dir)
        .stderr(Stdio::inherit())
        .output()
        .map_err(|e| format!("postgres.sh: {e}"))?;
    let url = String::from_utf8_lossy(&out.stdout).trim().to_string();
    if !out.status.success() || !url.starts_with("postgres://") {
        return Err(format!(
            "cannot start a private PostgreSQL server ({}; printed {url:?})",
            out.status
        ));
    }
    Ok(url)
}

fn stop_postgres(dir: &Path) {
    let _ = Command::new("bash")
        .arg(script())
        .arg("stop")
        .arg(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status();
}

/// A child process of the scenario, its log in the temporary folder.
struct Proc {
    child: Child,
    /// A server's URL (empty for a worker).
    url: String,
}

impl Proc {
    /// A server on the shared store at `url`, or (`url` empty) on its
    /// own SQLite file under the temporary folder.
    fn server(binary: &Path, url: &str, dir: &Path, name: &str) -> Result<Proc, String> {
        let log =
            std::fs::File::create(dir.join(format!("{name}.log"))).map_err(|e| e.to_string())?;
        let mut cmd = Command::new(binary);
        cmd.args([
            "serve",
            "--addr",
            "127.0.0.1:0",
            "--workers",
            "2",
            "--queue",
            "1024",
        ]);
        if url.is_empty() {
            cmd.arg("--data").arg(dir.join(format!("{name}-data")));
        } else {
            cmd.args(["--database", url]);
        }
        let mut child = cmd
            .env_remove("BRICKPLAN_DATABASE")
            .arg("--web")
            .arg(dir.join("no-web-app"))
            .env("RUST_LOG", "warn")
            .stdout(Stdio::piped())
            .stderr(log)
            .spawn()
            .map_err(|e| format!("{}: {e}", binary.display()))?;
        let mut line = String::new();
        let stdout = child.stdout.take().ok_or("no stdout")?;
        let _ = BufReader::new(stdout).read_line(&mut line);
        match line
            .split_whitespace()
            .find(|w| w.starts_with("http://"))
            .map(|u| u.trim_end_matches('/').to_string())
        {
            Some(url) => Ok(Proc { child, url }),
            None => {
                let _ = child.kill();
                Err(format!("server {name} did not start (printed {line:?})"))
            }
        }
    }

    fn worker(binary: &Path, url: &str, dir: &Path, name: &str) -> Result<Proc, String> {
        let log =
            std::fs::File::create(dir.join(format!("{name}.log"))).map_err(|e| e.to_string())?;
        let child = Command::new(binary)
            .args([
                "worker",
                "--threads",
                "1",
                "--lease-seconds",
                LEASE_S,
                "--database",
                url,
            ])
            .args(["--name", name])
            .env("RUST_LOG", "info")
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .map_err(|e| format!("{}: {e}", binary.display()))?;
        Ok(Proc {
            child,
            url: String::new(),
        })
    }

    /// SIGKILL: no shutdown path runs.
    fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.kill();
    }
}

fn agent() -> ureq::Agent {
    ureq::Agent::config_builder()
        .http_status_as_error(false)
        .timeout_global(Some(Duration::from_secs(60)))
        .build()
        .into()
}

fn call(
    agent: &ureq::Agent,
    method: &str,
    url: &str,
    body: Option<&Value>,
) -> Result<(u16, Value), String> {
    let builder = ureq::http::Request::builder().method(method).uri(url);
    let result = match body {
        Some(b) => builder
            .header("content-type", "application/json")
            .body(b.to_string())
            .map_err(|e| e.to_string())
            .map(|r| agent.run(r)),
        None => builder
            .body(())
            .map_err(|e| e.to_string())
            .map(|r| agent.run(r)),
    }?;
    let mut r = result.map_err(|e| format!("{method} {url}: {e}"))?;
    let status = r.status().as_u16();
    let text = r.body_mut().read_to_string().map_err(|e| e.to_string())?;
    Ok((
        status,
        serde_json::from_str(&text).unwrap_or(Value::String(text)),
    ))
}

/// A small shape: a wall `n` studs long and `h` layers high (every one has
/// a plan; a few milliseconds each).
fn wall(i: usize) -> Value {
    let (n, h) = (2 + i % 5, 1 + i % 3);
    let mut voxels = Vec::new();
    for z in 0..h {
        for x in 0..n {
            voxels.push(json!([x, 0, z]));
        }
    }
    json!({"name": format!("wall-{i}"), "size": [n, 1, h], "voxels": voxels})
}

/// The training shape: the hand-made chair, which the paper network does
/// not learn to build within the scenario's steps, so each training job
/// runs to its step limit and a worker dies in the middle of one.
fn training_shape() -> Value {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/benchmarks/handmade/chair.json");
    let text = std::fs::read_to_string(&path).unwrap_or_default();
    serde_json::from_str(&text).unwrap_or(Value::Null)
}

/// Environment steps of each training job.
const TRAIN_STEPS: u64 = 12_000;

fn submit_plan(agent: &ureq::Agent, server: &str, i: usize) -> Result<i64, String> {
    submit_shape(agent, server, i, wall(i))
}

fn submit_shape(agent: &ureq::Agent, server: &str, i: usize, shape: Value) -> Result<i64, String> {
    let body = json!({"shape": shape});
    let (status, doc) = call(
        agent,
        "POST",
        &format!("{server}/api/v1/plan?async=true"),
        Some(&body),
    )?;
    if status != 202 {
        return Err(format!("plan job {i}: {status} {doc}"));
    }
    doc["id"]
        .as_i64()
        .ok_or_else(|| format!("plan job {i}: no id in {doc}"))
}

fn submit_training(agent: &ureq::Agent, server: &str, seed: u64) -> Result<i64, String> {
    let body = json!({"kind": "train", "shape": training_shape(), "mask": "full",
        "steps": TRAIN_STEPS, "seed": seed});
    let (status, doc) = call(agent, "POST", &format!("{server}/api/v1/jobs"), Some(&body))?;
    if status != 202 {
        return Err(format!("training job: {status} {doc}"));
    }
    doc["id"]
        .as_i64()
        .ok_or_else(|| format!("training job: no id in {doc}"))
}

fn job(agent: &ureq::Agent, server: &str, id: i64) -> Result<Value, String> {
    let (status, doc) = call(agent, "GET", &format!("{server}/api/v1/jobs/{id}"), None)?;
    if status != 200 {
        return Err(format!("job {id}: {status} {doc}"));
    }
    Ok(doc)
}

/// Waits until `pred` holds for job `id` (polling either server that
/// answers), for `limit` at most.
fn wait_job(
    agent: &ureq::Agent,
    servers: &[&str],
    id: i64,
    limit: Duration,
    pred: impl Fn(&Value) -> bool,
) -> Result<Value, String> {
    let t = Instant::now();
    loop {
        for s in servers {
            if let Ok(doc) = job(agent, s, id) {
                if pred(&doc) {
                    return Ok(doc);
                }
                break;
            }
        }
        if t.elapsed() > limit {
            return Err(format!("job {id}: waited {limit:?}"));
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn finished(doc: &Value) -> bool {
    !matches!(
        doc["status"].as_str(),
        Some("queued") | Some("running") | None
    )
}

/// Reads a job's events from `server` until `stop` says so or the stream
/// ends: the events' names.
fn follow(
    server: &str,
    id: i64,
    mut stop: impl FnMut(&str, &Value) -> bool,
) -> Result<Vec<String>, String> {
    let agent: ureq::Agent = ureq::Agent::config_builder()
        .http_status_as_error(false)
        .timeout_global(Some(Duration::from_secs(300)))
        .build()
        .into();
    let mut r = agent
        .get(format!("{server}/api/v1/jobs/{id}/events"))
        .call()
        .map_err(|e| format!("events of job {id}: {e}"))?;
    if r.status().as_u16() != 200 {
        return Err(format!("events of job {id}: {}", r.status()));
    }
    let mut names = Vec::new();
    let mut name = String::new();
    for line in BufReader::new(r.body_mut().as_reader()).lines() {
        let Ok(line) = line else { break };
        if let Some(n) = line.strip_prefix("event: ") {
            name = n.to_string();
        } else if let Some(d) = line.strip_prefix("data: ") {
            let data: Value =
                serde_json::from_str(d).map_err(|e| format!("event data: {e}: {d}"))?;
            names.push(name.clone());
            if stop(&name, &data) {
                break;
            }
        }
    }
    Ok(names)
}

/// The worker process a running job is on: its `worker` field is
/// `NAME/slot`.
fn worker_of(doc: &Value) -> Option<String> {
    doc["worker"]
        .as_str()
        .and_then(|w| w.split('/').next())
        .map(str::to_string)
}

fn scenario(args: &Args, binary: &Path, url: &str, dir: &Path) -> Result<String, String> {
    let began = Instant::now();
    let agent = agent();
    let mut servers = [
        Proc::server(binary, url, dir, "server-a")?,
        Proc::server(binary, url, dir, "server-b")?,
    ];
    let mut workers: HashMap<String, Proc> = HashMap::new();
    for name in ["worker-1", "worker-2", "worker-3"] {
        workers.insert(name.into(), Proc::worker(binary, url, dir, name)?);
    }
    let (a, b) = (servers[0].url.clone(), servers[1].url.clone());
    let mut log = String::new();

    // Training jobs first (through server A), so they run while the plans
    // pour in.
    let mut trainings = Vec::new();
    for i in 0..args.trainings {
        trainings.push(submit_training(&agent, &a, i as u64)?);
    }
    let watched = trainings[0];
    // Wait until the first training job runs and has stored a checkpoint:
    // then kill -9 its worker.
    let running = wait_job(&agent, &[&a, &b], watched, Duration::from_secs(300), |d| {
        d["status"] == "running" && d["progress"]["checkpoint_steps"].as_u64().is_some()
    })?;
    let checkpointed = running["progress"]["checkpoint_steps"]
        .as_u64()
        .unwrap_or(0);
    let victim = worker_of(&running).ok_or("a running job names no worker")?;
    let mut killed = workers
        .remove(&victim)
        .ok_or_else(|| format!("job {watched} runs on {victim:?}, not one of ours"))?;
    killed.kill();
    log += &format!(
        "killed {victim} (kill -9) in the middle of training job {watched} (attempt {})\n",
        running["attempts"]
    );
    workers.insert(
        "worker-4".into(),
        Proc::worker(binary, url, dir, "worker-4")?,
    );

    // Follow training job 2's events through server B (it was taken by
    // server A); kill -9 server B in the middle of the stream; go on through
    // server A.
    let streamed = trainings.get(1).copied().unwrap_or(watched);
    let mut seen = 0;
    let names = follow(&b, streamed, |name, _| {
        seen += 1;
        name == "progress" && seen >= 3
    })?;
    servers[1].kill();
    log += &format!(
        "followed job {streamed}'s events through server B ({} events), killed server B (kill -9) mid-stream\n",
        names.len()
    );

    // The plan burst, through server A while B is down, and through B again
    // once it is back.
    let mut plans = Vec::new();
    for i in 0..args.plans / 2 {
        plans.push(submit_plan(&agent, &a, i)?);
    }
    servers[1] = Proc::server(binary, url, dir, "server-b")?;
    let b = servers[1].url.clone();
    log += "restarted server B\n";
    // Kill a worker in the middle of the burst (whatever it is running).
    let mut burst_kill = None;
    for i in args.plans / 2..args.plans {
        plans.push(submit_plan(&agent, &b, i)?);
        if burst_kill.is_none() && i == args.plans * 3 / 4 {
            let name = workers
                .keys()
                .find(|n| n.as_str() != "worker-4")
                .cloned()
                .unwrap_or_else(|| "worker-4".into());
            if let Some(mut w) = workers.remove(&name) {
                w.kill();
                burst_kill = Some(name.clone());
                workers.insert(
                    "worker-5".into(),
                    Proc::worker(binary, url, dir, "worker-5")?,
                );
            }
        }
    }
    if let Some(name) = &burst_kill {
        log += &format!("killed {name} (kill -9) during the plan burst, started worker-5\n");
    }
    // The rest of job `streamed`'s events through server A, to its end.
    let rest = follow(&a, streamed, |name, _| name != "progress")?;
    let last = rest.last().cloned().unwrap_or_default();
    if last != "done" {
        return Err(format!(
            "job {streamed}'s stream through server A ended with {last:?}, not done ({rest:?})"
        ));
    }
    log += &format!(
        "the rest of job {streamed}'s events through server A: {} events, ending in {last}\n",
        rest.len()
    );

    // Every job ends, exactly once, with its result.
    let all: Vec<i64> = trainings.iter().chain(&plans).copied().collect();
    let mut docs = HashMap::new();
    for id in &all {
        let d = wait_job(&agent, &[&a, &b], *id, Duration::from_secs(600), finished)?;
        docs.insert(*id, d);
    }
    let mut failures = Vec::new();
    for (i, id) in plans.iter().enumerate() {
        let d = &docs[id];
        if d["status"] != "done" {
            failures.push(format!("plan job {id}: {} ({})", d["status"], d["error"]));
            continue;
        }
        let body = json!({"shape": wall(i), "plan": d["result"]["plan"]});
        let (status, report) = call(&agent, "POST", &format!("{a}/api/v1/check"), Some(&body))?;
        if status != 200 || report["valid"] != true {
            failures.push(format!(
                "plan job {id}: its plan does not check: {status} {report}"
            ));
        }
    }
    let (_, policies) = call(&agent, "GET", &format!("{a}/api/v1/policies"), None)?;
    let mut by_job: HashMap<i64, usize> = HashMap::new();
    for p in policies.as_array().cloned().unwrap_or_default() {
        if let Some(j) = p["job_id"].as_i64() {
            *by_job.entry(j).or_default() += 1;
        }
    }
    for id in &trainings {
        let d = &docs[id];
        if d["status"] != "done" {
            failures.push(format!(
                "training job {id}: {} ({})",
                d["status"], d["error"]
            ));
            continue;
        }
        let pid = d["result"]["policy_id"].as_i64();
        match by_job.get(id) {
            Some(1) => {}
            n => failures.push(format!(
                "training job {id}: {n:?} policies stored, not exactly one"
            )),
        }
        if pid.is_none() {
            failures.push(format!("training job {id}: no policy id in its result"));
        }
    }
    let watched_doc = &docs[&watched];
    let attempts = watched_doc["attempts"].as_u64().unwrap_or(0);
    if attempts < 2 {
        failures.push(format!(
            "training job {watched}: {attempts} attempts after its worker was killed"
        ));
    }
    // Resumed from its checkpoint: the last attempt's curve starts after
    // the checkpoint stored before the kill (a fresh start's first point is
    // one update in).
    let first_steps = watched_doc["result"]["curve"][0]["env_steps"]
        .as_u64()
        .unwrap_or(0);
    if first_steps <= checkpointed {
        failures.push(format!(
            "training job {watched}: its last attempt did not resume from the checkpoint at {checkpointed} steps (its curve starts at {first_steps})"
        ));
    }
    let (_, listed) = call(&agent, "GET", &format!("{b}/api/v1/jobs"), None)?;
    // Jobs from before the scenario (a database given with
    // BRICKPLAN_TEST_DATABASE that others used) are not its business.
    let since = all.iter().copied().min().unwrap_or(0);
    let listed: Vec<i64> = listed
        .as_array()
        .map(|l| {
            l.iter()
                .filter_map(|j| j["id"].as_i64())
                .filter(|&id| id >= since)
                .collect()
        })
        .unwrap_or_default();
    let given: HashSet<i64> = all.iter().copied().collect();
    let unique: HashSet<i64> = listed.iter().copied().collect();
    if unique.len() != listed.len() {
        failures.push("the job list repeats a job".into());
    }
    let extra: Vec<_> = unique.difference(&given).collect();
    let lost: Vec<_> = given.difference(&unique).collect();
    if !extra.is_empty() || !lost.is_empty() {
        failures.push(format!("jobs not given: {extra:?}; jobs lost: {lost:?}"));
    }
    let retaken = docs
        .values()
        .filter(|d| d["attempts"].as_u64().unwrap_or(0) > 1)
        .count();
    log += &format!(
        "{} jobs ({} plan, {} training): {} done, {} taken again after a worker died; lost 0 and duplicated 0 unless listed below\n",
        all.len(),
        plans.len(),
        trainings.len(),
        docs.values().filter(|d| d["status"] == "done").count(),
        retaken
    );
    log += &format!(
        "training job {watched}: {attempts} attempts; killed after its checkpoint at {checkpointed} steps, its curve goes on from {first_steps}\n"
    );
    // Cancel reaches the worker that runs a job: a training job taken
    // through server A, cancelled through server B while it runs.
    let cancelled = submit_training(&agent, &a, 99)?;
    wait_job(&agent, &[&b], cancelled, Duration::from_secs(300), |d| {
        d["status"] == "running"
    })?;
    let (status, _) = call(
        &agent,
        "DELETE",
        &format!("{b}/api/v1/jobs/{cancelled}"),
        None,
    )?;
    let end = wait_job(&agent, &[&a], cancelled, Duration::from_secs(60), finished)?;
    if status != 202 || end["status"] != "cancelled" {
        failures.push(format!(
            "training job {cancelled}: cancel through server B answered {status}, the job ended {}",
            end["status"]
        ));
    } else {
        log += &format!(
            "cancelled running training job {cancelled} through server B: its worker stopped it\n"
        );
    }
    // A queued job is cancelled at once: with every worker stopped, none
    // takes it.
    // (The store, not a worker, ends it; the workers are back afterwards.)
    let paused: Vec<String> = workers.keys().cloned().collect();
    for name in &paused {
        if let Some(mut w) = workers.remove(name) {
            w.kill();
        }
    }
    let queued = submit_plan(&agent, &a, 0)?;
    let (status, doc) = call(&agent, "DELETE", &format!("{b}/api/v1/jobs/{queued}"), None)?;
    let (again, _) = call(&agent, "DELETE", &format!("{a}/api/v1/jobs/{queued}"), None)?;
    if status != 202 || doc["status"] != "cancelled" || again != 409 {
        failures.push(format!(
            "queued job {queued}: cancel answered {status} {doc}, again {again}"
        ));
    }
    for name in &paused {
        workers.insert(name.clone(), Proc::worker(binary, url, dir, name)?);
    }
    match parity(&agent, binary, &a, dir) {
        Ok(n) => log += &format!("the PostgreSQL and SQLite stores gave the same {n} answers\n"),
        Err(e) => failures.push(format!("stores differ: {e}")),
    }

    // `eval --database`: the hand-made set spread over the workers gives
    // the report a local run gives (the same table and plans; times aside).
    let set = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/benchmarks/handmade");
    let (local, queued) = (dir.join("eval-local"), dir.join("eval-queued"));
    for (out, extra) in [(&local, None), (&queued, Some(url))] {
        let mut cmd = Command::new(binary);
        cmd.arg("eval").arg(&set).arg("--out").arg(out);
        if let Some(u) = extra {
            cmd.args(["--database", u]);
        }
        let status = cmd
            .stdout(Stdio::null())
            .stderr(Stdio::inherit())
            .status()
            .map_err(|e| e.to_string())?;
        if !status.success() {
            return Err(format!("{log}eval {}: {status}", out.display()));
        }
    }
    match same_outputs(&local, &queued) {
        Ok(n) => log += &format!(
            "eval of the hand-made set through the queue: the same report and {n} plan files as the local run\n"
        ),
        Err(e) => failures.push(format!("eval --database differs from the local run: {e}")),
    }
    log += &format!("scenario took {:.1} s\n", began.elapsed().as_secs_f64());
    if failures.is_empty() {
        Ok(log + "scale scenario passed\n")
    } else {
        Err(format!("{log}{}", failures.join("\n")))
    }
}

/// `v` with what differs between stores (ids, times) blanked.
fn idless(v: &Value) -> Value {
    match v {
        Value::Object(m) => Value::Object(
            m.iter()
                .map(|(k, v)| {
                    let v = match k.as_str() {
                        "id" | "design_id" | "created" | "updated" => Value::Null,
                        _ => idless(v),
                    };
                    (k.clone(), v)
                })
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.iter().map(idless).collect()),
        v => v.clone(),
    }
}

/// The same requests to server `pg` (the PostgreSQL store) and to an
/// embedded server (SQLite): the same statuses and bodies, ids and times
/// aside; how many answers were compared.
fn parity(agent: &ureq::Agent, binary: &Path, pg: &str, dir: &Path) -> Result<usize, String> {
    let embedded = Proc::server(binary, "", dir, "parity-sqlite")?;
    let lite = embedded.url.as_str();
    let shape = wall(4);
    let plan = {
        let (_, answer) = call(
            agent,
            "POST",
            &format!("{lite}/api/v1/plan"),
            Some(&json!({"shape": shape})),
        )?;
        answer["plan"].clone()
    };
    for (server, store) in [(pg, "postgres"), (lite, "sqlite")] {
        let (_, h) = call(agent, "GET", &format!("{server}/api/v1/health"), None)?;
        if h["store"] != store {
            return Err(format!(
                "{server} says its store is {}, not {store}",
                h["store"]
            ));
        }
    }
    let mut compared = 0;
    let mut ids: HashMap<&str, (i64, i64)> = HashMap::new();
    let steps: Vec<(&str, &str, String, Option<Value>)> = vec![
        (
            "create",
            "POST",
            "/api/v1/designs".into(),
            Some(json!({"name": "parity", "shape": shape, "notes": "n"})),
        ),
        ("get", "GET", "/api/v1/designs/{d}".into(), None),
        (
            "rename",
            "PUT",
            "/api/v1/designs/{d}".into(),
            Some(json!({"name": "renamed"})),
        ),
        (
            "store plan",
            "POST",
            "/api/v1/designs/{d}/plans".into(),
            Some(json!({"plan": plan})),
        ),
        (
            "list plans",
            "GET",
            "/api/v1/designs/{d}/plans".into(),
            None,
        ),
        (
            "bad plan",
            "POST",
            "/api/v1/designs/{d}/plans".into(),
            Some(json!({"plan": {"steps": [{"brick_id": 5, "x": 40, "y": 0, "z": 0}]}})),
        ),
        (
            "reshape",
            "PUT",
            "/api/v1/designs/{d}".into(),
            Some(json!({"shape": wall(7)})),
        ),
        (
            "plans after",
            "GET",
            "/api/v1/designs/{d}/plans".into(),
            None,
        ),
        ("delete", "DELETE", "/api/v1/designs/{d}".into(), None),
        ("gone", "GET", "/api/v1/designs/{d}".into(), None),
        ("delete again", "DELETE", "/api/v1/designs/{d}".into(), None),
        ("no job", "GET", "/api/v1/jobs/987654321".into(), None),
        (
            "no policy",
            "GET",
            "/api/v1/policies/987654321".into(),
            None,
        ),
    ];
    for (what, method, path, body) in steps {
        let mut answers = Vec::new();
        for (k, server) in [pg, lite].into_iter().enumerate() {
            let d = ids
                .get("design")
                .map_or(0, |p| if k == 0 { p.0 } else { p.1 });
            let url = format!("{server}{}", path.replace("{d}", &d.to_string()));
            let (status, doc) = call(agent, method, &url, body.as_ref())?;
            if what == "create" {
                let id = doc["id"].as_i64().unwrap_or(0);
                let e = ids.entry("design").or_insert((0, 0));
                if k == 0 {
                    e.0 = id
                } else {
                    e.1 = id
                }
            }
            answers.push((status, idless(&doc)));
        }
        if answers[0] != answers[1] {
            return Err(format!(
                "{what}: PostgreSQL {:?} vs SQLite {:?}",
                answers[0], answers[1]
            ));
        }
        compared += 1;
    }
    Ok(compared)
}

/// `v` without what differs between runs: times and the thread count.
fn timeless(v: &Value) -> Value {
    match v {
        Value::Object(m) => Value::Object(
            m.iter()
                .filter(|(k, _)| {
                    !matches!(
                        k.as_str(),
                        "ms" | "median_ms" | "max_ms" | "trained_ms" | "jobs" | "plan_ms"
                    )
                })
                .map(|(k, v)| (k.clone(), timeless(v)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.iter().map(timeless).collect()),
        v => v.clone(),
    }
}

/// Whether two `eval` output folders hold the same report and plans (times
/// aside); how many plan files.
fn same_outputs(a: &Path, b: &Path) -> Result<usize, String> {
    let read = |p: &Path| -> Result<Value, String> {
        let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))
    };
    let (ra, rb) = (read(&a.join("report.json"))?, read(&b.join("report.json"))?);
    if timeless(&ra["rows"]) != timeless(&rb["rows"])
        || timeless(&ra["shapes"]) != timeless(&rb["shapes"])
    {
        return Err(format!("report.json: {} vs {}", ra["rows"], rb["rows"]));
    }
    let list = |d: &Path| -> Vec<PathBuf> {
        let mut files: Vec<PathBuf> = std::fs::read_dir(d.join("plans/handmade"))
            .map(|it| it.filter_map(|e| e.ok()).map(|e| e.path()).collect())
            .unwrap_or_default();
        files.sort();
        files
    };
    let (fa, fb) = (list(a), list(b));
    let names = |f: &[PathBuf]| {
        f.iter()
            .map(|p| p.file_name().map(|n| n.to_owned()))
            .collect::<Vec<_>>()
    };
    if names(&fa) != names(&fb) || fa.is_empty() {
        return Err(format!("plan files: {} vs {}", fa.len(), fb.len()));
    }
    for (x, y) in fa.iter().zip(&fb) {
        if timeless(&read(x)?) != timeless(&read(y)?) {
            return Err(format!("{} differs", x.display()));
        }
    }
    Ok(fa.len())
}

fn throughput(args: &Args, binary: &Path, url: &str, dir: &Path) -> Result<String, String> {
    let agent = agent();
    let shape = match &args.shape {
        Some(p) => Some(
            std::fs::read_to_string(p)
                .map_err(|e| format!("{}: {e}", p.display()))
                .and_then(|t| {
                    serde_json::from_str::<Value>(&t).map_err(|e| format!("{}: {e}", p.display()))
                })?,
        ),
        None => None,
    };
    let server = Proc::server(binary, url, dir, "server")?;
    let embedded = Proc::server(binary, "", dir, "embedded")?;
    let mut out =
        String::from("| runs the jobs | plan jobs | seconds | jobs/s |\n|---|---|---|---|\n");
    // The baseline first: the embedded server's own pool of 2 on its SQLite
    // file.
    for &n in std::iter::once(&0).chain(&args.throughput) {
        let target = if n == 0 { &embedded.url } else { &server.url };
        let workers: Vec<Proc> = (0..n)
            .map(|i| Proc::worker(binary, url, dir, &format!("tp-{n}-{i}")))
            .collect::<Result<_, _>>()?;
        // Let the workers connect before the clock starts.
        std::thread::sleep(Duration::from_millis(1500));
        let t = Instant::now();
        let mut ids = Vec::new();
        for i in 0..args.plans {
            ids.push(match &shape {
                Some(s) => submit_shape(&agent, target, i, s.clone())?,
                None => submit_plan(&agent, target, i)?,
            });
        }
        for id in &ids {
            let d = wait_job(&agent, &[target], *id, Duration::from_secs(600), finished)?;
            if d["status"] != "done" {
                return Err(format!("plan job {id}: {}", d["status"]));
            }
        }
        let s = t.elapsed().as_secs_f64();
        let who = if n == 0 {
            "the embedded server (SQLite, --workers 2)".to_string()
        } else {
            format!(
                "{n} worker process{} (--threads 1)",
                if n == 1 { "" } else { "es" }
            )
        };
        out += &format!(
            "| {who} | {} | {s:.2} | {:.1} |\n",
            ids.len(),
            ids.len() as f64 / s
        );
        drop(workers);
    }
    Ok(out)
}
