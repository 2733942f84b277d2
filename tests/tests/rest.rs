//! End to end over HTTP: the real `brickplan serve` process on an ephemeral
//! port with a temporary data folder, driven like a client would: every
//! endpoint, bad and hostile input, 64 concurrent plans, a job's progress
//! over Server-Sent Events and its cancellation, and a `kill -9` followed by a
//! restart on the same data (designs intact, the running job marked
//! interrupted).

mod common;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

use common::agent;
use serde_json::{json, Value};

fn assets() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets")
}

struct Server {
    child: Child,
    url: String,
}

impl Server {
    fn start(data: &Path) -> Server {
        Server::start_with(data, 2, 128)
    }

    fn start_with(data: &Path, workers: usize, queue: usize) -> Server {
        let (workers, queue) = (workers.to_string(), queue.to_string());
        let (child, url) = common::serve(
            data,
            &data.join("no-web-app"),
            &["--workers", &workers, "--queue", &queue],
        );
        Server { child, url }
    }

    fn kill(&mut self) {
        let _ = self.child.kill(); // SIGKILL: no shutdown path runs.
        let _ = self.child.wait();
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.kill();
    }
}

fn answer(r: Result<ureq::http::Response<ureq::Body>, ureq::Error>) -> (u16, Value) {
    let mut r = r.unwrap();
    let status = r.status().as_u16();
    let text = r.body_mut().read_to_string().unwrap_or_default();
    let v = serde_json::from_str(&text).unwrap_or(Value::String(text));
    (status, v)
}

fn get(s: &Server, path: &str) -> (u16, Value) {
    answer(agent().get(format!("{}{path}", s.url)).call())
}

fn post_text(s: &Server, path: &str, body: &str) -> (u16, Value) {
    answer(
        agent()
            .post(format!("{}{path}", s.url))
            .header("content-type", "application/json")
            .send(body),
    )
}

fn post(s: &Server, path: &str, body: &Value) -> (u16, Value) {
    post_text(s, path, &body.to_string())
}

/// POSTs `len` bytes of JSON padding over a raw connection; (status, body).
fn oversize_post(s: &Server, path: &str, len: usize) -> (u16, Value) {
    use std::io::{Read, Write};
    let host = s.url.trim_start_matches("http://").to_string();
    let mut conn = std::net::TcpStream::connect(&host).unwrap();
    let mut writer = conn.try_clone().unwrap();
    let head = format!(
        "POST {path} HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json\r\nContent-Length: {len}\r\nConnection: close\r\n\r\n"
    );
    let sender = std::thread::spawn(move || {
        let _ = writer.write_all(head.as_bytes());
        let _ = writer.write_all(&vec![b' '; len]);
    });
    let mut text = String::new();
    let _ = conn.read_to_string(&mut text);
    let _ = sender.join();
    let status: u16 = text
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let body = text.split("\r\n\r\n").nth(1).unwrap_or("");
    (status, serde_json::from_str(body).unwrap_or(Value::Null))
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("brickplan-rest-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn shape(name: &str) -> Value {
    let p = assets().join("shapes").join(format!("{name}.json"));
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()
}

fn benchmark(set: &str, file: &str) -> Value {
    let p = assets().join("benchmarks").join(set).join(file);
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()
}

/// A shape the planner cannot finish in minutes: a two-layer 8×8 table top
/// on a single 1×1 leg at its corner. Every brick of the top adds torque on the
/// leg's one stud, so the search keeps finding partial tops that pass and
/// later ones that break it, across the many tilings of the top.
fn unfinishable() -> Value {
    let mut voxels: Vec<[u32; 3]> = (0..4).map(|z| [0, 0, z]).collect();
    for z in 4..6 {
        for x in 0..8 {
            for y in 0..8 {
                voxels.push([x, y, z]);
            }
        }
    }
    json!({ "name": "corner_table", "size": [8, 8, 6], "voxels": voxels })
}

fn assert_error(v: &Value, status: u16, want: u16) {
    assert_eq!(status, want, "{v}");
    assert!(v["error"].is_string(), "an error body: {v}");
    assert!(v.get("detail").is_some(), "with detail: {v}");
}

#[test]
fn every_endpoint_answers() {
    let data = temp_dir("endpoints");
    let s = Server::start(&data);
    let (st, h) = get(&s, "/api/v1/health");
    assert_eq!((st, h["status"].as_str()), (200, Some("ok")), "{h}");
    // CORS is off: no cross-origin grant, even when asked.
    let r = agent()
        .get(format!("{}/api/v1/health", s.url))
        .header("origin", "http://elsewhere.example")
        .call()
        .unwrap();
    assert!(r.headers().get("access-control-allow-origin").is_none());
    let (st, lib) = get(&s, "/api/v1/library");
    assert_eq!(st, 200);
    assert_eq!(lib["bricks"].as_array().unwrap().len(), 8, "{lib}");
    let (st, doc) = get(&s, "/api/v1/openapi.json");
    assert_eq!(st, 200);
    for p in [
        "/api/v1/plan",
        "/api/v1/check",
        "/api/v1/stability",
        "/api/v1/mask",
        "/api/v1/generate",
        "/api/v1/designs/{id}/plans",
        "/api/v1/jobs/{id}/events",
    ] {
        assert!(doc["paths"].get(p).is_some(), "OpenAPI lists {p}");
    }
    assert!(doc["components"]["schemas"].get("PlanRequest").is_some());
    // The web app: a page saying how to build it when it is absent.
    let (st, page) = get(&s, "/");
    assert_eq!(st, 200);
    assert!(
        page.as_str().unwrap().contains("frontend/build.sh"),
        "{page}"
    );
    // Nothing outside the web app's folder is served, however the path is
    // spelled, and a missing file is a 404.
    for p in [
        "/../Cargo.toml",
        "/%2e%2e/Cargo.toml",
        "/..%2fCargo.toml",
        "/nope.js",
    ] {
        let (st, _) = get(&s, p);
        assert_eq!(st, 404, "{p}");
    }

    // Plan, then check the plan, then break it and check again.
    let arch = shape("arch");
    let (st, out) = post(
        &s,
        "/api/v1/plan",
        &json!({ "shape": arch, "time_limit_s": 30 }),
    );
    assert_eq!(st, 200, "{out}");
    let plan = out["plan"].clone();
    assert!(out["stats"]["nodes"].as_u64().unwrap() > 0);
    let (st, rep) = post(&s, "/api/v1/check", &json!({ "shape": arch, "plan": plan }));
    assert_eq!((st, rep["valid"].as_bool()), (200, Some(true)), "{rep}");
    let mut broken = plan.clone();
    let steps = broken["steps"].as_array_mut().unwrap();
    let last = steps.len() - 1;
    steps.swap(0, last);
    let (st, rep) = post(
        &s,
        "/api/v1/check",
        &json!({ "shape": arch, "plan": broken }),
    );
    assert_eq!((st, rep["valid"].as_bool()), (200, Some(false)), "{rep}");
    assert!(rep["fault"]["constraint"].is_string(), "{rep}");

    // Stability of the finished structure: a score per brick.
    let (st, an) = post(&s, "/api/v1/stability", &json!({ "structure": plan }));
    assert_eq!(st, 200, "{an}");
    assert_eq!(
        an["scores"].as_array().unwrap().len(),
        plan["steps"].as_array().unwrap().len()
    );
    assert_eq!(an["stable"], true);

    // The mask after the first step: valid actions, and why others fail.
    let first = json!({ "steps": [plan["steps"][0]] });
    let (st, m) = post(
        &s,
        "/api/v1/mask",
        &json!({ "shape": arch, "plan_so_far": first, "reasons": true }),
    );
    assert_eq!(st, 200, "{m}");
    assert!(!m["valid"].as_array().unwrap().is_empty(), "{m}");
    let rejected = m["rejected"].as_array().unwrap();
    assert!(
        rejected.iter().any(|r| r["constraint"] == "collision"),
        "{m}"
    );

    // Generated shapes come with witnesses that check.
    let (st, g) = post(
        &s,
        "/api/v1/generate",
        &json!({ "count": 2, "seed": 5, "max_steps": 6 }),
    );
    assert_eq!(st, 200, "{g}");
    for item in g["shapes"].as_array().unwrap() {
        let (st, rep) = post(
            &s,
            "/api/v1/check",
            &json!({ "shape": item["shape"], "plan": item["plan"] }),
        );
        assert_eq!((st, rep["valid"].as_bool()), (200, Some(true)), "{rep}");
    }

    // An impossible shape: 422 with the reason.
    let table = json!({ "name": "float", "size": [2, 1, 3], "voxels": [[0, 0, 2], [1, 0, 2]] });
    let (st, e) = post(&s, "/api/v1/plan", &json!({ "shape": table }));
    assert_error(&e, st, 422);
    assert_eq!(e["detail"]["kind"], "impossible", "{e}");
    drop(s);
    let _ = std::fs::remove_dir_all(&data);
}

#[test]
fn bad_input_gets_4xx_with_a_json_error() {
    let data = temp_dir("bad");
    let s = Server::start(&data);
    let arch = shape("arch");
    let (st, e) = post_text(&s, "/api/v1/plan", "{\"shape\": ");
    assert_error(&e, st, 400);
    let (st, e) = post(&s, "/api/v1/plan", &json!({ "shape": "stairs" }));
    assert_error(&e, st, 422);
    let (st, e) = post(&s, "/api/v1/plan", &json!({ "shape": arch, "seed": "x" }));
    assert_error(&e, st, 422);
    assert_eq!(
        e["detail"], "seed: invalid type: string \"x\", expected u64",
        "{e}"
    );
    let (st, e) = post(
        &s,
        "/api/v1/plan",
        &json!({ "shape": arch, "planner": "mcts", "iterations": 0 }),
    );
    assert_error(&e, st, 422);
    // The step limit's bounds, in the words the page's planner uses too
    // (both check requests through `service::plan`).
    for n in [0, 20_000] {
        let (st, e) = post(
            &s,
            "/api/v1/plan",
            &json!({ "shape": arch, "max_steps": n }),
        );
        assert_error(&e, st, 422);
        assert_eq!(e["error"], "max_steps", "{e}");
        assert_eq!(e["detail"], "max_steps: expected 1..=10000", "{e}");
    }
    let (st, e) = post(&s, "/api/v1/plan", &json!({ "shape": {} }));
    assert_error(&e, st, 422);
    assert!(
        e["detail"]
            .as_str()
            .unwrap_or("")
            .starts_with("shape: expected a shape"),
        "{e}"
    );
    let (st, e) = post(
        &s,
        "/api/v1/plan",
        &json!({ "shape": arch, "mask": "strong" }),
    );
    assert_error(&e, st, 422);
    let (st, e) = post(
        &s,
        "/api/v1/plan",
        &json!({ "shape": arch, "time_limit_s": -1 }),
    );
    assert_error(&e, st, 422);
    let (st, e) = post(
        &s,
        "/api/v1/plan",
        &json!({ "shape": arch, "time_limit_s": 1e9 }),
    );
    assert_error(&e, st, 422);
    let (st, e) = post(
        &s,
        "/api/v1/plan",
        &json!({ "shape": { "name": "v", "size": [4, 4, 4], "voxels": [[9, 0, 0]] } }),
    );
    assert_error(&e, st, 422);
    assert!(e["detail"].as_str().unwrap().contains("voxels[0]"), "{e}");
    // Grids over 64 per side are not solved.
    let wide = json!({ "name": "w", "size": [100, 2, 2], "voxels": [[0, 0, 0]] });
    let (st, e) = post(&s, "/api/v1/plan", &json!({ "shape": wide }));
    assert_error(&e, st, 422);
    // Bodies over 2 MiB: the server answers 413 (maybe before the client
    // has sent it all, so the body goes out from another thread).
    let (st, e) = oversize_post(&s, "/api/v1/plan", 3 << 20);
    assert_error(&e, st, 413);
    // Unknown ids and endpoints.
    for path in [
        "/api/v1/designs/999",
        "/api/v1/jobs/999",
        "/api/v1/designs/999/plans",
        "/api/v1/nothing",
    ] {
        let (st, e) = get(&s, path);
        assert_error(&e, st, 404);
    }
    // Errors axum raises itself are JSON too: a non-numeric id, a bad query,
    // a method the route lacks.
    let (st, e) = get(&s, "/api/v1/designs/abc");
    assert_error(&e, st, 400);
    let (st, e) = post(&s, "/api/v1/plan?async=maybe", &json!({ "shape": arch }));
    assert_error(&e, st, 400);
    let (st, e) = answer(
        agent()
            .patch(format!("{}/api/v1/designs", s.url))
            .send("{}"),
    );
    assert_error(&e, st, 405);
    let (st, e) = post(&s, "/api/v1/designs", &json!({ "name": "", "shape": arch }));
    assert_error(&e, st, 422);
    // Names are counted in characters, as the document's maxLength is.
    for (name, status) in [
        ("é".repeat(200), 201),
        ("é".repeat(201), 422),
        ("   ".into(), 422),
    ] {
        let (st, d) = post(
            &s,
            "/api/v1/designs",
            &json!({ "name": name, "shape": arch }),
        );
        assert_eq!(st, status, "{} characters: {d}", name.chars().count());
    }
    let (st, e) = post(
        &s,
        "/api/v1/plan?async=true&sync=no",
        &json!({ "shape": arch }),
    );
    assert_error(&e, st, 400);
    let (st, e) = post(&s, "/api/v1/generate", &json!({ "count": 0 }));
    assert_error(&e, st, 422);
    let (st, e) = post(
        &s,
        "/api/v1/stability",
        &json!({ "structure": { "steps": [] } }),
    );
    assert_error(&e, st, 422);
    // Structures and replays are bounded (each step is an LP).
    let many: Vec<Value> = (0..1025)
        .map(|i| json!({ "brick_id": 10, "x": i % 64, "y": i / 64, "z": 0, "ori": 0 }))
        .collect();
    let (st, e) = post(
        &s,
        "/api/v1/stability",
        &json!({ "structure": { "steps": many } }),
    );
    assert_error(&e, st, 422);
    assert_eq!(e["detail"]["limit"], 1024, "{e}");
    let (st, e) = post(
        &s,
        "/api/v1/mask",
        &json!({ "shape": arch, "plan_so_far": { "steps": [{ "brick_id": 2, "x": 30, "y": 0, "z": 0, "ori": 0 }] } }),
    );
    assert_error(&e, st, 422);
    // The server is still fine.
    assert_eq!(get(&s, "/api/v1/health").0, 200);
    drop(s);
    let _ = std::fs::remove_dir_all(&data);
}

#[test]
fn sixty_four_concurrent_plans_are_all_answered() {
    let data = temp_dir("load");
    let s = Server::start(&data);
    let body = json!({ "shape": shape("arch"), "time_limit_s": 30 }).to_string();
    let url = format!("{}/api/v1/plan", s.url);
    let started = Instant::now();
    let handles: Vec<_> = (0..64)
        .map(|_| {
            let (url, body) = (url.clone(), body.clone());
            std::thread::spawn(move || {
                let t = Instant::now();
                let (st, v) = answer(
                    agent()
                        .post(&url)
                        .header("content-type", "application/json")
                        .send(&body),
                );
                (st, v, t.elapsed())
            })
        })
        .collect();
    let mut ms: Vec<f64> = Vec::new();
    for h in handles {
        let (st, v, t) = h.join().unwrap();
        assert_eq!(st, 200, "{v}");
        assert!(!v["plan"]["steps"].as_array().unwrap().is_empty());
        ms.push(t.as_secs_f64() * 1e3);
    }
    ms.sort_by(f64::total_cmp);
    eprintln!(
        "64 concurrent plans: all answered in {:.0} ms; p50 {:.0} ms, max {:.0} ms",
        started.elapsed().as_secs_f64() * 1e3,
        ms[31],
        ms[63]
    );
    drop(s);
    let _ = std::fs::remove_dir_all(&data);
}

/// Reads SSE events (name, data) until the stream ends.
fn events(s: &Server, job: i64) -> Vec<(String, Value)> {
    let mut r = agent()
        .get(format!("{}/api/v1/jobs/{job}/events", s.url))
        .call()
        .unwrap();
    assert_eq!(r.status().as_u16(), 200);
    let reader = BufReader::new(r.body_mut().as_reader());
    let (mut out, mut name) = (Vec::new(), String::new());
    for line in reader.lines() {
        let line = line.unwrap();
        if let Some(n) = line.strip_prefix("event: ") {
            name = n.to_string();
        } else if let Some(d) = line.strip_prefix("data: ") {
            out.push((name.clone(), serde_json::from_str(d).unwrap()));
        }
    }
    out
}

#[test]
fn a_job_streams_progress_and_can_be_cancelled() {
    let data = temp_dir("jobs");
    let s = Server::start(&data);
    // A job that finishes: progress, then done with the plan.
    let (st, job) = post(
        &s,
        "/api/v1/plan?async=true",
        &json!({ "shape": benchmark("handmade", "gallows.json"), "time_limit_s": 60 }),
    );
    assert_eq!(st, 202, "{job}");
    let id = job["id"].as_i64().unwrap();
    let ev = events(&s, id);
    let (last, data_last) = ev.last().unwrap();
    assert_eq!(last, "done", "{ev:?}");
    assert!(!data_last["result"]["plan"]["steps"]
        .as_array()
        .unwrap()
        .is_empty());
    assert!(
        ev[..ev.len() - 1].iter().all(|e| e.0 == "progress"),
        "{ev:?}"
    );
    let (_, j) = get(&s, &format!("/api/v1/jobs/{id}"));
    assert_eq!(j["status"], "done", "{j}");
    // A shape the planner cannot finish: progress events while it searches,
    // then cancelled once a client asks.
    let (st, job) = post(
        &s,
        "/api/v1/plan?async=true",
        &json!({ "shape": unfinishable(), "time_limit_s": 600 }),
    );
    assert_eq!(st, 202, "{job}");
    let id = job["id"].as_i64().unwrap();
    let url = s.url.clone();
    let canceller = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(800));
        answer(agent().delete(format!("{url}/api/v1/jobs/{id}")).call())
    });
    let started = Instant::now();
    let ev = events(&s, id);
    let (st, _) = canceller.join().unwrap();
    assert_eq!(st, 202);
    assert!(
        started.elapsed() < Duration::from_secs(60),
        "cancel stops the solve"
    );
    assert_eq!(ev.last().unwrap().0, "cancelled", "{ev:?}");
    assert!(
        ev.iter()
            .any(|e| e.0 == "progress" && e.1["nodes"].as_u64().unwrap_or(0) > 0),
        "progress with a node count: {ev:?}"
    );
    assert!(
        ev.iter()
            .any(|e| e.0 == "progress" && e.1["best_covered"].as_u64().unwrap_or(0) > 12),
        "partial results: the best partial build covers the leg and part of the top: {ev:?}"
    );
    let (st, e) = answer(agent().delete(format!("{}/api/v1/jobs/{id}", s.url)).call());
    assert_error(&e, st, 409);
    drop(s);
    let _ = std::fs::remove_dir_all(&data);
}

#[test]
fn a_full_queue_answers_503_with_retry_after() {
    let data = temp_dir("busy");
    let s = Server::start_with(&data, 1, 0);
    // One worker, no queue: a long job holds the only place.
    let (st, job) = post(
        &s,
        "/api/v1/plan?async=true",
        &json!({ "shape": unfinishable(), "time_limit_s": 600 }),
    );
    assert_eq!(st, 202, "{job}");
    let mut r = agent()
        .post(format!("{}/api/v1/plan", s.url))
        .header("content-type", "application/json")
        .send(json!({ "shape": shape("arch") }).to_string())
        .unwrap();
    assert_eq!(r.status().as_u16(), 503);
    assert_eq!(
        r.headers().get("retry-after").and_then(|v| v.to_str().ok()),
        Some("1")
    );
    let e: Value = serde_json::from_str(&r.body_mut().read_to_string().unwrap()).unwrap();
    assert!(
        e["error"].as_str().unwrap().contains("queue is full"),
        "{e}"
    );
    // Cancelling the job frees the place.
    let id = job["id"].as_i64().unwrap();
    let (st, _) = answer(agent().delete(format!("{}/api/v1/jobs/{id}", s.url)).call());
    assert_eq!(st, 202);
    let _ = events(&s, id);
    let (st, out) = post(&s, "/api/v1/plan", &json!({ "shape": shape("arch") }));
    assert_eq!(st, 200, "{out}");
    drop(s);
    let _ = std::fs::remove_dir_all(&data);
}

#[cfg(unix)]
#[test]
fn sigterm_shuts_down_gracefully() {
    let data = temp_dir("term");
    let mut s = Server::start(&data);
    assert_eq!(get(&s, "/api/v1/health").0, 200);
    let pid = s.child.id().to_string();
    let killed = Command::new("kill").args(["-TERM", &pid]).status().unwrap();
    assert!(killed.success());
    let status = s.child.wait().unwrap();
    assert!(status.success(), "exit status {status:?}");
    let _ = std::fs::remove_dir_all(&data);
}

#[test]
fn designs_survive_kill_9_and_running_jobs_are_marked_interrupted() {
    let data = temp_dir("restart");
    let mut s = Server::start(&data);
    let arch = shape("arch");
    let (st, d) = post(
        &s,
        "/api/v1/designs",
        &json!({ "name": "arch", "shape": arch, "notes": "two pillars" }),
    );
    assert_eq!(st, 201, "{d}");
    let id = d["id"].as_i64().unwrap();
    assert_eq!(d["name"], "arch");
    let (st, d2) = answer(
        agent()
            .put(format!("{}/api/v1/designs/{id}", s.url))
            .header("content-type", "application/json")
            .send(json!({ "notes": "two pillars and a lintel" }).to_string()),
    );
    assert_eq!(st, 200, "{d2}");
    assert_eq!(d2["notes"], "two pillars and a lintel");
    let (_, out) = post(&s, "/api/v1/plan", &json!({ "shape": arch }));
    let (st, p) = post(
        &s,
        &format!("/api/v1/designs/{id}/plans"),
        &json!({ "plan": out["plan"] }),
    );
    assert_eq!(st, 201, "{p}");
    // Its LDraw export parses back to the same placements, one step each.
    let pid = p["id"].as_i64().unwrap();
    let (st, ldr) = get(
        &s,
        &format!("/api/v1/designs/{id}/plans/{pid}/export?format=ldraw"),
    );
    assert_eq!(st, 200);
    let lib = brickplan_shared::brick::Library::standard();
    let model =
        brickplan_shared::format::ldraw::import(ldr.as_str().unwrap(), &lib, false).unwrap();
    let stored = brickplan_shared::format::plan::read_plan(&out["plan"], &lib).unwrap();
    assert_eq!(model.plan.steps, stored.steps);
    assert_eq!(model.steps.len(), stored.steps.len());
    for f in ["bricklink", "csv"] {
        let (st, text) = get(
            &s,
            &format!("/api/v1/designs/{id}/plans/{pid}/export?format={f}"),
        );
        assert_eq!(st, 200);
        assert!(text.as_str().unwrap().contains("3003"), "{f}: {text}");
    }
    // Each format's media type and file name, as the page saves it too
    // (`ExportFormat`).
    for f in brickplan_shared::format::export::ExportFormat::ALL {
        let r = agent()
            .get(format!(
                "{}/api/v1/designs/{id}/plans/{pid}/export?format={f}",
                s.url
            ))
            .call()
            .unwrap();
        assert_eq!(r.headers()["content-type"], f.media_type(), "{f}");
        let file = r.headers()["content-disposition"].to_str().unwrap();
        assert!(
            file.ends_with(&format!(".{}\"", f.extension())),
            "{f}: {file}"
        );
    }
    let (st, e) = get(
        &s,
        &format!("/api/v1/designs/{id}/plans/{pid}/export?format=pdf"),
    );
    assert_error(&e, st, 422);
    // Its building instructions: a booklet with its steps, or why not.
    let mut r = agent()
        .get(format!(
            "{}/api/v1/designs/{id}/plans/{pid}/instructions?bricks_per_step=1..3&page=letter",
            s.url
        ))
        .call()
        .unwrap();
    assert_eq!(r.status().as_u16(), 200);
    assert!(r.headers()["content-type"]
        .to_str()
        .unwrap()
        .starts_with("text/html"));
    let html = r.body_mut().read_to_string().unwrap();
    assert!(html.matches("class=\"step\"").count() >= 1, "{html:.200}");
    assert!(html.contains("size: letter"));
    // The same booklet as a PDF.
    let mut r = agent()
        .get(format!(
            "{}/api/v1/designs/{id}/plans/{pid}/instructions?format=pdf&bricks_per_step=1..3&colours=lego",
            s.url
        ))
        .call()
        .unwrap();
    assert_eq!(r.status().as_u16(), 200);
    assert_eq!(r.headers()["content-type"], "application/pdf");
    let pdf = r.body_mut().read_to_vec().unwrap();
    assert!(pdf.starts_with(b"%PDF-"));
    let steps = html.matches("class=\"step\"").count();
    let pages = 1 + steps.div_ceil(6) + 1;
    assert!(String::from_utf8_lossy(&pdf).contains(&format!("/Count {pages}")));
    // The LDraw export with one 0 STEP per instruction step.
    let mut r = agent()
        .get(format!(
            "{}/api/v1/designs/{id}/plans/{pid}/export?bricks_per_step=1..3",
            s.url
        ))
        .call()
        .unwrap();
    assert_eq!(r.status().as_u16(), 200);
    let ldr = r.body_mut().read_to_string().unwrap();
    assert_eq!(ldr.matches("0 STEP").count(), steps, "{ldr:.300}");
    for query in ["format=csv&bricks_per_step=2", "bricks_per_step=0"] {
        let (st, e) = get(
            &s,
            &format!("/api/v1/designs/{id}/plans/{pid}/export?{query}"),
        );
        assert_error(&e, st, 422);
    }
    for (query, status) in [
        ("bricks_per_step=9", 422),
        ("page=a5", 422),
        ("format=docx", 422),
        ("colours=rainbow", 422),
        ("pages=2", 400),
    ] {
        let (st, e) = get(
            &s,
            &format!("/api/v1/designs/{id}/plans/{pid}/instructions?{query}"),
        );
        assert_error(&e, st, status);
    }
    // A misspelt parameter is an error, not a silent LDraw export.
    let (st, e) = get(
        &s,
        &format!("/api/v1/designs/{id}/plans/{pid}/export?fromat=csv"),
    );
    assert_error(&e, st, 400);
    let (st, e) = get(
        &s,
        &format!("/api/v1/designs/{id}/plans/999/export?format=csv"),
    );
    assert_error(&e, st, 404);
    // A plan that does not build the design is refused.
    let (st, e) = post(
        &s,
        &format!("/api/v1/designs/{id}/plans"),
        &json!({ "plan": { "steps": [] } }),
    );
    assert_error(&e, st, 422);
    let (st, list) = get(&s, "/api/v1/designs");
    assert_eq!((st, list.as_array().unwrap().len()), (200, 1));
    // A long job is running when the process dies.
    let (st, job) = post(
        &s,
        "/api/v1/plan?async=true",
        &json!({ "shape": unfinishable(), "time_limit_s": 600 }),
    );
    assert_eq!(st, 202);
    let job = job["id"].as_i64().unwrap();
    std::thread::sleep(Duration::from_millis(300));
    s.kill();
    let restarted = Instant::now();
    let s = Server::start(&data);
    let (st, h) = get(&s, "/api/v1/health");
    eprintln!(
        "restart after kill -9: serving again in {:.0} ms",
        restarted.elapsed().as_secs_f64() * 1e3
    );
    assert_eq!(st, 200);
    assert_eq!(h["interrupted_at_start"], 1, "{h}");
    assert_eq!(h["store"], "sqlite", "{h}");
    let (_, d3) = get(&s, &format!("/api/v1/designs/{id}"));
    assert_eq!(d3["notes"], "two pillars and a lintel", "{d3}");
    let sorted = |v: &Value| {
        let mut cells: Vec<String> = v.as_array().unwrap().iter().map(Value::to_string).collect();
        cells.sort();
        cells
    };
    assert_eq!(sorted(&d3["shape"]["voxels"]), sorted(&arch["voxels"]));
    let (_, plans) = get(&s, &format!("/api/v1/designs/{id}/plans"));
    assert_eq!(plans.as_array().unwrap().len(), 1, "{plans}");
    let (_, j) = get(&s, &format!("/api/v1/jobs/{job}"));
    assert_eq!(j["status"], "interrupted", "{j}");
    // Deleting the design takes its plans.
    let (st, _) = answer(
        agent()
            .delete(format!("{}/api/v1/designs/{id}", s.url))
            .call(),
    );
    assert_eq!(st, 204);
    assert_eq!(get(&s, &format!("/api/v1/designs/{id}")).0, 404);
    drop(s);
    let _ = std::fs::remove_dir_all(&data);
}

/// LEGO colours painted on a design: the plan's steps carry them, its
/// exports name them (LDraw codes, BrickLink ids, names), and repainting
/// the design keeps the stored plan and recolours its exports.
#[test]
fn painted_designs_colour_their_plans_and_every_export() {
    let data = temp_dir("paint");
    let s = Server::start(&data);
    let mut arch = shape("arch");
    let voxels = arch["voxels"].clone();
    let first: Vec<Value> = voxels.as_array().unwrap()[..4].to_vec();
    arch["paint"] = json!([{ "colour": 4, "voxels": first }]);
    let (st, out) = post(&s, "/api/v1/plan", &json!({ "shape": arch }));
    assert_eq!(st, 200, "{out}");
    let steps = out["plan"]["steps"].as_array().unwrap();
    let red = steps.iter().filter(|p| p["colour"] == 4).count();
    assert!(red >= 1, "a brick over the red voxels is red: {steps:?}");
    assert!(steps
        .iter()
        .all(|p| p["colour"] == 4 || p.get("colour").is_none()));
    let (st, d) = post(
        &s,
        "/api/v1/designs",
        &json!({ "name": "red arch", "shape": arch }),
    );
    assert_eq!(st, 201, "{d}");
    assert_eq!(d["shape"]["paint"][0]["colour"], 4, "{d}");
    let id = d["id"].as_i64().unwrap();
    let (st, p) = post(
        &s,
        &format!("/api/v1/designs/{id}/plans"),
        &json!({ "plan": out["plan"] }),
    );
    assert_eq!(st, 201, "{p}");
    let pid = p["id"].as_i64().unwrap();
    let export = |f: &str| {
        let (st, text) = get(
            &s,
            &format!("/api/v1/designs/{id}/plans/{pid}/export?format={f}"),
        );
        assert_eq!(st, 200, "{f}: {text}");
        text.as_str().unwrap().to_string()
    };
    let lib = brickplan_shared::brick::Library::standard();
    let model = brickplan_shared::format::ldraw::import(&export("ldraw"), &lib, false).unwrap();
    assert_eq!(
        model.plan.colours.iter().filter(|c| **c == Some(4)).count(),
        red
    );
    assert!(export("bricklink").contains("<COLOR>5</COLOR>"));
    assert!(export("csv").contains(",Red,"));
    // Repainted all white: the plan stays, every export is white.
    let white = json!({
        "name": "white arch", "size": arch["size"], "voxels": voxels,
        "paint": [{ "colour": 15, "voxels": voxels }],
    });
    let (st, d2) = answer(
        agent()
            .put(format!("{}/api/v1/designs/{id}", s.url))
            .header("content-type", "application/json")
            .send(json!({ "shape": white }).to_string()),
    );
    assert_eq!(st, 200, "{d2}");
    let (_, plans) = get(&s, &format!("/api/v1/designs/{id}/plans"));
    assert_eq!(
        plans.as_array().unwrap().len(),
        1,
        "repainting keeps the plan"
    );
    let ldr = export("ldraw");
    let bricks = ldr.lines().filter(|l| l.starts_with("1 ")).count();
    assert_eq!(bricks, steps.len());
    assert_eq!(
        ldr.lines().filter(|l| l.starts_with("1 15 ")).count(),
        bricks
    );
    let csv = export("csv");
    assert!(csv.contains(",White,") && !csv.contains(",Red,"), "{csv}");
    let mut r = agent()
        .get(format!(
            "{}/api/v1/designs/{id}/plans/{pid}/instructions?colours=lego",
            s.url
        ))
        .call()
        .unwrap();
    let html = r.body_mut().read_to_string().unwrap();
    assert!(html.contains("<td>White</td>"), "{html:.300}");
    // Paint in a colour brickplan does not know, or off the shape: 422
    // naming the field.
    let mut bad = shape("arch");
    bad["paint"] = json!([{ "colour": 9999, "voxels": [voxels[0]] }]);
    let (st, e) = post(&s, "/api/v1/plan", &json!({ "shape": bad }));
    assert_error(&e, st, 422);
    assert!(
        e["detail"]
            .as_str()
            .unwrap()
            .contains("shape.paint[0].colour"),
        "{e}"
    );
    bad["paint"] = json!([{ "colour": 4, "voxels": [[63, 63, 63]] }]);
    let (st, e) = post(&s, "/api/v1/plan", &json!({ "shape": bad }));
    assert_error(&e, st, 422);
    assert!(
        e["detail"]
            .as_str()
            .unwrap()
            .contains("shape.paint[0].voxels[0]"),
        "{e}"
    );
    drop(s);
    let _ = std::fs::remove_dir_all(&data);
}

/// A training job: PPO on a small shape; its events carry the reward curve
/// point of each update, the result names the stored policy, and that policy
/// file reads back and plans the shape.
#[test]
fn a_training_job_streams_its_curve_and_stores_the_policy() {
    let data = temp_dir("train");
    let s = Server::start(&data);
    let cube = json!({ "name": "cube", "size": [2, 2, 2],
        "voxels": [[0,0,0],[1,0,0],[0,1,0],[1,1,0],[0,0,1],[1,0,1],[0,1,1],[1,1,1]] });
    let (st, job) = post(
        &s,
        "/api/v1/jobs",
        &json!({ "kind": "train", "shape": cube, "steps": 20480, "seed": 3 }),
    );
    assert_eq!(st, 202, "{job}");
    assert_eq!(job["kind"], "train");
    let id = job["id"].as_i64().unwrap();
    let ev = events(&s, id);
    let (last, data_) = ev.last().unwrap();
    assert_eq!(last, "done", "{ev:?}");
    let points: Vec<&Value> = ev
        .iter()
        .filter(|e| e.0 == "progress")
        .filter_map(|e| e.1.get("point"))
        .collect();
    assert!(
        !points.is_empty(),
        "progress events carry curve points: {ev:?}"
    );
    assert!(points
        .iter()
        .all(|p| p["env_steps"].as_u64().unwrap() >= 256));
    let result = &data_["result"];
    assert_eq!(result["builds"], true, "{result}");
    let curve = result["curve"].as_array().unwrap();
    assert_eq!(curve.len() as u64, result["updates"].as_u64().unwrap());
    assert_eq!(curve.last().unwrap()["deploys"], true);
    // The stored policy.
    let pid = result["policy_id"].as_i64().unwrap();
    let (st, list) = get(&s, "/api/v1/policies");
    assert_eq!(st, 200);
    assert_eq!(list[0]["id"].as_i64(), Some(pid), "{list}");
    assert_eq!(list[0]["builds"], true);
    assert!(list[0].get("doc").is_none(), "the list has no weights");
    let (st, doc) = get(&s, &format!("/api/v1/policies/{pid}"));
    assert_eq!(st, 200);
    let (net, meta) = brickplan_shared::format::policy::read_policy(&doc).unwrap();
    assert_eq!(meta.shape, "cube");
    assert_eq!(meta.mask, Some(brickplan_shared::mask::Mask::Full));
    let lib = brickplan_shared::brick::Library::standard();
    let shape = brickplan_shared::format::shape::read_shape(&cube, &lib).unwrap();
    let start = brickplan_shared::env::BuildState::new(
        lib.clone(),
        shape,
        brickplan_shared::brick::Inventory::paper(&lib),
        60,
    );
    let full = brickplan_shared::mask::Mask::Full;
    // Deployed as the server's policy planner deploys it (most likely
    // rollout, then sampled ones).
    let plan = brickplan_shared::learn::rollout::deploy_tries(
        &net,
        &start,
        Some(full),
        brickplan_shared::learn::rollout::DEPLOY_TRIES,
        false,
    )
    .expect("the stored policy builds the cube");
    let report = brickplan_shared::mask::check_plan(
        start,
        &plan,
        full,
        &brickplan_shared::stability::Analyzer::new(),
    );
    assert!(report.fault.is_none(), "{:?}", report.fault);
    // The server plans with the stored policy: the same plan.
    let (st, answer) = post(
        &s,
        "/api/v1/plan",
        &json!({ "shape": cube, "planner": "policy", "policy_id": pid }),
    );
    assert_eq!(st, 200, "{answer}");
    assert_eq!(answer["plan"]["planner"], "policy");
    assert_eq!(
        answer["plan"]["steps"].as_array().unwrap().len(),
        plan.len(),
        "{answer}"
    );
    // A policy that does not exist, a policy without an id, and the paper
    // network's policy on a shape of another size.
    let (st, e) = post(
        &s,
        "/api/v1/plan",
        &json!({ "shape": cube, "planner": "policy", "policy_id": 999 }),
    );
    assert_error(&e, st, 404);
    let (st, e) = post(
        &s,
        "/api/v1/plan",
        &json!({ "shape": cube, "planner": "policy" }),
    );
    assert_error(&e, st, 422);
    assert!(e["detail"].to_string().contains("policy_id"), "{e}");
    // The policy learnt on the cube's 2×2×2 box: a shape whose box is wider
    // does not fit it; one whose box fits plans, wherever it stands.
    let wide = json!({ "name": "wide", "size": [3, 2, 2], "voxels": [[0, 0, 0], [2, 0, 0]] });
    let (st, e) = post(
        &s,
        "/api/v1/plan",
        &json!({ "shape": wide, "planner": "policy", "policy_id": pid }),
    );
    assert_error(&e, st, 422);
    assert!(e["detail"].to_string().contains("workspace"), "{e}");
    let corner = json!({ "name": "corner", "size": [3, 2, 2], "voxels": [[2, 1, 0]] });
    let (st, out) = post(
        &s,
        "/api/v1/plan",
        &json!({ "shape": corner, "planner": "policy", "policy_id": pid }),
    );
    assert_eq!(st, 200, "{out}");
    let step = &out["plan"]["steps"][0];
    assert_eq!(
        (step["x"].as_u64(), step["y"].as_u64()),
        (Some(2), Some(1)),
        "{out}"
    );
    // Bad requests.
    for (body, field) in [
        (json!({ "kind": "dance", "shape": cube }), "kind"),
        (
            json!({ "kind": "train", "shape": cube, "steps": 0 }),
            "steps",
        ),
        (
            json!({ "kind": "train", "shape": cube, "mask": "sometimes" }),
            "mask",
        ),
        (
            json!({ "kind": "train", "shape": cube, "network": "transformer" }),
            "network",
        ),
        (
            json!({ "kind": "train", "shape": { "size": [20, 20, 20], "voxels": [[0, 0, 0]] } }),
            "shape",
        ),
    ] {
        let (st, e) = post(&s, "/api/v1/jobs", &body);
        assert_error(&e, st, 422);
        assert!(e["detail"].to_string().contains(field), "{field}: {e}");
    }
    let (st, e) = get(&s, "/api/v1/policies/999");
    assert_error(&e, st, 404);
    drop(s);
    let _ = std::fs::remove_dir_all(&data);
}

/// A raw HTTP/1.1 request to the server, for headers a client library sets
/// itself: the status and the body.
fn raw(url: &str, request: &str) -> (u16, String) {
    use std::io::{Read, Write};
    let addr = url.trim_start_matches("http://").trim_end_matches('/');
    let mut c = std::net::TcpStream::connect(addr).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    c.write_all(request.as_bytes()).unwrap();
    let mut out = String::new();
    let _ = c.read_to_string(&mut out);
    let status = out
        .split_whitespace()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let body = out.split("\r\n\r\n").nth(1).unwrap_or("").to_string();
    (status, body)
}

/// A page on another site can post a form or `text/plain` to the server
/// without asking (no CORS preflight), and can reach it through a name of
/// its own that resolves to the server (DNS rebinding): both are refused.
#[test]
fn cross_site_writes_and_foreign_hosts_are_refused() {
    let data = temp_dir("cross-site");
    let s = Server::start(&data);
    let body = json!({ "name": "x", "shape": shape("arch") }).to_string();
    for t in ["text/plain", "application/x-www-form-urlencoded"] {
        let (st, e) = answer(
            agent()
                .post(format!("{}/api/v1/designs", s.url))
                .header("content-type", t)
                .send(&body),
        );
        assert_error(&e, st, 415);
    }
    let (st, list) = get(&s, "/api/v1/designs");
    assert_eq!((st, list), (200, json!([])), "nothing was stored");
    let get_health = |host: &str| {
        raw(
            &s.url,
            &format!("GET /api/v1/health HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n"),
        )
    };
    let (st, body) = get_health("evil.example:8080");
    assert_eq!(st, 403, "{body}");
    let e: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(e["error"], "host not allowed", "{e}");
    assert_eq!(get_health("localhost").0, 200);
    assert_eq!(get_health("127.0.0.1:1").0, 200);
    drop(s);
    // A name the operator allows is answered.
    let (child, url) = common::serve(
        &data,
        &data.join("no-web-app"),
        &["--allow-host", "bricks.example"],
    );
    let s = Server { child, url };
    let (st, body) = raw(
        &s.url,
        "GET /api/v1/health HTTP/1.1\r\nHost: Bricks.Example\r\nConnection: close\r\n\r\n",
    );
    assert_eq!(st, 200, "{body}");
}

/// What the server answers to bad requests is what its OpenAPI document
/// says the operation may answer.
#[test]
fn bad_requests_get_statuses_the_openapi_document_lists() {
    let data = temp_dir("documented");
    let s = Server::start(&data);
    let (_, doc) = get(&s, "/api/v1/openapi.json");
    // (method, template, path, content type, body)
    let cases: Vec<(&str, &str, String, Option<&str>, String)> = vec![
        (
            "post",
            "/api/v1/plan",
            "/api/v1/plan".into(),
            None,
            String::new(),
        ),
        (
            "post",
            "/api/v1/plan",
            "/api/v1/plan".into(),
            Some("application/json"),
            String::new(),
        ),
        (
            "post",
            "/api/v1/plan",
            "/api/v1/plan".into(),
            Some("application/json"),
            "{\"shape\": {}}".into(),
        ),
        (
            "post",
            "/api/v1/generate",
            "/api/v1/generate".into(),
            Some("application/json"),
            "{\"count\": 0}".into(),
        ),
        (
            "post",
            "/api/v1/designs",
            "/api/v1/designs".into(),
            Some("text/plain"),
            "{}".into(),
        ),
        (
            "get",
            "/api/v1/designs/{id}",
            "/api/v1/designs/9223372036854775808".into(),
            None,
            String::new(),
        ),
        (
            "get",
            "/api/v1/designs/{id}",
            "/api/v1/designs/5".into(),
            None,
            String::new(),
        ),
        (
            "get",
            "/api/v1/jobs/{id}",
            "/api/v1/jobs/x".into(),
            None,
            String::new(),
        ),
        (
            "delete",
            "/api/v1/jobs/{id}",
            "/api/v1/jobs/77".into(),
            None,
            String::new(),
        ),
        (
            "get",
            "/api/v1/designs/{id}/plans/{pid}/export",
            "/api/v1/designs/1/plans/2/export?format=ldraw".into(),
            None,
            String::new(),
        ),
    ];
    for (method, template, path, content_type, body) in cases {
        let url = format!("{}{path}", s.url);
        let r = match method {
            "get" => agent().get(&url).call(),
            "delete" => agent().delete(&url).call(),
            _ => {
                let mut b = agent().post(&url);
                if let Some(t) = content_type {
                    b = b.header("content-type", t);
                }
                b.send(body.as_str())
            }
        };
        let (status, answer) = answer(r);
        let listed = &doc["paths"][template][method]["responses"];
        assert!(
            listed.get(status.to_string()).is_some(),
            "{method} {path} ({content_type:?}) answered {status}, which its document does not list: {}; {answer}",
            listed.as_object().map(|o| o.keys().cloned().collect::<Vec<_>>().join(", ")).unwrap_or_default()
        );
        assert!(status >= 400, "{method} {path}: {status}");
        assert!(
            answer["error"].is_string(),
            "{method} {path}: a JSON error body: {answer}"
        );
    }
    // A body declared over the limit is refused before it is sent.
    let (status, answer) = raw(
        &s.url,
        "POST /api/v1/plan HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\nContent-Length: 3145728\r\nConnection: close\r\n\r\n",
    );
    assert_eq!(status, 413, "{answer}");
    assert!(doc["paths"]["/api/v1/plan"]["post"]["responses"]
        .get("413")
        .is_some());
}

/// Slow and idle clients are cut off: headers that never end and a kept-alive
/// connection that sends nothing are closed, a body that does not arrive
/// gets 408, and one declared over the limit gets 413 before it is sent.
#[test]
fn slow_idle_and_oversized_clients_are_cut_off() {
    use std::io::{Read, Write};
    let data = temp_dir("slow");
    let s = Server::start(&data);
    let addr = s.url.trim_start_matches("http://").to_string();
    let connect = || {
        let c = std::net::TcpStream::connect(&addr).unwrap();
        c.set_read_timeout(Some(Duration::from_secs(40))).unwrap();
        c
    };
    // Each case in its own thread: the server's timeouts run side by side.
    // A connection that sends `first` then nothing: how long until the
    // server closes it, and what it answered meanwhile.
    let wait_for_close = |first: &'static [u8]| {
        let mut c = connect();
        std::thread::spawn(move || {
            c.write_all(first).unwrap();
            let started = Instant::now();
            let mut buf = Vec::new();
            let _ = c.read_to_end(&mut buf);
            (
                started.elapsed(),
                String::from_utf8_lossy(&buf).into_owned(),
            )
        })
    };
    let trickle = wait_for_close(b"GET /api/v1/health HTTP/1.1\r\nHost: localhost\r\nX-Slow: ");
    let idle = wait_for_close(b"GET /api/v1/health HTTP/1.1\r\nHost: localhost\r\n\r\n");
    let stalled_body = {
        let mut c = connect();
        std::thread::spawn(move || {
            c.write_all(
                b"POST /api/v1/plan HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n{\"shape\"",
            )
            .unwrap();
            let mut buf = [0u8; 4096];
            let n = c.read(&mut buf).unwrap_or(0);
            String::from_utf8_lossy(&buf[..n]).into_owned()
        })
    };
    let mut c = connect();
    c.write_all(
        b"POST /api/v1/plan HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\nContent-Length: 3145728\r\n\r\n",
    )
    .unwrap();
    let mut buf = [0u8; 4096];
    let n = c.read(&mut buf).unwrap_or(0);
    let head = String::from_utf8_lossy(&buf[..n]).into_owned();
    assert!(
        head.starts_with("HTTP/1.1 413"),
        "declared too large: {head}"
    );
    let (waited, answer) = trickle.join().unwrap();
    assert!(
        waited < Duration::from_secs(35),
        "headers that never end: closed after {waited:?}"
    );
    assert!(!answer.contains("200 OK"), "{answer}");
    let (waited, answer) = idle.join().unwrap();
    assert!(answer.starts_with("HTTP/1.1 200"), "{answer}");
    assert!(
        waited < Duration::from_secs(35),
        "an idle kept-alive connection: closed after {waited:?}"
    );
    let answer = stalled_body.join().unwrap();
    assert!(
        answer.starts_with("HTTP/1.1 408"),
        "a body that never arrives: {answer}"
    );
}

fn ldraw_fixture(name: &str) -> String {
    std::fs::read_to_string(assets().join("ldraw").join(name)).unwrap()
}

#[test]
fn ldraw_models_import_and_their_orders_are_audited() {
    let data = temp_dir("ldraw");
    let s = Server::start(&data);
    let (_, doc) = get(&s, "/api/v1/openapi.json");
    for p in ["/api/v1/import", "/api/v1/audit"] {
        assert!(doc["paths"].get(p).is_some(), "OpenAPI lists {p}");
    }
    // Import: the shape, the author's order with colours, its steps.
    let (st, m) = post(
        &s,
        "/api/v1/import",
        &json!({ "ldraw": ldraw_fixture("submodels.mpd") }),
    );
    assert_eq!(st, 200, "{m}");
    assert_eq!(m["shape"]["name"], "main");
    assert_eq!(m["shape"]["size"], json!([8, 2, 4]));
    assert_eq!(m["plan"]["steps"].as_array().unwrap().len(), 7);
    assert_eq!(m["plan"]["steps"][3]["colour"], 4);
    assert_eq!(m["steps"][1], json!({ "start": 3, "end": 6 }));
    assert_eq!(m["lines"][6], 9);
    // The author's order is a plan of that shape: /check replays it.
    let (st, c) = post(
        &s,
        "/api/v1/check",
        &json!({ "shape": m["shape"], "plan": m["plan"] }),
    );
    assert_eq!((st, &c["valid"]), (200, &json!(true)), "{c}");
    // Unsupported lines: 422 listing every one, or left out on request.
    let text = ldraw_fixture("unsupported.ldr");
    let (st, e) = post(&s, "/api/v1/import", &json!({ "ldraw": text }));
    assert_error(&e, st, 422);
    let lines: Vec<_> = e["detail"]["lines"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["line"].as_u64().unwrap())
        .collect();
    assert_eq!(lines, vec![4, 5, 6, 7], "{e}");
    assert_eq!(e["detail"]["lines"][0]["part"], "3062b.dat");
    let (st, m) = post(
        &s,
        "/api/v1/import",
        &json!({ "ldraw": text, "skip_unsupported": true, "name": "kept" }),
    );
    assert_eq!(st, 200, "{m}");
    assert_eq!(m["dropped"].as_array().unwrap().len(), 4);
    assert_eq!(m["shape"]["name"], "kept");
    // Audit: a valid order, and one that collapses with its proposal.
    let (st, a) = post(
        &s,
        "/api/v1/audit",
        &json!({ "ldraw": ldraw_fixture("valid.ldr") }),
    );
    assert_eq!((st, &a["valid"]), (200, &json!(true)), "{a}");
    assert!(a.get("proposal").is_none());
    let (st, a) = post(
        &s,
        "/api/v1/audit",
        &json!({ "ldraw": ldraw_fixture("collapses.ldr"), "mask": "full" }),
    );
    assert_eq!((st, &a["valid"]), (200, &json!(false)), "{a}");
    assert_eq!(a["faults"][0]["brick"], 4);
    assert_eq!(a["faults"][0]["constraint"], "stability");
    assert!(a["faults"][0]["score"].as_f64().unwrap() >= 0.99);
    assert_eq!(a["faults"][1]["constraint"], "operability");
    assert_eq!(a["proposal"]["moved"].as_array().unwrap().len(), 2);
    assert_eq!(a["proposal"]["plan"]["mask"], "full");
    let (st, c) = post(
        &s,
        "/api/v1/check",
        &json!({ "shape": post(&s, "/api/v1/import", &json!({ "ldraw": ldraw_fixture("collapses.ldr") })).1["shape"], "plan": a["proposal"]["plan"] }),
    );
    assert_eq!((st, &c["valid"]), (200, &json!(true)), "{c}");
    // Bad requests: 4xx with a message.
    for (path, body, needle) in [
        (
            "/api/v1/audit",
            json!({ "ldraw": ldraw_fixture("valid.ldr"), "mask": "strong" }),
            "unknown mask",
        ),
        (
            "/api/v1/audit",
            json!({ "ldraw": ldraw_fixture("valid.ldr"), "time_limit_s": 0 }),
            "time_limit_s",
        ),
        (
            "/api/v1/audit",
            json!({ "ldraw": ldraw_fixture("tilted.ldr") }),
            "tilted or mirrored",
        ),
        ("/api/v1/import", json!({ "ldraw": "" }), "no model"),
        ("/api/v1/import", json!({ "ldraw": 7 }), "ldraw"),
        (
            "/api/v1/import",
            json!({ "ldraw": ldraw_fixture("valid.ldr"), "name": "" }),
            "name",
        ),
    ] {
        let (st, e) = post(&s, path, &body);
        assert_error(&e, st, 422);
        assert!(e.to_string().contains(needle), "{path} {body}: {e}");
    }
}
