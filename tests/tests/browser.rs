//! The web app in a real browser: `brickplan serve` on an ephemeral port
//! serves the bundle that `frontend/build.sh` wrote to `frontend/dist`;
//! headless Chromium (software WebGL2 through SwiftShader, no GPU) opens it
//! through ChromeDriver (WebDriver over HTTP), and the test reads what the
//! page reports about itself (its title and `#status` element).
//!
//! Needs the bundle and Debian's `chromium` + `chromium-driver`, so it is
//! ignored by a plain `cargo test`; `./check.sh` installs both, builds the
//! bundle and runs it with `--ignored`.

mod common;

use std::net::TcpListener;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::{agent, root};

use base64::Engine;
use serde_json::{json, Value};

/// A child process killed on drop.
struct Proc(Child);

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A WebDriver session on a ChromeDriver child.
struct Browser {
    _driver: Proc,
    base: String,
    session: String,
}

impl Browser {
    fn start(profile: &Path) -> Browser {
        let port = free_port();
        let driver = Proc(
            Command::new("chromedriver")
                .arg(format!("--port={port}"))
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .expect("chromedriver is installed (Debian: chromium-driver)"),
        );
        let base = format!("http://127.0.0.1:{port}");
        let deadline = Instant::now() + Duration::from_secs(20);
        while agent().get(format!("{base}/status")).call().is_err() {
            assert!(Instant::now() < deadline, "chromedriver did not start");
            std::thread::sleep(Duration::from_millis(100));
        }
        let args = [
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--enable-unsafe-swiftshader",
            "--window-size=1280,800",
        ];
        let mut args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
        args.push(format!("--user-data-dir={}", profile.display()));
        let caps = json!({ "capabilities": { "alwaysMatch": {
            "browserName": "chrome",
            "goog:chromeOptions": { "binary": "/usr/bin/chromium", "args": args },
        }}});
        let mut b = Browser {
            _driver: driver,
            base,
            session: String::new(),
        };
        let v = b.call("POST", "/session", Some(caps));
        b.session = v["sessionId"]
            .as_str()
            .unwrap_or_else(|| panic!("no WebDriver session: {v}"))
            .to_string();
        b
    }

    fn call(&self, method: &str, path: &str, body: Option<Value>) -> Value {
        let url = format!("{}{path}", self.base);
        let r = match (method, body) {
            ("GET", _) => agent().get(&url).call(),
            ("DELETE", _) => agent().delete(&url).call(),
            (_, b) => agent()
                .post(&url)
                .header("content-type", "application/json")
                .send(b.unwrap_or(json!({})).to_string()),
        };
        let text = r.unwrap().body_mut().read_to_string().unwrap();
        let v: Value = serde_json::from_str(&text).unwrap();
        v["value"].clone()
    }

    fn at(&self, what: &str) -> String {
        format!("/session/{}/{what}", self.session)
    }

    fn open(&self, url: &str) {
        self.call("POST", &self.at("url"), Some(json!({ "url": url })));
    }

    fn title(&self) -> String {
        self.call("GET", &self.at("title"), None)
            .as_str()
            .unwrap_or_default()
            .to_string()
    }

    fn status(&self) -> Value {
        let v = self.call(
            "POST",
            &self.at("execute/sync"),
            Some(json!({ "script": "return document.getElementById('status').textContent", "args": [] })),
        );
        serde_json::from_str(v.as_str().unwrap_or("{}")).unwrap_or(Value::Null)
    }

    /// Sets the window's outer size, CSS pixels.
    fn resize(&self, width: u32, height: u32) {
        self.call(
            "POST",
            &self.at("window/rect"),
            Some(json!({ "width": width, "height": height })),
        );
    }

    /// Waits until the title contains one of `any`.
    fn wait_title(&self, any: &[&str], secs: u64) -> String {
        let deadline = Instant::now() + Duration::from_secs(secs);
        loop {
            let t = self.title();
            if any.iter().any(|a| t.contains(a)) {
                return t;
            }
            assert!(Instant::now() < deadline, "title stayed {t:?}");
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    /// A left click at `(x, y)` CSS pixels of the viewport.
    fn click(&self, x: f64, y: f64) {
        let actions = json!({ "actions": [{
            "type": "pointer", "id": "mouse", "parameters": { "pointerType": "mouse" },
            "actions": [
                { "type": "pointerMove", "duration": 0, "x": x as i64, "y": y as i64, "origin": "viewport" },
                { "type": "pause", "duration": 100 },
                { "type": "pointerDown", "button": 0 },
                { "type": "pause", "duration": 50 },
                { "type": "pointerUp", "button": 0 },
            ],
        }]});
        self.call("POST", &self.at("actions"), Some(actions));
    }

    /// Ctrl + `key`.
    fn ctrl(&self, key: &str) {
        const CONTROL: &str = "\u{E009}";
        let actions = json!({ "actions": [{
            "type": "key", "id": "keyboard",
            "actions": [
                { "type": "keyDown", "value": CONTROL },
                { "type": "keyDown", "value": key },
                { "type": "keyUp", "value": key },
                { "type": "keyUp", "value": CONTROL },
            ],
        }]});
        self.call("POST", &self.at("actions"), Some(actions));
    }

    /// Types `text` into the focused element, key by key.
    fn type_keys(&self, keys: &[&str]) {
        let mut actions = Vec::new();
        for k in keys {
            actions.push(json!({ "type": "keyDown", "value": k }));
            actions.push(json!({ "type": "keyUp", "value": k }));
        }
        let actions =
            json!({ "actions": [{ "type": "key", "id": "keyboard", "actions": actions }] });
        self.call("POST", &self.at("actions"), Some(actions));
    }

    /// Replaces the text of the focused one-line field (End, then
    /// Backspace over `old_len` characters) with `text`.
    fn retype(&self, old_len: usize, text: &str) {
        const END: &str = "\u{E010}";
        const BACKSPACE: &str = "\u{E003}";
        let chars: Vec<String> = text.chars().map(String::from).collect();
        let mut keys = vec![END];
        keys.extend(std::iter::repeat_n(BACKSPACE, old_len));
        keys.extend(chars.iter().map(String::as_str));
        self.type_keys(&keys);
    }

    /// The designs kept in the page's local storage, by name.
    fn kept(&self) -> Value {
        let v = self.call(
            "POST",
            &self.at("execute/sync"),
            Some(
                json!({ "script": "return localStorage.getItem('brickplan.designs')", "args": [] }),
            ),
        );
        v.as_str()
            .and_then(|t| serde_json::from_str(t).ok())
            .unwrap_or(json!({}))
    }

    /// Clicks the middle of the widget the page reports as `name` (its
    /// `#status` `widgets`), waiting for it to be drawn.
    fn click_widget(&self, name: &str) {
        let s = self.wait_status(&format!("the widget {name}"), 20, |s| {
            s["widgets"][name].is_array()
        });
        let r: Vec<f64> = s["widgets"][name]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        self.click((r[0] + r[2]) / 2.0, (r[1] + r[3]) / 2.0);
    }

    /// Waits until `#status` satisfies `ok`.
    fn wait_status(&self, what: &str, secs: u64, ok: impl Fn(&Value) -> bool) -> Value {
        let deadline = Instant::now() + Duration::from_secs(secs);
        loop {
            let s = self.status();
            if ok(&s) {
                return s;
            }
            assert!(Instant::now() < deadline, "waiting for {what}: status {s}");
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    fn screenshot(&self) -> Vec<u8> {
        let b64 = self.call("GET", &self.at("screenshot"), None);
        base64::engine::general_purpose::STANDARD
            .decode(b64.as_str().unwrap())
            .unwrap()
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        if !self.session.is_empty() {
            let _ = agent()
                .delete(format!("{}/session/{}", self.base, self.session))
                .call();
        }
    }
}

/// Distinct colours and the share of pixels that are neither the view's
/// background nor panel grey, in the middle of the picture (the 3D view).
fn picture_stats(png_bytes: &[u8]) -> (usize, f64) {
    let decoder = png::Decoder::new(std::io::Cursor::new(png_bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let (w, h) = (info.width as usize, info.height as usize);
    let channels = info.color_type.samples();
    let mut colours = std::collections::HashSet::new();
    let (mut coloured, mut total) = (0usize, 0usize);
    for y in h / 4..3 * h / 4 {
        for x in w / 3..2 * w / 3 {
            let i = (y * w + x) * channels;
            let (r, g, b) = (buf[i], buf[i + 1], buf[i + 2]);
            colours.insert((r, g, b));
            total += 1;
            // The view's background is (32, 34, 40).
            let background = r.abs_diff(32) < 8 && g.abs_diff(34) < 8 && b.abs_diff(40) < 8;
            let saturated = r.max(g).max(b) - r.min(g).min(b) > 24;
            if !background && saturated {
                coloured += 1;
            }
        }
    }
    (colours.len(), coloured as f64 / total as f64)
}

fn percent(s: &str) -> String {
    s.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' => (b as char).to_string(),
            _ => format!("%{b:02X}"),
        })
        .collect()
}

#[test]
#[ignore = "needs frontend/dist and Chromium: ./check.sh builds and runs it"]
fn the_page_plans_an_example_and_draws_it() {
    let dist = root().join("frontend/dist");
    assert!(
        dist.join("index.html").exists() && dist.join("brickplan_frontend_bg.wasm").exists(),
        "build the bundle first: frontend/build.sh"
    );
    let tmp = std::env::temp_dir().join(format!("brickplan-browser-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    let (server, url) = common::serve(&tmp.join("data"), &dist, &[]);
    let _server = Proc(server);
    // What the server plans for the same example, to compare with the page.
    let arch: Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("assets/shapes/arch.json")).unwrap(),
    )
    .unwrap();
    let mut r = agent()
        .post(format!("{url}/api/v1/plan"))
        .header("content-type", "application/json")
        .send(json!({ "shape": arch }).to_string())
        .unwrap();
    let server_plan: Value = serde_json::from_str(&r.body_mut().read_to_string().unwrap()).unwrap();
    let server_steps = server_plan["plan"]["steps"].as_array().map_or(0, Vec::len);
    assert!(server_steps > 0, "{server_plan}");

    let browser = Browser::start(&tmp.join("profile"));
    let started = Instant::now();
    browser.open(&format!("{url}/?example=arch&plan=1"));
    let title = browser.wait_title(&["planned", "no plan", "failed"], 90);
    eprintln!(
        "page initialised and planned in {:.0} ms: {title}",
        started.elapsed().as_secs_f64() * 1e3
    );
    let status = browser.status();
    assert_eq!(status["initialised"], true, "{status}");
    let first_frame = status["first_frame_ms"].as_f64().unwrap_or(0.0);
    assert!(first_frame > 0.0, "{status}");
    eprintln!("time to first frame: {first_frame:.0} ms after navigation start");
    assert_eq!(status["planned"], true, "{status}");
    assert_eq!(status["shape"], "arch", "{status}");
    // The page's planner (the shared crate in a web worker) and the server's
    // are the same code with the same defaults: the same plan length.
    assert_eq!(
        status["steps"].as_u64(),
        Some(server_steps as u64),
        "{status}"
    );
    // The build is drawn: many colours and the bricks' saturated kind colours
    // fill a good part of the 3D view.
    let shot = browser.screenshot();
    // Kept for people to look at: target/browser-shots/.
    let shots = root().join("target/browser-shots");
    std::fs::create_dir_all(&shots).unwrap();
    std::fs::write(shots.join("arch.png"), &shot).unwrap();
    let (colours, share) = picture_stats(&shot);
    eprintln!(
        "screenshot: {colours} colours, {:.0} % brick-coloured",
        share * 100.0
    );
    assert!(colours > 8, "a blank canvas: {colours} colours");
    assert!(share > 0.1, "too little of the view shows bricks: {share}");

    // Mid-way through the build: the current brick outlined (kept as a
    // screenshot for people to look at), the view drawn.
    browser.open(&format!("{url}/?example=arch&plan=1&step=5"));
    let status = browser.wait_status("the build at step 5", 90, |s| s.get("step").is_some());
    assert_eq!(status["step"], 5, "{status}");
    let shot = browser.screenshot();
    std::fs::write(shots.join("arch-midway.png"), &shot).unwrap();
    let (colours, _) = picture_stats(&shot);
    assert!(colours > 8, "a blank canvas: {colours} colours");

    // Its instruction steps, grouped in the page: fewer steps than bricks,
    // the last step's bricks all highlighted, and still drawn.
    browser.open(&format!("{url}/?example=arch&plan=1&instructions=1"));
    let status = browser.wait_status("the instruction steps", 90, |s| {
        s.get("instruction_steps").is_some()
    });
    let grouped = status["instruction_steps"].as_u64().unwrap_or(0);
    assert!(
        (1..server_steps as u64).contains(&grouped),
        "{grouped} instruction steps for {server_steps} bricks: {status}"
    );
    let highlighted = status["highlighted"].as_u64().unwrap_or(0);
    assert!((1..=7).contains(&highlighted), "{status}");
    let shot = browser.screenshot();
    std::fs::write(shots.join("arch-instructions.png"), &shot).unwrap();
    let (colours, _) = picture_stats(&shot);
    assert!(colours > 8, "a blank canvas: {colours} colours");
    eprintln!("arch in the page: {grouped} instruction steps for {server_steps} bricks");

    // The same example planned by the server's job API, followed by the page.
    browser.open(&format!("{url}/?example=arch&plan=server"));
    let title = browser.wait_title(&["planned", "no plan", "failed"], 90);
    let status = browser.status();
    assert_eq!(status["planned"], true, "{title}: {status}");
    assert_eq!(
        status["steps"].as_u64(),
        Some(server_steps as u64),
        "{status}"
    );
    let mut r = agent().get(format!("{url}/api/v1/jobs")).call().unwrap();
    let jobs: Value = serde_json::from_str(&r.body_mut().read_to_string().unwrap()).unwrap();
    assert_eq!(jobs[0]["status"], "done", "the page's job: {jobs}");

    // The arch with its top two layers painted lime: the page's plan takes
    // the colour (as the server's does), and the view shows it.
    let lime_pixels = |png: &[u8]| {
        let decoder = png::Decoder::new(std::io::Cursor::new(png));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        let n = info.color_type.samples();
        buf.chunks(n)
            .filter(|p| {
                let (r, g, b) = (i32::from(p[0]), i32::from(p[1]), i32::from(p[2]));
                g > 100 && r > 60 && b < 60 && g > r && 3 * g > 4 * b + 200
            })
            .count()
    };
    let top: Vec<Value> = arch["voxels"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|v| v[2].as_u64() >= Some(3))
        .cloned()
        .collect();
    let mut painted = arch.clone();
    painted["paint"] = json!([{ "colour": 27, "voxels": top }]);
    let mut r = agent()
        .post(format!("{url}/api/v1/plan"))
        .header("content-type", "application/json")
        .send(json!({ "shape": painted }).to_string())
        .unwrap();
    let server_painted: Value =
        serde_json::from_str(&r.body_mut().read_to_string().unwrap()).unwrap();
    let server_lime = server_painted["plan"]["steps"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["colour"] == 27)
        .count();
    assert!(server_lime > 0, "{server_painted}");
    let plain_lime = lime_pixels(&browser.screenshot());
    browser.open(&format!(
        "{url}/?shape={}&plan=1",
        percent(&painted.to_string())
    ));
    let title = browser.wait_title(&["planned", "no plan", "failed"], 60);
    let status = browser.status();
    assert_eq!(status["planned"], true, "{title}: {status}");
    assert_eq!(
        status["painted"].as_u64(),
        Some(server_lime as u64),
        "{status}"
    );
    let shot = browser.screenshot();
    std::fs::write(shots.join("arch-painted.png"), &shot).unwrap();
    let lime = lime_pixels(&shot);
    eprintln!(
        "painted arch: {server_lime} lime bricks, {lime} lime pixels (unpainted: {plain_lime})"
    );
    assert!(
        lime > 500 && lime > 10 * plain_lime.max(1),
        "{lime} vs {plain_lime}"
    );

    // A shape with a voxel that nothing can hold: the page says which.
    let floating =
        json!({ "name": "floating", "size": [2, 1, 3], "voxels": [[0, 0, 0], [1, 0, 2]] });
    browser.open(&format!(
        "{url}/?shape={}&plan=1",
        percent(&floating.to_string())
    ));
    let title = browser.wait_title(&["planned", "no plan", "failed"], 60);
    assert!(title.contains("no plan"), "{title}");
    let status = browser.status();
    assert_eq!(status["planned"], false, "{status}");
    let why = status["error"].as_str().unwrap_or_default();
    assert!(why.contains("[1, 0, 2]"), "names the voxel: {why}");
    std::fs::write(shots.join("floating.png"), browser.screenshot()).unwrap();

    // A malformed `?shape=` is not planned in its place: the page says so.
    browser.open(&format!(
        "{url}/?shape={}&plan=1",
        percent("{\"size\": [2]}")
    ));
    let title = browser.wait_title(&["planned", "no plan", "failed"], 60);
    assert!(title.contains("no plan"), "{title}");
    let status = browser.status();
    assert_eq!(status["planned"], false, "{status}");
    let why = status["error"].as_str().unwrap_or_default();
    assert!(why.starts_with("?shape="), "{why}");

    // A real-size model: the 1,004-voxel figure of the large set plans in
    // the page's worker with the limits that suit its size (unlimited bricks,
    // enough steps). Its time is printed, not asserted (the benchmark figure
    // comes from a release bundle).
    let figure: Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("assets/benchmarks/large/figure.json")).unwrap(),
    )
    .unwrap();
    browser.open(&format!(
        "{url}/?shape={}&plan=1",
        percent(&figure.to_string())
    ));
    let title = browser.wait_title(&["planned", "no plan", "failed"], 300);
    let status = browser.status();
    assert_eq!(status["planned"], true, "{title}: {status}");
    assert_eq!(status["shape"], "figure", "{status}");
    // More steps than the paper's 60, at most one per voxel.
    let steps = status["steps"].as_u64().unwrap_or(0);
    assert!((61..=1004).contains(&steps), "{status}");
    eprintln!(
        "figure (1,004 voxels) planned in the page: {steps} steps in {:.0} ms",
        status["plan_ms"].as_f64().unwrap_or(f64::NAN)
    );

    // Training on the server from the page: the job's reward curve comes to
    // the page's plot, and the policy is stored.
    let cells: Vec<[u32; 3]> = (0..8).map(|i| [i % 2, (i / 2) % 2, i / 4]).collect();
    let cube = json!({ "name": "cube", "size": [2, 2, 2], "voxels": cells });
    browser.open(&format!(
        "{url}/?shape={}&train=20480&plan=policy",
        percent(&cube.to_string())
    ));
    // The status, not the title: the page follows the jobs' event streams,
    // so the policy's plan may replace the "trained" title within moments.
    let status = browser.wait_status("the training's end", 180, |s| s.get("trained").is_some());
    assert_eq!(status["trained"], true, "{status}");
    // Then the page plans the cube on the server with the stored policy: a
    // plan exactly when the training's own deployment built the cube.
    let planned = browser.wait_status("the policy's plan", 60, |s| s.get("planned").is_some());
    assert_eq!(planned["planned"], planned["builds"], "{planned}");
    assert_eq!(
        planned["builds"], true,
        "20480 steps build the cube: {planned}"
    );
    assert!(
        status["curve_points"].as_u64().unwrap_or(0) >= 1,
        "the curve reached the page: {status}"
    );
    let mut r = agent()
        .get(format!("{url}/api/v1/policies/{}", status["policy_id"]))
        .call()
        .unwrap();
    let policy: Value = serde_json::from_str(&r.body_mut().read_to_string().unwrap()).unwrap();
    assert_eq!(policy["format"], "brickplan-policy", "the stored policy");

    // Sculpting with the mouse: a click in the middle of the 3D view adds a
    // voxel (on the plate or on the face hit), Ctrl+Z takes it back, Ctrl+Y
    // brings it again.
    let one = json!({ "name": "one", "size": [8, 8, 4], "voxels": [[0, 0, 0]] });
    browser.open(&format!("{url}/?shape={}", percent(&one.to_string())));
    let status = browser.wait_status("the view", 60, |s| s["voxels"] == 1 && s["view"].is_array());
    let v: Vec<f64> = status["view"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    browser.click((v[0] + v[2]) / 2.0, (v[1] + v[3]) / 2.0);
    browser.wait_status("a voxel added by a click", 20, |s| s["voxels"] == 2);
    browser.ctrl("z");
    browser.wait_status("undo", 20, |s| s["voxels"] == 1);
    browser.ctrl("y");
    browser.wait_status("redo", 20, |s| s["voxels"] == 2);
    // The paint tool: white chosen, a click paints the voxel under the
    // pointer; undo takes the paint off.
    browser.click_widget("tool:Paint");
    browser.click_widget("swatch:15");
    browser.click((v[0] + v[2]) / 2.0, (v[1] + v[3]) / 2.0);
    browser.wait_status("a voxel painted by a click", 20, |s| {
        s["painted_voxels"] == 1 && s["voxels"] == 2
    });
    browser.ctrl("z");
    browser.wait_status("undo the paint", 20, |s| s["painted_voxels"] == 0);

    // Save / open: the name field in the open menu takes a click and text
    // (the menu stays open), saving under a kept name says it replaces it,
    // and kept designs are renamed and deleted from the menu, in the
    // browser and on the server.
    browser.open(&format!("{url}/?example=arch"));
    browser.wait_status("the page", 60, |s| s["design"] == "arch");
    browser.click_widget("save_open");
    browser.click_widget("name_field");
    browser.retype("arch".len(), "my arch");
    let s = browser.wait_status("the new name", 20, |s| s["design"] == "my arch");
    assert!(
        s["widgets"]["save_local"].is_array(),
        "the menu stays open: {s}"
    );
    browser.click_widget("save_local");
    browser.wait_status("kept", 20, |s| {
        s["notice"] == "kept my arch in this browser"
    });
    assert_eq!(browser.kept()["my arch"]["name"], "my arch");
    browser.click_widget("save_open");
    // The name is taken now: the button says it replaces the kept design.
    let s = browser.wait_status("the replace warning", 20, |s| {
        s["widgets"]["replace_local"].is_array()
    });
    assert!(s["widgets"]["save_local"].is_null(), "{s}");
    browser.click_widget("name_field");
    browser.retype("my arch".len(), "arch two");
    browser.wait_status("another name", 20, |s| {
        s["design"] == "arch two" && s["widgets"]["save_local"].is_array()
    });
    browser.click_widget("rename:my arch");
    browser.wait_status("renamed", 20, |s| {
        s["notice"] == "my arch is now arch two in this browser"
    });
    let kept = browser.kept();
    assert!(kept.get("my arch").is_none(), "{kept}");
    assert_eq!(kept["arch two"]["name"], "arch two", "{kept}");
    browser.click_widget("delete:arch two");
    browser.wait_status("deleted", 20, |s| {
        s["notice"] == "arch two deleted from this browser"
    });
    assert_eq!(browser.kept(), json!({}));
    // On the server.
    browser.click_widget("save_server");
    browser.wait_status("saved on the server", 20, |s| {
        s["notice"] == "saved arch two on the server"
    });
    let designs = |path: &str| -> (u16, Value) {
        match agent().get(format!("{url}/api/v1/designs{path}")).call() {
            Ok(mut r) => (
                r.status().as_u16(),
                serde_json::from_str(&r.body_mut().read_to_string().unwrap()).unwrap(),
            ),
            Err(ureq::Error::StatusCode(code)) => (code, Value::Null),
            Err(e) => panic!("{e}"),
        }
    };
    let (_, list) = designs("");
    let id = list
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["name"] == "arch two")
        .unwrap_or_else(|| panic!("{list}"))["id"]
        .as_i64()
        .unwrap();
    browser.click_widget("save_open");
    browser.click_widget("list_server");
    browser.click_widget("name_field");
    browser.retype("arch two".len(), "arch three");
    browser.click_widget(&format!("server_rename:{id}"));
    browser.wait_status("renamed on the server", 20, |s| {
        s["notice"] == format!("design #{id} is now arch three").as_str()
    });
    assert_eq!(designs(&format!("/{id}")).1["name"], "arch three");
    browser.click_widget(&format!("server_delete:{id}"));
    browser.wait_status("deleted on the server", 20, |s| {
        s["notice"] == format!("design #{id} deleted").as_str()
    });
    // The list refreshes by itself (and leaves the outcome's notice).
    let row = format!("server_delete:{id}");
    let s = browser.wait_status("the refreshed list", 20, |s| {
        s["widgets"].get(&row).is_none()
    });
    assert_eq!(s["notice"], format!("design #{id} deleted"), "{s}");
    assert_eq!(designs(&format!("/{id}")).0, 404);

    // A small window (1024 x 600): the 3D view keeps its place and size
    // when a plan appears (the side panels do not widen) and keeps at least
    // 40 % of the width.
    browser.resize(1024, 600);
    browser.open(&format!("{url}/?example=arch"));
    let before = browser.wait_status("the view", 60, |s| s["view"].is_array())["view"].clone();
    browser.open(&format!("{url}/?example=arch&plan=1&instructions=1"));
    browser.wait_status("the instruction steps", 90, |s| {
        s.get("instruction_steps").is_some()
    });
    // The view's rect is reported as it changes; give it a frame or two.
    std::thread::sleep(Duration::from_millis(500));
    let after = browser.status()["view"].clone();
    assert_eq!(before, after, "the view moved when the plan appeared");
    let v: Vec<f64> = after
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(v[2] - v[0] >= 0.4 * 1000.0, "the view is too narrow: {v:?}");
    std::fs::write(shots.join("small-window.png"), browser.screenshot()).unwrap();
    browser.resize(1280, 800);

    // An LDraw model dropped on the page: it opens in its author's order at
    // the first failing brick, with the reason, and the proposed order can
    // be stepped through.
    browser.open(&format!("{url}/"));
    browser.wait_status("the page", 60, |s| s["initialised"] == true);
    let model = std::fs::read_to_string(root().join("assets/ldraw/collapses.ldr")).unwrap();
    let drop_file = "const [text, name] = arguments; \
        const dt = new DataTransfer(); \
        dt.items.add(new File([text], name, { type: 'text/plain' })); \
        const canvas = document.getElementById('brickplan'); \
        for (const kind of ['dragenter', 'dragover', 'drop']) { \
          canvas.dispatchEvent(new DragEvent(kind, { dataTransfer: dt, bubbles: true, cancelable: true })); \
        } \
        return true;";
    browser.call(
        "POST",
        &browser.at("execute/sync"),
        Some(json!({ "script": drop_file, "args": [model, "collapses.ldr"] })),
    );
    let s = browser.wait_status("the dropped model's audit", 60, |s| {
        s.get("audit_valid").is_some()
    });
    assert_eq!(s["model"], "collapses", "{s}");
    assert_eq!(s["audit_valid"], false, "{s}");
    assert_eq!(s["audit_faults"], 2, "{s}");
    assert_eq!(
        s["first_fault"],
        json!({ "brick": 5, "line": 12, "constraint": "stability" }),
        "{s}"
    );
    assert_eq!(
        (s["order"].as_str(), s["step"].as_u64()),
        (Some("author"), Some(5)),
        "{s}"
    );
    assert_eq!(s["proposal"]["moved"], 2, "{s}");
    std::fs::write(shots.join("ldraw-audit.png"), browser.screenshot()).unwrap();
    browser.click_widget("order_proposal");
    let s = browser.wait_status("the proposed order", 20, |s| s["order"] == "proposal");
    assert_eq!(s["step"], 8, "{s}");
    let (colours, _) = picture_stats(&browser.screenshot());
    assert!(colours > 8, "a blank canvas: {colours} colours");
    browser.click_widget("audit_first");
    let s = browser.wait_status("the first failing brick", 20, |s| s["order"] == "author");
    assert_eq!(s["step"], 5, "{s}");

    // The 10,000-voxel scene: the page measures its own frame time.
    browser.open(&format!("{url}/?bench=10000"));
    let title = browser.wait_title(&["ms/frame"], 180);
    let status = browser.status();
    assert_eq!(status["bench_voxels"], 10_000, "{status}");
    let frame_ms = status["frame_ms"].as_f64().unwrap();
    let update_ms = status["update_ms"].as_f64().unwrap();
    assert!(frame_ms > 0.0 && update_ms > 0.0, "{status}");
    eprintln!(
        "10,000 voxels, software WebGL2 (SwiftShader): {frame_ms:.1} ms per frame, {update_ms:.2} ms of it in the app's update ({title})"
    );
    let (colours, _) = picture_stats(&browser.screenshot());
    assert!(colours > 3, "the bench scene is drawn: {colours} colours");
    drop(browser);
    let _ = std::fs::remove_dir_all(&tmp);
}
