//! End to end: every benchmark shape in `assets/shapes/` and both StableLego
//! reference objects are planned with the full mask through the CLI, and
//! `brickplan check` accepts every plan.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

fn assets() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets")
}

fn cli(args: &[&str]) -> (i32, String, String) {
    let argv: Vec<OsString> = std::iter::once("brickplan")
        .chain(args.iter().copied())
        .map(OsString::from)
        .collect();
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let code = brickplan_backend::cli::run(argv, &mut out, &mut err);
    (
        code,
        String::from_utf8_lossy(&out).into_owned(),
        String::from_utf8_lossy(&err).into_owned(),
    )
}

fn plan_and_check(shape: &Path) {
    let name = shape.file_stem().unwrap().to_string_lossy().into_owned();
    let plan =
        std::env::temp_dir().join(format!("brickplan-e2e-{}-{name}.json", std::process::id()));
    let (code, _, err) = cli(&[
        "plan",
        shape.to_str().unwrap(),
        "-o",
        plan.to_str().unwrap(),
        "--time-limit",
        "120",
    ]);
    assert_eq!(code, 0, "{name}: {err}");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    assert!(
        doc["steps"].as_array().unwrap().len() <= 60,
        "{name}: step limit"
    );
    let (code, out, err) = cli(&[
        "check",
        shape.to_str().unwrap(),
        plan.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{name}: {out} {err}");
    let rep: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(rep["valid"], true, "{name}");
    // The scores written into the plan agree with the checker's replay.
    for (s, c) in doc["steps"]
        .as_array()
        .unwrap()
        .iter()
        .zip(rep["steps"].as_array().unwrap())
    {
        let (a, b) = (
            s["max_score"].as_f64().unwrap(),
            c["max_score"].as_f64().unwrap(),
        );
        assert!((a - b).abs() < 1e-5, "{name}: {a} vs {b}");
    }
    std::fs::remove_file(&plan).ok();
}

#[test]
fn every_benchmark_shape_plans_and_checks() {
    let mut shapes: Vec<PathBuf> = std::fs::read_dir(assets().join("shapes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    shapes.sort();
    assert!(shapes.len() >= 12, "a dozen shapes at least");
    for s in &shapes {
        plan_and_check(s);
    }
}

#[test]
fn both_reference_objects_plan_and_check() {
    for n in [3, 4] {
        plan_and_check(&assets().join(format!("reference/stablelego_object_{n}.shape.json")));
    }
}
