//! `soak`: drives mixed traffic at a real `brickplan serve` process for a
//! while, kills it with SIGKILL at random moments and starts it again on the
//! same data folder, then checks that every write the server acknowledged is
//! still there.
//!
//! ```text
//! cargo build -p brickplan-backend && cargo run -p brickplan-e2e --bin soak -- --minutes 30
//! ```
//!
//! Traffic, from `--clients` threads at once: designs created, renamed,
//! reshaped, read and deleted; plans solved and stored with their design;
//! plan jobs started, followed over Server-Sent Events and cancelled; bad
//! input of many kinds. Each client owns its designs, so what it last wrote
//! is what it must read back. A write whose answer never came (the process
//! died first) may or may not have happened: both outcomes are accepted,
//! and the next read settles which.
//!
//! It fails (exit 1) on any 5xx but a 503 with `Retry-After`, an answer that
//! is not the documented JSON, a read that disagrees with what was
//! acknowledged, an acknowledged write missing after a restart, or a server
//! that does not come back. Bad flags exit 2.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, RwLock};
use std::time::{Duration, Instant};

use clap::Parser;
use serde_json::{json, Value};

#[derive(Parser, Debug)]
#[command(about = "Mixed traffic, kill -9 and restart; then every acknowledged write is checked")]
struct Args {
    /// How long to drive traffic.
    #[arg(long, default_value_t = 1.0)]
    minutes: f64,
    /// Mean seconds between kills (each drawn uniformly from half to one and
    /// a half times this).
    #[arg(long, default_value_t = 20.0)]
    kill_every: f64,
    /// Client threads.
    #[arg(long, default_value_t = 4)]
    clients: usize,
    /// The `brickplan` binary (default: the one beside this program).
    #[arg(long)]
    binary: Option<PathBuf>,
    /// Data folder (default: a fresh temporary one, removed afterwards).
    #[arg(long)]
    data: Option<PathBuf>,
    /// Seed of the traffic's choices.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

fn main() {
    let args = Args::parse();
    if !(args.minutes > 0.0 && args.minutes <= 24.0 * 60.0) {
        usage("--minutes: expected more than 0 and at most 1440");
    }
    if !(args.kill_every >= 1.0 && args.kill_every.is_finite()) {
        usage("--kill-every: expected at least 1 second");
    }
    if !(1..=64).contains(&args.clients) {
        usage("--clients: expected 1..=64");
    }
    let binary = args.binary.clone().unwrap_or_else(|| {
        let exe = std::env::current_exe().unwrap_or_default();
        exe.with_file_name(format!("brickplan{}", std::env::consts::EXE_SUFFIX))
    });
    if !binary.exists() {
        usage(&format!(
            "{} is missing: run `cargo build -p brickplan-backend` or pass --binary",
            binary.display()
        ));
    }
    let (data, temporary) = match &args.data {
        Some(d) => (d.clone(), false),
        None => {
            let d = std::env::temp_dir().join(format!("brickplan-soak-{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&d);
            (d, true)
        }
    };
    match run(&args, &binary, &data) {
        Ok(report) => {
            print!("{report}");
            if temporary {
                let _ = std::fs::remove_dir_all(&data);
            }
            if !report.failures.is_empty() {
                std::process::exit(1);
            }
        }
        Err(e) => {
            eprintln!("soak: {e}");
            std::process::exit(1);
        }
    }
}

fn usage(message: &str) -> ! {
    eprintln!("soak: {message}");
    std::process::exit(2);
}

/// The server process and the URL it printed.
struct Server {
    child: Child,
    url: String,
}

impl Server {
    fn start(binary: &Path, data: &Path) -> Result<Server, String> {
        let mut child = Command::new(binary)
            .args(["serve", "--addr", "127.0.0.1:0", "--workers", "2"])
            .arg("--data")
            .arg(data)
            .arg("--web")
            .arg(data.join("no-web-app"))
            .env("RUST_LOG", "error")
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(|e| format!("{}: {e}", binary.display()))?;
        let mut line = String::new();
        let stdout = child.stdout.take().ok_or("no stdout")?;
        let _ = BufReader::new(stdout).read_line(&mut line);
        let url = line
            .split_whitespace()
            .find(|w| w.starts_with("http://"))
            .map(|u| u.trim_end_matches('/').to_string());
        match url {
            Some(url) => Ok(Server { child, url }),
            None => {
                let status = child.wait().ok();
                Err(format!(
                    "the server did not start on {} (exit {status:?}, printed {line:?})",
                    data.display()
                ))
            }
        }
    }

    /// SIGKILL: no shutdown path runs.
    fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// What a request came to.
enum Outcome {
    /// An answer: status, `Retry-After` present, body.
    Answer(u16, bool, Value),
    /// No connection: nothing was sent.
    Refused,
    /// Sent, but no answer came (the process died): it may have happened.
    Lost,
}

fn agent() -> ureq::Agent {
    ureq::Agent::config_builder()
        .http_status_as_error(false)
        .timeout_global(Some(Duration::from_secs(60)))
        .build()
        .into()
}

fn request(agent: &ureq::Agent, method: &str, url: &str, body: Option<(&str, String)>) -> Outcome {
    let builder = ureq::http::Request::builder().method(method).uri(url);
    let result = match body {
        Some((content_type, text)) => builder
            .header("content-type", content_type)
            .body(text)
            .map_err(|e| e.to_string())
            .map(|r| agent.run(r)),
        None => builder
            .body(())
            .map_err(|e| e.to_string())
            .map(|r| agent.run(r)),
    };
    match result {
        Err(_) => Outcome::Refused,
        Ok(Err(ureq::Error::ConnectionFailed)) => Outcome::Refused,
        Ok(Err(ureq::Error::Io(e))) if e.kind() == std::io::ErrorKind::ConnectionRefused => {
            Outcome::Refused
        }
        Ok(Err(_)) => Outcome::Lost,
        Ok(Ok(mut r)) => {
            let status = r.status().as_u16();
            let retry = r.headers().contains_key("retry-after");
            match r.body_mut().read_to_string() {
                Ok(text) => Outcome::Answer(
                    status,
                    retry,
                    serde_json::from_str(&text).unwrap_or(Value::String(text)),
                ),
                Err(_) => Outcome::Lost,
            }
        }
    }
}

/// A design's content as the client last wrote it.
#[derive(Debug, Clone, PartialEq)]
struct Content {
    name: String,
    notes: String,
    size: Value,
    voxels: Vec<String>,
}

impl Content {
    fn of(d: &Value) -> Content {
        let mut voxels: Vec<String> = d["shape"]["voxels"]
            .as_array()
            .map(|a| a.iter().map(Value::to_string).collect())
            .unwrap_or_default();
        voxels.sort();
        Content {
            name: d["name"].as_str().unwrap_or_default().to_string(),
            notes: d["notes"].as_str().unwrap_or_default().to_string(),
            size: d["shape"]["size"].clone(),
            voxels,
        }
    }
}

/// What a design may be: each possibility its content, or `None` (deleted).
/// One possibility once a write or a read settled it; more while a write's
/// answer never came.
#[derive(Debug, Clone)]
struct Expect {
    may_be: Vec<Option<Content>>,
    /// Plans acknowledged with its current shape: they must be listed.
    plans: HashSet<i64>,
}

/// The `id`s of a JSON list of resources.
fn ids(list: &Value) -> HashSet<i64> {
    list.as_array()
        .map(|a| a.iter().filter_map(|r| r["id"].as_i64()).collect())
        .unwrap_or_default()
}

impl Expect {
    /// A read (or a 404 of a write) saw `got`: it must be one of the
    /// possibilities, and is now the one. Says why not otherwise.
    fn observe(&mut self, got: Option<Content>) -> Result<(), String> {
        let ok = self.may_be.contains(&got);
        let was = std::mem::replace(&mut self.may_be, vec![got]);
        if ok {
            Ok(())
        } else {
            Err(format!(
                "reads {:?}, expected one of {was:?}",
                self.may_be[0]
            ))
        }
    }

    fn settled(&self) -> Option<&Option<Content>> {
        match self.may_be.as_slice() {
            [one] => Some(one),
            _ => None,
        }
    }
}

#[derive(Default)]
struct Tally {
    /// (operation, status or `refused`/`lost`) → count.
    outcomes: BTreeMap<(String, String), u64>,
    failures: Vec<String>,
    acknowledged_writes: u64,
    uncertain_writes: u64,
    plans_stored: u64,
    jobs: Vec<i64>,
    sse_events: u64,
}

impl Tally {
    fn count(&mut self, op: &str, outcome: &Outcome) {
        let key = match outcome {
            Outcome::Answer(s, _, _) => s.to_string(),
            Outcome::Refused => "refused".into(),
            Outcome::Lost => "lost".into(),
        };
        *self.outcomes.entry((op.to_string(), key)).or_default() += 1;
    }

    fn fail(&mut self, message: String) {
        if self.failures.len() < 200 {
            self.failures.push(message);
        }
    }
}

struct Shared {
    url: RwLock<String>,
    stop: AtomicBool,
    tally: Mutex<Tally>,
}

/// A small deterministic generator (xorshift64*), one per client.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n.max(1)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A filled box of studs (always buildable): `{name, size, voxels}`.
fn box_shape(rng: &mut Rng) -> Value {
    let (x, y, z) = (1 + rng.below(4), 1 + rng.below(4), 1 + rng.below(3));
    let mut voxels = Vec::new();
    for k in 0..z {
        for j in 0..y {
            for i in 0..x {
                voxels.push(json!([i, j, k]));
            }
        }
    }
    json!({ "name": format!("box {x}x{y}x{z}"), "size": [x + 1, y + 1, z], "voxels": voxels })
}

/// Bodies the server must refuse with a 4xx (content type, path, body).
fn bad_request(rng: &mut Rng) -> (&'static str, &'static str, String) {
    let cases: [(&str, &str, String); 10] = [
        ("application/json", "/api/v1/plan", "{".into()),
        (
            "text/plain",
            "/api/v1/designs",
            r#"{"name":"x","shape":{}}"#.into(),
        ),
        ("application/json", "/api/v1/plan", r#"{"shape":{}}"#.into()),
        (
            "application/json",
            "/api/v1/plan",
            r#"{"shape":{"size":[2,2,1],"voxels":[[5,5,5]]}}"#.into(),
        ),
        (
            "application/json",
            "/api/v1/designs",
            r#"{"name":"","shape":[]}"#.into(),
        ),
        (
            "application/json",
            "/api/v1/check",
            r#"{"shape":{"size":[1,1,1],"voxels":[[0,0,0]]},"plan":{"steps":"no"}}"#.into(),
        ),
        (
            "application/json",
            "/api/v1/stability",
            r#"{"structure":7}"#.into(),
        ),
        (
            "application/json",
            "/api/v1/generate",
            r#"{"count":0}"#.into(),
        ),
        (
            "application/json",
            "/api/v1/jobs",
            r#"{"kind":"dance"}"#.into(),
        ),
        (
            "application/json",
            "/api/v1/plan",
            format!(
                "{{\"max_steps\":1e20,\"shape\":{}}}",
                "[".repeat(rng.below(200) as usize)
            ),
        ),
    ];
    let i = rng.below(cases.len() as u64) as usize;
    cases[i].clone()
}

/// Checks an answer's form: a JSON body, and for errors `{"error", …}`;
/// any 5xx but a 503 with `Retry-After` is a failure.
fn check_form(tally: &mut Tally, op: &str, outcome: &Outcome) {
    if let Outcome::Answer(status, retry, body) = outcome {
        if *status >= 500 && !(*status == 503 && *retry) {
            tally.fail(format!("{op}: {status} {body}"));
        } else if *status >= 400 && !body["error"].is_string() {
            tally.fail(format!("{op}: {status} without an error body: {body}"));
        }
    }
}

struct Client {
    shared: Arc<Shared>,
    agent: ureq::Agent,
    rng: Rng,
    designs: HashMap<i64, Expect>,
    /// Designs whose creation was sent but not answered: they may exist
    /// under an id never learnt; the final list may hold them.
    unknown_creations: u64,
}

impl Client {
    fn url(&self, path: &str) -> String {
        format!(
            "{}{path}",
            self.shared
                .url
                .read()
                .map(|u| u.clone())
                .unwrap_or_default()
        )
    }

    /// One request; while the server is down (refused), a short pause
    /// instead of a busy loop.
    fn call(&self, method: &str, path: &str, body: Option<Value>) -> Outcome {
        let body = body.map(|b| ("application/json", b.to_string()));
        let out = request(&self.agent, method, &self.url(path), body);
        if matches!(out, Outcome::Refused) {
            std::thread::sleep(Duration::from_millis(20));
        }
        out
    }

    fn record(&self, op: &str, outcome: &Outcome) {
        let mut t = self.shared.tally.lock().unwrap();
        t.count(op, outcome);
        check_form(&mut t, op, outcome);
    }

    fn fail(&self, message: String) {
        self.shared.tally.lock().unwrap().fail(message);
    }

    fn write_acknowledged(&self, certain: bool) {
        let mut t = self.shared.tally.lock().unwrap();
        if certain {
            t.acknowledged_writes += 1;
        } else {
            t.uncertain_writes += 1;
        }
    }

    fn run(&mut self) {
        while !self.shared.stop.load(Ordering::Relaxed) {
            let pick = self.rng.below(100);
            match pick {
                0..=19 => self.create(),
                20..=31 => self.update(),
                32..=41 => self.read_one(),
                42..=47 => self.delete(),
                48..=61 => self.plan_and_store(),
                62..=69 => self.job(),
                70..=73 => self.list(),
                _ => self.bad_input(),
            }
        }
    }

    fn some_design(&mut self) -> Option<i64> {
        let ids: Vec<i64> = self.designs.keys().copied().collect();
        if ids.is_empty() {
            return None;
        }
        Some(ids[self.rng.below(ids.len() as u64) as usize])
    }

    fn create(&mut self) {
        let shape = box_shape(&mut self.rng);
        let name = format!("soak {}", self.rng.below(1_000_000));
        let notes = format!("created with {}", shape["name"]);
        let out = self.call(
            "POST",
            "/api/v1/designs",
            Some(json!({ "name": name, "shape": shape, "notes": notes })),
        );
        self.record("create design", &out);
        match out {
            Outcome::Answer(201, _, d) => {
                let Some(id) = d["id"].as_i64() else {
                    return self.fail(format!("create design: no id in {d}"));
                };
                let content = Content::of(&d);
                let sent = Content::of(&json!({ "name": name, "notes": notes, "shape": shape }));
                if content != sent {
                    self.fail(format!("create design {id}: answered {d}"));
                }
                self.designs.insert(
                    id,
                    Expect {
                        may_be: vec![Some(sent)],
                        plans: HashSet::new(),
                    },
                );
                self.write_acknowledged(true);
            }
            Outcome::Lost => {
                self.unknown_creations += 1;
                self.write_acknowledged(false);
            }
            _ => {}
        }
    }

    fn update(&mut self) {
        let Some(id) = self.some_design() else { return };
        let new_shape = self.rng.below(3) == 0;
        let mut body = json!({ "notes": format!("note {}", self.rng.below(1_000_000)) });
        if self.rng.below(2) == 0 {
            body["name"] = json!(format!("renamed {}", self.rng.below(1_000_000)));
        }
        if new_shape {
            body["shape"] = box_shape(&mut self.rng);
        }
        let out = self.call("PUT", &format!("/api/v1/designs/{id}"), Some(body.clone()));
        self.record("update design", &out);
        let Some(e) = self.designs.get_mut(&id) else {
            return;
        };
        let applied = |c: &Option<Content>| {
            c.as_ref().map(|c| {
                let mut c = c.clone();
                if let Some(n) = body["name"].as_str() {
                    c.name = n.to_string();
                }
                c.notes = body["notes"].as_str().unwrap_or_default().to_string();
                if new_shape {
                    c = Content::of(
                        &json!({ "name": c.name, "notes": c.notes, "shape": body["shape"] }),
                    );
                }
                c
            })
        };
        match out {
            Outcome::Answer(200, _, d) => {
                // It existed, so any deleted possibility is gone.
                let after: Vec<Option<Content>> = e
                    .may_be
                    .iter()
                    .filter(|c| c.is_some())
                    .map(applied)
                    .collect();
                let got = Some(Content::of(&d));
                if !after.contains(&got) {
                    let message =
                        format!("update design {id}: answered {d}, expected one of {after:?}");
                    self.shared.tally.lock().unwrap().fail(message);
                }
                e.may_be = vec![got];
                if new_shape {
                    e.plans.clear();
                }
                self.write_acknowledged(true);
            }
            Outcome::Answer(404, _, _) => {
                if let Err(why) = e.observe(None) {
                    let message = format!("update design {id}: 404: {why}");
                    self.shared.tally.lock().unwrap().fail(message);
                }
            }
            Outcome::Lost => {
                let mut more: Vec<Option<Content>> = e.may_be.iter().map(applied).collect();
                e.may_be.append(&mut more);
                e.may_be.dedup();
                if new_shape {
                    e.plans.clear();
                }
                self.write_acknowledged(false);
            }
            _ => {}
        }
    }

    fn read_one(&mut self) {
        let Some(id) = self.some_design() else { return };
        let out = self.call("GET", &format!("/api/v1/designs/{id}"), None);
        self.record("read design", &out);
        self.settle(id, &out);
        if self.rng.below(2) == 0 {
            let out = self.call("GET", &format!("/api/v1/designs/{id}/plans"), None);
            self.record("list plans", &out);
            self.check_plans(id, &out);
        }
    }

    /// A read of design `id` must be one of its possibilities; it settles it.
    fn settle(&mut self, id: i64, out: &Outcome) {
        let Some(e) = self.designs.get_mut(&id) else {
            return;
        };
        let got = match out {
            Outcome::Answer(200, _, d) => Some(Content::of(d)),
            Outcome::Answer(404, _, _) => None,
            _ => return,
        };
        if let Err(why) = e.observe(got) {
            self.shared
                .tally
                .lock()
                .unwrap()
                .fail(format!("design {id} {why}"));
        }
    }

    fn check_plans(&mut self, id: i64, out: &Outcome) {
        let Some(e) = self.designs.get(&id) else {
            return;
        };
        if let Outcome::Answer(200, _, list) = out {
            let listed = ids(list);
            let missing: Vec<&i64> = e.plans.difference(&listed).collect();
            if !missing.is_empty() {
                let message = format!("design {id}: acknowledged plans {missing:?} are not listed");
                self.shared.tally.lock().unwrap().fail(message);
            }
        }
    }

    fn delete(&mut self) {
        let Some(id) = self.some_design() else { return };
        let out = self.call("DELETE", &format!("/api/v1/designs/{id}"), None);
        self.record("delete design", &out);
        let Some(e) = self.designs.get_mut(&id) else {
            return;
        };
        match out {
            Outcome::Answer(204, _, _) => {
                e.may_be = vec![None];
                e.plans.clear();
                self.write_acknowledged(true);
            }
            Outcome::Answer(404, _, _) => {
                if let Err(why) = e.observe(None) {
                    let message = format!("delete design {id}: 404: {why}");
                    self.shared.tally.lock().unwrap().fail(message);
                }
            }
            Outcome::Lost => {
                e.may_be.push(None);
                e.plans.clear();
                self.write_acknowledged(false);
            }
            _ => {}
        }
    }

    /// Plans a settled design's shape and stores the plan with it.
    fn plan_and_store(&mut self) {
        let Some(id) = self.some_design() else { return };
        let Some(Some(content)) = self.designs.get(&id).and_then(Expect::settled).cloned() else {
            return;
        };
        let voxels: Vec<Value> = content
            .voxels
            .iter()
            .filter_map(|v| serde_json::from_str(v).ok())
            .collect();
        let shape = json!({ "name": "soak", "size": content.size, "voxels": voxels });
        let out = self.call(
            "POST",
            "/api/v1/plan",
            Some(json!({ "shape": shape, "time_limit_s": 5 })),
        );
        self.record("plan", &out);
        let Outcome::Answer(200, _, answer) = out else {
            return;
        };
        let out = self.call(
            "POST",
            &format!("/api/v1/designs/{id}/plans"),
            Some(json!({ "plan": answer["plan"] })),
        );
        self.record("store plan", &out);
        let Some(e) = self.designs.get_mut(&id) else {
            return;
        };
        match out {
            Outcome::Answer(201, _, p) => {
                if let Some(pid) = p["id"].as_i64() {
                    e.plans.insert(pid);
                    self.shared.tally.lock().unwrap().plans_stored += 1;
                    self.write_acknowledged(true);
                }
            }
            // Its shape changed under a lost write: settle by reading.
            Outcome::Answer(404 | 422, _, _) if e.may_be.len() > 1 => {}
            Outcome::Lost => self.write_acknowledged(false),
            _ => {}
        }
    }

    /// Starts a plan job; follows its events for a while or cancels it.
    fn job(&mut self) {
        let side = 3 + self.rng.below(4);
        let mut voxels = Vec::new();
        for k in 0..3 {
            for j in 0..side {
                for i in 0..side {
                    if (i + j + k) % 5 != 0 {
                        voxels.push(json!([i, j, k]));
                    }
                }
            }
        }
        let shape = json!({ "name": "soak job", "size": [side, side, 3], "voxels": voxels });
        let out = self.call(
            "POST",
            "/api/v1/plan?async=true",
            Some(json!({ "shape": shape, "time_limit_s": 20 })),
        );
        self.record("start job", &out);
        let Outcome::Answer(202, _, job) = out else {
            return;
        };
        let Some(id) = job["id"].as_i64() else {
            return self.fail(format!("start job: no id in {job}"));
        };
        self.shared.tally.lock().unwrap().jobs.push(id);
        self.write_acknowledged(true);
        if self.rng.below(3) == 0 {
            let out = self.call("DELETE", &format!("/api/v1/jobs/{id}"), None);
            self.record("cancel job", &out);
        } else {
            self.follow(id);
        }
    }

    /// Reads a job's Server-Sent Events for up to a few seconds.
    fn follow(&mut self, id: i64) {
        let agent: ureq::Agent = ureq::Agent::config_builder()
            .http_status_as_error(false)
            .timeout_global(Some(Duration::from_secs(1 + self.rng.below(5))))
            .build()
            .into();
        let Ok(mut r) = agent
            .get(self.url(&format!("/api/v1/jobs/{id}/events")))
            .call()
        else {
            return;
        };
        let status = r.status().as_u16();
        let mut events = 0;
        for line in BufReader::new(r.body_mut().as_reader()).lines() {
            let Ok(line) = line else { break };
            if let Some(d) = line.strip_prefix("data: ") {
                events += 1;
                if serde_json::from_str::<Value>(d).is_err() {
                    self.fail(format!("job {id}: an event's data is not JSON: {d}"));
                }
            }
        }
        let mut t = self.shared.tally.lock().unwrap();
        t.count("follow job", &Outcome::Answer(status, false, Value::Null));
        t.sse_events += events;
        if status != 200 {
            t.fail(format!("follow job {id}: {status}"));
        }
    }

    fn list(&mut self) {
        let out = self.call("GET", "/api/v1/designs", None);
        self.record("list designs", &out);
        if let Outcome::Answer(200, _, list) = &out {
            let listed = ids(list);
            for (id, e) in &self.designs {
                if let Some(settled) = e.settled() {
                    if settled.is_some() != listed.contains(id) {
                        let message = format!(
                            "design {id}: listed {}, expected {settled:?}",
                            listed.contains(id)
                        );
                        self.shared.tally.lock().unwrap().fail(message);
                    }
                }
            }
        }
    }

    fn bad_input(&mut self) {
        let (content_type, path, body) = bad_request(&mut self.rng);
        let out = request(
            &self.agent,
            "POST",
            &self.url(path),
            Some((content_type, body.clone())),
        );
        if matches!(out, Outcome::Refused) {
            std::thread::sleep(Duration::from_millis(20));
        }
        self.record("bad input", &out);
        if let Outcome::Answer(status, _, v) = &out {
            if !(400..500).contains(status) {
                self.fail(format!("bad input to {path} ({body:.80}): {status} {v}"));
            }
        }
    }
}

/// The run's figures.
struct Report {
    minutes: f64,
    kills: u64,
    restart_ms: Vec<f64>,
    interrupted_at_start: u64,
    tally: Tally,
    designs_checked: u64,
    designs_present: u64,
    designs_deleted: u64,
    designs_uncertain: u64,
    plans_checked: u64,
    jobs_checked: u64,
    failures: Vec<String>,
}

impl std::fmt::Display for Report {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (mut answered, mut refused, mut lost) = (0u64, 0u64, 0u64);
        for ((_, outcome), n) in &self.tally.outcomes {
            match outcome.as_str() {
                "refused" => refused += n,
                "lost" => lost += n,
                _ => answered += n,
            }
        }
        writeln!(
            f,
            "soak: {:.1} min, {answered} requests answered, {lost} cut off by a kill, {refused} refused while the server was down; {} kills (kill -9) and restarts",
            self.minutes, self.kills
        )?;
        let mut ms = self.restart_ms.clone();
        ms.sort_by(f64::total_cmp);
        if let (Some(lo), Some(hi)) = (ms.first(), ms.last()) {
            writeln!(f, "  restart to serving: {lo:.0}..{hi:.0} ms (median {:.0}); jobs marked interrupted at start: {}", ms[ms.len() / 2], self.interrupted_at_start)?;
        }
        writeln!(f, "  by operation and outcome:")?;
        let mut by_op: BTreeMap<&str, Vec<String>> = BTreeMap::new();
        for ((op, status), n) in &self.tally.outcomes {
            by_op.entry(op).or_default().push(format!("{status}: {n}"));
        }
        for (op, parts) in by_op {
            writeln!(f, "    {op:<14} {}", parts.join(", "))?;
        }
        writeln!(
            f,
            "  writes acknowledged: {}, sent but unanswered (either outcome accepted): {}; plans stored: {}; jobs started: {}; SSE events read: {}",
            self.tally.acknowledged_writes, self.tally.uncertain_writes, self.tally.plans_stored, self.tally.jobs.len(), self.tally.sse_events
        )?;
        writeln!(
            f,
            "  after the last restart: {} designs checked ({} present, {} deleted, {} settled by the check), {} acknowledged plans listed, {} acknowledged jobs found",
            self.designs_checked, self.designs_present, self.designs_deleted, self.designs_uncertain, self.plans_checked, self.jobs_checked
        )?;
        if self.failures.is_empty() {
            writeln!(f, "  failures: 0")
        } else {
            writeln!(f, "  failures: {}", self.failures.len())?;
            for m in &self.failures {
                writeln!(f, "    {m}")?;
            }
            Ok(())
        }
    }
}

fn run(args: &Args, binary: &Path, data: &Path) -> Result<Report, String> {
    let mut server = Server::start(binary, data)?;
    let shared = Arc::new(Shared {
        url: RwLock::new(server.url.clone()),
        stop: AtomicBool::new(false),
        tally: Mutex::new(Tally::default()),
    });
    let mut rng = Rng(args.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let clients: Vec<_> = (0..args.clients)
        .map(|i| {
            let client = Client {
                shared: shared.clone(),
                agent: agent(),
                rng: Rng((args.seed + 1 + i as u64).wrapping_mul(0x2545_F491_4F6C_DD1D) | 1),
                designs: HashMap::new(),
                unknown_creations: 0,
            };
            std::thread::spawn(move || {
                let mut client = client;
                client.run();
                (client.designs, client.unknown_creations)
            })
        })
        .collect();
    let started = Instant::now();
    let end = started + Duration::from_secs_f64(args.minutes * 60.0);
    let (mut kills, mut restart_ms, mut interrupted) = (0u64, Vec::new(), 0u64);
    let mut restart = |server: &mut Server, kills: &mut u64| -> Result<(), String> {
        server.kill();
        *kills += 1;
        let t = Instant::now();
        *server = Server::start(binary, data)?;
        let health = request(
            &agent(),
            "GET",
            &format!("{}/api/v1/health", server.url),
            None,
        );
        restart_ms.push(t.elapsed().as_secs_f64() * 1e3);
        match health {
            Outcome::Answer(200, _, h) => {
                interrupted += h["interrupted_at_start"].as_u64().unwrap_or(0);
            }
            _ => return Err("the restarted server does not answer /health".into()),
        }
        if let Ok(mut u) = shared.url.write() {
            *u = server.url.clone();
        }
        Ok(())
    };
    let mut failure = None;
    while Instant::now() < end {
        let wait = args.kill_every * (0.5 + rng.unit());
        let until = (Instant::now() + Duration::from_secs_f64(wait)).min(end);
        while Instant::now() < until {
            std::thread::sleep(Duration::from_millis(50));
        }
        if Instant::now() < end {
            if let Err(e) = restart(&mut server, &mut kills) {
                failure = Some(e);
                break;
            }
        }
    }
    shared.stop.store(true, Ordering::Relaxed);
    let mut owned: Vec<(HashMap<i64, Expect>, u64)> = Vec::new();
    for c in clients {
        owned.push(c.join().map_err(|_| "a client thread panicked")?);
    }
    // The last state is a state after a crash too.
    if failure.is_none() {
        if let Err(e) = restart(&mut server, &mut kills) {
            failure = Some(e);
        }
    }
    let mut tally = std::mem::take(&mut *shared.tally.lock().map_err(|_| "tally poisoned")?);
    let mut report = Report {
        minutes: started.elapsed().as_secs_f64() / 60.0,
        kills,
        restart_ms,
        interrupted_at_start: interrupted,
        designs_checked: 0,
        designs_present: 0,
        designs_deleted: 0,
        designs_uncertain: 0,
        plans_checked: 0,
        jobs_checked: 0,
        failures: Vec::new(),
        tally: Tally::default(),
    };
    if let Some(e) = failure {
        tally.fail(e);
    } else {
        verify(&server.url, &owned, &mut tally, &mut report);
    }
    server.kill();
    report.failures = std::mem::take(&mut tally.failures);
    report.tally = tally;
    Ok(report)
}

/// After the last restart: every design is one of its possibilities, every
/// acknowledged plan is listed, every acknowledged job is found.
fn verify(
    url: &str,
    owned: &[(HashMap<i64, Expect>, u64)],
    tally: &mut Tally,
    report: &mut Report,
) {
    let agent = agent();
    let get = |path: &str| request(&agent, "GET", &format!("{url}{path}"), None);
    let listed: HashSet<i64> = match get("/api/v1/designs") {
        Outcome::Answer(200, _, list) => ids(&list),
        _ => {
            tally.fail("GET /designs after the last restart failed".into());
            return;
        }
    };
    let mut known: HashSet<i64> = HashSet::new();
    let mut unknown_creations = 0;
    for (designs, unknown) in owned {
        unknown_creations += unknown;
        for (id, e) in designs {
            known.insert(*id);
            report.designs_checked += 1;
            let got = match get(&format!("/api/v1/designs/{id}")) {
                Outcome::Answer(200, _, d) => Some(Content::of(&d)),
                Outcome::Answer(404, _, _) => None,
                _ => {
                    tally.fail(format!("GET /designs/{id} after the last restart failed"));
                    continue;
                }
            };
            if e.may_be.len() > 1 {
                report.designs_uncertain += 1;
            }
            if !e.may_be.contains(&got) {
                tally.fail(format!(
                    "design {id} after the last restart: {got:?}, expected one of {:?}",
                    e.may_be
                ));
            }
            if got.is_some() != listed.contains(id) {
                tally.fail(format!(
                    "design {id}: GET and the list disagree after the last restart"
                ));
            }
            match got {
                Some(_) => {
                    report.designs_present += 1;
                    if !e.plans.is_empty() {
                        if let Outcome::Answer(200, _, plans) =
                            get(&format!("/api/v1/designs/{id}/plans"))
                        {
                            let listed = ids(&plans);
                            for pid in &e.plans {
                                if listed.contains(pid) {
                                    report.plans_checked += 1;
                                } else {
                                    tally
                                        .fail(format!("design {id}: acknowledged plan {pid} lost"));
                                }
                            }
                        }
                    }
                }
                None => report.designs_deleted += 1,
            }
        }
    }
    let strangers = listed.difference(&known).count() as u64;
    if strangers > unknown_creations {
        tally.fail(format!(
            "{strangers} listed designs no client created (at most {unknown_creations} creations went unanswered)"
        ));
    }
    let jobs = tally.jobs.clone();
    for id in jobs {
        match get(&format!("/api/v1/jobs/{id}")) {
            Outcome::Answer(200, _, j) if j["status"].is_string() => report.jobs_checked += 1,
            other => {
                let what = match other {
                    Outcome::Answer(s, _, v) => format!("{s} {v}"),
                    _ => "no answer".into(),
                };
                tally.fail(format!(
                    "acknowledged job {id} after the last restart: {what}"
                ));
            }
        }
    }
}
