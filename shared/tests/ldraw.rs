//! LDraw import and the audit of an author's order, on the hand-written
//! models of `assets/ldraw/` (sub-models, turned parts, unsupported and
//! tilted parts, an order that collapses at a known step, a valid one),
//! and the round trip of brickplan's own export.

use brickplan_shared::audit::{self, Moved};
use brickplan_shared::brick::Library;
use brickplan_shared::format::export::{ldraw, ldraw_in_frame};
use brickplan_shared::format::ldraw::{import, Frame, ImportError, Model};
use brickplan_shared::format::{self, plan::read_plan};
use brickplan_shared::mask::{check_plan, Mask, Rejection};
use brickplan_shared::placement::Placement;
use brickplan_shared::plan::reorder::ReorderError;
use brickplan_shared::plan::NodeBudget;
use brickplan_shared::stability::Analyzer;

fn fixture(name: &str) -> String {
    let path = format!("{}/../assets/ldraw/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn model(name: &str) -> Model {
    import(&fixture(name), &Library::standard(), false).unwrap()
}

fn at(id: u32, x: u32, y: u32, z: u32, ori: u8) -> Placement {
    let lib = Library::standard();
    Placement::new(&lib, lib.index_of(id).unwrap(), x, y, z, ori)
}

fn unsupported_lines(e: ImportError) -> Vec<(usize, Option<String>)> {
    match e {
        ImportError::Unsupported(u) => u.into_iter().map(|u| (u.line, u.part)).collect(),
        other => panic!("expected unsupported lines, got {other}"),
    }
}

#[test]
fn a_model_centred_on_the_origin_moves_onto_the_plate_with_its_turns_and_colours() {
    let m = model("valid.ldr");
    assert_eq!(m.name, "valid");
    // Centred on the origin, its lowest bricks' tops at Y = 0: moved so the
    // lowest stud corner is stud 0 and the lowest layer is layer 0.
    assert_eq!(
        m.frame,
        Frame {
            x: -40,
            y: 24,
            z: -20
        }
    );
    assert_eq!(
        (m.shape.dims().x, m.shape.dims().y, m.shape.dims().z),
        (8, 2, 3)
    );
    assert_eq!(
        m.plan.steps,
        vec![
            at(2, 0, 0, 0, 1),
            at(2, 4, 0, 0, 1),
            at(2, 2, 0, 1, 1),
            at(12, 0, 0, 1, 0),
            at(12, 6, 0, 1, 0),
            // Turned by 90° and by 270°: long side along our y.
            at(9, 0, 0, 2, 0),
            // Turned by 180°: the same footprint as unturned.
            at(2, 2, 0, 2, 1),
            at(9, 7, 0, 2, 0),
        ]
    );
    assert_eq!(m.steps, vec![0..2, 2..5, 5..8]);
    assert_eq!(m.lines, vec![5, 6, 8, 9, 10, 12, 13, 14]);
    let colours: Vec<_> = (0..8).map(|i| m.plan.colour(i)).collect();
    assert_eq!(colours, [4, 4, 15, 15, 15, 14, 14, 14].map(Some).to_vec());
    // The shape is painted with them.
    assert_eq!(m.shape.paint.get([0, 0, 0]), Some(4));
    assert_eq!(m.shape.paint.get([7, 1, 2]), Some(14));
    // A valid order: the audit finds nothing and proposes nothing.
    let lib = Library::standard();
    for mask in Mask::PRESETS {
        let a = audit::audit(&m, &lib, mask, &Analyzer::new(), &mut NodeBudget(10_000));
        assert!(a.valid(), "{mask:?}: {:?}", a.faults);
        assert!(a.proposal.is_none());
    }
}

#[test]
fn sub_models_are_placed_with_their_transforms_and_the_referencing_colour() {
    let m = model("submodels.mpd");
    assert_eq!(m.name, "main");
    assert_eq!(
        m.plan.steps,
        vec![
            at(12, 0, 0, 0, 0),
            at(12, 0, 0, 1, 0),
            at(9, 0, 1, 2, 1),
            // The second pillar is turned by 90°: its 1x2 runs along our y.
            at(12, 6, 0, 0, 0),
            at(12, 6, 0, 1, 0),
            at(9, 7, 0, 2, 0),
            at(4, 0, 1, 3, 1),
        ]
    );
    // Colour 16 takes the referencing line's: blue, then red pillars.
    let colours: Vec<_> = (0..7).map(|i| m.plan.colour(i)).collect();
    assert_eq!(colours, [1, 1, 1, 4, 4, 4, 14].map(Some).to_vec());
    // A sub-model's bricks join the step that places it (its own steps
    // are not the model's); lines are those of the parts in their file.
    assert_eq!(m.steps, vec![0..3, 3..6, 6..7]);
    assert_eq!(m.lines, vec![15, 17, 19, 15, 17, 19, 9]);
    let r = audit::replay(
        &m,
        &Library::standard(),
        Mask::Full,
        &Analyzer::new(),
        &mut NodeBudget(100),
    );
    assert_eq!((r.faults.len(), r.replayed), (0, 7));
    // A budget that runs out stops the replay: not valid, not proposed.
    let a = audit::audit(
        &m,
        &Library::standard(),
        Mask::Full,
        &Analyzer::new(),
        &mut NodeBudget(3),
    );
    assert_eq!((a.replayed, a.bricks, a.valid()), (3, 7, false));
    assert!(a.proposal.is_none());
}

#[test]
fn unsupported_parts_and_geometry_are_listed_line_by_line_or_skipped() {
    let lib = Library::standard();
    let text = fixture("unsupported.ldr");
    let err = import(&text, &lib, false).unwrap_err();
    let message = err.to_string();
    assert!(message.starts_with("4 unsupported lines: line 4 (3062b.dat): not a brick of the library (3005, 3004, 3010, 3009, 3008, 3003, 3001, 2456)"), "{message}");
    assert!(message.contains("line 6: drawn geometry"), "{message}");
    assert_eq!(
        unsupported_lines(err),
        vec![
            (4, Some("3062b.dat".into())),
            (5, Some("3023.dat".into())),
            (6, None),
            (7, Some("wheel.ldr".into())),
        ]
    );
    let m = import(&text, &lib, true).unwrap();
    // The 2x2 stands on the middle of the 2x4.
    assert_eq!(m.plan.steps, vec![at(2, 0, 0, 0, 1), at(12, 1, 0, 1, 0)]);
    assert_eq!(
        m.dropped.iter().map(|u| u.line).collect::<Vec<_>>(),
        vec![4, 5, 6, 7]
    );
}

#[test]
fn tilted_mirrored_and_off_grid_bricks_are_refused() {
    let lib = Library::standard();
    let text = fixture("tilted.ldr");
    let err = import(&text, &lib, false).unwrap_err();
    let message = err.to_string();
    assert!(
        message.contains("line 4 (3001.dat): tilted or mirrored"),
        "{message}"
    );
    assert!(
        message.contains("line 6 (3001.dat): off the stud grid"),
        "{message}"
    );
    assert_eq!(
        unsupported_lines(err)
            .into_iter()
            .map(|u| u.0)
            .collect::<Vec<_>>(),
        vec![4, 5, 6]
    );
    let m = import(&text, &lib, true).unwrap();
    assert_eq!(m.lines, vec![3, 7]);
    assert_eq!(m.plan.steps, vec![at(2, 0, 0, 0, 1), at(2, 0, 0, 1, 1)]);
}

#[test]
fn an_order_that_collapses_is_caught_at_its_step_and_reordered() {
    let lib = Library::standard();
    let m = model("collapses.ldr");
    let a = audit::audit(
        &m,
        &lib,
        Mask::Full,
        &Analyzer::new(),
        &mut NodeBudget(10_000),
    );
    assert!(!a.valid());
    // The fifth stair tears the first off its foot (S); the column's top
    // cannot be pressed in between its lower brick and the stair (O).
    assert_eq!(a.faults.len(), 2, "{:?}", a.faults);
    assert_eq!((a.faults[0].brick, a.faults[0].step), (4, 2));
    match a.faults[0].rejection {
        Rejection::Stability { brick, score, .. } => {
            assert_eq!(brick, 0);
            assert!(score >= 0.99, "{score}");
        }
        ref r => panic!("expected S, got {r}"),
    }
    assert_eq!((a.faults[1].brick, a.faults[1].step), (7, 3));
    assert_eq!(a.faults[1].rejection, Rejection::Operability);
    // The proposal builds the column before the last two stairs: the
    // fewest moves are those two bricks.
    let p = a.proposal.unwrap().unwrap();
    assert_eq!(p.order, vec![0, 1, 2, 5, 6, 7, 3, 4]);
    assert_eq!(
        p.moved,
        vec![Moved { brick: 3, to: 6 }, Moved { brick: 4, to: 7 }]
    );
    assert_eq!(p.changed_steps, vec![1, 2]);
    assert_eq!(p.steps, vec![0..2, 2..3, 3..6, 6..7, 7..8]);
    let start = audit::start_state(&m, &lib);
    assert!(
        check_plan(start, &p.plan.steps, Mask::Full, &Analyzer::new())
            .fault
            .is_none()
    );
    // Colours follow their bricks.
    assert_eq!(p.plan.colour(3), Some(4));
    assert_eq!(p.plan.colour(7), Some(14));
    // One more brick on the broken staircase: its step fails S with the
    // same weakest brick, a failure that persists rather than a new one.
    let text = fixture("collapses.ldr");
    let mut lines: Vec<&str> = text.lines().collect();
    lines.insert(12, "1 14 150 -120 10 1 0 0 0 1 0 0 0 1 3005.dat");
    let more = import(&lines.join("\n"), &lib, false).unwrap();
    let faults = audit::replay(
        &more,
        &lib,
        Mask::Full,
        &Analyzer::new(),
        &mut NodeBudget(100),
    )
    .faults;
    assert_eq!(
        faults
            .iter()
            .map(|f| (f.brick, f.follows))
            .collect::<Vec<_>>(),
        vec![(4, None), (5, Some(0)), (8, None)],
        "{faults:?}"
    );
    assert!(audit::describe(&more, &lib, &faults[1]).ends_with("(a brick that failed before)"));
    // Without its second foot the finished staircase falls: no order can
    // pass, and the audit says so at once rather than search every order.
    let text = fixture("collapses.ldr");
    let cut = text.lines().take(12).collect::<Vec<_>>().join("\n");
    let alone = import(&cut, &lib, false).unwrap();
    assert_eq!(alone.plan.steps.len(), 5);
    let a = audit::audit(
        &alone,
        &lib,
        Mask::Full,
        &Analyzer::new(),
        &mut NodeBudget(10_000),
    );
    match a.proposal {
        Some(Err(ReorderError::Unstable { brick: 0, score })) => assert!(score >= 0.99),
        other => panic!("expected an unstable finished model, got {other:?}"),
    }
    // A brick in the air: no order links it to the plate.
    let floating =
        "1 4 0 0 0 1 0 0 0 1 0 0 0 1 3005.dat\n1 4 40 -48 0 1 0 0 0 1 0 0 0 1 3005.dat\n";
    let m2 = import(floating, &lib, false).unwrap();
    let a = audit::audit(
        &m2,
        &lib,
        Mask::Heuristic,
        &Analyzer::new(),
        &mut NodeBudget(10_000),
    );
    assert_eq!(a.faults.len(), 1);
    assert_eq!(a.proposal, Some(Err(ReorderError::Floating { brick: 1 })));
    // Without S the staircase stands; only the shut-in column brick fails.
    let weak = audit::audit(
        &m,
        &lib,
        Mask::Operable,
        &Analyzer::new(),
        &mut NodeBudget(10_000),
    );
    assert_eq!(weak.faults.len(), 1);
    assert_eq!(weak.faults[0].rejection, Rejection::Operability);
}

#[test]
fn brickplans_own_export_imports_back_to_the_same_plan() {
    let lib = Library::standard();
    for name in ["arch", "bridge", "stairs"] {
        let path = format!(
            "{}/../assets/benchmarks/handmade/{name}.plan.json",
            env!("CARGO_MANIFEST_DIR")
        );
        let text = std::fs::read_to_string(&path).unwrap();
        let mut plan = read_plan(&format::parse(&text).unwrap(), &lib).unwrap();
        // Some bricks painted, the rest in their kind's colour.
        plan.colours = (0..plan.steps.len())
            .map(|i| [Some(15), Some(4), None][i % 3])
            .collect();
        let m = import(&ldraw(&plan, &lib), &lib, false).unwrap();
        assert_eq!(m.frame, Frame::default(), "{name}");
        assert_eq!(m.plan.steps, plan.steps, "{name}");
        for i in 0..plan.steps.len() {
            let kind = lib.kind(plan.steps[i].kind);
            let expected = plan
                .colour(i)
                .unwrap_or_else(|| brickplan_shared::colour::brick_colour(kind, None).ldraw);
            assert_eq!(m.plan.colour(i), Some(expected), "{name} brick {i}");
        }
    }
    // A model written back in its author's frame imports to the same
    // bricks in the same frame.
    let m = model("collapses.ldr");
    let back = ldraw_in_frame(&m.plan, &lib, Some(&m.steps), &m.frame, Some(&m.header));
    // Under the author's own header lines.
    assert!(
        back.starts_with("0 Staircase built out before its second foot\n0 Name: collapses.ldr\n0 Author: brickplan tests\n"),
        "{back}"
    );
    let again = import(&back, &lib, false).unwrap();
    assert_eq!(
        (again.plan.steps, again.steps, again.frame, again.name),
        (m.plan.steps, m.steps, m.frame, m.name)
    );
}

#[test]
fn models_that_cannot_be_read_say_why() {
    let lib = Library::standard();
    let brick = "1 4 0 0 0 1 0 0 0 1 0 0 0 1 3003.dat\n";
    let invalid = |text: &str| match import(text, &lib, true) {
        Err(ImportError::Invalid(m)) => m,
        other => panic!("expected an invalid model, got {other:?}"),
    };
    assert!(invalid("").contains("no model"));
    assert!(invalid("0 just a title\n").contains("no model"));
    assert!(invalid("0 just a title\n0 STEP\n").contains("no bricks"));
    assert!(invalid("0 FILE a.ldr\n0 STEP\n").contains("no bricks"));
    // A sub-model that places itself.
    let cycle = "0 FILE a.ldr\n1 16 0 -24 0 1 0 0 0 1 0 0 0 1 b.ldr\n0 FILE b.ldr\n1 16 0 -24 0 1 0 0 0 1 0 0 0 1 a.ldr\n";
    assert!(
        invalid(cycle).contains("contains itself"),
        "{}",
        invalid(cycle)
    );
    // Ten levels of ten references each: refused after a bounded walk.
    let mut bomb = String::new();
    for level in 0..10 {
        bomb.push_str(&format!("0 FILE m{level}.ldr\n"));
        for _ in 0..10 {
            bomb.push_str(&format!(
                "1 16 0 0 0 1 0 0 0 1 0 0 0 1 m{}.ldr\n",
                level + 1
            ));
        }
    }
    bomb.push_str("0 FILE m10.ldr\n");
    bomb.push_str(brick);
    assert!(invalid(&bomb).contains("expands to more than"));
    // Too wide for the grid.
    let wide = format!("{brick}1 4 4000 0 0 1 0 0 0 1 0 0 0 1 3003.dat\n");
    assert!(
        invalid(&wide).contains("more than 128 studs"),
        "{}",
        invalid(&wide)
    );
    // Two bricks in one place: the second is the unsupported line.
    let twice = format!("{brick}{brick}");
    let err = import(&twice, &lib, false).unwrap_err();
    assert!(
        err.to_string()
            .contains("line 2 (3003.dat): overlaps the brick of line 1"),
        "{err}"
    );
    assert_eq!(import(&twice, &lib, true).unwrap().plan.steps.len(), 1);
    // Malformed lines are listed like unsupported parts.
    let err = import(
        "1 4 0 0 0 1 0 0\n1 4 x 0 0 1 0 0 0 1 0 0 0 1 3003.dat\n",
        &lib,
        false,
    )
    .unwrap_err();
    assert_eq!(
        unsupported_lines(err),
        vec![(1, None), (2, Some("3003.dat".into()))]
    );
}
