//! Stepping through a plan: the build after step k, each brick's stress
//! score there, the parts of the current step, the running bill of materials,
//! the inventory left, and why a brick cannot go at a position ("Why not
//! here?"); the plan grouped into instruction steps (the Instructions view)
//! and its booklet. Independent of the GUI (tested natively).

use std::collections::BTreeMap;
use std::ops::Range;

use brickplan_shared::brick::{Inventory, KindIx, Library};
use brickplan_shared::env::BuildState;
use brickplan_shared::format::plan::{paint_steps, Plan};
use brickplan_shared::grid::{Cell, Shape, VoxelSet};
use brickplan_shared::instructions::booklet::{self, Booklet, Paper};
use brickplan_shared::instructions::picture::Palette;
use brickplan_shared::instructions::{group_steps_within, pdf, StepSize};
use brickplan_shared::mask::{self, Mask, ScoreBoard};
use brickplan_shared::placement::Placement;
use brickplan_shared::plan::Budget;
use brickplan_shared::stability::Analyzer;

/// A plan being stepped through.
#[derive(Debug, Clone)]
pub struct Stepper {
    /// The shape the plan builds.
    pub shape: Shape,
    /// The inventory the plan started from.
    pub inventory: Inventory,
    /// The mask the plan was made with.
    pub mask: Mask,
    /// The steps.
    pub steps: Vec<Placement>,
    /// The weakest brick's score after each step, as the planner reported.
    pub step_scores: Vec<Option<f64>>,
    /// Steps shown (0 = nothing built, `steps.len()` = all).
    pub step: usize,
    /// Per shown step count, every brick's score (computed on demand).
    stress: BTreeMap<usize, Vec<f64>>,
    /// The plan replayed up to some step, its force model warm, for the
    /// stress scores (the same replay as `check`'s, so the scores agree).
    replay: Option<(BuildState, ScoreBoard)>,
    /// The plan's instruction steps, once grouped, and the size they were
    /// grouped with.
    grouped: Option<(StepSize, Vec<Range<usize>>)>,
    /// Where a time limit cut that grouping short (one brick a step from
    /// this brick on).
    cut_at: Option<usize>,
}

/// What "Why not here?" found for one placement.
#[derive(Debug, Clone, PartialEq)]
pub struct WhyNot {
    /// The placement probed.
    pub placement: Placement,
    /// `None` when every constraint of the mask accepts it; otherwise the
    /// constraint's letter (T, C, I, O, S, or U for the robot) and the reason.
    pub rejection: Option<(char, String)>,
}

impl Stepper {
    /// Starts at the complete build.
    pub fn new(
        shape: Shape,
        inventory: Inventory,
        mask: Mask,
        steps: Vec<Placement>,
        step_scores: Vec<Option<f64>>,
    ) -> Self {
        let step = steps.len();
        Stepper {
            shape,
            inventory,
            mask,
            steps,
            step_scores,
            step,
            stress: BTreeMap::new(),
            replay: None,
            grouped: None,
            cut_at: None,
        }
    }

    /// Groups the plan into instruction steps of `size` bricks, each safe
    /// in any order under the plan's mask, within `budget` (past it, one
    /// brick a step: `instructions::group_steps_within`); kept until
    /// another size is asked for. Also where the budget cut the grouping.
    pub fn group(
        &mut self,
        library: &Library,
        size: StepSize,
        analyzer: &Analyzer,
        budget: &mut dyn Budget,
    ) -> Result<(&[Range<usize>], Option<usize>), String> {
        if self.grouped.as_ref().is_none_or(|g| g.0 != size) {
            let start = BuildState::new(
                library.clone(),
                self.shape.clone(),
                self.inventory.clone(),
                self.steps.len().max(1),
            );
            let g = group_steps_within(&start, &self.steps, self.mask, size, analyzer, budget)
                .map_err(|e| e.to_string())?;
            self.cut_at = g.cut_at;
            self.grouped = Some((size, g.steps));
        }
        Ok((self.instruction_steps().unwrap_or(&[]), self.cut_at))
    }

    /// The instruction steps, once grouped.
    pub fn instruction_steps(&self) -> Option<&[Range<usize>]> {
        self.grouped.as_ref().map(|g| g.1.as_slice())
    }

    /// The instruction steps shown: the number of the last step whose bricks
    /// are all built (0 = none).
    pub fn instruction_step(&self) -> usize {
        self.instruction_steps()
            .map_or(0, |s| s.iter().take_while(|r| r.end <= self.step).count())
    }

    /// Shows the build after instruction step `k` (0 = nothing built;
    /// clamped).
    pub fn go_instruction(&mut self, k: usize) {
        let end = match self.instruction_steps() {
            Some(s) if k > 0 => s[k.min(s.len()) - 1].end,
            _ => 0,
        };
        self.go(end);
    }

    /// Bricks the view highlights as the shown step's: the instruction
    /// step's when the build ends one (and `instructions` is on), else the
    /// last brick.
    pub fn highlighted(&self, instructions: bool) -> usize {
        let k = self.instruction_step();
        match self.instruction_steps() {
            Some(s) if instructions && k > 0 && s[k - 1].end == self.step => s[k - 1].len(),
            _ => usize::from(self.step > 0),
        }
    }

    /// The parts of instruction step `k` (1-based): kind and count.
    pub fn instruction_parts(&self, k: usize) -> Vec<(KindIx, u32)> {
        let mut m: BTreeMap<KindIx, u32> = BTreeMap::new();
        if let Some(r) = self
            .instruction_steps()
            .and_then(|s| k.checked_sub(1).and_then(|i| s.get(i)))
        {
            for p in &self.steps[r.clone()] {
                *m.entry(p.kind).or_insert(0) += 1;
            }
        }
        m.into_iter().collect()
    }

    /// The plan as a document's plan: its steps in the colours painted on
    /// the shape ([`Plan::painted`]).
    pub fn plan(&self, library: &Library) -> Plan {
        Plan::painted(&self.shape, self.steps.clone(), library)
    }

    /// Each step's LEGO colour, from the paint on its voxels (empty: none
    /// painted).
    pub fn colours(&self, library: &Library) -> Vec<Option<u32>> {
        paint_steps(&self.shape.paint, &self.steps, library)
    }

    /// Step `i`'s LEGO colour (0-based), from the paint on its voxels.
    pub fn colour(&self, library: &Library, i: usize) -> Option<u32> {
        let p = self.steps.get(i)?;
        self.shape.paint.brick(p.footprint(library).cells())
    }

    /// The cells of step `i`'s brick (0-based).
    pub fn brick_cells(&self, library: &Library, i: usize) -> Vec<Cell> {
        self.steps
            .get(i)
            .map(|p| p.footprint(library).cells().collect())
            .unwrap_or_default()
    }

    /// The booklet of the grouped steps as `format` (`html` or `pdf`), its
    /// pictures in `palette`: its file name and bytes.
    pub fn booklet(
        &self,
        library: &Library,
        format: &str,
        paper: Paper,
        palette: Palette,
    ) -> Result<(String, Vec<u8>), String> {
        let steps = self
            .instruction_steps()
            .ok_or("group the plan into instruction steps first")?;
        let colours = self.colours(library);
        let b = Booklet {
            title: &self.shape.name,
            library,
            plan: &self.steps,
            colours: &colours,
            steps,
            mask: self.mask,
            cut_at: self.cut_at,
            paper,
            palette,
        };
        let name = &self.shape.name;
        match format {
            "html" => Ok((
                format!("{name}.instructions.html"),
                booklet::html(&b).into_bytes(),
            )),
            "pdf" => Ok((format!("{name}.instructions.pdf"), pdf::pdf(&b))),
            other => Err(format!("unknown booklet format {other}")),
        }
    }

    /// Number of steps.
    pub fn len(&self) -> usize {
        self.steps.len()
    }

    /// Whether the plan has no steps.
    pub fn is_empty(&self) -> bool {
        self.steps.is_empty()
    }

    /// Shows `step` steps (clamped).
    pub fn go(&mut self, step: usize) {
        self.step = step.min(self.steps.len());
    }

    /// One step forward; false at the end.
    pub fn forward(&mut self) -> bool {
        let before = self.step;
        self.go(self.step + 1);
        self.step != before
    }

    /// One step back; false at the start.
    pub fn back(&mut self) -> bool {
        let before = self.step;
        self.go(self.step.saturating_sub(1));
        self.step != before
    }

    /// The state after the shown steps.
    pub fn state(&self, library: &Library) -> BuildState {
        let mut s = BuildState::new(
            library.clone(),
            self.shape.clone(),
            self.inventory.clone(),
            self.steps.len().max(1) + 1,
        );
        for p in &self.steps[..self.step] {
            s.apply(*p);
        }
        s
    }

    /// The cells the shown steps fill.
    pub fn built_cells(&self, library: &Library) -> VoxelSet {
        let mut v = VoxelSet::new(self.shape.dims());
        for p in &self.steps[..self.step] {
            for c in p.footprint(library).cells() {
                v.insert(c);
            }
        }
        v
    }

    /// The brick placed by the shown step (the last one built).
    pub fn current(&self) -> Option<(usize, Placement)> {
        self.step.checked_sub(1).map(|i| (i, self.steps[i]))
    }

    /// The built brick that fills `cell` after the shown steps: its step
    /// (0-based).
    pub fn brick_at(&self, library: &Library, cell: Cell) -> Option<usize> {
        self.steps[..self.step].iter().position(|p| {
            let f = p.footprint(library);
            (f.x0..f.x1).contains(&cell[0]) && (f.y0..f.y1).contains(&cell[1]) && f.z == cell[2]
        })
    }

    /// Whether the brick of step `i` (0-based) is pressed on from below: it
    /// hangs under a brick already built (`instructions::pressed_from_below`).
    pub fn from_below(&self, library: &Library, i: usize) -> bool {
        i < self.steps.len()
            && brickplan_shared::instructions::pressed_from_below(&self.steps, i, library)
    }

    /// Every built brick's stress score after the shown steps (0 = no load,
    /// 1 = at the knob capacity), computed once per step.
    pub fn stress(&mut self, library: &Library, analyzer: &Analyzer) -> &[f64] {
        let step = self.step;
        if !self.stress.contains_key(&step) {
            let (state, board) = self.replay.get_or_insert_with(|| {
                let s = BuildState::new(
                    library.clone(),
                    self.shape.clone(),
                    self.inventory.clone(),
                    self.steps.len().max(1) + 1,
                );
                (s, ScoreBoard::default())
            });
            // Back by undoing (each undo restores the earlier optimum),
            // forward by placing and analysing each brick, as `check` does.
            while state.steps() > step {
                state.undo();
                board.undo();
            }
            while state.steps() < step {
                let b = state.steps();
                state.apply(self.steps[b]);
                let a = state.analyse_around(b, analyzer);
                board.record(b, &a);
            }
            let scores = board.scores()[..step].to_vec();
            self.stress.insert(step, scores);
        }
        &self.stress[&step]
    }

    /// Bricks used by the shown steps, per kind, in library order.
    pub fn bill_of_materials(&self, library: &Library) -> Vec<(KindIx, u32)> {
        let mut counts = vec![0u32; library.len()];
        for p in &self.steps[..self.step] {
            counts[p.kind] += 1;
        }
        counts.into_iter().enumerate().filter(|c| c.1 > 0).collect()
    }

    /// What is left of the inventory after the shown steps, per kind.
    pub fn inventory_left(&self, library: &Library) -> Vec<(KindIx, u32)> {
        let used = self.bill_of_materials(library);
        (0..library.len())
            .map(|k| {
                let u = used.iter().find(|e| e.0 == k).map_or(0, |e| e.1);
                (k, self.inventory.count(k).saturating_sub(u))
            })
            .collect()
    }

    /// Why a brick of `kind` in orientation `ori` with its corner at `cell`
    /// can or cannot be placed after the shown steps, under the plan's mask.
    pub fn why_not(
        &self,
        library: &Library,
        analyzer: &Analyzer,
        cell: Cell,
        kind: KindIx,
        ori: u8,
    ) -> WhyNot {
        let mut s = self.state(library);
        let p = Placement::new(library, kind, cell[0], cell[1], cell[2], ori);
        let rejection = match mask::check_step(&mut s, &p, self.mask, analyzer) {
            Ok(_) => None,
            Err(r) => Some((r.constraint().letter(), r.to_string())),
        };
        WhyNot {
            placement: p,
            rejection,
        }
    }
}

/// The probe's orientations of `kind` with how each lies: one for a square
/// kind ("either way"), else "along x" and "along y" by the extent each
/// orientation really has (a 1x2's orientation 0 lies along y).
pub fn orientations(library: &Library, kind: KindIx) -> Vec<(u8, &'static str)> {
    let k = library.kind(kind);
    let (dx, dy) = k.extent(0);
    if dx == dy {
        return vec![(0, "either way")];
    }
    let along = |ori: u8| {
        let (dx, dy) = k.extent(ori);
        if dx > dy {
            "along x"
        } else {
            "along y"
        }
    };
    let mut v = vec![(0, along(0)), (1, along(1))];
    v.sort_by_key(|o| o.1);
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use brickplan_shared::format::{parse, shape::read_shape};
    use brickplan_shared::plan::{search::SearchPlanner, NodeBudget, Planner};

    fn planned(name: &str) -> (Library, Stepper) {
        let lib = Library::standard();
        let text = crate::session::EXAMPLES
            .iter()
            .find(|e| e.0 == name)
            .unwrap()
            .1;
        let shape = read_shape(&parse(text).unwrap(), &lib).unwrap();
        let inv = Inventory::paper(&lib);
        let state = BuildState::new(lib.clone(), shape.clone(), inv.clone(), 60);
        let o = SearchPlanner::new(Mask::Full, 0)
            .plan(state, &mut NodeBudget(20_000))
            .unwrap();
        (
            lib,
            Stepper::new(shape, inv, Mask::Full, o.steps, o.step_scores),
        )
    }

    #[test]
    fn instruction_steps_cover_the_plan_and_step_through_it() {
        let (lib, mut s) = planned("arch");
        let an = Analyzer::new();
        assert!(
            s.booklet(&lib, "pdf", Paper::A4, Palette::Kind).is_err(),
            "not grouped yet"
        );
        let size = StepSize { min: 1, max: 3 };
        let (steps, cut) = s.group(&lib, size, &an, &mut NodeBudget(u64::MAX)).unwrap();
        assert_eq!(cut, None);
        let steps = steps.to_vec();
        assert!(steps.len() < s.len(), "{steps:?}");
        assert!(steps.iter().all(|r| (1..=3).contains(&r.len())));
        assert_eq!(steps.last().unwrap().end, s.len());
        // At the complete build: the last instruction step, all its bricks
        // highlighted.
        assert_eq!(s.instruction_step(), steps.len());
        assert_eq!(s.highlighted(true), steps.last().unwrap().len());
        assert_eq!(s.highlighted(false), 1);
        s.go_instruction(1);
        assert_eq!(s.step, steps[0].end);
        assert_eq!(s.instruction_step(), 1);
        let parts: u32 = s.instruction_parts(1).iter().map(|p| p.1).sum();
        assert_eq!(parts as usize, steps[0].len());
        // Mid-step the build highlights its last brick only.
        if steps[1].len() > 1 {
            s.go(steps[1].start + 1);
            assert_eq!(s.instruction_step(), 1);
            assert_eq!(s.highlighted(true), 1);
        }
        s.go_instruction(0);
        assert_eq!((s.step, s.highlighted(true)), (0, 0));
        let (name, html) = s.booklet(&lib, "html", Paper::A4, Palette::Kind).unwrap();
        assert!(name.ends_with(".instructions.html"));
        let html = String::from_utf8(html).unwrap();
        assert_eq!(html.matches("class=\"step\"").count(), steps.len());
        let (_, pdf) = s
            .booklet(&lib, "pdf", Paper::Letter, Palette::Lego)
            .unwrap();
        assert!(pdf.starts_with(b"%PDF-"));
        assert!(s.booklet(&lib, "docx", Paper::A4, Palette::Kind).is_err());
    }

    #[test]
    fn stepping_moves_within_the_plan_and_counts_parts() {
        let (lib, mut s) = planned("arch");
        let n = s.len();
        assert!(n > 2);
        assert_eq!(s.step, n, "starts at the complete build");
        assert!(!s.forward());
        assert!(s.back());
        assert_eq!(s.current().unwrap().0, n - 2);
        s.go(0);
        assert!(s.current().is_none());
        assert!(!s.back());
        assert!(s.bill_of_materials(&lib).is_empty());
        s.go(2);
        let bom: u32 = s.bill_of_materials(&lib).iter().map(|e| e.1).sum();
        assert_eq!(bom, 2);
        let left = s.inventory_left(&lib);
        let k = s.steps[0].kind;
        assert_eq!(
            left[k].1 + s.steps[..2].iter().filter(|p| p.kind == k).count() as u32,
            s.inventory.count(k)
        );
        assert_eq!(
            s.built_cells(&lib).len() as u32,
            s.steps[..2]
                .iter()
                .map(|p| p.footprint(&lib).area())
                .sum::<u32>()
        );
        s.go(1000);
        assert_eq!(s.step, n);
        assert_eq!(
            s.built_cells(&lib),
            s.shape.voxels,
            "the plan builds exactly the shape"
        );
    }

    #[test]
    fn stress_matches_the_planners_weakest_score() {
        let (lib, mut s) = planned("bridge");
        let an = Analyzer::new();
        let n = s.len();
        let worst = s.stress(&lib, &an).iter().copied().fold(0.0, f64::max);
        let reported = s.step_scores[n - 1].unwrap();
        assert!((worst - reported).abs() < 1e-6, "{worst} vs {reported}");
        s.go(0);
        assert!(s.stress(&lib, &an).is_empty());
    }

    #[test]
    fn a_built_cell_names_its_brick() {
        let (lib, mut s) = planned("arch");
        let p = s.steps[3];
        let f = p.footprint(&lib);
        let cell = [f.x1 - 1, f.y1 - 1, f.z];
        assert_eq!(s.brick_at(&lib, cell), Some(3));
        s.go(3);
        assert_eq!(s.brick_at(&lib, cell), None, "not built yet");
        assert_eq!(s.brick_at(&lib, [127, 127, 127]), None);
    }

    #[test]
    fn a_brick_hung_under_a_built_one_is_pressed_from_below() {
        let lib = Library::standard();
        let b11 = lib.index_of(10).unwrap();
        let b24 = lib.index_of(2).unwrap();
        // A column, a 2x4 across it, a 1x1 hung under the 2x4's far end.
        let steps = vec![
            Placement::new(&lib, b11, 0, 0, 0, 0),
            Placement::new(&lib, b11, 0, 0, 1, 0),
            Placement::new(&lib, b24, 0, 0, 2, 1),
            Placement::new(&lib, b11, 3, 0, 1, 0),
        ];
        let cells: Vec<_> = steps
            .iter()
            .flat_map(|p| p.footprint(&lib).cells().collect::<Vec<_>>())
            .collect();
        let shape = Shape::new(
            "hang",
            brickplan_shared::grid::Dims::new(4, 2, 3).unwrap(),
            &cells,
        )
        .unwrap();
        let s = Stepper::new(
            shape,
            Inventory::unlimited(&lib),
            Mask::Full,
            steps,
            vec![None; 4],
        );
        let below: Vec<bool> = (0..4).map(|i| s.from_below(&lib, i)).collect();
        assert_eq!(below, vec![false, false, false, true]);
        assert!(!s.from_below(&lib, 9));
    }

    #[test]
    fn the_probe_names_orientations_by_how_the_brick_lies() {
        let lib = Library::standard();
        for k in 0..lib.len() {
            let kind = lib.kind(k);
            let os = orientations(&lib, k);
            if kind.size[0] == kind.size[1] {
                assert_eq!(os.len(), 1, "{}", kind.name);
                continue;
            }
            assert_eq!(os.len(), 2);
            for (ori, label) in os {
                let f = Placement::new(&lib, k, 0, 0, 0, ori).footprint(&lib);
                let along_x = f.x1 - f.x0 > f.y1 - f.y0;
                assert_eq!(label == "along x", along_x, "{} ori {ori}", kind.name);
            }
        }
        // The 1x2 of the report: orientation 0 lies along y.
        let b12 = lib.index_of(9).unwrap();
        assert_eq!(
            orientations(&lib, b12),
            vec![(1, "along x"), (0, "along y")]
        );
    }

    #[test]
    fn why_not_names_the_constraint() {
        let (lib, mut s) = planned("arch");
        let an = Analyzer::new();
        let first = s.steps[0];
        // After the whole build, the first brick's place is taken.
        let w = s.why_not(
            &lib,
            &an,
            [first.x, first.y, first.z],
            first.kind,
            first.ori,
        );
        assert_eq!(w.rejection.as_ref().unwrap().0, 'C', "{w:?}");
        // Before anything is built, it is valid.
        s.go(0);
        let w = s.why_not(
            &lib,
            &an,
            [first.x, first.y, first.z],
            first.kind,
            first.ori,
        );
        assert_eq!(w.rejection, None);
        // Outside the target: T.
        let d = s.shape.dims();
        let outside = (0..d.volume())
            .map(|i| d.cell(i))
            .find(|&c| !s.shape.voxels.contains(c))
            .expect("the arch leaves cells of its workspace empty");
        let one = lib.bricks.iter().position(|b| b.size == [1, 1]).unwrap();
        let w = s.why_not(&lib, &an, outside, one, 0);
        assert_eq!(w.rejection.unwrap().0, 'T');
    }
}
