//! A small load tool for `POST /api/v1/plan`: CLIENTS threads each send
//! REQUESTS plans of SHAPE.json, one after another, and the latencies are
//! reported as p50 / p90 / p99 / max with the throughput.
//!
//! `cargo run --release -p brickplan-backend --example load -- URL SHAPE.json [CLIENTS] [REQUESTS]`
//! (URL as printed by `brickplan serve`, e.g. `http://127.0.0.1:8080`).

use std::time::{Duration, Instant};

fn main() {
    let mut args = std::env::args().skip(1);
    let (Some(url), Some(shape)) = (args.next(), args.next()) else {
        eprintln!("usage: load URL SHAPE.json [CLIENTS] [REQUESTS]");
        std::process::exit(2);
    };
    let clients: usize = args.next().and_then(|v| v.parse().ok()).unwrap_or(64);
    let requests: usize = args.next().and_then(|v| v.parse().ok()).unwrap_or(10);
    let shape: serde_json::Value = match std::fs::read_to_string(&shape)
        .map_err(|e| e.to_string())
        .and_then(|t| serde_json::from_str(&t).map_err(|e| e.to_string()))
    {
        Ok(v) => v,
        Err(e) => {
            eprintln!("{shape}: {e}");
            std::process::exit(2);
        }
    };
    let body = serde_json::json!({ "shape": shape, "time_limit_s": 60 }).to_string();
    let endpoint = format!("{}/api/v1/plan", url.trim_end_matches('/'));
    let started = Instant::now();
    let workers: Vec<_> = (0..clients)
        .map(|_| {
            let (endpoint, body) = (endpoint.clone(), body.clone());
            std::thread::spawn(move || {
                let agent: ureq::Agent = ureq::Agent::config_builder()
                    .http_status_as_error(false)
                    .timeout_global(Some(Duration::from_secs(600)))
                    .build()
                    .into();
                let mut out = Vec::with_capacity(requests);
                for _ in 0..requests {
                    let t = Instant::now();
                    let status = agent
                        .post(&endpoint)
                        .header("content-type", "application/json")
                        .send(&body)
                        .map(|mut r| {
                            let _ = r.body_mut().read_to_string();
                            r.status().as_u16()
                        })
                        .unwrap_or(0);
                    out.push((status, t.elapsed().as_secs_f64() * 1e3));
                }
                out
            })
        })
        .collect();
    let mut ms = Vec::new();
    let mut failed = 0usize;
    for w in workers {
        for (status, t) in w.join().unwrap_or_default() {
            if status == 200 {
                ms.push(t);
            } else {
                failed += 1;
            }
        }
    }
    let wall = started.elapsed().as_secs_f64();
    ms.sort_by(f64::total_cmp);
    let pct = |p: f64| {
        if ms.is_empty() {
            f64::NAN
        } else {
            ms[((ms.len() as f64 * p).ceil() as usize).clamp(1, ms.len()) - 1]
        }
    };
    println!(
        "{} clients x {} requests: {} ok, {} failed in {:.2} s ({:.1} req/s); latency ms p50 {:.1}, p90 {:.1}, p99 {:.1}, max {:.1}",
        clients,
        requests,
        ms.len(),
        failed,
        wall,
        ms.len() as f64 / wall,
        pct(0.50),
        pct(0.90),
        pct(0.99),
        pct(1.0)
    );
}
