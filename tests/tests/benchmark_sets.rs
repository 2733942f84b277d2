//! The shipped benchmark sets: every shape has a witness plan beside it that
//! `brickplan check` (full mask) accepts, and each set has the complexity its
//! README promises (C_s of the hard set at least 0.6, sizes in range; the large set's
//! models 500-5,000 voxels).

use std::ffi::OsString;
use std::path::PathBuf;

use brickplan_shared::brick::Library;
use brickplan_shared::format::{parse, shape::read_shape};
use brickplan_shared::metrics::complexity;

fn sets() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/benchmarks")
}

fn check(shape: &str, plan: &str) -> (i32, String) {
    let argv: Vec<OsString> = ["brickplan", "check", shape, plan]
        .into_iter()
        .map(OsString::from)
        .collect();
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let code = brickplan_backend::cli::run(argv, &mut out, &mut err);
    (
        code,
        String::from_utf8_lossy(&out).into_owned() + &String::from_utf8_lossy(&err),
    )
}

#[test]
fn every_shape_has_a_witness_that_check_accepts() {
    let lib = Library::standard();
    let mut counts = Vec::new();
    for set in ["selfsup", "handmade", "stablelego", "hard", "large"] {
        let dir = sets().join(set);
        let mut shapes: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| {
                let n = p.file_name().unwrap().to_string_lossy();
                n.ends_with(".json") && !n.ends_with(".plan.json")
            })
            .collect();
        shapes.sort();
        for shape in &shapes {
            let s = shape.to_str().unwrap();
            let plan = s
                .trim_end_matches(".json")
                .trim_end_matches(".shape")
                .to_string()
                + ".plan.json";
            let (code, text) = check(s, &plan);
            assert_eq!(code, 0, "{s}: {text}");
            let doc = parse(&std::fs::read_to_string(shape).unwrap()).unwrap();
            let c = complexity(&read_shape(&doc, &lib).unwrap());
            match set {
                "hard" => assert!(
                    c.unsupported_share >= 0.6,
                    "{s}: C_s {}",
                    c.unsupported_share
                ),
                "handmade" => assert!((60..=140).contains(&c.voxels), "{s}: C_v {}", c.voxels),
                "stablelego" => assert!((40..=140).contains(&c.voxels), "{s}: C_v {}", c.voxels),
                "large" => assert!((500..=5000).contains(&c.voxels), "{s}: C_v {}", c.voxels),
                _ => {}
            }
        }
        counts.push((set, shapes.len()));
    }
    assert_eq!(
        counts,
        [
            ("selfsup", 150),
            ("handmade", 10),
            ("stablelego", 8),
            ("hard", 40),
            ("large", 9)
        ]
    );
}
