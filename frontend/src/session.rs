//! The app's state, independent of the GUI toolkit (so it is tested
//! natively): the embedded examples, the design being sculpted, the mask and
//! inventory chosen, the plan being made or stepped through, imports and
//! exports as text or bytes.

use brickplan_shared::audit::{self, Audit};
use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::format::export::ExportFormat;
use brickplan_shared::format::ldraw::{self as ldraw_import, Model};
use brickplan_shared::format::parse;
use brickplan_shared::format::shape::{read_shape, write_shape};
use brickplan_shared::format::vox::read_vox;
use brickplan_shared::grid::{Dims, Shape};
use brickplan_shared::mask::Mask;
use brickplan_shared::plan::{Budget, NodeBudget};
use brickplan_shared::stability::{Analyzer, Interrupt};

use crate::request::{self, read_answer};
use crate::sculpt::{Design, MAX_WORKSPACE};
use crate::stepper::Stepper;

/// The example shapes compiled into the app.
pub const EXAMPLES: [(&str, &str); 8] = [
    ("stairs", include_str!("../../assets/shapes/stairs.json")),
    ("arch", include_str!("../../assets/shapes/arch.json")),
    ("bridge", include_str!("../../assets/shapes/bridge.json")),
    (
        "mushroom",
        include_str!("../../assets/shapes/mushroom.json"),
    ),
    ("gate", include_str!("../../assets/shapes/gate.json")),
    ("table", include_str!("../../assets/shapes/table.json")),
    (
        "lever",
        include_str!("../../assets/benchmarks/handmade/lever.json"),
    ),
    (
        "chair",
        include_str!("../../assets/benchmarks/handmade/chair.json"),
    ),
];

/// Shapes up to this many voxels are planned in the page by default; larger
/// ones go to the server.
pub const IN_PAGE_VOXELS: usize = 2_000;

/// Where a plan is being made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Planner {
    /// In the page (a web worker running the shared crate).
    Page,
    /// On the server (`POST /api/v1/plan?async=true`).
    Server,
}

/// What planning is doing.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    /// Nothing asked yet, or the design changed since.
    Idle,
    /// A plan is being made.
    Planning {
        /// Where.
        at: Planner,
        /// Voxels the best partial build covers.
        covered: usize,
        /// Voxels of the target.
        target: usize,
    },
    /// A plan is shown.
    Planned {
        /// Steps.
        steps: usize,
    },
    /// No plan: why.
    Failed(String),
}

/// Seconds an audit may take on the page's thread (the replay and the
/// proposal's search; the page waits for it).
pub const AUDIT_SECONDS: f64 = 5.0;

/// Seconds the page may spend grouping a plan into instruction steps (on
/// its own thread); past them, one brick a step.
pub const GROUP_SECONDS: f64 = 5.0;

/// Without a clock (tests), the units of work an audit may take: bricks
/// replayed and search nodes (each places a brick or takes one back).
pub const AUDIT_NODES: u64 = 20_000;

/// A budget that ends at a time of a clock in milliseconds.
struct Deadline {
    now: fn() -> f64,
    until_ms: f64,
}

impl Budget for Deadline {
    fn exhausted(&mut self) -> bool {
        (self.now)() >= self.until_ms
    }

    fn interrupt(&self) -> Interrupt {
        let (now, until_ms) = (self.now, self.until_ms);
        Interrupt::when(move || now() >= until_ms)
    }
}

/// Which order of an imported model the build shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Order {
    /// The author's, as the file lists it.
    Author,
    /// The audit's proposal.
    Proposal,
}

/// An imported LDraw model and the audit of its author's order.
#[derive(Debug, Clone)]
pub struct ModelAudit {
    /// The model (its bricks in the author's order, lines, steps, frame).
    pub model: Model,
    /// The audit under the session's mask when it ran.
    pub audit: Audit,
    /// Which order the build shows.
    pub showing: Order,
}

impl ModelAudit {
    /// The fault of brick `i` of the order shown, in words (the author's
    /// order only: the proposal passes).
    pub fn fault_of(&self, library: &Library, i: usize) -> Option<String> {
        if self.showing != Order::Author {
            return None;
        }
        self.audit
            .faults
            .iter()
            .find(|f| f.brick == i)
            .map(|f| audit::describe(&self.model, library, f))
    }

    /// The bricks of the order shown that fail (indices into it).
    pub fn failing(&self) -> Vec<usize> {
        match self.showing {
            Order::Author => self.audit.faults.iter().map(|f| f.brick).collect(),
            Order::Proposal => Vec::new(),
        }
    }
}

/// The app's state.
#[derive(Debug, Clone)]
pub struct Session {
    /// The library (standard kinds).
    pub library: Library,
    /// The example shapes.
    pub examples: Vec<Shape>,
    /// The design being sculpted.
    pub design: Design,
    /// The mask the planner uses.
    pub mask: Mask,
    /// The inventory the planner may use (editable counts); `None`: what
    /// suits the shape (the paper's counts at the paper's scale, else
    /// unlimited; see `limits`).
    pub inventory: Option<Inventory>,
    /// Seconds the planner may take.
    pub time_limit_s: f64,
    /// The plan shown, once made.
    pub stepper: Option<Stepper>,
    /// What planning is doing.
    pub status: Status,
    /// The imported LDraw model whose order the build shows, with its audit.
    pub model: Option<ModelAudit>,
    /// The page's clock in milliseconds, where there is one: audits stop
    /// after [`AUDIT_SECONDS`] by it, else after [`AUDIT_NODES`].
    pub clock: Option<fn() -> f64>,
    /// Plans of earlier designs, newest last: undo and redo bring a design
    /// back with its plan.
    shelf: Vec<Stepper>,
}

/// Plans the shelf keeps.
const SHELF: usize = 4;

impl Default for Session {
    fn default() -> Self {
        Session::new()
    }
}

impl Session {
    /// A budget of `seconds` by the page's clock, or without one (tests)
    /// of `nodes` units of work.
    pub fn deadline(&self, seconds: f64, nodes: u64) -> Box<dyn Budget> {
        match self.clock {
            Some(now) => Box::new(Deadline {
                now,
                until_ms: now() + seconds * 1e3,
            }),
            None => Box::new(NodeBudget(nodes)),
        }
    }

    /// Loads the embedded shapes and opens the first.
    pub fn new() -> Self {
        let library = Library::standard();
        let examples: Vec<Shape> = EXAMPLES
            .iter()
            .filter_map(|(_, text)| read_shape(&parse(text).ok()?, &library).ok())
            .collect();
        let design = match examples.first() {
            Some(s) => Design::from_shape(s),
            None => Design::empty("design", default_dims()),
        };
        Session {
            library,
            examples,
            design,
            mask: Mask::Full,
            inventory: None,
            time_limit_s: 20.0,
            stepper: None,
            status: Status::Idle,
            model: None,
            clock: None,
            shelf: Vec::new(),
        }
    }

    /// Opens example `i` (undoable).
    pub fn open_example(&mut self, i: usize) {
        if let Some(s) = self.examples.get(i).cloned() {
            self.open(&s);
        }
    }

    /// Opens `shape` as the design (undoable), forgetting the plan.
    pub fn open(&mut self, shape: &Shape) {
        self.design.load(shape);
        self.forget_plan();
    }

    /// Drops the plan (the design changed); it stays on the shelf, so that
    /// undo can bring it back with its design.
    pub fn forget_plan(&mut self) {
        self.model = None;
        if let Some(st) = self.stepper.take() {
            self.shelf.retain(|s| s.shape.voxels != st.shape.voxels);
            self.shelf.push(st);
            if self.shelf.len() > SHELF {
                self.shelf.remove(0);
            }
        }
        self.status = Status::Idle;
    }

    /// Undoes the last edit of the design (an opened example or import
    /// included): the design as it was, name and workspace, with its plan
    /// when it had one.
    pub fn undo(&mut self) -> bool {
        let done = self.design.undo();
        if done {
            self.design_restored();
        }
        done
    }

    /// Redoes the last undone edit, as [`Session::undo`].
    pub fn redo(&mut self) -> bool {
        let done = self.design.redo();
        if done {
            self.design_restored();
        }
        done
    }

    fn design_restored(&mut self) {
        self.forget_plan();
        let Ok(shape) = self.design.shape() else {
            return;
        };
        // A plan builds the voxels; the design's name and paint are now
        // the restored design's.
        if let Some(i) = self
            .shelf
            .iter()
            .position(|s| s.shape.voxels == shape.voxels)
        {
            let mut st = self.shelf.remove(i);
            st.shape = shape;
            self.status = Status::Planned { steps: st.len() };
            self.stepper = Some(st);
        }
    }

    /// Imports a file by its name and bytes: an LDraw model (`.ldr`,
    /// `.mpd`: see [`Session::import_ldraw`]), a shape or a StableLego task
    /// graph as JSON, or a MagicaVoxel `.vox` model. `Ok` carries a notice
    /// to show (what an LDraw import left out).
    pub fn import(&mut self, name: &str, bytes: &[u8]) -> Result<Option<String>, String> {
        if ldraw_import::is_model_name(name) {
            return self.import_ldraw(name, bytes);
        }
        let stem = name
            .rsplit(['/', '\\'])
            .next()
            .unwrap_or(name)
            .split('.')
            .next()
            .unwrap_or("import")
            .to_string();
        let shape = if bytes.starts_with(b"VOX ") || name.to_ascii_lowercase().ends_with(".vox") {
            read_vox(bytes, &stem).map_err(|e| format!("{name}: {e}"))?
        } else {
            let text = std::str::from_utf8(bytes).map_err(|_| format!("{name}: not UTF-8 text"))?;
            let v = parse(text).map_err(|e| format!("{name}: {e}"))?;
            let mut s = read_shape(&v, &self.library).map_err(|e| format!("{name}: {e}"))?;
            if s.name.is_empty() || s.name == "task_graph" {
                s.name = stem;
            }
            s
        };
        let d = shape.dims();
        if d.x.max(d.y).max(d.z) > MAX_WORKSPACE {
            return Err(format!(
                "{name}: the workspace {}×{}×{} is larger than {MAX_WORKSPACE} per side",
                d.x, d.y, d.z
            ));
        }
        self.open(&shape);
        Ok(None)
    }

    /// Opens an LDraw model with its author's order and audits that order
    /// under the session's mask: the build shows the author's order at its
    /// first failing brick (or complete when it passes). Unsupported lines
    /// are left out and named in the notice.
    pub fn import_ldraw(&mut self, name: &str, bytes: &[u8]) -> Result<Option<String>, String> {
        let text = String::from_utf8_lossy(bytes);
        let model =
            ldraw_import::import(&text, &self.library, true).map_err(|e| format!("{name}: {e}"))?;
        let d = model.shape.dims();
        if d.x.max(d.y).max(d.z) > MAX_WORKSPACE {
            return Err(format!(
                "{name}: the model spans {}×{}×{}, larger than {MAX_WORKSPACE} per side",
                d.x, d.y, d.z
            ));
        }
        let notice = (!model.dropped.is_empty()).then(|| {
            format!(
                "{name}: left out {} unsupported line{}: {}",
                model.dropped.len(),
                if model.dropped.len() == 1 { "" } else { "s" },
                ldraw_import::list_lines(&model.dropped, 5)
            )
        });
        self.open(&model.shape);
        self.audit_model(model);
        Ok(notice)
    }

    /// Audits `model`'s order under the session's mask and shows it.
    fn audit_model(&mut self, model: Model) {
        let mut budget = self.deadline(AUDIT_SECONDS, AUDIT_NODES);
        let audit = audit::audit(
            &model,
            &self.library,
            self.mask,
            &Analyzer::new(),
            budget.as_mut(),
        );
        self.model = Some(ModelAudit {
            model,
            audit,
            showing: Order::Author,
        });
        self.show_order(Order::Author);
    }

    /// Audits the model shown again, under the session's mask as it is now.
    pub fn reaudit(&mut self) {
        if let Some(m) = self.model.take() {
            self.audit_model(m.model);
        }
    }

    /// Shows `order` of the imported model (the proposal only where the
    /// audit found one): the author's at its first failing brick, the
    /// proposal complete.
    pub fn show_order(&mut self, order: Order) {
        let Some(m) = self.model.as_mut() else {
            return;
        };
        let steps = match (order, &m.audit.proposal) {
            (Order::Proposal, Some(Ok(p))) => p.plan.steps.clone(),
            (Order::Proposal, _) => return,
            (Order::Author, _) => m.model.plan.steps.clone(),
        };
        m.showing = order;
        let inventory =
            Inventory::counting(&self.library, m.model.plan.steps.iter().map(|p| p.kind));
        let n = steps.len();
        let at = match order {
            Order::Author => m.audit.faults.first().map_or(n, |f| f.brick + 1),
            Order::Proposal => n,
        };
        let mut st = Stepper::new(
            m.model.shape.clone(),
            inventory,
            m.audit.mask,
            steps,
            vec![None; n],
        );
        st.go(at);
        self.stepper = Some(st);
        self.status = Status::Planned { steps: n };
    }

    /// The proposal as an LDraw model in the author's coordinates: its
    /// file name and text.
    pub fn proposal_ldraw(&self) -> Option<(String, String)> {
        let m = self.model.as_ref()?;
        let Some(Ok(p)) = &m.audit.proposal else {
            return None;
        };
        let text = audit::proposal_ldraw(&m.model, &self.library, p);
        Some((format!("{}-reordered.ldr", m.model.name), text))
    }

    /// The design as shape JSON text.
    pub fn shape_json(&self) -> Result<String, String> {
        let s = self.design.shape()?;
        serde_json::to_string_pretty(&write_shape(&s)).map_err(|e| e.to_string())
    }

    /// Where the design is planned by default.
    pub fn default_planner(&self) -> Planner {
        if self.design.voxels().len() <= IN_PAGE_VOXELS {
            Planner::Page
        } else {
            Planner::Server
        }
    }

    /// The plan request for the design, and marks planning as started.
    pub fn start_planning(&mut self, at: Planner) -> Result<String, String> {
        let shape = self.design.shape()?;
        // A plan of the model's shape replaces the model's orders.
        self.model = None;
        let body = request::request(
            &shape,
            self.mask,
            self.inventory.as_ref(),
            &self.library,
            self.time_limit_s,
        );
        // The plan shown (of this design) stays until a better answer comes:
        // a failed or cancelled attempt keeps it.
        self.status = Status::Planning {
            at,
            covered: 0,
            target: shape.voxels.len(),
        };
        Ok(body)
    }

    /// Progress of the running plan.
    pub fn progress(&mut self, covered: usize, target: usize) {
        if let Status::Planning {
            covered: c,
            target: t,
            ..
        } = &mut self.status
        {
            *c = covered.max(*c);
            *t = target;
        }
    }

    /// Takes the planner's answer (a plan document or an error).
    pub fn finish_planning(&mut self, answer: &str) {
        let shape = match self.design.shape() {
            Ok(s) => s,
            Err(e) => {
                self.status = Status::Failed(e);
                return;
            }
        };
        match read_answer(answer, &self.library) {
            Ok(p) => {
                let n = p.steps.len();
                let inventory = p.inventory.clone().unwrap_or_else(|| {
                    brickplan_shared::limits::resolve(
                        &shape,
                        &self.library,
                        self.inventory.clone(),
                        None,
                    )
                    .0
                });
                self.stepper = Some(Stepper::new(
                    shape,
                    inventory,
                    self.mask,
                    p.steps,
                    p.step_scores,
                ));
                self.status = Status::Planned { steps: n };
            }
            Err(e) => self.status = Status::Failed(e),
        }
    }

    /// The voxel a failed plan names (the one no brick could hold), inside
    /// the workspace: the view highlights it.
    pub fn blocked_cell(&self) -> Option<brickplan_shared::grid::Cell> {
        let Status::Failed(why) = &self.status else {
            return None;
        };
        // The first `[x, y, z]` of the reason.
        let mut rest = why.as_str();
        while let Some(open) = rest.find('[') {
            let after = &rest[open + 1..];
            let Some(close) = after.find(']') else {
                break;
            };
            let nums: Vec<u32> = after[..close]
                .split(',')
                .filter_map(|t| t.trim().parse().ok())
                .collect();
            if let [x, y, z] = nums[..] {
                let c = [x, y, z];
                if self.design.dims().contains(c) {
                    return Some(c);
                }
            }
            rest = &after[close..];
        }
        None
    }

    /// Planning stopped by the user.
    pub fn cancel_planning(&mut self) {
        if matches!(self.status, Status::Planning { .. }) {
            self.status = Status::Failed("cancelled".into());
        }
    }

    /// Paints the voxels among `cells` (a brush's, or a built brick's) with
    /// LEGO colour `code` (`None` wipes it) as one undoable edit. Colour
    /// changes no step: the plan shown stays and takes the new colours.
    pub fn colour(&mut self, cells: Vec<brickplan_shared::grid::Cell>, code: Option<u32>) -> bool {
        let changed = self.design.colour(cells, code);
        if changed {
            if let Some(st) = self.stepper.as_mut() {
                if st.shape.voxels == *self.design.voxels() {
                    st.shape.paint = self.design.paint().clone();
                }
            }
        }
        changed
    }

    /// Paints the brick of step `i` (0-based) of the plan shown.
    pub fn colour_brick(&mut self, i: usize, code: Option<u32>) -> bool {
        let cells = match self.stepper.as_ref() {
            Some(st) => st.brick_cells(&self.library, i),
            None => return false,
        };
        self.colour(cells, code)
    }

    /// The shown plan exported in `format` (LDraw with a step per brick, a
    /// bill of materials, a BrickLink wanted list), each brick in its painted
    /// colour; the file name (the design's, with the format's extension)
    /// and text.
    pub fn export(&self, format: ExportFormat) -> Result<(String, String), String> {
        let st = self.stepper.as_ref().ok_or("plan the shape first")?;
        let plan = st.plan(&self.library);
        let name = format!("{}.{}", st.shape.name, format.extension());
        Ok((name, format.write(&plan, &self.library)))
    }
}

/// Designs kept by name (the browser's store: name → shape JSON).
pub type Kept = serde_json::Map<String, serde_json::Value>;

/// Renames the kept design `old` to `new` (its shape's name too); an error
/// when `old` is not kept, `new` is blank, or `new` is taken.
pub fn rename_kept(kept: &mut Kept, old: &str, new: &str) -> Result<(), String> {
    let new = new.trim();
    if new.is_empty() {
        return Err("a design needs a name".into());
    }
    if new != old && kept.contains_key(new) {
        return Err(format!("a design named {new} is kept already"));
    }
    let mut v = kept
        .remove(old)
        .ok_or_else(|| format!("no design named {old} is kept"))?;
    if let Some(o) = v.as_object_mut() {
        o.insert("name".into(), new.into());
    }
    kept.insert(new.to_string(), v);
    Ok(())
}

/// The workspace of a new empty design.
pub fn default_dims() -> Dims {
    Dims::new(16, 16, 12).expect("a valid default size")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fake clock: 0.1 ms a reading, per test thread.
    fn clock() -> f64 {
        thread_local!(static T: std::cell::Cell<f64> = const { std::cell::Cell::new(0.0) });
        T.with(|t| {
            t.set(t.get() + 1e-4);
            t.get()
        })
    }

    #[test]
    fn kept_designs_rename_with_their_shape_and_refuse_clashes() {
        let mut kept = Kept::new();
        kept.insert(
            "a".into(),
            serde_json::json!({ "name": "a", "size": [1, 1, 1] }),
        );
        kept.insert(
            "b".into(),
            serde_json::json!({ "name": "b", "size": [1, 1, 1] }),
        );
        assert!(rename_kept(&mut kept, "a", "b")
            .unwrap_err()
            .contains("kept already"));
        assert!(rename_kept(&mut kept, "a", "  ").is_err());
        assert!(rename_kept(&mut kept, "zz", "c").is_err());
        rename_kept(&mut kept, "a", " tower ").unwrap();
        assert!(!kept.contains_key("a"));
        assert_eq!(kept["tower"]["name"], "tower");
        assert_eq!(kept.len(), 2);
    }

    #[test]
    fn an_ldraw_model_opens_at_its_first_failing_brick_with_the_proposal_beside() {
        let mut s = Session::new();
        let text = include_str!("../../assets/ldraw/collapses.ldr");
        assert_eq!(s.import("collapses.ldr", text.as_bytes()), Ok(None));
        let m = s.model.as_ref().unwrap();
        assert_eq!((m.model.plan.steps.len(), m.showing), (8, Order::Author));
        assert_eq!(m.failing(), vec![4, 7]);
        // The build shows the author's order up to its first failing brick.
        let st = s.stepper.as_ref().unwrap();
        assert_eq!((st.len(), st.step), (8, 5));
        assert_eq!(st.steps, m.model.plan.steps);
        let why = m.fault_of(&s.library, 4).unwrap();
        assert!(
            why.starts_with("brick 5 (line 12, 1x8) in step 3: stability"),
            "{why}"
        );
        assert_eq!(m.fault_of(&s.library, 3), None);
        assert_eq!(s.design.voxels(), &m.model.shape.voxels);
        // The proposal: the same bricks in another order, complete.
        s.show_order(Order::Proposal);
        let m = s.model.as_ref().unwrap();
        let st = s.stepper.as_ref().unwrap();
        assert_eq!(m.showing, Order::Proposal);
        assert_eq!(st.step, 8);
        assert_ne!(st.steps, m.model.plan.steps);
        assert!(m.failing().is_empty() && m.fault_of(&s.library, 4).is_none());
        let (name, ldr) = s.proposal_ldraw().unwrap();
        assert_eq!(name, "collapses-reordered.ldr");
        assert!(ldr.contains("3008.dat"));
        // Another mask audits again: without S only the column fails.
        s.mask = Mask::Operable;
        s.reaudit();
        assert_eq!(s.model.as_ref().unwrap().failing(), vec![7]);
        // Planning the shape leaves the model's orders.
        s.start_planning(Planner::Page).unwrap();
        assert!(s.model.is_none());
        // Unsupported lines are left out and named; a valid order shows
        // complete.
        let text = include_str!("../../assets/ldraw/unsupported.ldr");
        let notice = s
            .import("unsupported.ldr", text.as_bytes())
            .unwrap()
            .unwrap();
        assert!(
            notice.contains("left out 4 unsupported lines: line 4 (3062b.dat)"),
            "{notice}"
        );
        assert!(s.model.as_ref().unwrap().audit.valid());
        let st = s.stepper.as_ref().unwrap();
        assert_eq!((st.len(), st.step), (2, 2));
        // What cannot be read at all is an error.
        assert!(s
            .import("empty.ldr", b"0 nothing")
            .unwrap_err()
            .starts_with("empty.ldr: no model"));
    }

    #[test]
    fn every_example_loads() {
        let s = Session::new();
        assert_eq!(s.examples.len(), EXAMPLES.len());
        assert_eq!(s.design.name, s.examples[0].name);
    }

    #[test]
    fn plan_an_example_step_through_it_and_export() {
        let mut s = Session::new();
        s.open_example(1);
        assert_eq!(s.default_planner(), Planner::Page);
        let req = s.start_planning(Planner::Page).unwrap();
        assert!(matches!(s.status, Status::Planning { .. }));
        let answer = request::plan(&req, clock, &mut |_, _| {});
        s.finish_planning(&answer);
        let Status::Planned { steps } = s.status else {
            panic!("{:?}", s.status)
        };
        let st = s.stepper.as_mut().unwrap();
        assert_eq!(st.len(), steps);
        st.go(1);
        let (name, ldr) = s.export(ExportFormat::Ldraw).unwrap();
        assert!(name.ends_with(".ldr"));
        assert_eq!(
            ldr.matches("0 STEP").count(),
            steps,
            "every brick is a step"
        );
        let (_, csv) = s.export(ExportFormat::Csv).unwrap();
        assert!(csv.lines().count() > 1);
        // Editing the design forgets nothing by itself; opening another does.
        s.open_example(0);
        assert!(s.stepper.is_none() && s.status == Status::Idle);
    }

    #[test]
    fn painting_a_planned_brick_keeps_the_plan_and_colours_every_export() {
        let mut s = Session::new();
        s.open_example(1);
        let req = s.start_planning(Planner::Page).unwrap();
        s.finish_planning(&request::plan(&req, clock, &mut |_, _| {}));
        let steps = s.stepper.as_ref().unwrap().len();
        let (_, plain) = s.export(ExportFormat::Ldraw).unwrap();
        assert!(!plain.contains("\n1 15 "), "nothing is white yet");
        // The first brick painted white (LDraw 15, BrickLink 1).
        assert!(s.colour_brick(0, Some(15)));
        assert!(!s.colour_brick(0, Some(15)), "already white");
        assert_eq!(s.status, Status::Planned { steps }, "the plan stays");
        let st = s.stepper.as_ref().unwrap();
        assert_eq!(st.colours(&s.library)[0], Some(15));
        assert_eq!(st.colour(&s.library, 0), Some(15));
        assert_eq!(st.colour(&s.library, 1), None);
        assert!(st.colours(&s.library)[1..].iter().all(Option::is_none));
        let (_, ldr) = s.export(ExportFormat::Ldraw).unwrap();
        assert_eq!(ldr.matches("\n1 15 ").count(), 1, "{ldr}");
        let (_, xml) = s.export(ExportFormat::BrickLink).unwrap();
        assert!(xml.contains("<COLOR>1</COLOR>"), "{xml}");
        let (_, csv) = s.export(ExportFormat::Csv).unwrap();
        assert!(csv.contains(",White,1\n"), "{csv}");
        // The design's file keeps the paint.
        let json = s.shape_json().unwrap();
        let back = read_shape(&parse(&json).unwrap(), &s.library).unwrap();
        assert_eq!(&back.paint, s.design.paint());
        // Undo takes the paint off and keeps the plan.
        assert!(s.undo());
        assert!(s.design.paint().is_empty());
        assert_eq!(s.status, Status::Planned { steps });
        assert!(s.stepper.as_ref().unwrap().colours(&s.library).is_empty());
        assert!(s.redo());
        assert_eq!(s.stepper.as_ref().unwrap().colours(&s.library)[0], Some(15));
    }

    #[test]
    fn undo_after_opening_an_example_brings_back_the_design_its_name_and_plan() {
        let mut s = Session::new();
        s.open_example(1);
        let arch = s.design.shape().unwrap();
        let req = s.start_planning(Planner::Page).unwrap();
        s.finish_planning(&request::plan(&req, clock, &mut |_, _| {}));
        let steps = s.stepper.as_ref().unwrap().len();
        s.open_example(0);
        assert!(s.stepper.is_none());
        let stairs = s.design.shape().unwrap();
        assert_ne!(stairs.name, arch.name);
        assert!(s.undo());
        assert_eq!(s.design.shape().unwrap(), arch, "name and voxels");
        assert_eq!(s.design.name, arch.name);
        assert_eq!(s.status, Status::Planned { steps });
        assert_eq!(s.stepper.as_ref().unwrap().len(), steps);
        // Redo: the other example again, which had no plan.
        assert!(s.redo());
        assert_eq!(s.design.shape().unwrap(), stairs);
        assert!(s.stepper.is_none() && s.status == Status::Idle);
        // An edit and its undo: the plan of the design before it is back.
        assert!(s.undo());
        let d = s.design.dims();
        let free = (0..d.volume())
            .map(|i| d.cell(i))
            .find(|&c| !s.design.voxels().contains(c))
            .unwrap();
        assert!(s.design.add(free));
        s.forget_plan();
        assert!(s.undo());
        assert_eq!(s.status, Status::Planned { steps });
    }

    #[test]
    fn a_failed_or_cancelled_replan_keeps_the_plan_shown() {
        let mut s = Session::new();
        s.open_example(1);
        let req = s.start_planning(Planner::Page).unwrap();
        s.finish_planning(&request::plan(&req, clock, &mut |_, _| {}));
        let steps = s.stepper.as_ref().unwrap().steps.clone();
        s.start_planning(Planner::Server).unwrap();
        assert!(s.stepper.is_some(), "shown while planning again");
        let no_plan = r#"{"error": "no plan", "detail": {"kind": "time_limit", "reason": "time limit reached"}}"#;
        s.finish_planning(no_plan);
        assert!(matches!(&s.status, Status::Failed(why) if why.contains("time limit")));
        assert_eq!(s.stepper.as_ref().unwrap().steps, steps);
        s.start_planning(Planner::Page).unwrap();
        s.cancel_planning();
        assert_eq!(s.status, Status::Failed("cancelled".into()));
        assert_eq!(s.stepper.as_ref().unwrap().steps, steps);
    }

    #[test]
    fn imports_json_task_graphs_and_rejects_junk() {
        let mut s = Session::new();
        let json = s.shape_json().unwrap();
        s.design.clear();
        s.import("copy.json", json.as_bytes()).unwrap();
        assert_eq!(s.design.voxels().len(), s.examples[0].voxels.len());
        let e = s.import("bad.json", b"{\"size\": [2, 2]}").unwrap_err();
        assert!(e.starts_with("bad.json"), "{e}");
        let e = s.import("bad.vox", b"VOX junk").unwrap_err();
        assert!(e.starts_with("bad.vox"), "{e}");
        assert!(s.import("bin.json", &[0xff, 0xfe]).is_err());
        // The import is undoable.
        s.design.clear();
        s.design.undo();
        assert!(!s.design.voxels().is_empty());
    }

    #[test]
    fn a_failed_plan_says_why() {
        let mut s = Session::new();
        s.design.clear();
        assert!(s.start_planning(Planner::Page).is_err(), "empty design");
        s.design.add([0, 0, 3]);
        let req = s.start_planning(Planner::Page).unwrap();
        s.finish_planning(&request::plan(&req, clock, &mut |_, _| {}));
        let Status::Failed(why) = &s.status else {
            panic!("{:?}", s.status)
        };
        assert!(why.contains("[0, 0, 3]"), "{why}");
        assert_eq!(s.blocked_cell(), Some([0, 0, 3]));
        s.status = Status::Failed("step 2 of [1, 2]: [999, 0, 0] then [1, 1, 1]".into());
        assert_eq!(
            s.blocked_cell(),
            Some([1, 1, 1]),
            "the first inside the workspace"
        );
        s.status = Status::Idle;
        assert_eq!(s.blocked_cell(), None);
        assert!(s.export(ExportFormat::Ldraw).is_err());
    }
}
