//! The egui app: sculpt a shape in 3D (or one layer at a time), plan it in the
//! page or on the server, and step through the build brick by brick.
//!
//! Test hooks in the URL: `?example=NAME` opens an example, `?shape=JSON` a
//! shape, `&plan=1` plans it at once in the page (`&plan=server` on the server), `?bench=N` measures the frame time of an
//! N-voxel scene; the page reports in its title and `#status` element.
//!
//! Input: mouse and touch on the 3D view (left drag orbits, right or middle
//! drag pans, wheel or pinch zooms, a click sculpts), keyboard shortcuts
//! (Ctrl+Z undo, Ctrl+Shift+Z or Ctrl+Y redo, ←/→ step, Space play,
//! Home/End), files by picker or drag-and-drop. All state lives in
//! [`Session`]; this module draws it and turns input into its calls.

use std::sync::Arc;

use brickplan_shared::brick::{Inventory, KindIx};
use brickplan_shared::grid::{Cell, Dims};
use brickplan_shared::mask::Mask;
use brickplan_shared::stability::Analyzer;
use eframe::egui;

use crate::camera::{pick, project, Camera, Hit, LAYER_HEIGHT};
use crate::render::Frame;
use crate::scene::{self, BoxInstance, BuildLook};
use crate::session::{Planner, Session, Status};
use crate::training::{self, Curve, TrainStatus};
use crate::web::{self, Event, Inbox, ServerJob, ServerPlan, WorkerPlan};

/// What a click in the 3D view does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Tool {
    Add,
    Erase,
    BoxFill,
    BoxErase,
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

/// The app.
pub struct App {
    session: Session,
    inbox: Inbox,
    analyzer: Analyzer,
    camera: Camera,
    mode: Mode,
    tool: Tool,
    box_corner: Option<Cell>,
    layer_mode: bool,
    layer: u32,
    studs: bool,
    ghosts: bool,
    heat: bool,
    playing: bool,
    last_tick: f64,
    probe_kind: KindIx,
    probe_ori: u8,
    hover: Option<Hit>,
    why: Option<String>,
    /// What `why` was computed for: (step, cell, kind, orientation).
    why_key: Option<(usize, Cell, KindIx, u8)>,
    running: Option<Running>,
    /// A training job on the server, its status and curve, and the form.
    training: Option<ServerJob>,
    train_status: TrainStatus,
    curve: Curve,
    train_steps: u64,
    train_network: usize,
    train_vanilla: bool,
    notice: Option<String>,
    size: [u32; 3],
    server_designs: Vec<(i64, String)>,
    frame: Option<Frame>,
    generation: u64,
    scene_key: Option<SceneKey>,
    // Test hook state.
    auto_plan: Option<Planner>,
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
    /// What the page reports about itself (`#status`).
    status: serde_json::Map<String, serde_json::Value>,
    /// Where the 3D view was drawn last (CSS pixels).
    view_rect: Option<egui::Rect>,
}

/// What the drawn boxes depend on (rebuilt when it changes).
#[derive(Debug, Clone, PartialEq)]
struct SceneKey {
    mode: Mode,
    voxels: usize,
    design_hash: u64,
    step: usize,
    studs: bool,
    ghosts: bool,
    heat: bool,
    steps: usize,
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
        if let Some(name) = web::query("example") {
            if let Some(i) = session.examples.iter().position(|s| s.name == name) {
                session.open_example(i);
            }
        }
        let mut notice = None;
        if let Some(text) = web::query("shape") {
            if let Err(e) = session.import("shape.json", text.as_bytes()) {
                notice = Some(e);
            }
        }
        let plan_query = web::query("plan");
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
            tool: Tool::Add,
            box_corner: None,
            layer_mode: false,
            layer: 0,
            studs: true,
            ghosts: true,
            heat: false,
            playing: false,
            last_tick: 0.0,
            probe_kind: one_by_two,
            probe_ori: 0,
            hover: None,
            why: None,
            why_key: None,
            running: None,
            training: None,
            train_status: TrainStatus::Idle,
            curve: Curve::default(),
            train_steps: 20_000,
            train_network: 0,
            train_vanilla: false,
            notice,
            size: [d.x, d.y, d.z],
            server_designs: Vec::new(),
            frame: None,
            generation: 0,
            scene_key: None,
            auto_plan,
            auto_train,
            auto_policy_plan,
            bench,
            frame_ms: 0.0,
            last_update_ms: 0.0,
            first_frame_ms: 0.0,
            plan_started_ms: 0.0,
            status: serde_json::Map::new(),
            view_rect: None,
        }
    }

    /// Reports `fields` (with `initialised` and the first frame's time) to
    /// the page's `#status` element, and `title` as the document title.
    fn report(&mut self, fields: serde_json::Value, title: Option<&str>) {
        if let serde_json::Value::Object(m) = fields {
            self.status.extend(m);
        }
        self.status.insert("initialised".into(), true.into());
        self.status
            .insert("first_frame_ms".into(), self.first_frame_ms.into());
        web::report(
            &serde_json::Value::Object(self.status.clone()).to_string(),
            title,
        );
    }

    /// Reports the design's size and the 3D view's place when they change.
    fn report_changes(&mut self) {
        let voxels = self.session.design.voxels().len();
        let view = self
            .view_rect
            .map(|r| [r.left(), r.top(), r.right(), r.bottom()]);
        let changed = self.status.get("voxels").and_then(|v| v.as_u64()) != Some(voxels as u64)
            || self.status.get("view") != Some(&serde_json::json!(view));
        if changed {
            self.report(serde_json::json!({ "voxels": voxels, "view": view }), None);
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
                        self.plan_started_ms = web::now_ms();
                    }
                    Err(e) => self.session.finish_planning(
                        &serde_json::json!({ "error": "no plan", "detail": e }).to_string(),
                    ),
                }
            }
            Err(e) => self.notice = Some(e),
        }
    }

    /// Plans the design on the server with the stored policy `policy_id`.
    fn plan_with_policy(&mut self, policy_id: i64) {
        self.cancel_plan();
        let req = self
            .session
            .start_planning(Planner::Server)
            .and_then(|r| training::with_policy(&r, policy_id));
        match req {
            Ok(r) => {
                self.running = Some(Running::Server(ServerPlan::start(r, &self.inbox)));
                self.plan_started_ms = web::now_ms();
            }
            Err(e) => self.session.finish_planning(
                &serde_json::json!({ "error": "no plan", "detail": e }).to_string(),
            ),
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
                    self.why_key = None;
                    self.session.finish_planning(&a);
                    if let Status::Planned { steps } = self.session.status {
                        self.mode = Mode::Build;
                        let name = self.session.design.name.clone();
                        let plan_ms = web::now_ms() - self.plan_started_ms;
                        self.report(
                            serde_json::json!({ "planned": true, "shape": name, "steps": steps, "plan_ms": plan_ms }),
                            Some(&format!("brickplan: planned {name}: {steps} steps")),
                        );
                    } else if let Status::Failed(why) = &self.session.status {
                        let why = why.clone();
                        self.report(
                            serde_json::json!({ "planned": false, "error": why }),
                            Some("brickplan: no plan"),
                        );
                    }
                }
                Event::File { name, bytes } => match self.session.import(&name, &bytes) {
                    Ok(()) => self.after_open(),
                    Err(e) => self.notice = Some(e),
                },
                Event::Designs(list) => {
                    self.notice = Some(format!("{} designs on the server", list.len()));
                    self.server_designs = list;
                }
                Event::Design(text) => match self.session.import("design.json", text.as_bytes()) {
                    Ok(()) => self.after_open(),
                    Err(e) => self.notice = Some(e),
                },
                Event::Notice(n) => self.notice = Some(n),
                Event::Curve(point) => {
                    if self.training.is_some() {
                        self.curve.push(&point);
                    }
                }
                Event::Trained(answer) => {
                    self.training = None;
                    let (status, curve) = training::read_end(&answer);
                    if !curve.points.is_empty() {
                        self.curve = curve;
                    }
                    if let TrainStatus::Done {
                        policy_id, builds, ..
                    } = status
                    {
                        self.report(
                            serde_json::json!({ "trained": true, "policy_id": policy_id,
                                                "builds": builds, "curve_points": self.curve.points.len() }),
                            Some("brickplan: trained"),
                        );
                        if std::mem::take(&mut self.auto_policy_plan) {
                            self.plan_with_policy(policy_id);
                        }
                    } else if let TrainStatus::Failed(why) = &status {
                        self.report(
                            serde_json::json!({ "trained": false, "error": why }),
                            Some("brickplan: not trained"),
                        );
                    }
                    self.train_status = status;
                }
            }
        }
    }

    fn after_open(&mut self) {
        let d = self.session.design.dims();
        self.size = [d.x, d.y, d.z];
        self.camera.fit(d);
        self.mode = Mode::Sculpt;
        self.box_corner = None;
        self.layer = self.layer.min(d.z.saturating_sub(1));
    }

    fn edited(&mut self) {
        if self.session.stepper.is_some() || self.session.status != Status::Idle {
            self.cancel_plan();
            self.session.forget_plan();
        }
    }

    fn shortcuts(&mut self, ctx: &egui::Context) {
        let (undo, redo, left, right, space, home, end) = ctx.input_mut(|i| {
            let redo = i.consume_key(
                egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
                egui::Key::Z,
            ) || i.consume_key(egui::Modifiers::COMMAND, egui::Key::Y);
            let undo = i.consume_key(egui::Modifiers::COMMAND, egui::Key::Z);
            (
                undo,
                redo,
                i.key_pressed(egui::Key::ArrowLeft),
                i.key_pressed(egui::Key::ArrowRight),
                i.key_pressed(egui::Key::Space),
                i.key_pressed(egui::Key::Home),
                i.key_pressed(egui::Key::End),
            )
        });
        if ctx.wants_keyboard_input() {
            return;
        }
        if undo && self.session.design.undo() {
            self.edited();
        }
        if redo && self.session.design.redo() {
            self.edited();
        }
        if let Some(st) = self.session.stepper.as_mut() {
            if left {
                st.back();
                self.playing = false;
            }
            if right {
                st.forward();
                self.playing = false;
            }
            if home {
                st.go(0);
            }
            if end {
                st.go(st.len());
            }
            if space {
                if st.step == st.len() {
                    st.go(0);
                }
                self.playing = !self.playing;
            }
        }
        // Files dropped on the page.
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        for f in dropped {
            if let Some(bytes) = f.bytes {
                self.inbox.push(Event::File {
                    name: f.name,
                    bytes: bytes.to_vec(),
                });
            }
        }
    }

    fn top_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            ui.strong("brickplan");
            ui.separator();
            ui.selectable_value(&mut self.mode, Mode::Sculpt, "Sculpt");
            let has_plan = self.session.stepper.is_some();
            ui.add_enabled_ui(has_plan, |ui| {
                ui.selectable_value(&mut self.mode, Mode::Build, "Build");
            });
            ui.separator();
            let mut chosen = None;
            egui::ComboBox::from_id_salt("examples")
                .selected_text("Examples")
                .show_ui(ui, |ui| {
                    for (i, s) in self.session.examples.iter().enumerate() {
                        if ui.selectable_label(false, &s.name).clicked() {
                            chosen = Some(i);
                        }
                    }
                });
            if let Some(i) = chosen {
                self.cancel_plan();
                self.session.open_example(i);
                self.after_open();
            }
            if ui.button("Import…").on_hover_text("shape JSON, StableLego task graph or MagicaVoxel .vox (or drop a file on the page)").clicked() {
                web::pick_file(&self.inbox);
            }
            if ui.button("Export shape").clicked() {
                match self.session.shape_json() {
                    Ok(t) => {
                        let name = format!("{}.json", self.session.design.name);
                        if let Err(e) = web::download(&name, &t, "application/json") {
                            self.notice = Some(e);
                        }
                    }
                    Err(e) => self.notice = Some(e),
                }
            }
            ui.menu_button("Save / open", |ui| self.storage_menu(ui));
            ui.separator();
            if ui
                .add_enabled(self.session.design.can_undo(), egui::Button::new("Undo"))
                .on_hover_text("Undo (Ctrl+Z)")
                .clicked()
                && self.session.design.undo()
            {
                self.edited();
            }
            if ui
                .add_enabled(self.session.design.can_redo(), egui::Button::new("Redo"))
                .on_hover_text("Redo (Ctrl+Shift+Z, Ctrl+Y)")
                .clicked()
                && self.session.design.redo()
            {
                self.edited();
            }
            ui.separator();
            ui.label(format!(
                "{}: {} voxels",
                self.session.design.name,
                self.session.design.voxels().len()
            ));
            if self.frame_ms > 0.0 {
                ui.weak(format!("{:.1} ms/frame", self.frame_ms));
            }
        });
    }

    fn storage_menu(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.label("name");
            ui.text_edit_singleline(&mut self.session.design.name);
        });
        if ui.button("Save in this browser").clicked() {
            let r = self
                .session
                .shape_json()
                .and_then(|t| web::save_local(&self.session.design.name, &t));
            self.notice = Some(match r {
                Ok(()) => format!("kept {} in this browser", self.session.design.name),
                Err(e) => e,
            });
            ui.close();
        }
        if ui.button("Save on the server").clicked() {
            match self.session.shape_json() {
                Ok(t) => web::save_on_server(self.session.design.name.clone(), t, &self.inbox),
                Err(e) => self.notice = Some(e),
            }
            ui.close();
        }
        ui.separator();
        ui.label("In this browser:");
        let local = web::local_designs();
        let mut open = None;
        for (name, v) in &local {
            if ui.button(name).clicked() {
                open = Some(v.to_string());
            }
        }
        if local.is_empty() {
            ui.weak("(none yet)");
        }
        ui.separator();
        if ui.button("List the server's designs").clicked() {
            web::list_server_designs(&self.inbox);
        }
        for (id, name) in self.server_designs.clone() {
            if ui.button(format!("#{id} {name}")).clicked() {
                web::open_server_design(id, &self.inbox);
                ui.close();
            }
        }
        if let Some(text) = open {
            match self.session.import("design.json", text.as_bytes()) {
                Ok(()) => self.after_open(),
                Err(e) => self.notice = Some(e),
            }
            ui.close();
        }
    }

    fn sculpt_panel(&mut self, ui: &mut egui::Ui) {
        ui.heading("Sculpt");
        ui.horizontal_wrapped(|ui| {
            for (t, label, tip) in [
                (Tool::Add, "Add", "click a face to add a voxel beside it"),
                (Tool::Erase, "Erase", "click a voxel to erase it"),
                (Tool::BoxFill, "Box fill", "click two corners"),
                (Tool::BoxErase, "Box erase", "click two corners"),
            ] {
                if ui
                    .selectable_label(self.tool == t, label)
                    .on_hover_text(tip)
                    .clicked()
                {
                    self.tool = t;
                    self.box_corner = None;
                }
            }
        });
        if let Some(c) = self.box_corner {
            ui.label(format!("first corner {c:?}: click the second"));
        }
        ui.horizontal(|ui| {
            ui.checkbox(&mut self.session.design.mirror.x, "mirror X");
            ui.checkbox(&mut self.session.design.mirror.y, "mirror Y");
        });
        let top = self.session.design.dims().z.saturating_sub(1);
        ui.checkbox(&mut self.layer_mode, "layer slice (paint one layer in 2D)");
        ui.add(egui::Slider::new(&mut self.layer, 0..=top).text("layer z"));
        ui.separator();
        ui.label("Workspace (studs × studs × layers)");
        ui.horizontal(|ui| {
            for v in &mut self.size {
                ui.add(egui::DragValue::new(v).range(1..=crate::sculpt::MAX_WORKSPACE));
            }
            if ui.button("Apply").clicked() {
                if let Ok(d) = Dims::new(self.size[0], self.size[1], self.size[2]) {
                    self.session.design.resize(d);
                    self.edited();
                    self.camera.fit(d);
                }
            }
        });
        ui.horizontal(|ui| {
            if ui.button("Clear").clicked() {
                self.session.design.clear();
                self.edited();
            }
            if ui.button("Fit view").clicked() {
                self.camera.fit(self.session.design.dims());
            }
        });
    }

    fn plan_panel(&mut self, ui: &mut egui::Ui) {
        ui.heading("Plan");
        egui::ComboBox::from_label("mask")
            .selected_text(self.session.mask.name())
            .show_ui(ui, |ui| {
                for m in Mask::PRESETS {
                    ui.selectable_value(&mut self.session.mask, m, m.name());
                }
            });
        ui.add(
            egui::Slider::new(&mut self.session.time_limit_s, 1.0..=600.0)
                .logarithmic(true)
                .text("time limit (s)"),
        );
        egui::CollapsingHeader::new("Inventory").show(ui, |ui| {
            let mut auto = self.session.inventory.is_none();
            if ui
                .checkbox(&mut auto, "automatic")
                .on_hover_text(
                    "The paper's counts for a shape the paper's bricks could build in 60 steps, \
                     an unlimited supply for larger ones",
                )
                .changed()
            {
                self.session.inventory = (!auto).then(|| Inventory::paper(&self.session.library));
            }
            if let Some(inv) = &mut self.session.inventory {
                egui::Grid::new("inventory").num_columns(2).show(ui, |ui| {
                    for k in 0..self.session.library.len() {
                        let kind = self.session.library.kind(k).clone();
                        let mut n = inv.count(k);
                        legend_swatch(ui, kind.colour);
                        ui.horizontal(|ui| {
                            ui.label(&kind.name);
                            if ui
                                .add(egui::DragValue::new(&mut n).range(0..=999))
                                .changed()
                            {
                                inv.counts[k] = n;
                            }
                        });
                        ui.end_row();
                    }
                });
            }
        });
        let planning = matches!(self.session.status, Status::Planning { .. });
        ui.horizontal(|ui| {
            let default = self.session.default_planner();
            if ui
                .add_enabled(!planning, egui::Button::new("▶ Plan"))
                .on_hover_text(match default {
                    Planner::Page => "plans in this page (a web worker)",
                    Planner::Server => "large shape: plans on the server",
                })
                .clicked()
            {
                self.start_plan(default);
            }
            if ui
                .add_enabled(!planning, egui::Button::new("Plan on server"))
                .clicked()
            {
                self.start_plan(Planner::Server);
            }
            if planning && ui.button("Cancel").clicked() {
                self.cancel_plan();
            }
        });
        match &self.session.status {
            Status::Idle => {}
            Status::Planning {
                at,
                covered,
                target,
            } => {
                let where_ = if *at == Planner::Page {
                    "in the page"
                } else {
                    "on the server"
                };
                let frac = if *target > 0 {
                    *covered as f32 / *target as f32
                } else {
                    0.0
                };
                ui.add(
                    egui::ProgressBar::new(frac)
                        .text(format!(
                            "planning {where_}: best partial {covered}/{target}"
                        ))
                        .animate(true),
                );
            }
            Status::Planned { steps } => {
                ui.label(format!("✔ planned: {steps} steps"));
            }
            Status::Failed(why) => {
                ui.colored_label(egui::Color32::from_rgb(230, 90, 80), format!("✘ {why}"));
            }
        }
    }

    fn start_training(&mut self) {
        if let Some(t) = self.training.take() {
            t.cancel();
        }
        let mask = (!self.train_vanilla).then_some(self.session.mask);
        let req = self.session.shape_json().and_then(|shape| {
            training::train_request(
                &shape,
                mask,
                self.train_steps,
                training::NETWORKS[self.train_network],
            )
        });
        match req {
            Ok(r) => {
                self.curve = Curve::default();
                self.train_status = TrainStatus::Running;
                self.training = Some(ServerJob::train(r, &self.inbox));
            }
            Err(e) => self.notice = Some(e),
        }
    }

    /// Training a policy on the server, with its reward curve.
    fn train_section(&mut self, ui: &mut egui::Ui) {
        let mut plan_policy = None;
        egui::CollapsingHeader::new("Train a policy (server)").show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.label("steps");
                ui.add(
                    egui::DragValue::new(&mut self.train_steps)
                        .range(256..=2_000_000)
                        .speed(256),
                );
                egui::ComboBox::from_id_salt("network")
                    .selected_text(training::NETWORKS[self.train_network])
                    .show_ui(ui, |ui| {
                        for (i, n) in training::NETWORKS.iter().enumerate() {
                            ui.selectable_value(&mut self.train_network, i, *n);
                        }
                    });
            });
            ui.checkbox(&mut self.train_vanilla, "vanilla RL (no mask, penalties)")
                .on_hover_text("otherwise PPO with the mask chosen above");
            let running = self.training.is_some();
            ui.horizontal(|ui| {
                if ui
                    .add_enabled(!running, egui::Button::new("▶ Train"))
                    .on_hover_text("PPO on the server; stops once the policy builds the shape")
                    .clicked()
                {
                    self.start_training();
                }
                if running && ui.button("Cancel").clicked() {
                    if let Some(t) = self.training.take() {
                        t.cancel();
                    }
                    self.train_status = TrainStatus::Failed("cancelled".into());
                }
            });
            match &self.train_status {
                TrainStatus::Idle => {}
                TrainStatus::Running => {
                    ui.label(format!("training: {} updates", self.curve.points.len()));
                }
                TrainStatus::Done {
                    policy_id,
                    builds,
                    env_steps,
                } => {
                    ui.label(format!(
                        "✔ policy #{policy_id} after {env_steps} steps: {}",
                        if *builds {
                            "its deployment builds the shape"
                        } else {
                            "does not build the shape yet"
                        }
                    ));
                    let id = *policy_id;
                    if ui
                        .button(format!("▶ Plan with policy #{id}"))
                        .on_hover_text("the server follows the policy's most likely valid action")
                        .clicked()
                    {
                        plan_policy = Some(id);
                    }
                }
                TrainStatus::Failed(why) => {
                    ui.colored_label(egui::Color32::from_rgb(230, 90, 80), format!("✘ {why}"));
                }
            }
            if !self.curve.points.is_empty() {
                curve_plot(ui, &self.curve);
            }
        });
        if let Some(id) = plan_policy {
            self.plan_with_policy(id);
        }
    }

    fn build_panel(&mut self, ui: &mut egui::Ui) {
        let lib = self.session.library.clone();
        let Some(st) = self.session.stepper.as_mut() else {
            ui.weak("Plan the shape to step through its build.");
            return;
        };
        ui.heading("Build");
        let n = st.len();
        let mut step = st.step;
        ui.add(egui::Slider::new(&mut step, 0..=n).text("step"));
        ui.horizontal(|ui| {
            if ui.button("⏮").on_hover_text("Home").clicked() {
                step = 0;
            }
            if ui.button("◀").on_hover_text("←").clicked() {
                step = step.saturating_sub(1);
                self.playing = false;
            }
            let label = if self.playing { "⏸" } else { "▶" };
            if ui.button(label).on_hover_text("Space").clicked() {
                if step == n {
                    step = 0;
                }
                self.playing = !self.playing;
            }
            if ui.button("▶|").on_hover_text("→").clicked() {
                step = (step + 1).min(n);
                self.playing = false;
            }
            if ui.button("⏭").on_hover_text("End").clicked() {
                step = n;
            }
        });
        st.go(step);
        ui.horizontal(|ui| {
            ui.checkbox(&mut self.heat, "stress heat map");
            ui.checkbox(&mut self.ghosts, "ghost later bricks");
            ui.checkbox(&mut self.studs, "studs");
        });
        if let Some((i, p)) = st.current() {
            let kind = lib.kind(p.kind);
            let score = st.step_scores.get(i).copied().flatten();
            ui.label(format!(
                "step {}: {} at ({}, {}, {}){}",
                i + 1,
                kind.name,
                p.x,
                p.y,
                p.z,
                if p.ori == 1 { ", turned" } else { "" }
            ));
            if let Some(s) = score {
                ui.label(format!("weakest brick after it scores {s:.3}"));
            }
        } else {
            ui.label("nothing built yet");
        }
        if self.heat {
            let stress = st.stress(&lib, &self.analyzer);
            if let Some((b, s)) = stress.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)) {
                ui.label(format!("most loaded: brick of step {} at {s:.3}", b + 1));
            }
            heat_legend(ui);
        }
        ui.separator();
        ui.label("Bill of materials so far / inventory left");
        let bom = st.bill_of_materials(&lib);
        let left = st.inventory_left(&lib);
        egui::Grid::new("bom").num_columns(3).show(ui, |ui| {
            for (k, l) in left {
                let used = bom.iter().find(|e| e.0 == k).map_or(0, |e| e.1);
                let kind = lib.kind(k);
                ui.horizontal(|ui| {
                    legend_swatch(ui, kind.colour);
                    ui.label(&kind.name);
                });
                ui.label(format!("{used} used"));
                ui.label(format!("{l} left"));
                ui.end_row();
            }
        });
        ui.separator();
        ui.label("Why not here? (hover the view)");
        ui.horizontal(|ui| {
            egui::ComboBox::from_id_salt("probe")
                .selected_text(lib.kind(self.probe_kind).name.clone())
                .show_ui(ui, |ui| {
                    for k in 0..lib.len() {
                        ui.selectable_value(&mut self.probe_kind, k, lib.kind(k).name.clone());
                    }
                });
            ui.selectable_value(&mut self.probe_ori, 0, "along x");
            ui.selectable_value(&mut self.probe_ori, 1, "along y");
        });
        if let Some(w) = &self.why {
            ui.label(w);
        }
        ui.separator();
        ui.horizontal(|ui| {
            for (fmt, label, mime) in [
                ("ldraw", "LDraw .ldr", "text/plain"),
                ("csv", "BOM .csv", "text/csv"),
                ("bricklink", "BrickLink XML", "application/xml"),
            ] {
                if ui.button(label).clicked() {
                    let r = self
                        .session
                        .export(fmt)
                        .and_then(|(name, text)| web::download(&name, &text, mime));
                    if let Err(e) = r {
                        self.notice = Some(e);
                    }
                }
            }
        });
    }

    fn legend(&self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            for k in 0..self.session.library.len() {
                let kind = self.session.library.kind(k);
                legend_swatch(ui, kind.colour);
                ui.label(&kind.name);
            }
        });
    }

    fn scene_key(&self) -> SceneKey {
        let st = self.session.stepper.as_ref();
        SceneKey {
            mode: self.mode,
            voxels: self.session.design.voxels().len(),
            design_hash: hash_cells(self.session.design.voxels().iter()),
            step: st.map_or(0, |s| s.step),
            studs: self.studs,
            ghosts: self.ghosts,
            heat: self.heat,
            steps: st.map_or(0, |s| s.len()),
        }
    }

    fn rebuild_scene(&mut self) {
        let key = self.scene_key();
        if self.scene_key.as_ref() == Some(&key) && self.frame.is_some() {
            return;
        }
        let dims = self.session.design.dims();
        let mut boxes: Vec<BoxInstance> = Vec::new();
        scene::plate(dims, self.studs && dims.x * dims.y <= 64 * 64, &mut boxes);
        let lib = self.session.library.clone();
        match (self.mode, self.session.stepper.as_mut()) {
            (Mode::Build, Some(st)) => {
                let stress = if self.heat {
                    Some(st.stress(&lib, &self.analyzer).to_vec())
                } else {
                    None
                };
                let look = BuildLook {
                    step: st.step,
                    stress: stress.as_deref(),
                    ghosts: self.ghosts,
                    studs: self.studs,
                };
                scene::bricks(&st.steps, &lib, look, &mut boxes);
            }
            _ => scene::voxels(self.session.design.voxels(), &mut boxes),
        }
        let solid = scene::order(&mut boxes);
        self.generation += 1;
        self.frame = Some(Frame {
            boxes: Arc::new(boxes),
            solid,
            generation: self.generation,
            view_proj: self.camera.view_proj(1.0),
            overlay: Vec::new(),
        });
        self.scene_key = Some(key);
    }

    fn view_3d(&mut self, ui: &mut egui::Ui) {
        let (rect, response) =
            ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
        let aspect = rect.width() / rect.height().max(1.0);
        self.view_rect = Some(rect);
        // Camera: left drag orbits, right/middle drag pans, wheel/pinch zooms.
        if response.dragged_by(egui::PointerButton::Primary) {
            let d = response.drag_delta();
            self.camera.orbit(d.x * 0.008, d.y * 0.008);
        }
        if response.dragged_by(egui::PointerButton::Secondary)
            || response.dragged_by(egui::PointerButton::Middle)
        {
            let d = response.drag_delta();
            self.camera
                .pan(d.x / rect.height().max(1.0), d.y / rect.height().max(1.0));
        }
        if response.hovered() {
            let (scroll, zoom, multi) =
                ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta(), i.multi_touch()));
            if scroll != 0.0 {
                self.camera.zoom((-scroll * 0.002).exp());
            }
            if zoom != 1.0 {
                self.camera.zoom(1.0 / zoom);
            }
            if let Some(t) = multi {
                self.camera.pan(
                    t.translation_delta.x / rect.height(),
                    t.translation_delta.y / rect.height(),
                );
            }
        }
        // Picking.
        let voxels = match (self.mode, self.session.stepper.as_ref()) {
            (Mode::Build, Some(st)) => st.built_cells(&self.session.library),
            _ => self.session.design.voxels().clone(),
        };
        self.hover = response.hover_pos().and_then(|p| {
            let u = (p.x - rect.left()) / rect.width();
            let v = (p.y - rect.top()) / rect.height();
            pick(&self.camera.ray(u, v, aspect), &voxels)
        });
        if response.clicked() && self.mode == Mode::Sculpt {
            self.sculpt_click();
        }
        self.update_why();
        self.rebuild_scene();
        let mut overlay: Vec<BoxInstance> = Vec::new();
        if let Some(c) = self.hover_target() {
            overlay.push(BoxInstance {
                min: [c[0] as f32, c[1] as f32, c[2] as f32 * LAYER_HEIGHT],
                size: [1.0, 1.0, LAYER_HEIGHT],
                colour: [1.0, 1.0, 0.3, 0.45],
            });
        }
        if let Some(a) = self.box_corner {
            overlay.push(BoxInstance {
                min: [a[0] as f32, a[1] as f32, a[2] as f32 * LAYER_HEIGHT],
                size: [1.0, 1.0, LAYER_HEIGHT],
                colour: [0.3, 0.9, 1.0, 0.5],
            });
        }
        if let Some(frame) = self.frame.as_mut() {
            frame.view_proj = self.camera.view_proj(aspect);
            frame.overlay = overlay;
            ui.painter()
                .add(eframe::egui_wgpu::Callback::new_paint_callback(
                    rect,
                    frame.clone(),
                ));
        }
        self.gizmo(ui, rect, aspect);
    }

    /// The cell the hovered face designates for the current tool.
    fn hover_target(&self) -> Option<Cell> {
        let hit = self.hover?;
        let dims = self.session.design.dims();
        match (self.mode, self.tool) {
            (Mode::Sculpt, Tool::Add | Tool::BoxFill) => hit.add_cell(dims),
            (Mode::Sculpt, _) => match hit {
                Hit::Voxel { cell, .. } => Some(cell),
                Hit::Plate { .. } => None,
            },
            (Mode::Build, _) => hit.add_cell(dims),
        }
    }

    fn sculpt_click(&mut self) {
        let Some(c) = self.hover_target() else {
            return;
        };
        let changed = match self.tool {
            Tool::Add => self.session.design.add(c),
            Tool::Erase => self.session.design.erase(c),
            Tool::BoxFill | Tool::BoxErase => match self.box_corner.take() {
                None => {
                    self.box_corner = Some(c);
                    false
                }
                Some(a) => self
                    .session
                    .design
                    .fill_box(a, c, self.tool == Tool::BoxFill),
            },
        };
        if changed {
            self.edited();
        }
    }

    /// "Why not here?" for the hovered cell; recomputed only when the cell,
    /// the step or the probed brick changes (it replays the plan and may
    /// solve an LP, too much for every frame).
    fn update_why(&mut self) {
        let key = match (
            self.mode,
            self.session.stepper.as_ref(),
            self.hover_target(),
        ) {
            (Mode::Build, Some(st), Some(cell)) => {
                Some((st.step, cell, self.probe_kind, self.probe_ori))
            }
            _ => None,
        };
        if key == self.why_key {
            return;
        }
        self.why_key = key;
        self.why = None;
        let Some((_, cell, _, _)) = key else {
            return;
        };
        let lib = self.session.library.clone();
        let Some(st) = self.session.stepper.as_ref() else {
            return;
        };
        let w = st.why_not(&lib, &self.analyzer, cell, self.probe_kind, self.probe_ori);
        let name = &lib.kind(self.probe_kind).name;
        self.why = Some(match w.rejection {
            None => format!(
                "{name} at {cell:?}: every constraint of {} accepts it",
                st.mask.name()
            ),
            Some((letter, why)) => format!("{name} at {cell:?}: {letter} — {why}"),
        });
    }

    fn gizmo(&self, ui: &egui::Ui, rect: egui::Rect, aspect: f32) {
        let vp = self.camera.view_proj(aspect);
        let o = self.camera.target;
        let origin = project(&vp, o);
        let centre = rect.left_bottom() + egui::vec2(40.0, -40.0);
        let painter = ui.painter_at(rect);
        for (axis, colour, label) in [
            ([1.0, 0.0, 0.0], egui::Color32::from_rgb(230, 80, 80), "x"),
            ([0.0, 1.0, 0.0], egui::Color32::from_rgb(80, 200, 80), "y"),
            ([0.0, 0.0, 1.0], egui::Color32::from_rgb(90, 140, 240), "z"),
        ] {
            let tip = project(&vp, [o[0] + axis[0], o[1] + axis[1], o[2] + axis[2]]);
            let mut d = egui::vec2(tip[0] - origin[0], -(tip[1] - origin[1]));
            if d.length() > 1e-6 {
                d = d.normalized() * 28.0;
            }
            painter.line_segment([centre, centre + d], egui::Stroke::new(2.0, colour));
            painter.text(
                centre + d * 1.2,
                egui::Align2::CENTER_CENTER,
                label,
                egui::FontId::proportional(12.0),
                colour,
            );
        }
    }

    fn layer_view(&mut self, ui: &mut egui::Ui) {
        let d = self.session.design.dims();
        let z = self.layer.min(d.z.saturating_sub(1));
        let avail = ui.available_size();
        let cell = (avail.x / d.x as f32)
            .min(avail.y / d.y as f32)
            .clamp(4.0, 48.0);
        let (rect, response) = ui.allocate_exact_size(
            egui::vec2(cell * d.x as f32, cell * d.y as f32),
            egui::Sense::click_and_drag(),
        );
        let painter = ui.painter_at(rect);
        let at = |x: u32, y: u32| {
            egui::Rect::from_min_size(
                rect.min + egui::vec2(x as f32 * cell, (d.y - 1 - y) as f32 * cell),
                egui::vec2(cell, cell),
            )
        };
        for y in 0..d.y {
            for x in 0..d.x {
                let r = at(x, y).shrink(1.0);
                if self.session.design.voxels().contains([x, y, z]) {
                    painter.rect_filled(r, 2.0, egui::Color32::from_rgb(158, 173, 199));
                } else if z > 0 && self.session.design.voxels().contains([x, y, z - 1]) {
                    painter.rect_filled(r, 2.0, egui::Color32::from_gray(60));
                } else {
                    painter.rect_stroke(
                        r,
                        2.0,
                        egui::Stroke::new(1.0, egui::Color32::from_gray(70)),
                        egui::StrokeKind::Inside,
                    );
                }
            }
        }
        // Paint with the primary button, erase with the secondary.
        let erase = self.tool == Tool::Erase || self.tool == Tool::BoxErase;
        let pointer = response.interact_pointer_pos();
        if let Some(p) = pointer {
            let down_primary = ui.input(|i| i.pointer.primary_down());
            let fill = down_primary != erase;
            let x = ((p.x - rect.left()) / cell).floor();
            let y = d.y as f32 - 1.0 - ((p.y - rect.top()) / cell).floor();
            if x >= 0.0
                && y >= 0.0
                && (x as u32) < d.x
                && (y as u32) < d.y
                && self
                    .session
                    .design
                    .paint_layer(z, &[(x as u32, y as u32)], fill)
            {
                self.edited();
            }
        }
        ui.weak(format!(
            "layer {z}: drag to paint ({}), the right button does the opposite; the layer below is shaded",
            if erase { "erase" } else { "fill" }
        ));
    }

    fn tick(&mut self, ctx: &egui::Context) {
        let now = web::now_ms();
        if self.playing {
            if now - self.last_tick > 400.0 {
                self.last_tick = now;
                if let Some(st) = self.session.stepper.as_mut() {
                    if !st.forward() {
                        self.playing = false;
                    }
                }
            }
            ctx.request_repaint_after(std::time::Duration::from_millis(50));
        }
        if let Some(b) = self.bench.as_mut() {
            if b.frames == 0 {
                b.start = now;
            } else {
                // The previous frame's update, from its start to this one's.
                b.cpu += self.last_update_ms;
            }
            b.frames += 1;
            if b.frames == 121 {
                self.frame_ms = (now - b.start) / 120.0;
                let cpu_ms = b.cpu / 120.0;
                let (voxels, frame_ms) = (b.voxels, self.frame_ms);
                self.bench = None;
                self.report(
                    serde_json::json!({ "bench_voxels": voxels, "frame_ms": frame_ms, "update_ms": cpu_ms }),
                    Some(&format!("brickplan: {voxels} voxels at {frame_ms:.2} ms/frame")),
                );
            } else {
                // Keep the camera turning so every frame redraws the scene.
                self.camera.orbit(0.01, 0.0);
                ctx.request_repaint();
            }
        }
    }
}

fn hash_cells(cells: impl Iterator<Item = Cell>) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for c in cells {
        for v in c {
            h = (h ^ u64::from(v)).wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

/// The reward curve: mean return over environment steps, with the first
/// update after which deployment built the shape marked.
fn curve_plot(ui: &mut egui::Ui, curve: &Curve) {
    let w = ui.available_width().max(120.0);
    let (rect, _) = ui.allocate_exact_size(egui::vec2(w, 110.0), egui::Sense::hover());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 2.0, egui::Color32::from_gray(24));
    let inner = rect.shrink2(egui::vec2(6.0, 14.0));
    let pts: Vec<egui::Pos2> = curve
        .screen(inner.width(), inner.height())
        .into_iter()
        .map(|[x, y]| inner.min + egui::vec2(x, y))
        .collect();
    let green = egui::Color32::from_rgb(120, 200, 120);
    if pts.len() > 1 {
        painter.add(egui::Shape::line(
            pts.clone(),
            egui::Stroke::new(1.5, green),
        ));
    } else if let Some(p) = pts.first() {
        painter.circle_filled(*p, 2.5, green);
    }
    if let Some(i) = curve.first_deploy() {
        let x = pts[i].x;
        painter.line_segment(
            [egui::pos2(x, inner.top()), egui::pos2(x, inner.bottom())],
            egui::Stroke::new(1.0, egui::Color32::from_rgb(240, 200, 60)),
        );
    }
    let ([_, x1], [y0, y1]) = curve.ranges();
    let font = egui::FontId::proportional(10.0);
    let grey = egui::Color32::from_gray(170);
    painter.text(
        rect.left_top() + egui::vec2(4.0, 1.0),
        egui::Align2::LEFT_TOP,
        format!("return {y1:.2}"),
        font.clone(),
        grey,
    );
    painter.text(
        rect.left_bottom() + egui::vec2(4.0, -1.0),
        egui::Align2::LEFT_BOTTOM,
        format!("{y0:.2}"),
        font.clone(),
        grey,
    );
    painter.text(
        rect.right_bottom() + egui::vec2(-4.0, -1.0),
        egui::Align2::RIGHT_BOTTOM,
        format!("{x1:.0} steps"),
        font,
        grey,
    );
}

fn legend_swatch(ui: &mut egui::Ui, c: [u8; 3]) {
    let (r, _) = ui.allocate_exact_size(egui::vec2(12.0, 12.0), egui::Sense::hover());
    ui.painter()
        .rect_filled(r, 2.0, egui::Color32::from_rgb(c[0], c[1], c[2]));
}

fn heat_legend(ui: &mut egui::Ui) {
    ui.horizontal(|ui| {
        ui.label("0");
        for i in 0..=10 {
            let c = scene::heat(i as f64 / 10.0);
            let (r, _) = ui.allocate_exact_size(egui::vec2(10.0, 10.0), egui::Sense::hover());
            ui.painter().rect_filled(
                r,
                0.0,
                egui::Color32::from_rgb(
                    (c[0] * 255.0) as u8,
                    (c[1] * 255.0) as u8,
                    (c[2] * 255.0) as u8,
                ),
            );
        }
        ui.label("1 (knob capacity)");
    });
}

impl eframe::App for App {
    fn update(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
        let began = web::now_ms();
        self.handle_events();
        self.shortcuts(ctx);
        if let Some(at) = self.auto_plan.take() {
            self.start_plan(at);
        }
        if let Some(steps) = self.auto_train.take() {
            self.train_steps = steps.clamp(256, 2_000_000);
            self.start_training();
        }
        self.tick(ctx);
        egui::TopBottomPanel::top("top").show(ctx, |ui| self.top_bar(ui));
        egui::TopBottomPanel::bottom("legend").show(ctx, |ui| {
            self.legend(ui);
            if let Some(n) = &self.notice {
                ui.label(n);
            }
        });
        egui::SidePanel::left("sculpt")
            .resizable(true)
            .show(ctx, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.sculpt_panel(ui));
            });
        egui::SidePanel::right("plan")
            .resizable(true)
            .min_width(260.0)
            .show(ctx, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    self.plan_panel(ui);
                    self.train_section(ui);
                    ui.separator();
                    self.build_panel(ui);
                });
            });
        egui::CentralPanel::default()
            .frame(egui::Frame::NONE.fill(egui::Color32::from_rgb(32, 34, 40)))
            .show(ctx, |ui| {
                if self.layer_mode && self.mode == Mode::Sculpt {
                    self.layer_view(ui);
                } else {
                    self.view_3d(ui);
                }
            });
        let end = web::now_ms();
        self.last_update_ms = end - began;
        if self.first_frame_ms == 0.0 {
            self.first_frame_ms = end;
            self.report(serde_json::json!({}), Some("brickplan: ready"));
        }
        self.report_changes();
    }
}
