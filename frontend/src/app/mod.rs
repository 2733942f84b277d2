//! The egui app: sculpt a shape in 3D (or one layer at a time), plan it in the
//! page or on the server, and step through the build brick by brick.
//!
//! Test hooks in the URL: `?example=NAME` opens an example, `?shape=JSON` a
//! shape, `&plan=1` plans it at once in the page (`&plan=server` on the server), `&instructions=1`
//! then shows its instruction steps, `&step=N` the build after N bricks, `?bench=N` measures the frame time of an
//! N-voxel scene; the page reports in its title and `#status` element.
//!
//! Input: mouse and touch on the 3D view (left drag orbits, right or middle
//! drag pans, wheel or pinch zooms, a click sculpts), keyboard shortcuts
//! (Ctrl+Z undo, Ctrl+Shift+Z or Ctrl+Y redo, ←/→ step, Space play,
//! Home/End), files by picker or drag-and-drop. The design and the build
//! live in [`Session`]; `App` keeps what drawing needs beside it, grouped by
//! concern (sculpt tools, view options, the probe, training, the scene
//! cache, the test hooks). Here: the app, its events and status reports;
//! each panel in its own file ([`top_bar`], [`sculpt_panel`],
//! [`plan_panel`], [`train_panel`], [`build_panel`], [`view_3d`]).

use std::sync::Arc;

use brickplan_shared::brick::{Inventory, KindIx};
use brickplan_shared::grid::{Cell, Dims};
use brickplan_shared::instructions::booklet::Paper;
use brickplan_shared::instructions::picture::Palette;
use brickplan_shared::instructions::StepSize;
use brickplan_shared::mask::Mask;
use brickplan_shared::stability::Analyzer;
use eframe::egui;

use crate::camera::{pick, project, Camera, Hit, LAYER_HEIGHT};
use crate::render::Frame;
use crate::scene::{self, BoxInstance, BuildLook, SceneKey};
use crate::session::{Order, Planner, Session, Status};
use crate::training::{self, Curve, TrainStatus};
use crate::web::{self, Event, Inbox, ServerJob, ServerPlan, WorkerPlan};

mod build_panel;
mod plan_panel;
mod sculpt_panel;
mod top_bar;
mod train_panel;
mod view_3d;

/// What a click in the 3D view does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Tool {
    Add,
    Erase,
    BoxFill,
    BoxErase,
    /// Paints voxels with the brush's LEGO colour.
    Paint,
}

/// Which half of the app is in front.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Sculpt,
    Build,
}

/// A plan in flight.
enum Running {
    Page(WorkerPlan),
    Server(ServerPlan),
}

/// Frame-time measurement for the test hook (`?bench=N`).
struct Bench {
    frames: u32,
    start: f64,
    voxels: usize,
    /// Time spent in `update` over the measured frames.
    cpu: f64,
}

/// The app: the session (the design, the plan, the build being stepped) and
/// what drawing and the browser need beside it, grouped by concern.
pub struct App {
    session: Session,
    inbox: Inbox,
    analyzer: Analyzer,
    camera: Camera,
    mode: Mode,
    sculpt: SculptTools,
    view: ViewOptions,
    probe: Probe,
    playing: bool,
    last_tick: f64,
    /// The keyboard and mouse help is shown.
    help: bool,
    running: Option<Running>,
    train: Training,
    notice: Option<String>,
    server_designs: Vec<(i64, String)>,
    scene: SceneCache,
    hooks: TestHooks,
}

/// The sculpt tools: what a click does, a box's first corner, the size form.
struct SculptTools {
    tool: Tool,
    /// The first corner of a box fill or erase.
    box_corner: Option<Cell>,
    /// The design's size as the form edits it.
    size: [u32; 3],
    /// The layer view's stroke while a button is held.
    stroke: Option<crate::sculpt::Stroke>,
    /// The LEGO colour the paint tool (and a click on a built brick, with
    /// `paint_bricks`) applies: an LDraw code, `None` wipes paint off.
    brush: Option<u32>,
    /// In the build view, a click paints the brick instead of going to its
    /// step.
    paint_bricks: bool,
}

/// How the view draws the design and the build.
struct ViewOptions {
    studs: bool,
    ghosts: bool,
    /// Colour the built bricks by their stability score.
    heat: bool,
    /// Draw the bricks in their LEGO colours (painted, else as bought)
    /// instead of the kinds' colours.
    lego: bool,
    /// Step through instruction steps (a few bricks each) instead of bricks.
    instructions: bool,
    /// Move the camera to the current brick when the step changes.
    keep_in_view: bool,
    /// The step the camera last moved to.
    followed: Option<usize>,
    /// Playback speed, bricks per second.
    play_speed: f32,
    /// Their size.
    step_size: StepSize,
    /// Sculpt one layer at a time in a 2D view.
    layer_mode: bool,
    layer: u32,
}

/// The placement probe: a kind and orientation at the hovered cell, and why
/// the mask rejects it there.
struct Probe {
    kind: KindIx,
    ori: u8,
    hover: Option<Hit>,
    why: Option<String>,
    /// What `why` was computed for: (step, cell, kind, orientation).
    why_key: Option<(usize, Cell, KindIx, u8)>,
}

/// Training a policy on the server (`train_panel`): the job, its status and
/// reward curve, and the form.
struct Training {
    job: Option<ServerJob>,
    status: TrainStatus,
    curve: Curve,
    steps: u64,
    network: usize,
    vanilla: bool,
}

/// The 3D scene as last uploaded, and what it was built from.
struct SceneCache {
    frame: Option<Frame>,
    generation: u64,
    key: Option<SceneKey>,
}

/// The URL's test hooks and what the page reports about itself (`#status`).
struct TestHooks {
    auto_plan: Option<Planner>,
    /// Why `?shape=` could not be read (reported on the first frame).
    shape_error: Option<String>,
    /// Whether a report has set the title.
    titled: bool,
    /// `&instructions=1`: once planned, show the instruction steps.
    auto_instructions: bool,
    /// `&step=N`: once planned, show the build after N bricks.
    auto_step: Option<usize>,
    /// `?train=STEPS`: start a training job on the server.
    auto_train: Option<u64>,
    /// `?plan=policy` (with `train`): plan with the trained policy once stored.
    auto_policy_plan: bool,
    bench: Option<Bench>,
    frame_ms: f64,
    last_update_ms: f64,
    /// Milliseconds from navigation start to the end of the first frame's update (0 before).
    first_frame_ms: f64,
    /// When the running plan started (`web::now_ms`), for `#status`'s `plan_ms`.
    plan_started_ms: f64,
    status: serde_json::Map<String, serde_json::Value>,
    /// Where the 3D view was drawn last (CSS pixels).
    view_rect: Option<egui::Rect>,
    /// Where the widgets a test clicks were drawn this frame (CSS pixels),
    /// by name (`save_open`, `name_field`, `rename:NAME`, …).
    widgets: serde_json::Map<String, serde_json::Value>,
}

impl App {
    /// Creates the app, installs the 3D renderer and reads the test hooks
    /// from the URL (`?example=NAME&plan=1`, `?bench=VOXELS`).
    pub fn new(cc: &eframe::CreationContext<'_>) -> Self {
        if let Some(rs) = cc.wgpu_render_state.as_ref() {
            crate::render::Renderer::install(rs);
        }
        let inbox = Inbox::default();
        inbox.attach(&cc.egui_ctx);
        let mut session = Session::new();
        session.clock = Some(web::now_ms);
        if let Some(name) = web::query("example") {
            if let Some(i) = session.examples.iter().position(|s| s.name == name) {
                session.open_example(i);
            }
        }
        let mut notice = None;
        let mut shape_error = None;
        if let Some(text) = web::query("shape") {
            if let Err(e) = session.import("shape.json", text.as_bytes()) {
                notice = Some(e.clone());
                shape_error = Some(e);
            }
        }
        // A malformed `?shape=` is not planned in place of the shape asked for.
        let plan_query = web::query("plan").filter(|_| shape_error.is_none());
        let auto_policy_plan = plan_query.as_deref() == Some("policy");
        let auto_plan = plan_query
            .filter(|p| p != "policy")
            .map(|p| match p.as_str() {
                "server" => Planner::Server,
                _ => Planner::Page,
            });
        let auto_train = web::query("train").and_then(|v| v.parse::<u64>().ok());
        let mut bench = None;
        if let Some(n) = web::query("bench").and_then(|v| v.parse::<usize>().ok()) {
            let n = n.clamp(1, 60 * 60 * 60);
            let side = ((n as f64).cbrt().ceil() as u32).clamp(1, 60);
            let d = Dims::new(side, side, side).expect("a valid bench size");
            session.design.resize(d);
            session.design.name = "bench".into();
            let mut left = n;
            'fill: for z in 0..side {
                for y in 0..side {
                    for x in 0..side {
                        if left == 0 {
                            break 'fill;
                        }
                        session.design.add([x, y, z]);
                        left -= 1;
                    }
                }
            }
            bench = Some(Bench {
                frames: 0,
                start: 0.0,
                voxels: session.design.voxels().len(),
                cpu: 0.0,
            });
        }
        let d = session.design.dims();
        let painted = !session.design.paint().is_empty();
        let mut camera = Camera::default();
        camera.fit(d);
        let one_by_two = session
            .library
            .bricks
            .iter()
            .position(|b| b.size == [1, 2])
            .unwrap_or(0);
        App {
            session,
            inbox,
            analyzer: Analyzer::new(),
            camera,
            mode: Mode::Sculpt,
            sculpt: SculptTools {
                tool: Tool::Add,
                box_corner: None,
                size: [d.x, d.y, d.z],
                stroke: None,
                brush: Some(4),
                paint_bricks: false,
            },
            view: ViewOptions {
                studs: true,
                ghosts: true,
                heat: false,
                lego: painted,
                instructions: false,
                keep_in_view: false,
                followed: None,
                play_speed: 2.5,
                step_size: StepSize::DEFAULT,
                layer_mode: false,
                layer: 0,
            },
            probe: Probe {
                kind: one_by_two,
                ori: 0,
                hover: None,
                why: None,
                why_key: None,
            },
            playing: false,
            last_tick: 0.0,
            help: false,
            running: None,
            train: Training {
                job: None,
                status: TrainStatus::Idle,
                curve: Curve::default(),
                steps: 20_000,
                network: 0,
                vanilla: false,
            },
            notice,
            server_designs: Vec::new(),
            scene: SceneCache {
                frame: None,
                generation: 0,
                key: None,
            },
            hooks: TestHooks {
                auto_plan,
                shape_error,
                titled: false,
                auto_instructions: web::query("instructions").is_some(),
                auto_step: web::query("step").and_then(|v| v.parse().ok()),
                auto_train,
                auto_policy_plan,
                bench,
                frame_ms: 0.0,
                last_update_ms: 0.0,
                first_frame_ms: 0.0,
                plan_started_ms: 0.0,
                status: serde_json::Map::new(),
                view_rect: None,
                widgets: serde_json::Map::new(),
            },
        }
    }

    /// Reports `fields` (with `initialised` and the first frame's time) to
    /// the page's `#status` element, and `title` as the document title.
    fn report(&mut self, fields: serde_json::Value, title: Option<&str>) {
        self.hooks.titled |= title.is_some();
        if let serde_json::Value::Object(m) = fields {
            self.hooks.status.extend(m);
        }
        self.hooks.status.insert("initialised".into(), true.into());
        self.hooks
            .status
            .insert("first_frame_ms".into(), self.hooks.first_frame_ms.into());
        web::report(
            &serde_json::Value::Object(self.hooks.status.clone()).to_string(),
            title,
        );
    }

    /// Records where widget `name` was drawn (a test hook: `#status`'s
    /// `widgets`).
    fn mark(&mut self, name: impl Into<String>, r: &egui::Response) {
        let rect = r.rect;
        self.hooks.widgets.insert(
            name.into(),
            serde_json::json!([rect.left(), rect.top(), rect.right(), rect.bottom()]),
        );
    }

    /// Reports the design (its name, size and painted voxels), the 3D
    /// view's place, the marked widgets and the notice when they change.
    fn report_changes(&mut self) {
        let view = self
            .hooks
            .view_rect
            .map(|r| [r.left(), r.top(), r.right(), r.bottom()]);
        let now = serde_json::json!({
            "voxels": self.session.design.voxels().len(),
            "design": self.session.design.name,
            "painted_voxels": self.session.design.paint().len(),
            "view": view,
            "widgets": std::mem::take(&mut self.hooks.widgets),
            "notice": self.notice,
        });
        let changed = now
            .as_object()
            .is_some_and(|m| m.iter().any(|(k, v)| self.hooks.status.get(k) != Some(v)));
        if changed {
            self.report(now, None);
        }
    }

    fn start_plan(&mut self, at: Planner) {
        self.cancel_plan();
        match self.session.start_planning(at) {
            Ok(req) => {
                let started = match at {
                    Planner::Page => WorkerPlan::start(&req, &self.inbox).map(Running::Page),
                    Planner::Server => Ok(Running::Server(ServerPlan::start(req, &self.inbox))),
                };
                match started {
                    Ok(r) => {
                        self.running = Some(r);
                        self.hooks.plan_started_ms = web::now_ms();
                        let name = self.session.design.name.clone();
                        self.forget_status(&["planned", "steps", "error", "plan_ms"]);
                        self.report(
                            serde_json::json!({ "planning": true }),
                            Some(&format!("brickplan: planning {name}")),
                        );
                    }
                    Err(e) => self.session.finish_planning(&web::fail_body("no plan", e)),
                }
            }
            Err(e) => self.notice = Some(e),
        }
    }

    fn cancel_plan(&mut self) {
        match self.running.take() {
            Some(Running::Server(s)) => s.cancel(),
            Some(Running::Page(w)) => drop(w),
            None => {}
        }
        self.session.cancel_planning();
    }

    fn handle_events(&mut self) {
        for e in self.inbox.drain() {
            match e {
                Event::Progress { covered, target } => self.session.progress(covered, target),
                Event::Answer(a) => {
                    self.running = None;
                    // A new plan: the probe's last answer no longer holds.
                    self.probe.why_key = None;
                    self.session.finish_planning(&a);
                    if let Status::Planned { steps } = self.session.status {
                        self.mode = Mode::Build;
                        let name = self.session.design.name.clone();
                        let plan_ms = web::now_ms() - self.hooks.plan_started_ms;
                        if self.hooks.auto_instructions {
                            self.view.instructions = true;
                            self.group_instructions();
                        }
                        if let (Some(n), Some(st)) =
                            (self.hooks.auto_step.take(), self.session.stepper.as_mut())
                        {
                            st.go(n);
                            let shown = st.step;
                            self.report(serde_json::json!({ "step": shown }), None);
                        }
                        self.forget_status(&["error"]);
                        // Bricks that take a painted LEGO colour.
                        let painted = self.session.stepper.as_ref().map_or(0, |st| {
                            st.colours(&self.session.library)
                                .iter()
                                .filter(|c| c.is_some())
                                .count()
                        });
                        self.report(
                            serde_json::json!({ "planned": true, "planning": false, "shape": name, "steps": steps, "plan_ms": plan_ms, "painted": painted }),
                            Some(&format!("brickplan: planned {name}: {steps} steps")),
                        );
                    } else if let Status::Failed(why) = &self.session.status {
                        let why = why.clone();
                        self.report(
                            serde_json::json!({ "planned": false, "planning": false, "error": why }),
                            Some("brickplan: no plan"),
                        );
                    }
                }
                Event::File { name, bytes } => match self.session.import(&name, &bytes) {
                    Ok(notice) => {
                        self.after_open();
                        if notice.is_some() {
                            self.notice = notice;
                        }
                    }
                    Err(e) => self.notice = Some(e),
                },
                Event::Designs { list, announce } => {
                    if announce {
                        self.notice = Some(format!("{} designs on the server", list.len()));
                    }
                    self.server_designs = list;
                }
                Event::Design(text) => match self.session.import("design.json", text.as_bytes()) {
                    Ok(_) => self.after_open(),
                    Err(e) => self.notice = Some(e),
                },
                Event::Notice(n) => self.notice = Some(n),
                Event::Curve(point) => {
                    if self.train.job.is_some() {
                        self.train.curve.push(&point);
                    }
                }
                Event::Trained(answer) => self.trained(&answer),
            }
        }
    }

    fn after_open(&mut self) {
        self.follow_design();
        self.camera.fit(self.session.design.dims());
        self.mode = Mode::Sculpt;
        if self.session.model.is_some() {
            // An LDraw model opens at its audit: the build in the author's
            // order, at its first failing brick.
            self.mode = Mode::Build;
            self.report_audit();
        }
    }

    /// Reports the audit of the model shown in `#status` and the title.
    pub(super) fn report_audit(&mut self) {
        let Some(m) = &self.session.model else {
            return;
        };
        let a = &m.audit;
        let proposal = match &a.proposal {
            Some(Ok(p)) => {
                serde_json::json!({ "moved": p.moved.len(), "steps": p.plan.steps.len() })
            }
            Some(Err(e)) => serde_json::json!({ "none": e.to_string() }),
            None => serde_json::Value::Null,
        };
        let first = a.faults.first().map(|f| {
            serde_json::json!({
                "brick": f.brick + 1,
                "line": m.model.lines[f.brick],
                "constraint": f.rejection.constraint().name(),
            })
        });
        let order = match m.showing {
            Order::Author => "author",
            Order::Proposal => "proposal",
        };
        let step = self.session.stepper.as_ref().map(|s| s.step);
        let title = format!(
            "brickplan: audited {}: {}",
            m.model.name,
            if a.valid() { "valid" } else { "invalid" }
        );
        let fields = serde_json::json!({
            "model": m.model.name,
            "bricks": m.model.plan.steps.len(),
            "audit_valid": a.valid(),
            "audit_faults": a.faults.len(),
            "replayed": a.replayed,
            "first_fault": first,
            "proposal": proposal,
            "order": order,
            "step": step,
        });
        self.report(fields, Some(&title));
    }

    /// The sculpt tools and the layer follow the design's workspace (after
    /// it was opened, or came back by undo or redo).
    fn follow_design(&mut self) {
        let d = self.session.design.dims();
        self.sculpt.size = [d.x, d.y, d.z];
        self.sculpt.box_corner = None;
        self.view.layer = self.view.layer.min(d.z.saturating_sub(1));
        // A painted design shows its colours.
        self.view.lego |= !self.session.design.paint().is_empty();
    }

    /// Undo (or redo) through the session: the design as it was, its name,
    /// workspace fields and plan; a running plan of the other design stops.
    fn undo_redo(&mut self, undo: bool) {
        let before = self.session.design.shape().ok();
        let done = if undo {
            self.session.undo()
        } else {
            self.session.redo()
        };
        if !done {
            return;
        }
        let voxels =
            |s: &Option<brickplan_shared::grid::Shape>| s.as_ref().map(|s| s.voxels.clone());
        if self.running.is_some() && voxels(&self.session.design.shape().ok()) != voxels(&before) {
            self.cancel_plan();
        }
        self.follow_design();
        self.mode = if self.session.stepper.is_some() {
            Mode::Build
        } else {
            Mode::Sculpt
        };
    }

    /// The design's paint changed: the plan stays; the view shows the LEGO
    /// colours, which is where paint shows.
    fn painted(&mut self) {
        self.view.lego = true;
    }

    fn edited(&mut self) {
        if self.session.stepper.is_some() || self.session.status != Status::Idle {
            self.cancel_plan();
            self.session.forget_plan();
            // The page no longer shows that plan (or its failure).
            self.forget_status(&["planned", "steps", "error", "plan_ms", "planning"]);
            self.report(serde_json::json!({}), Some("brickplan"));
        }
    }

    /// Drops `keys` from `#status` (reported with the next report).
    fn forget_status(&mut self, keys: &[&str]) {
        for k in keys {
            self.hooks.status.remove(*k);
        }
    }
}

/// The side panels' widths for a window `width` points wide: about a fifth
/// and a third, within what their controls need and leaving the view at
/// least 40 % of a 1024-wide window.
fn panel_widths(width: f32) -> (f32, f32) {
    (
        (width * 0.18).clamp(190.0, 240.0),
        (width * 0.3).clamp(300.0, 400.0),
    )
}

impl eframe::App for App {
    fn update(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
        let began = web::now_ms();
        self.handle_events();
        self.shortcuts(ctx);
        if let Some(at) = self.hooks.auto_plan.take() {
            self.start_plan(at);
        }
        if let Some(e) = self.hooks.shape_error.take() {
            self.report(
                serde_json::json!({ "planned": false, "error": format!("?shape=: {e}") }),
                Some("brickplan: no plan (the shape could not be read)"),
            );
        }
        if let Some(steps) = self.hooks.auto_train.take() {
            self.train.steps = steps.clamp(1, brickplan_shared::limits::TRAIN_STEPS_MAX);
            self.start_training();
        }
        self.tick(ctx);
        egui::TopBottomPanel::top("top").show(ctx, |ui| self.top_bar(ui));
        self.help_window(ctx);
        egui::TopBottomPanel::bottom("legend").show(ctx, |ui| {
            self.legend(ui);
            if let Some(n) = &self.notice {
                ui.label(n);
            }
        });
        // Side panels of fixed widths for the window (content never widens
        // them, so the view does not move when a plan appears: what does
        // not fit scrolls, with visible bars, inside the panel).
        let (left_w, right_w) = panel_widths(ctx.content_rect().width());
        let bar = egui::scroll_area::ScrollBarVisibility::AlwaysVisible;
        egui::SidePanel::left("sculpt")
            .resizable(false)
            .exact_width(left_w)
            .show(ctx, |ui| {
                egui::ScrollArea::both()
                    .scroll_bar_visibility(bar)
                    .show(ui, |ui| self.sculpt_panel(ui));
            });
        egui::SidePanel::right("plan")
            .resizable(false)
            .exact_width(right_w)
            .show(ctx, |ui| {
                // Vertical only: its text wraps to the panel's width.
                egui::ScrollArea::vertical()
                    .scroll_bar_visibility(bar)
                    .show(ui, |ui| {
                        self.plan_panel(ui);
                        self.train_section(ui);
                        ui.separator();
                        self.build_panel(ui);
                    });
            });
        egui::CentralPanel::default()
            .frame(egui::Frame::NONE.fill(egui::Color32::from_rgb(196, 202, 210)))
            .show(ctx, |ui| {
                if self.view.layer_mode && self.mode == Mode::Sculpt {
                    self.layer_view(ui);
                } else {
                    self.view_3d(ui);
                }
            });
        let end = web::now_ms();
        self.hooks.last_update_ms = end - began;
        if self.hooks.first_frame_ms == 0.0 {
            self.hooks.first_frame_ms = end;
            // "ready" unless the frame already said more (a plan started, a
            // shape that could not be read).
            let title = (!self.hooks.titled).then_some("brickplan: ready");
            self.report(serde_json::json!({}), title);
        }
        self.report_changes();
    }
}
