//! The `brickplan` binary: exit codes and messages, bad input above all.

use std::path::PathBuf;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_brickplan"))
}

fn assets() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets")
}

fn tmp(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("brickplan-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Bad input: exit 2, one line naming the problem, no panic.
fn assert_bad_input(o: &Output, needle: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(needle), "expected {needle:?} in {err:?}");
}

#[test]
fn bad_shapes_exit_2_with_the_field() {
    let cases = [
        (
            "malformed.json",
            "{\"size\": [4, 4, 4], \"voxels\": [[0,0,0]],}",
            "invalid JSON at line 1",
        ),
        (
            "truncated.json",
            "{\"size\": [4, 4, 4], \"voxels\": [[0,0",
            "truncated",
        ),
        (
            "types.json",
            "{\"size\": \"big\", \"voxels\": []}",
            "size: expected an array, got a string",
        ),
        (
            "outside.json",
            "{\"size\": [2, 2, 2], \"voxels\": [[0,0,2]]}",
            "voxels[0]: cell [0, 0, 2] lies outside",
        ),
        (
            "negative.json",
            "{\"size\": [2, 2, 2], \"voxels\": [[0,-1,0]]}",
            "voxels[0][1]: expected a non-negative integer",
        ),
        (
            "empty.json",
            "{\"size\": [2, 2, 2], \"voxels\": []}",
            "voxels: the shape has no voxels",
        ),
        (
            "huge.json",
            "{\"size\": [129, 2, 2], \"voxels\": [[0,0,0]]}",
            "size[0]: expected 1..=128",
        ),
    ];
    for (name, text, needle) in cases {
        let p = tmp(name, text);
        assert_bad_input(&run(&["plan", p.to_str().unwrap()]), needle);
    }
    assert_bad_input(&run(&["plan", "/nonexistent/shape.json"]), "cannot read");
}

#[test]
fn bad_plans_and_structures_exit_2() {
    let shape = assets().join("shapes/tower.json");
    let shape = shape.to_str().unwrap();
    let cases = [
        (
            "ori.json",
            r#"{"steps": [{"brick_id": 12, "x": 0, "y": 0, "z": 0, "ori": 2}]}"#,
            "steps[0].ori: expected 0 or 1",
        ),
        (
            "id.json",
            r#"{"steps": [{"brick_id": 77, "x": 0, "y": 0, "z": 0, "ori": 0}]}"#,
            "steps[0].brick_id: unknown brick id 77",
        ),
        (
            "neg.json",
            r#"{"steps": [{"brick_id": 12, "x": -2, "y": 0, "z": 0, "ori": 0}]}"#,
            "steps[0].x: expected a non-negative integer",
        ),
    ];
    for (name, text, needle) in cases {
        let p = tmp(name, text);
        assert_bad_input(&run(&["check", shape, p.to_str().unwrap()]), needle);
        assert_bad_input(&run(&["stability", p.to_str().unwrap()]), needle);
    }
    let overlap = tmp(
        "overlap.json",
        r#"{"steps": [{"brick_id": 12, "x": 0, "y": 0, "z": 0}, {"brick_id": 10, "x": 1, "y": 1, "z": 0}]}"#,
    );
    assert_bad_input(
        &run(&["stability", overlap.to_str().unwrap()]),
        "steps[1]: overlaps steps[0]",
    );
    let far = tmp(
        "far.json",
        r#"{"steps": [{"brick_id": 2, "x": 126, "y": 0, "z": 0, "ori": 1}]}"#,
    );
    assert_bad_input(
        &run(&["stability", far.to_str().unwrap()]),
        "beyond the largest workspace",
    );
    assert_bad_input(&run(&["plan", shape, "--mask", "strong"]), "unknown mask");
    assert_bad_input(&run(&["plan", shape, "--time-limit=-1"]), "--time-limit");
    assert_bad_input(
        &run(&["plan", shape, "--time-limit", "soon"]),
        "invalid value",
    );
    let inv = tmp("inv.json", r#"{"2": "many"}"#);
    assert_bad_input(
        &run(&["plan", shape, "--inventory", inv.to_str().unwrap()]),
        "2: expected an integer",
    );
}

#[test]
fn plan_then_check_round_trip() {
    let shape = assets().join("shapes/arch.json");
    let out = std::env::temp_dir().join(format!("brickplan-arch-{}.json", std::process::id()));
    let o = run(&[
        "plan",
        shape.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--seed",
        "3",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(doc["mask"], "full");
    assert_eq!(doc["shape"], "arch");
    let steps = doc["steps"].as_array().unwrap();
    assert!(!steps.is_empty());
    assert!(steps
        .iter()
        .all(|s| s["max_score"].as_f64().is_some_and(|v| v < 0.99)));
    let o = run(&[
        "check",
        shape.to_str().unwrap(),
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    let rep: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(rep["valid"], true);
    // The same plan with its first step moved up a layer is invalid at step 0.
    let mut broken = doc.clone();
    broken["steps"][0]["z"] = serde_json::json!(1);
    let b = tmp("broken.json", &broken.to_string());
    let o = run(&[
        "check",
        shape.to_str().unwrap(),
        b.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let rep: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(rep["valid"], false);
    assert_eq!(rep["fault"]["step"], 0);
    assert!(rep["fault"]["constraint"].is_string());
    // Placing the first brick twice collides with it: the report names the brick.
    let mut twice = doc.clone();
    let first = twice["steps"][0].clone();
    twice["steps"].as_array_mut().unwrap().insert(1, first);
    let t = tmp("twice.json", &twice.to_string());
    let o = run(&[
        "check",
        shape.to_str().unwrap(),
        t.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let rep: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(rep["fault"]["step"], 1);
    assert_eq!(rep["fault"]["constraint"], "collision");
    assert_eq!(rep["fault"]["brick"], 0);
    let o = run(&["check", shape.to_str().unwrap(), t.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.starts_with("invalid: step 1: collision:"), "{text}");
    assert!(text.contains("brick of step 0"), "{text}");
}

#[test]
fn impossible_shape_exits_1_with_the_reason() {
    // A single voxel, but no 1x1 in the inventory.
    let shape = tmp(
        "one.json",
        r#"{"name": "one", "size": [1, 1, 1], "voxels": [[0, 0, 0]]}"#,
    );
    let inv = tmp("no11.json", r#"{"2": 5}"#);
    let o = run(&[
        "plan",
        shape.to_str().unwrap(),
        "--inventory",
        inv.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("impossible"), "{}", stderr(&o));
}

#[test]
fn stability_reports_scores_in_input_order() {
    let structure = tmp(
        "cantilever.json",
        r#"{"steps": [{"brick_id": 10, "x": 0, "y": 0, "z": 0}, {"brick_id": 5, "x": 0, "y": 0, "z": 1, "ori": 0}]}"#,
    );
    let o = run(&["stability", structure.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let scores: Vec<f64> = doc["scores"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    // Golden case 1x4_cantilever_on_1x1.
    assert!(
        (scores[0] - 0.01855).abs() < 1e-4 && (scores[1] - 0.019625).abs() < 1e-4,
        "{scores:?}"
    );
    assert_eq!(doc["stable"], true);
    assert_eq!(doc["weakest"], 1);
    assert!(doc["solve_ms"].as_f64().unwrap() >= 0.0);
    // A floating brick: unstable, exit 0 all the same.
    let floating = tmp(
        "floating.json",
        r#"{"steps": [{"brick_id": 10, "x": 0, "y": 0, "z": 1}]}"#,
    );
    let o = run(&["stability", floating.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(doc["stable"], false);
    assert_eq!(doc["max_score"], 1.0);
    assert!(doc["weakest_reason"]
        .as_str()
        .unwrap()
        .contains("unbalanced"));
}

#[test]
fn limits_too_small_for_a_shape_are_named_with_the_flag_that_raises_them() {
    let slab = |n: u32| {
        let voxels: Vec<String> = (0..n)
            .flat_map(|x| (0..n).map(move |y| format!("[{x},{y},0]")))
            .collect();
        tmp(
            &format!("slab{n}.json"),
            &format!(
                r#"{{"name": "slab", "size": [{n}, {n}, 1], "voxels": [{}]}}"#,
                voxels.join(",")
            ),
        )
    };
    let s30 = slab(30);
    // 900 voxels: the paper's inventory has the studs, but not in 60 bricks.
    let o = run(&["plan", s30.to_str().unwrap(), "--max-steps", "60"]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("needs at least") && e.contains("--max-steps"),
        "{e}"
    );
    // 16384 voxels: more than the paper inventory's 940 studs.
    let o = run(&[
        "plan",
        slab(128).to_str().unwrap(),
        "--inventory",
        "paper",
        "--max-steps",
        "100000",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("940 studs, fewer than the target's 16384 voxels") && e.contains("--inventory"),
        "{e}"
    );
    // Beyond the paper's scale the defaults suit the shape: one step per
    // voxel and unlimited bricks, so the same slab plans as it is.
    let plan = out_dir("slab30").with_extension("plan.json");
    let o = run(&["plan", s30.to_str().unwrap(), "-o", plan.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    assert!(doc["steps"].as_array().unwrap().len() > 60);
    assert!(
        doc["inventory"]["2"].is_null(),
        "unlimited is written as null"
    );
    let o = run(&["check", s30.to_str().unwrap(), plan.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("brickplan-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn generated_shapes_pass_check_and_are_reproducible() {
    let a = out_dir("gen-a");
    let b = out_dir("gen-b");
    for d in [&a, &b] {
        let o = run(&[
            "generate",
            "--count",
            "4",
            "--max-steps",
            "12",
            "--seed",
            "5",
            "--size",
            "10,10,6",
            "-o",
            d.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    for i in 0..4 {
        let shape = a.join(format!("gen_{i:03}.shape.json"));
        let plan = a.join(format!("gen_{i:03}.plan.json"));
        let o = run(&["check", shape.to_str().unwrap(), plan.to_str().unwrap()]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stdout)
        );
        let again = std::fs::read_to_string(b.join(format!("gen_{i:03}.shape.json"))).unwrap();
        assert_eq!(std::fs::read_to_string(&shape).unwrap(), again);
    }
}

#[test]
fn generate_rejects_bad_arguments() {
    let d = out_dir("gen-bad");
    let d = d.to_str().unwrap();
    assert_bad_input(
        &run(&["generate", "--count", "1", "--size", "0,4,4", "-o", d]),
        "--size",
    );
    assert_bad_input(
        &run(&["generate", "--count", "1", "--size", "4,4", "-o", d]),
        "--size",
    );
    assert_bad_input(
        &run(&["generate", "--count", "1", "--max-steps", "0", "-o", d]),
        "--max-steps",
    );
    assert_bad_input(
        &run(&["generate", "--count", "0", "-o", d]),
        "--count: expected at least 1",
    );
}

#[test]
fn eval_writes_the_table_and_weak_masks_fail_the_full_check() {
    // A set of two shapes: a lever (needs interlocking) and a plain wall.
    let set = out_dir("eval-set").join("tiny");
    std::fs::create_dir_all(&set).unwrap();
    std::fs::copy(assets().join("shapes/lever.json"), set.join("lever.json")).unwrap();
    std::fs::copy(
        assets().join("shapes/t_pillar.json"),
        set.join("t_pillar.json"),
    )
    .unwrap();
    let out = out_dir("eval-out");
    let (md, report) = eval_ok(
        &[
            set.to_str().unwrap(),
            "--mask",
            "intuitive,full",
            "--time-limit",
            "20",
            "--jobs",
            "2",
        ],
        &out,
    );
    assert!(md.contains("| search + full | 100.0 (100.0) |"), "{md}");
    let rows = report["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    let intuitive = &rows[0]["sets"]["tiny"];
    assert_eq!(rows[0]["mask"], "intuitive");
    // The intuitive mask finishes both shapes under its own rules, but its
    // bottom-up build with no regard for links fails the full check.
    assert_eq!(intuitive["finished_own_mask"], 2);
    assert!(intuitive["valid"].as_u64().unwrap() < 2, "{intuitive}");
    assert_eq!(rows[1]["sets"]["tiny"]["valid"], 2);
    for f in [
        "lever.search-full.plan.json",
        "t_pillar.search-intuitive.plan.json",
    ] {
        assert!(out.join("plans/tiny").join(f).is_file(), "{f}");
    }
    // The full row's plans pass `check`.
    let o = run(&[
        "check",
        set.join("lever.json").to_str().unwrap(),
        out.join("plans/tiny/lever.search-full.plan.json")
            .to_str()
            .unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0));
}

/// A set folder `name` (in a fresh test folder `dir`) holding `shape` alone.
fn one_shape_set(dir: &str, name: &str, shape: &serde_json::Value) -> std::path::PathBuf {
    let set = out_dir(dir).join(name);
    std::fs::create_dir_all(&set).unwrap();
    let file = format!("{}.json", shape["name"].as_str().unwrap());
    std::fs::write(set.join(file), shape.to_string()).unwrap();
    set
}

/// Runs `eval` with `args` and `--out out`, which must succeed: the table
/// it printed and `report.json`.
fn eval_ok(args: &[&str], out: &std::path::Path) -> (String, serde_json::Value) {
    let mut all = vec!["eval"];
    all.extend_from_slice(args);
    all.extend(["--out", out.to_str().unwrap()]);
    let o = run(&all);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let report =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    (String::from_utf8_lossy(&o.stdout).into_owned(), report)
}

/// Per-shape RL as rows of the table: the paper network trained on each
/// shape (over its bounding box, so a cube in a corner of a 20×20×20
/// workspace trains like a 2×2×2 one), under the full mask and as vanilla
/// RL, then deployed and re-checked with the full mask.
#[test]
fn eval_trains_the_paper_network_per_shape() {
    let cells: Vec<[u32; 3]> = (0..8)
        .map(|i| [13 + i % 2, 4 + (i / 2) % 2, i / 4])
        .collect();
    let cube = serde_json::json!({ "name": "cube", "size": [20, 20, 20], "voxels": cells });
    let set = one_shape_set("eval-rl-set", "cubes", &cube);
    let out = out_dir("eval-rl-out");
    let (md, report) = eval_ok(
        &[
            set.to_str().unwrap(),
            "--planner",
            "rl",
            "--mask",
            "full,none",
            "--train-steps",
            "20480",
            "--train-seconds",
            "100",
            "--jobs",
            "2",
        ],
        &out,
    );
    assert!(md.contains("| rl + full | 100.0 (100.0) |"), "{md}");
    assert!(md.contains("| rl + none |"), "{md}");
    assert_eq!(report["config"]["rl_train_steps"], 20480);
    // Deployment's sampled tries, stated in both reports.
    let tries = brickplan_shared::learn::rollout::DEPLOY_TRIES;
    assert_eq!(report["config"]["deploy_tries"], tries);
    assert_eq!(
        report["config"]["rl_completion_bonus"], 0.0,
        "the paper's reward"
    );
    let shapes = report["shapes"].as_array().unwrap();
    assert_eq!(shapes.len(), 2);
    for s in shapes {
        let trained = s["trained_ms"].as_f64().unwrap();
        assert!(trained > 0.0 && trained <= s["ms"].as_f64().unwrap(), "{s}");
    }
    let md_file = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md_file.contains("rl: the paper network trained on each shape"),
        "{md_file}"
    );
    assert!(
        md_file.contains(&format!(
            "by up to {tries} rollouts sampled from the policy"
        )),
        "{md_file}"
    );
    assert_eq!(report["config"]["lookahead"], false);
    // Training and deployment with the dead-end lookahead (beyond the
    // paper), stated in both reports.
    let ahead = out_dir("eval-rl-lookahead-out");
    let (md, report) = eval_ok(
        &[
            set.to_str().unwrap(),
            "--planner",
            "rl",
            "--train-steps",
            "20480",
            "--lookahead",
        ],
        &ahead,
    );
    assert!(md.contains("| rl + full | 100.0 (100.0) |"), "{md}");
    assert_eq!(report["config"]["lookahead"], true);
    let md_file = std::fs::read_to_string(ahead.join("report.md")).unwrap();
    assert!(md_file.contains("the dead-end lookahead"), "{md_file}");
    // Vanilla RL is a mask of the rl rows only.
    assert_bad_input(
        &run(&[
            "eval",
            set.to_str().unwrap(),
            "--mask",
            "none",
            "--out",
            out.to_str().unwrap(),
        ]),
        "--mask none (vanilla RL) needs --planner rl",
    );
    assert_bad_input(
        &run(&[
            "eval",
            set.to_str().unwrap(),
            "--planner",
            "rl",
            "--train-seconds",
            "0",
            "--out",
            out.to_str().unwrap(),
        ]),
        "--train-seconds",
    );
    assert_bad_input(
        &run(&[
            "eval",
            set.to_str().unwrap(),
            "--planner",
            "rl",
            "--completion-bonus",
            "1000",
            "--out",
            out.to_str().unwrap(),
        ]),
        "--completion-bonus: expected 0..=100",
    );
}

/// MCTS at a time per decision (the paper's regime, scaled down): the
/// decisions end by the clock long before a million rollouts, the plans
/// pass the full check, and both reports state the budget.
#[test]
fn eval_runs_mcts_at_a_time_per_step() {
    let cells: Vec<[u32; 3]> = (0..12).map(|i| [i % 6, 0, i / 6]).collect();
    let wall = serde_json::json!({ "name": "wall", "size": [6, 1, 2], "voxels": cells });
    let set = one_shape_set("eval-mcts-step-set", "walls", &wall);
    let out = out_dir("eval-mcts-step-out");
    let (md, report) = eval_ok(
        &[
            set.to_str().unwrap(),
            "--planner",
            "mcts",
            "--iterations",
            "1000000",
            "--step-seconds",
            "0.05",
        ],
        &out,
    );
    assert!(md.contains("| mcts + full | 100.0 (100.0) |"), "{md}");
    assert_eq!(report["config"]["mcts_step_seconds"], 0.05);
    let md_file = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md_file.contains("or 0.05 s per decision"), "{md_file}");
    assert_bad_input(
        &run(&[
            "eval",
            set.to_str().unwrap(),
            "--planner",
            "mcts",
            "--step-seconds",
            "0",
            "--out",
            out.to_str().unwrap(),
        ]),
        "--step-seconds: expected a positive number of seconds",
    );
}

#[test]
fn eval_and_plan_reject_bad_arguments() {
    let out = out_dir("eval-bad");
    let out = out.to_str().unwrap();
    let shapes = assets().join("shapes");
    let shapes = shapes.to_str().unwrap();
    assert_bad_input(
        &run(&["eval", "/no/such/dir", "--out", out]),
        "cannot read the set folder",
    );
    assert_bad_input(
        &run(&["eval", shapes, "--mask", "bogus", "--out", out]),
        "unknown mask",
    );
    assert_bad_input(
        &run(&["eval", shapes, "--jobs", "0", "--out", out]),
        "--jobs",
    );
    assert_bad_input(
        &run(&["eval", shapes, "--planner", "policy", "--out", out]),
        "policy",
    );
    let stairs = assets().join("shapes/stairs.json");
    let stairs = stairs.to_str().unwrap();
    assert_bad_input(
        &run(&["plan", stairs, "--planner", "astar"]),
        "invalid value 'astar' for '--planner",
    );
    assert_bad_input(
        &run(&["plan", stairs, "--planner", "mcts", "--iterations", "0"]),
        "--iterations: expected at least 1",
    );
    assert_bad_input(
        &run(&["eval", shapes, "--iterations", "0", "--out", out]),
        "--iterations: expected at least 1",
    );
    for (file, text, needle) in [
        (
            "robot_bad.json",
            r#"{"press_kg": 1.0, "gripperr": {}}"#,
            "unknown field",
        ),
        ("robot_neg.json", r#"{"press_kg": -3}"#, "press_kg"),
    ] {
        let robot = tmp(file, text);
        let robot = robot.to_str().unwrap();
        assert_bad_input(
            &run(&["plan", stairs, "--mask", "robot", "--robot", robot]),
            needle,
        );
    }
}

#[test]
fn mcts_and_robot_plans_pass_the_full_check() {
    let shape = assets().join("shapes/t_pillar.json");
    let shape = shape.to_str().unwrap();
    for (mask, planner) in [("full", "mcts"), ("robot", "search")] {
        let plan = out_dir(&format!("plan-{planner}-{mask}")).with_extension("json");
        let o = run(&[
            "plan",
            shape,
            "--planner",
            planner,
            "--mask",
            mask,
            "--time-limit",
            "60",
            "-o",
            plan.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(0), "{planner}/{mask}: {}", stderr(&o));
        let doc: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
        assert_eq!(doc["planner"], planner);
        if mask == "robot" {
            for s in doc["steps"].as_array().unwrap() {
                assert!(s["grasp"] == "top" || s["grasp"] == "bottom", "{s}");
                assert!(s.get("support").is_some(), "{s}");
            }
        }
        let o = run(&["check", shape, plan.to_str().unwrap(), "--mask", mask]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stdout)
        );
    }
}

#[test]
fn export_writes_ldraw_bricklink_and_csv_and_rejects_bad_formats() {
    let witness = assets().join("benchmarks/handmade/arch.plan.json");
    let w = witness.to_str().unwrap();
    let steps = {
        let doc: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&witness).unwrap()).unwrap();
        doc["steps"].as_array().unwrap().len()
    };
    let o = run(&["export", w, "--format", "ldraw"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let ldr = String::from_utf8_lossy(&o.stdout);
    assert_eq!(ldr.lines().filter(|l| l.starts_with("1 ")).count(), steps);
    assert_eq!(ldr.lines().filter(|l| *l == "0 STEP").count(), steps);
    let out = std::env::temp_dir().join(format!("brickplan-cli-{}-bom.xml", std::process::id()));
    let o = run(&[
        "export",
        w,
        "--format",
        "bricklink",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let xml = std::fs::read_to_string(&out).unwrap();
    assert!(
        xml.starts_with("<?xml") && xml.contains("<INVENTORY>"),
        "{xml}"
    );
    let o = run(&["export", w, "--format", "csv"]);
    let csv = String::from_utf8_lossy(&o.stdout);
    let total: usize = csv
        .lines()
        .skip(1)
        .map(|l| l.rsplit(',').next().unwrap().parse::<usize>().unwrap())
        .sum();
    assert_eq!(total, steps, "{csv}");
    assert_bad_input(&run(&["export", w, "--format", "pdf"]), "pdf");
    assert_bad_input(
        &run(&["export", "/nonexistent.json", "--format", "csv"]),
        "cannot read",
    );
}

#[test]
fn import_reads_vox_and_task_graphs_and_rejects_garbage() {
    let out = std::env::temp_dir().join(format!("brickplan-cli-{}-imp.json", std::process::id()));
    let o_path = out.to_str().unwrap();
    let graph = assets().join("reference/stablelego_object_3.layout.json");
    let o = run(&[
        "import",
        graph.to_str().unwrap(),
        "-o",
        o_path,
        "--name",
        "obj3",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(doc["name"], "obj3");
    assert!(doc["voxels"].as_array().unwrap().len() > 50);
    let bad = tmp("bad.vox", "VOX but not really");
    assert_bad_input(
        &run(&["import", bad.to_str().unwrap(), "-o", o_path]),
        "bad.vox",
    );
}

/// `train` then `plan --planner policy` then `check`: the policy's plan is
/// valid; and the policy's bad uses exit 2.
#[test]
fn train_a_policy_deploy_it_and_check_the_plan() {
    let cube = tmp(
        "cube.json",
        r#"{"name": "cube", "size": [2, 2, 2], "voxels": [[0,0,0],[1,0,0],[0,1,0],[1,1,0],[0,0,1],[1,0,1],[0,1,1],[1,1,1]]}"#,
    );
    let dir = cube.parent().unwrap().to_path_buf();
    let policy = dir.join("cube.policy.json");
    let curve = dir.join("cube.curve.csv");
    let o = run(&[
        "train",
        cube.to_str().unwrap(),
        "-o",
        policy.to_str().unwrap(),
        "--curve",
        curve.to_str().unwrap(),
        "--steps",
        "20480",
        "--seed",
        "3",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&curve).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert!(rows[0].starts_with("update,env_steps"));
    assert!(rows.len() >= 2);
    let deploys = rows[0].split(',').position(|c| c == "deploys").unwrap();
    let last: Vec<&str> = rows.last().unwrap().split(',').collect();
    assert_eq!(last[deploys], "1", "the last update deploys: {text}");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&policy).unwrap()).unwrap();
    assert_eq!(doc["lookahead"], false);
    // With --lookahead the policy file records it (and so deploys with it).
    let ahead = dir.join("cube.ahead.policy.json");
    let o = run(&[
        "train",
        cube.to_str().unwrap(),
        "-o",
        ahead.to_str().unwrap(),
        "--steps",
        "512",
        "--lookahead",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&ahead).unwrap()).unwrap();
    assert_eq!(doc["lookahead"], true);
    let plan = dir.join("cube.policy-plan.json");
    let o = run(&[
        "plan",
        cube.to_str().unwrap(),
        "--planner",
        "policy",
        "--policy",
        policy.to_str().unwrap(),
        "-o",
        plan.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = run(&["check", cube.to_str().unwrap(), plan.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // Bad uses.
    let o = run(&["plan", cube.to_str().unwrap(), "--planner", "policy"]);
    assert_bad_input(&o, "needs --policy");
    let arch = assets().join("shapes/arch.json");
    let o = run(&[
        "plan",
        arch.to_str().unwrap(),
        "--planner",
        "policy",
        "--policy",
        policy.to_str().unwrap(),
    ]);
    assert_bad_input(&o, "trained on a 2×2×2 workspace");
    let o = run(&[
        "plan",
        arch.to_str().unwrap(),
        "--planner",
        "policy",
        "--policy",
        cube.to_str().unwrap(),
    ]);
    assert_bad_input(&o, "format");
    let o = run(&[
        "train",
        cube.to_str().unwrap(),
        "-o",
        policy.to_str().unwrap(),
        "--mask",
        "bogus",
    ]);
    assert_bad_input(&o, "--mask");
    let o = run(&[
        "train",
        cube.to_str().unwrap(),
        "-o",
        policy.to_str().unwrap(),
        "--steps",
        "0",
    ]);
    assert_bad_input(&o, "--steps");
}

/// The generalist: trained on a set (warm start, then PPO), evaluated as a
/// row of `eval`, and deployed on a shape of another size; its bad uses
/// exit 2.
#[test]
fn train_a_generalist_on_a_set_evaluate_it_and_plan_any_shape() {
    let set = out_dir("generalist-set");
    std::fs::create_dir_all(&set).unwrap();
    for name in ["selfsup_045", "selfsup_004", "selfsup_011"] {
        let from = assets().join(format!("benchmarks/selfsup/{name}.shape.json"));
        std::fs::copy(&from, set.join(format!("{name}.shape.json"))).unwrap();
    }
    let work = out_dir("generalist-out");
    std::fs::create_dir_all(&work).unwrap();
    let policy = work.join("g.json");
    let o = run(&[
        "train",
        set.to_str().unwrap(),
        "--network",
        "generalist",
        "--warm-start",
        "60",
        "--steps",
        "256",
        "-o",
        policy.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let said = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        said.contains("warm start: the search planner planned 3 of 3 shapes"),
        "{said}"
    );
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&policy).unwrap()).unwrap();
    assert_eq!(doc["network"], "generalist");
    assert!(doc.get("size").is_none(), "no workspace: {}", doc["shape"]);
    // A row of the table, deployed under the mask it learnt with and
    // checked under the full mask.
    let report = work.join("eval");
    let o = run(&[
        "eval",
        set.to_str().unwrap(),
        "--policy",
        policy.to_str().unwrap(),
        "--out",
        report.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("report.json")).unwrap())
            .unwrap();
    let rows = rep["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 1, "only the policy's row: {rows:?}");
    assert_eq!(rows[0]["planner"], "policy:g");
    assert_eq!(rows[0]["mask"], "full");
    let set_name = rep["sets"][0]["name"].as_str().unwrap();
    let cell = &rows[0]["sets"][set_name];
    assert!(
        cell["valid"].as_u64().unwrap() >= 2,
        "the imitated shapes are built: {cell}"
    );
    // Any workspace: the arch is another size.
    let arch = assets().join("shapes/arch.json");
    let o = run(&[
        "plan",
        arch.to_str().unwrap(),
        "--planner",
        "policy",
        "--policy",
        policy.to_str().unwrap(),
    ]);
    assert_ne!(o.status.code(), Some(2), "{}", stderr(&o));
    // Bad uses.
    let o = run(&[
        "train",
        set.to_str().unwrap(),
        "--network",
        "generalist",
        "--mask",
        "none",
        "--warm-start",
        "5",
        "-o",
        policy.to_str().unwrap(),
    ]);
    assert_bad_input(&o, "--warm-start");
    // The paper network learns on the targets' boxes, so a set of mixed
    // workspaces trains one network; under the robot mask it learns on the
    // whole workspace, which must then be one.
    let o = run(&[
        "train",
        set.to_str().unwrap(),
        "--mask",
        "robot",
        "-o",
        work.join("p.json").to_str().unwrap(),
    ]);
    assert_bad_input(&o, "one workspace");
    let paper = work.join("paper.json");
    let cube = tmp(
        "gcube.json",
        r#"{"name": "gcube", "size": [1, 1, 1], "voxels": [[0,0,0]]}"#,
    );
    run(&[
        "train",
        cube.to_str().unwrap(),
        "--steps",
        "1",
        "-o",
        paper.to_str().unwrap(),
    ]);
    let o = run(&[
        "eval",
        set.to_str().unwrap(),
        "--policy",
        paper.to_str().unwrap(),
        "--out",
        report.to_str().unwrap(),
    ]);
    assert_bad_input(&o, "generalist");
}

/// Files built to hurt: exit 2 with the file and the field named, without
/// allocating what the file asks for or reading a file that never ends.
#[test]
fn hostile_files_exit_2_without_crashing_or_reading_forever() {
    let shape = assets().join("shapes/arch.json");
    let shape = shape.to_str().unwrap();
    for actions in ["1000000000", "18446744073709551615"] {
        let policy = tmp(
            &format!("huge-{actions}.policy.json"),
            &format!(
                r#"{{"format": "brickplan-policy", "version": 1, "network": "paper",
                    "size": [6, 1, 4], "library": [2], "actions": {actions}, "params": []}}"#
            ),
        );
        let o = run(&[
            "plan",
            shape,
            "--planner",
            "policy",
            "--policy",
            policy.to_str().unwrap(),
        ]);
        assert_bad_input(&o, "actions: a 6×1×4 network with");
    }
    // A device that never ends is refused at the size limit.
    if std::path::Path::new("/dev/zero").exists() {
        let started = std::time::Instant::now();
        assert_bad_input(&run(&["plan", "/dev/zero"]), "larger than 64 MiB");
        assert!(started.elapsed().as_secs() < 60, "{:?}", started.elapsed());
    }
    let bad_utf8 =
        std::env::temp_dir().join(format!("brickplan-cli-{}-latin1.json", std::process::id()));
    std::fs::write(&bad_utf8, b"{\"name\": \"caf\xe9\"}").unwrap();
    assert_bad_input(
        &run(&["plan", bad_utf8.to_str().unwrap()]),
        "not UTF-8 text (invalid byte at offset 13)",
    );
    let robot = tmp("robot.json", r#"{"gripper": {"height": "two"}}"#);
    assert_bad_input(
        &run(&[
            "plan",
            shape,
            "--mask",
            "robot",
            "--robot",
            robot.to_str().unwrap(),
        ]),
        "robot.json: gripper.height: invalid type: string \"two\"",
    );
}

#[test]
fn a_structure_past_the_analysis_limit_exits_2() {
    let steps: Vec<String> = (0..8193)
        .map(|i| {
            format!(
                r#"{{"brick_id": 10, "x": {}, "y": {}, "z": {}}}"#,
                i % 64,
                (i / 64) % 64,
                i / 4096
            )
        })
        .collect();
    let f = tmp(
        "big-structure.json",
        &format!(r#"{{"steps": [{}]}}"#, steps.join(",")),
    );
    assert_bad_input(
        &run(&["stability", f.to_str().unwrap()]),
        "steps: 8193 bricks; a stability analysis takes at most 8192",
    );
}

#[test]
fn instructions_write_a_booklet_and_reject_bad_options() {
    let witness = assets().join("benchmarks/handmade/table.plan.json");
    let w = witness.to_str().unwrap();
    let out = std::env::temp_dir().join(format!("brickplan-cli-{}-table.html", std::process::id()));
    let o = run(&[
        "instructions",
        w,
        "-o",
        out.to_str().unwrap(),
        "--bricks-per-step",
        "1..3",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let html = std::fs::read_to_string(&out).unwrap();
    let steps = html.matches("class=\"step\"").count();
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        said.starts_with(&format!("{steps} steps written")),
        "{said}"
    );
    assert!(steps > 0 && html.contains("StableLego"), "{steps}");
    assert_eq!(html.matches("data:image/png;base64,").count(), steps + 1);
    // The PDF: the same steps (a page per six, the cover, the parts).
    let pdf_out = out.with_extension("pdf");
    let o = run(&[
        "instructions",
        w,
        "--format",
        "pdf",
        "-o",
        pdf_out.to_str().unwrap(),
        "--bricks-per-step",
        "1..3",
        "--page",
        "letter",
        "--colours",
        "lego",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let pdf = std::fs::read(&pdf_out).unwrap();
    assert!(pdf.starts_with(b"%PDF-") && pdf.ends_with(b"%%EOF"));
    let pages = 1 + steps.div_ceil(6) + 1;
    assert!(String::from_utf8_lossy(&pdf).contains(&format!("/Count {pages}")));
    assert!(String::from_utf8_lossy(&pdf).contains("/MediaBox [0 0 612 792]"));
    assert_bad_input(
        &run(&[
            "instructions",
            w,
            "--format",
            "docx",
            "-o",
            out.to_str().unwrap(),
        ]),
        "docx",
    );
    for bad in ["0..3", "2..9", "lots"] {
        assert_bad_input(
            &run(&[
                "instructions",
                w,
                "-o",
                out.to_str().unwrap(),
                "--bricks-per-step",
                bad,
            ]),
            "MIN..MAX",
        );
    }
    assert_bad_input(
        &run(&[
            "instructions",
            w,
            "-o",
            out.to_str().unwrap(),
            "--page",
            "a5",
        ]),
        "a4 or letter",
    );
    // A plan whose second brick floats fails its mask: exit 2, the step named.
    let floating = tmp(
        "floating.plan.json",
        r#"{"mask": "full", "steps": [{"brick_id": 2, "x": 0, "y": 0, "z": 0}, {"brick_id": 2, "x": 0, "y": 0, "z": 2}]}"#,
    );
    assert_bad_input(
        &run(&[
            "instructions",
            floating.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]),
        "step 1 of the plan fails the full mask",
    );
}

/// Asserts the exit code, showing what the tool printed otherwise.
fn exits(o: &Output, code: i32) {
    assert_eq!(
        o.status.code(),
        Some(code),
        "stdout: {}\nstderr: {}",
        String::from_utf8_lossy(&o.stdout),
        stderr(o)
    );
}

fn ldraw(name: &str) -> String {
    assets().join("ldraw").join(name).display().to_string()
}

#[test]
fn an_ldraw_model_imports_to_its_shape_and_the_authors_order() {
    let dir = out_dir("import-ldraw");
    std::fs::create_dir_all(&dir).unwrap();
    let shape = dir.join("gate.json");
    let plan = dir.join("gate.plan.json");
    let (s, p) = (shape.to_str().unwrap(), plan.to_str().unwrap());
    let o = run(&["import", &ldraw("submodels.mpd"), "-o", s, "--plan-out", p]);
    exits(&o, 0);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.starts_with("imported 7 bricks in 3 steps (28 voxels, 8x2x4)"),
        "{text}"
    );
    // The author's order is a plan of that shape: check replays it.
    let o = run(&["check", s, p]);
    exits(&o, 0);
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    assert_eq!(doc["planner"], "author");
    assert_eq!(doc["steps"][0]["colour"], 1);
    assert_eq!(doc["steps"][6]["colour"], 14);
    // Unsupported lines: exit 2 naming each, or imported without them.
    let o = run(&["import", &ldraw("unsupported.ldr"), "-o", s]);
    assert_bad_input(&o, "4 unsupported lines: line 4 (3062b.dat)");
    assert!(stderr(&o).contains("line 7 (wheel.ldr)"));
    assert!(stderr(&o).contains("--skip-unsupported"));
    let o = run(&[
        "import",
        &ldraw("tilted.ldr"),
        "-o",
        s,
        "--skip-unsupported",
    ]);
    exits(&o, 0);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("left out 3 unsupported lines"), "{text}");
    assert!(
        text.contains("line 4 (3001.dat): tilted or mirrored"),
        "{text}"
    );
    // LDraw-only flags on another format are bad input.
    let vox = tmp("x.json", "{\"size\": [1, 1, 1], \"voxels\": [[0,0,0]]}");
    let o = run(&["import", vox.to_str().unwrap(), "-o", s, "--plan-out", p]);
    assert_bad_input(&o, "are for LDraw models");
}

#[test]
fn audit_exits_0_for_a_valid_order_and_1_with_a_proposal_that_checks() {
    let o = run(&["audit", &ldraw("valid.ldr")]);
    exits(&o, 0);
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("valid: the author's order of 8 bricks"));
    let dir = out_dir("audit");
    std::fs::create_dir_all(&dir).unwrap();
    let plan = dir.join("fixed.plan.json");
    let fixed = dir.join("fixed.ldr");
    let o = run(&[
        "audit",
        &ldraw("collapses.ldr"),
        "-o",
        plan.to_str().unwrap(),
        "--ldraw-out",
        fixed.to_str().unwrap(),
    ]);
    exits(&o, 1);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains(
            "brick 5 (line 12, 1x8) in step 3: stability: brick 1 (line 6, 1x1) scores 1.0000"
        ),
        "{text}"
    );
    assert!(
        text.contains("brick 8 (line 16, 1x1) in step 4: operability"),
        "{text}"
    );
    assert!(
        text.contains("2 of 8 bricks moved (steps 2, 3 changed)"),
        "{text}"
    );
    // The reordered model audits valid; the plan checks against the shape
    // the model imports to.
    let o = run(&["audit", fixed.to_str().unwrap()]);
    exits(&o, 0);
    let shape = dir.join("shape.json");
    let o = run(&[
        "import",
        &ldraw("collapses.ldr"),
        "-o",
        shape.to_str().unwrap(),
    ]);
    exits(&o, 0);
    let o = run(&["check", shape.to_str().unwrap(), plan.to_str().unwrap()]);
    exits(&o, 0);
    // The JSON report: every fault with its constraint, the proposal.
    let o = run(&["audit", &ldraw("collapses.ldr"), "--json", "--mask", "full"]);
    assert_eq!(o.status.code(), Some(1));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(doc["valid"], false);
    assert_eq!(doc["faults"][0]["constraint"], "stability");
    assert_eq!(doc["faults"][0]["weakest"], 0);
    assert_eq!(doc["faults"][1]["constraint"], "operability");
    assert_eq!(
        doc["proposal"]["order"],
        serde_json::json!([0, 1, 2, 5, 6, 7, 3, 4])
    );
    // A real-size model built layer by layer: the failures of their own are
    // listed, the steps where an earlier failure persists counted, and the
    // reordered model passes.
    let o = run(&[
        "audit",
        &ldraw("tree-by-layers.ldr"),
        "--ldraw-out",
        fixed.to_str().unwrap(),
    ]);
    exits(&o, 1);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("connectivity: the brick would not be linked to the base plate"),
        "{text}"
    );
    assert!(
        text.contains("more steps where a brick that failed before still fails"),
        "{text}"
    );
    assert!(text.contains("bricks moved"), "{text}");
    let o = run(&["audit", fixed.to_str().unwrap()]);
    exits(&o, 0);
    // The time limit holds for the replay too (asked before each brick; 170
    // bricks cannot be checked in a microsecond): a replay cut short is not
    // valid.
    let o = run(&[
        "audit",
        &ldraw("tree-by-layers.ldr"),
        "--time-limit",
        "0.000001",
        "--json",
    ]);
    exits(&o, 1);
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(doc["replayed"].as_u64().unwrap() < 170, "{doc}");
    assert_eq!(doc["valid"], false);
    assert!(
        doc["no_proposal"]
            .as_str()
            .unwrap()
            .contains("ran out during the replay"),
        "{doc}"
    );
    // Bad input: exit 2.
    assert_bad_input(&run(&["audit", &ldraw("tilted.ldr")]), "tilted or mirrored");
    assert_bad_input(
        &run(&["audit", &ldraw("valid.ldr"), "--time-limit", "0"]),
        "--time-limit",
    );
    assert_bad_input(&run(&["audit", "/nonexistent.ldr"]), "cannot read");
}

/// Runs `args` and returns how it ended and the seconds it took.
fn timed(args: &[&str]) -> (Output, f64) {
    let t = std::time::Instant::now();
    let o = run(args);
    (o, t.elapsed().as_secs_f64())
}

#[test]
fn every_verb_keeps_its_time_limit_on_slow_inputs() {
    // A timed check with a generous margin (the limit plus 3 s, where the
    // answer comes at the limit plus about 0.5 s), not a speed claim: these
    // inputs overran their limits by seconds to minutes when the budget was
    // asked only between bricks and the explanation ran unbounded.
    let margin = 3.0;
    // The 253-brick tower: every check re-solves a tall column.
    let tower = assets().join("benchmarks/large/tower.json");
    let (o, secs) = timed(&["plan", tower.to_str().unwrap(), "--time-limit", "1"]);
    exits(&o, 1);
    assert!(stderr(&o).contains("time limit"), "{}", stderr(&o));
    assert!(secs < 1.0 + margin, "plan took {secs:.2} s");
    // A pyramid listed top-down: its proposal's every node tries every
    // brick left.
    let (o, secs) = timed(&[
        "audit",
        &ldraw("pyramid-top-down.ldr"),
        "--time-limit",
        "1",
        "--json",
    ]);
    exits(&o, 1);
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(doc["valid"], false, "{doc}");
    assert!(
        doc["no_proposal"].as_str().unwrap().contains("time limit"),
        "{doc}"
    );
    assert!(secs < 1.0 + margin, "audit took {secs:.2} s");
    // The tower's booklet: grouping its steps checks thousands of orders of
    // a tall column. Past the limit every brick left is a step of its own,
    // checked by the cheap rules only (a walk of analyses would take
    // seconds), and the cover says from which brick.
    let plan = assets().join("benchmarks/large/tower.plan.json");
    let out = std::env::temp_dir().join(format!("brickplan-tower-{}.html", std::process::id()));
    let (o, secs) = timed(&[
        "instructions",
        plan.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--time-limit",
        "1",
    ]);
    exits(&o, 0);
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(said.contains("time limit ran out while grouping"), "{said}");
    let html = std::fs::read_to_string(&out).unwrap();
    assert!(html.contains("<html"), "a booklet");
    assert!(
        html.contains("the time limit ran out, so from brick"),
        "the cover says where the checks stopped"
    );
    let _ = std::fs::remove_file(&out);
    // Every step is drawn after the limit: about 1.7 s in all on the
    // project's machine, 0.6 s of it the 207 pictures (without the limit it
    // takes over 120 s). Twice the margin: the pictures share the test
    // machine's two cores with the other tests.
    assert!(secs < 1.0 + 2.0 * margin, "instructions took {secs:.2} s");
    assert_bad_input(
        &run(&[
            "instructions",
            plan.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--time-limit",
            "0",
        ]),
        "--time-limit",
    );
}

/// The options a help text lists (`--name`, from its option lines).
fn options_of(help: &str) -> Vec<String> {
    help.lines()
        .filter_map(|l| {
            let l = l.trim_start();
            let l = l.split_once(", ").map_or(l, |(short, rest)| {
                if short.len() == 2 && short.starts_with('-') {
                    rest
                } else {
                    l
                }
            });
            let name: String = l
                .strip_prefix("--")?
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '-')
                .collect();
            (name != "help" && name != "version" && !name.is_empty()).then_some(name)
        })
        .collect()
}

#[test]
fn the_readme_lists_every_verb_and_option() {
    let readme = std::fs::read_to_string(assets().join("../README.md")).unwrap();
    let block = readme
        .split("## The command-line tool")
        .nth(1)
        .and_then(|s| s.split("```sh").nth(1))
        .and_then(|s| s.split("```").next())
        .expect("the README's command-line block");
    // Each verb's lines: from `brickplan VERB` to the next verb.
    let mut lines: std::collections::BTreeMap<String, String> = Default::default();
    let mut current = None;
    for l in block.lines() {
        if let Some(v) = l.strip_prefix("brickplan ") {
            current = v.split_whitespace().next().map(str::to_string);
        }
        if let Some(v) = &current {
            lines.entry(v.clone()).or_default().push_str(l);
        }
    }
    let help = String::from_utf8_lossy(&run(&["--help"]).stdout).to_string();
    let verbs: Vec<&str> = help
        .split("Commands:")
        .nth(1)
        .and_then(|s| s.split("Options:").next())
        .unwrap_or("")
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|v| *v != "help")
        .collect();
    assert!(verbs.len() >= 12, "{help}");
    let mut missing = Vec::new();
    for v in verbs {
        let Some(text) = lines.get(v) else {
            missing.push(format!("the verb {v}"));
            continue;
        };
        let o = run(&[v, "--help"]);
        for opt in options_of(&String::from_utf8_lossy(&o.stdout)) {
            // `-o` stands for `--output`.
            let shown =
                text.contains(&format!("--{opt}")) || (opt == "output" && text.contains("-o "));
            if !shown {
                missing.push(format!("{v} --{opt}"));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "README.md misses: {}",
        missing.join(", ")
    );
}
