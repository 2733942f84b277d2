//! The 3D view: the scene's boxes (rebuilt when what they show changes),
//! orbit, pan and zoom, the hover probe, the axis gizmo and playback.

use super::*;

impl App {
    pub(super) fn scene_key(&self) -> SceneKey {
        SceneKey::new(
            &self.session.design,
            self.session.stepper.as_ref(),
            self.mode == Mode::Build,
            [
                self.view.studs,
                self.view.ghosts,
                self.view.heat,
                self.view.lego,
            ],
            self.view.instructions,
        )
    }

    pub(super) fn rebuild_scene(&mut self) {
        let key = self.scene_key();
        if self.scene.key.as_ref() == Some(&key) && self.scene.frame.is_some() {
            return;
        }
        let dims = self.session.design.dims();
        let mut boxes: Vec<BoxInstance> = Vec::new();
        scene::plate(
            dims,
            self.view.studs && dims.x * dims.y <= 64 * 64,
            self.view.heat && self.mode == Mode::Build,
            &mut boxes,
        );
        let lib = self.session.library.clone();
        match (self.mode, self.session.stepper.as_mut()) {
            (Mode::Build, Some(st)) => {
                let stress = if self.view.heat {
                    Some(st.stress(&lib, &self.analyzer).to_vec())
                } else {
                    None
                };
                let colours = st.colours(&lib);
                let look = BuildLook {
                    step: st.step,
                    current: st.highlighted(self.view.instructions),
                    stress: stress.as_deref(),
                    ghosts: self.view.ghosts,
                    studs: self.view.studs,
                    lego: self.view.lego.then_some(colours.as_slice()),
                };
                scene::bricks(&st.steps, &lib, look, &mut boxes);
            }
            _ => scene::voxels(
                self.session.design.voxels(),
                self.session.design.paint(),
                &mut boxes,
            ),
        }
        let solid = scene::order(&mut boxes);
        self.scene.generation += 1;
        self.scene.frame = Some(Frame {
            boxes: Arc::new(boxes),
            solid,
            generation: self.scene.generation,
            view_proj: self.camera.view_proj(1.0),
            overlay: Vec::new(),
        });
        self.scene.key = Some(key);
    }

    pub(super) fn view_3d(&mut self, ui: &mut egui::Ui) {
        let (rect, response) =
            ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
        let aspect = rect.width() / rect.height().max(1.0);
        self.hooks.view_rect = Some(rect);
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
        self.probe.hover = response.hover_pos().and_then(|p| {
            let u = (p.x - rect.left()) / rect.width();
            let v = (p.y - rect.top()) / rect.height();
            pick(&self.camera.ray(u, v, aspect), &voxels)
        });
        if response.clicked() && self.mode == Mode::Sculpt {
            self.sculpt_click();
        }
        // Build: a click on a built brick shows the build up to its step,
        // or paints it.
        if response.clicked() && self.mode == Mode::Build {
            let lib = self.session.library.clone();
            let hit = match (self.probe.hover, self.session.stepper.as_ref()) {
                (Some(Hit::Voxel { cell, .. }), Some(st)) => st.brick_at(&lib, cell),
                _ => None,
            };
            if let Some(i) = hit {
                if self.sculpt.paint_bricks {
                    if self.session.colour_brick(i, self.sculpt.brush) {
                        self.painted();
                    }
                } else if let Some(st) = self.session.stepper.as_mut() {
                    st.go(i + 1);
                    self.playing = false;
                }
            }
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
        if let Some(c) = self.session.blocked_cell() {
            // The voxel a failed plan names.
            overlay.push(BoxInstance {
                min: [c[0] as f32, c[1] as f32, c[2] as f32 * LAYER_HEIGHT],
                size: [1.0, 1.0, LAYER_HEIGHT],
                colour: [1.0, 0.15, 0.1, 0.6],
            });
        }
        if let Some(a) = self.sculpt.box_corner {
            overlay.push(BoxInstance {
                min: [a[0] as f32, a[1] as f32, a[2] as f32 * LAYER_HEIGHT],
                size: [1.0, 1.0, LAYER_HEIGHT],
                colour: [0.3, 0.9, 1.0, 0.5],
            });
        }
        if let Some(frame) = self.scene.frame.as_mut() {
            frame.view_proj = self.camera.view_proj(aspect);
            frame.overlay = overlay;
            ui.painter()
                .add(eframe::egui_wgpu::Callback::new_paint_callback(
                    rect,
                    frame.clone(),
                ));
        }
        self.outline(ui, rect, aspect);
        self.gizmo(ui, rect, aspect);
        // The cell under the pointer.
        if let Some(c) = self.hover_target() {
            ui.painter_at(rect).text(
                rect.right_bottom() + egui::vec2(-10.0, -10.0),
                egui::Align2::RIGHT_BOTTOM,
                format!("x {}  y {}  z {}", c[0], c[1], c[2]),
                egui::FontId::monospace(13.0),
                egui::Color32::from_gray(30),
            );
        }
    }

    /// Outlines the current brick(s) (white) and, with the heat map, the
    /// most loaded brick (red), over everything; keeps the current brick in
    /// view when asked.
    fn outline(&mut self, ui: &egui::Ui, rect: egui::Rect, aspect: f32) {
        let lib = self.session.library.clone();
        let vp = self.camera.view_proj(aspect);
        let to_screen = move |p: [f32; 3]| {
            let q = project(&vp, p);
            egui::pos2(
                rect.left() + (q[0] + 1.0) / 2.0 * rect.width(),
                rect.top() + (1.0 - q[1]) / 2.0 * rect.height(),
            )
        };
        let painter = ui.painter_at(rect);
        let (Mode::Build, Some(st)) = (self.mode, self.session.stepper.as_mut()) else {
            // Sculpting: the workspace's bounds.
            let faint =
                egui::Stroke::new(1.0, egui::Color32::from_rgba_unmultiplied(60, 70, 90, 120));
            for (a, b) in scene::workspace_edges(self.session.design.dims()) {
                painter.line_segment([to_screen(a), to_screen(b)], faint);
            }
            return;
        };
        let n = st.highlighted(self.view.instructions);
        let current = st.steps[st.step - n..st.step].to_vec();
        if self.view.keep_in_view && self.view.followed != Some(st.step) {
            self.view.followed = Some(st.step);
            if let Some(p) = current.last() {
                self.camera.target = scene::centre(p, &lib);
            }
        }
        let mut outlined = vec![(current, egui::Color32::WHITE)];
        // An imported model's failing bricks, as far as they are built.
        if let Some(m) = &self.session.model {
            let failing: Vec<_> = m
                .failing()
                .into_iter()
                .filter(|&b| b < st.step)
                .map(|b| st.steps[b])
                .collect();
            if !failing.is_empty() {
                outlined.push((failing, build_panel::FAULT));
            }
        }
        if self.view.heat {
            let stress = st.stress(&lib, &self.analyzer);
            if let Some((b, _)) = stress.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)) {
                outlined.push((vec![st.steps[b]], egui::Color32::from_rgb(220, 30, 30)));
            }
        }
        for (bricks, colour) in outlined {
            for (a, b) in scene::outline_edges(&bricks, &lib) {
                painter.line_segment([to_screen(a), to_screen(b)], egui::Stroke::new(2.0, colour));
            }
        }
    }

    /// "Why not here?" for the hovered cell; recomputed only when the cell,
    /// the step or the probed brick changes (it replays the plan and may
    /// solve an LP, too much for every frame).
    pub(super) fn update_why(&mut self) {
        let key = match (
            self.mode,
            self.session.stepper.as_ref(),
            self.hover_target(),
        ) {
            (Mode::Build, Some(st), Some(cell)) => {
                Some((st.step, cell, self.probe.kind, self.probe.ori))
            }
            _ => None,
        };
        if key == self.probe.why_key {
            return;
        }
        self.probe.why_key = key;
        self.probe.why = None;
        let Some((_, cell, _, _)) = key else {
            return;
        };
        let lib = self.session.library.clone();
        let Some(st) = self.session.stepper.as_ref() else {
            return;
        };
        let w = st.why_not(&lib, &self.analyzer, cell, self.probe.kind, self.probe.ori);
        let name = &lib.kind(self.probe.kind).name;
        self.probe.why = Some(match w.rejection {
            None => format!(
                "{name} at {cell:?}: every constraint of {} accepts it",
                st.mask.name()
            ),
            Some((letter, why)) => format!("{name} at {cell:?}: {letter} — {why}"),
        });
    }

    pub(super) fn gizmo(&self, ui: &egui::Ui, rect: egui::Rect, aspect: f32) {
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

    pub(super) fn tick(&mut self, ctx: &egui::Context) {
        let now = web::now_ms();
        if self.playing {
            if now - self.last_tick > 1000.0 / f64::from(self.view.play_speed.max(0.1)) {
                self.last_tick = now;
                if let Some(st) = self.session.stepper.as_mut() {
                    if !st.forward() {
                        self.playing = false;
                    }
                }
            }
            ctx.request_repaint_after(std::time::Duration::from_millis(50));
        }
        if let Some(b) = self.hooks.bench.as_mut() {
            if b.frames == 0 {
                b.start = now;
            } else {
                // The previous frame's update, from its start to this one's.
                b.cpu += self.hooks.last_update_ms;
            }
            b.frames += 1;
            if b.frames == 121 {
                self.hooks.frame_ms = (now - b.start) / 120.0;
                let cpu_ms = b.cpu / 120.0;
                let (voxels, frame_ms) = (b.voxels, self.hooks.frame_ms);
                self.hooks.bench = None;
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
