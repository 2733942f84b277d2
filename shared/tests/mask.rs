//! Each constraint of the mask alone, on small hand-made states where it must
//! accept and where it must reject; then the presets and plan checking.

use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::BuildState;
use brickplan_shared::grid::{Dims, Shape};
use brickplan_shared::mask::{self, check_plan, Mask, PlanFault, Rejection};
use brickplan_shared::placement::Placement;
use brickplan_shared::stability::Analyzer;

fn lib() -> Library {
    Library::standard()
}

fn kind(id: u32) -> usize {
    lib().index_of(id).unwrap()
}

fn at(id: u32, x: u32, y: u32, z: u32, ori: u8) -> Placement {
    Placement::new(&lib(), kind(id), x, y, z, ori)
}

/// A state whose target is the box `[0, x) × [0, y) × [0, z)`.
fn boxed(x: u32, y: u32, z: u32) -> BuildState {
    let d = Dims::new(x, y, z).unwrap();
    let cells: Vec<_> = (0..z)
        .flat_map(|k| (0..y).flat_map(move |j| (0..x).map(move |i| [i, j, k])))
        .collect();
    let shape = Shape::new("box", d, &cells).unwrap();
    BuildState::new(lib(), shape, Inventory::paper(&lib()), 60)
}

#[test]
fn task_accepts_inside_rejects_outside() {
    let d = Dims::new(4, 4, 2).unwrap();
    let shape = Shape::new("l", d, &[[0, 0, 0], [1, 0, 0], [0, 1, 0]]).unwrap();
    let s = BuildState::new(lib(), shape, Inventory::paper(&lib()), 60);
    assert!(mask::task::check(&s, &at(9, 0, 0, 0, 1)).is_ok());
    assert_eq!(
        mask::task::check(&s, &at(12, 0, 0, 0, 0)),
        Err(Rejection::Task { cell: [1, 1, 0] })
    );
}

#[test]
fn collision_rejects_overlap_and_leaving_the_workspace() {
    let mut s = boxed(4, 4, 2);
    assert!(mask::collision::check(&s, &at(2, 0, 0, 0, 0)).is_ok());
    s.apply(at(2, 0, 0, 0, 0));
    assert_eq!(
        mask::collision::check(&s, &at(10, 1, 3, 0, 0)),
        Err(Rejection::Collision {
            cell: [1, 3, 0],
            brick: 0
        })
    );
    assert!(mask::collision::check(&s, &at(10, 2, 3, 0, 0)).is_ok());
    assert_eq!(
        mask::collision::check(&s, &at(2, 2, 1, 0, 0)),
        Err(Rejection::OutsideWorkspace)
    );
}

#[test]
fn inventory_rejects_an_exhausted_kind() {
    let mut s = boxed(12, 12, 1);
    for i in 0..5 {
        let p = at(3, 0, 2 * i, 0, 1);
        assert!(mask::inventory::check(&s, &p).is_ok());
        s.apply(p);
    }
    assert_eq!(
        mask::inventory::check(&s, &at(3, 6, 0, 0, 0)),
        Err(Rejection::Inventory { brick_id: 3 })
    );
    assert!(mask::inventory::check(&s, &at(2, 6, 0, 0, 0)).is_ok());
}

#[test]
fn operability_needs_a_free_layer_above_or_below() {
    let mut s = boxed(2, 2, 3);
    // On the plate: below is the plate, so above must be free.
    assert!(mask::operability::check(&s, &at(10, 0, 0, 0, 0)).is_ok());
    s.apply(at(10, 0, 0, 2, 0));
    assert_eq!(
        mask::operability::check(&s, &at(10, 0, 0, 1, 0)),
        Ok(()),
        "free below (layer 0) lets it be pressed from below"
    );
    s.apply(at(10, 0, 0, 0, 0));
    assert_eq!(
        mask::operability::check(&s, &at(10, 0, 0, 1, 0)),
        Err(Rejection::Operability),
        "sandwiched between two bricks"
    );
    assert_eq!(
        mask::operability::check(&s, &at(9, 0, 1, 1, 1)),
        Ok(()),
        "only the studs under and over the footprint count"
    );
    // A brick on the plate under an existing brick cannot be pressed.
    let mut t = boxed(2, 2, 2);
    t.apply(at(10, 0, 0, 1, 0));
    assert_eq!(
        mask::operability::check(&t, &at(10, 0, 0, 0, 0)),
        Err(Rejection::Operability)
    );
}

#[test]
fn connectivity_needs_a_path_to_the_plate() {
    let mut s = boxed(4, 1, 3);
    assert!(mask::connectivity::check(&s, &at(10, 0, 0, 0, 0)).is_ok());
    assert_eq!(
        mask::connectivity::check(&s, &at(10, 3, 0, 1, 0)),
        Err(Rejection::Floating)
    );
    s.apply(at(10, 0, 0, 0, 0));
    assert!(mask::connectivity::check(&s, &at(9, 0, 0, 1, 1)).is_ok());
}

#[test]
fn stability_rejects_a_heavy_cantilever_and_names_the_brick() {
    use brickplan_shared::brick::BrickKind;
    let analyzer = Analyzer::new();
    // StableLego's 200 g test weight (id 1, 2x2), as in its golden cases.
    let mut bricks = lib().bricks;
    bricks.push(BrickKind {
        id: 1,
        name: "weight".into(),
        size: [2, 2],
        mass_kg: 0.2,
        ldraw: None,
        colour: [0, 0, 0],
    });
    let heavy = Library::new(bricks).unwrap();
    let w = heavy.index_of(1).unwrap();
    let d = Dims::new(2, 2, 2).unwrap();
    let cells: Vec<_> = (0..2)
        .flat_map(|z| [[0, 0, z], [1, 0, z], [0, 1, z], [1, 1, z]])
        .collect();
    let shape = Shape::new("box", d, &cells).unwrap();
    let mut s = BuildState::new(heavy.clone(), shape, Inventory::unlimited(&heavy), 60);
    // On a 2x2: it stands (golden: 0).
    s.apply(Placement::new(
        &heavy,
        heavy.index_of(12).unwrap(),
        0,
        0,
        0,
        0,
    ));
    let a =
        mask::stability::check(&mut s, &Placement::new(&heavy, w, 0, 0, 1, 0), &analyzer).unwrap();
    assert!(a.max_score() < 1e-4);
    s.undo();
    // Cantilevered over a 1x2: the weight tears off (golden: 1.0).
    s.apply(Placement::new(
        &heavy,
        heavy.index_of(9).unwrap(),
        0,
        0,
        0,
        0,
    ));
    match mask::stability::check(&mut s, &Placement::new(&heavy, w, 0, 0, 1, 0), &analyzer) {
        Err(Rejection::Stability {
            brick,
            score,
            failure,
        }) => {
            assert_eq!(brick, 1, "the weight itself is the weakest brick");
            assert_eq!(score, 1.0);
            assert!(failure.is_some());
        }
        other => panic!("expected a stability rejection, got {other:?}"),
    }
    assert_eq!(s.assembly.len(), 1, "the check leaves the state as it was");
    // A floating brick cannot balance.
    let mut f = boxed(2, 1, 2);
    assert!(matches!(
        mask::stability::check(&mut f, &at(10, 1, 0, 1, 0), &analyzer),
        Err(Rejection::Stability { score, .. }) if score == 1.0
    ));
}

#[test]
fn presets_combine_their_constraints() {
    let analyzer = Analyzer::new();
    let mut s = boxed(2, 2, 3);
    s.apply(at(10, 0, 0, 2, 0)); // floating, allowed by the weak masks
    let sandwich_free_below = at(10, 1, 1, 1, 0);
    assert!(mask::check(&mut s, &sandwich_free_below, Mask::Operable, &analyzer).is_ok());
    assert_eq!(
        mask::check(&mut s, &sandwich_free_below, Mask::Heuristic, &analyzer),
        Err(Rejection::Floating)
    );
    let mut t = boxed(2, 2, 3);
    t.apply(at(10, 0, 0, 0, 0));
    t.apply(at(10, 0, 0, 2, 0));
    let sandwiched = at(10, 0, 0, 1, 0);
    assert!(mask::check(&mut t, &sandwiched, Mask::Intuitive, &analyzer).is_ok());
    assert_eq!(
        mask::check(&mut t, &sandwiched, Mask::Operable, &analyzer),
        Err(Rejection::Operability)
    );
}

#[test]
fn valid_actions_are_the_masked_candidates() {
    let analyzer = Analyzer::new();
    let mut s = boxed(2, 2, 1);
    let acts = mask::valid_actions(&mut s, Mask::Full, &analyzer);
    // 1x1 at 4 cells, 1x2 at 2+2, 2x2 at 1.
    assert_eq!(acts.len(), 9);
    for p in &acts {
        assert!(mask::check(&mut s, p, Mask::Full, &analyzer).is_ok());
    }
}

#[test]
fn check_plan_names_the_failing_step() {
    let analyzer = Analyzer::new();
    let s = boxed(2, 1, 2);
    let good = [at(9, 0, 0, 0, 1), at(9, 0, 0, 1, 1)];
    let r = check_plan(s.clone(), &good, Mask::Full, &analyzer);
    assert_eq!(r.fault, None);
    assert_eq!(r.steps.len(), 2);
    let bad = [at(9, 0, 0, 1, 1), at(9, 0, 0, 0, 1)];
    let r = check_plan(s.clone(), &bad, Mask::Full, &analyzer);
    assert!(matches!(
        r.fault,
        Some(PlanFault::Step {
            step: 0,
            rejection: Rejection::Stability { .. }
        })
    ));
    let r = check_plan(s.clone(), &good[..1], Mask::Full, &analyzer);
    assert_eq!(r.fault, Some(PlanFault::Incomplete { uncovered: 2 }));
    let mut short = s;
    short.max_steps = 1;
    let r = check_plan(short, &good, Mask::Full, &analyzer);
    assert!(matches!(
        r.fault,
        Some(PlanFault::TooManySteps {
            steps: 2,
            max_steps: 1
        })
    ));
}

/// The one pipeline: what planners run (the preset's cheap stage, then its
/// costly constraints) accepts exactly the steps the final arbiter
/// (`check_step`, which `check_plan` replays) accepts, for the full preset, at
/// every prefix of witness plans of shapes with overhangs and cantilevers,
/// for every placement that covers an uncovered voxel. The cheap stage of a
/// preset with S adds the path to the plate, which S implies.
#[test]
fn cheap_stage_then_costly_accepts_exactly_what_check_step_accepts() {
    use brickplan_shared::format::{parse, plan::read_plan, shape::read_shape};
    let root = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../assets/benchmarks/handmade/"
    );
    let analyzer = Analyzer::new();
    let mut floating_rejected_by_s = 0;
    for name in ["arch", "lever", "gallows"] {
        let read =
            |f: String| parse(&std::fs::read_to_string(format!("{root}{f}")).unwrap()).unwrap();
        let shape = read_shape(&read(format!("{name}.json")), &lib()).unwrap();
        let plan = read_plan(&read(format!("{name}.plan.json")), &lib()).unwrap();
        let mut state = BuildState::new(lib(), shape, Inventory::paper(&lib()), 60);
        for step in &plan.steps {
            let open: Vec<_> = state
                .target
                .voxels
                .iter()
                .filter(|&c| !state.built.contains(c))
                .collect();
            for c in open {
                for p in mask::placements_covering(&state, c) {
                    // Presets without S run their own cheap checks in both
                    // paths, and a cheap rejection is the same in both.
                    if mask::check_cheap(&state, &p, Mask::Operable).is_err() {
                        continue;
                    }
                    // The robot preset runs U after the same S in both
                    // paths (and its press analyses make it slow here).
                    let m = Mask::Full;
                    let arbiter = mask::check_step(&mut state, &p, m, &analyzer);
                    let staged = mask::check_cheap(&state, &p, m.cheap_stage()).and_then(|()| {
                        mask::check_costly(&mut state, &p, m, &analyzer, None).map(|_| ())
                    });
                    assert_eq!(
                        arbiter.is_ok(),
                        staged.is_ok(),
                        "{name}, step {}: {p:?}: {arbiter:?} vs {staged:?}",
                        state.steps()
                    );
                    if matches!(staged, Err(Rejection::Floating)) {
                        assert_eq!(
                            arbiter.as_ref().err().map(|r| r.constraint()),
                            Some(mask::Constraint::Stability)
                        );
                        floating_rejected_by_s += 1;
                    }
                }
            }
            state.apply(*step);
        }
        assert!(state.done(), "{name}");
    }
    // The shapes do offer floating placements, and S rejects every one.
    assert!(floating_rejected_by_s > 0);
}

#[test]
fn each_rejection_names_its_constraint_and_letter() {
    let cases = [
        (Rejection::Task { cell: [0, 0, 0] }, "task", 'T'),
        (Rejection::OutsideWorkspace, "collision", 'C'),
        (
            Rejection::Collision {
                cell: [0, 0, 0],
                brick: 0,
            },
            "collision",
            'C',
        ),
        (Rejection::Inventory { brick_id: 2 }, "inventory", 'I'),
        (Rejection::Operability, "operability", 'O'),
        (Rejection::Floating, "connectivity", 'S'),
        (
            Rejection::Stability {
                brick: 0,
                score: 1.0,
                failure: None,
            },
            "stability",
            'S',
        ),
    ];
    for (r, name, letter) in cases {
        assert_eq!(r.constraint().name(), name, "{r}");
        assert_eq!(r.constraint().letter(), letter, "{r}");
        // The message starts with the constraint's name.
        assert!(r.to_string().starts_with(name), "{r}");
    }
}

#[test]
fn vanilla_rl_is_written_none_and_reads_back_as_no_mask() {
    for m in [
        None,
        Some(Mask::Intuitive),
        Some(Mask::Full),
        Some(Mask::Robot),
    ] {
        assert_eq!(Mask::parse_or_vanilla(Mask::name_or_vanilla(m)), Ok(m));
    }
    assert_eq!(Mask::name_or_vanilla(None), "none");
    let e = Mask::parse_or_vanilla("nope").unwrap_err();
    assert!(e.contains("\"none\"") && e.contains("full"), "{e}");
}
