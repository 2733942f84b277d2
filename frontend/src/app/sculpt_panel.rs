//! The sculpt panel (tools, layers, the design's size) and the one-layer
//! view; what a click on the 3D view does to the design.

use super::*;

impl App {
    pub(super) fn sculpt_panel(&mut self, ui: &mut egui::Ui) {
        ui.heading("Sculpt");
        ui.horizontal_wrapped(|ui| {
            for (t, label, tip) in [
                (Tool::Add, "Add", "click a face to add a voxel beside it"),
                (Tool::Erase, "Erase", "click a voxel to erase it"),
                (Tool::BoxFill, "Box fill", "click two corners"),
                (Tool::BoxErase, "Box erase", "click two corners"),
                (
                    Tool::Paint,
                    "Paint",
                    "click a voxel to paint it the chosen LEGO colour (kept in the design, the plan and every export)",
                ),
            ] {
                let button = ui
                    .selectable_label(self.sculpt.tool == t, label)
                    .on_hover_text(tip);
                self.mark(format!("tool:{label}"), &button);
                if button.clicked() {
                    self.sculpt.tool = t;
                    self.sculpt.box_corner = None;
                }
            }
        });
        if let Some(c) = self.sculpt.box_corner {
            ui.label(format!("first corner {c:?}: click the second"));
        }
        if self.sculpt.tool == Tool::Paint {
            self.palette(ui);
        }
        ui.horizontal(|ui| {
            ui.checkbox(&mut self.session.design.mirror.x, "mirror X");
            ui.checkbox(&mut self.session.design.mirror.y, "mirror Y");
        });
        let top = self.session.design.dims().z.saturating_sub(1);
        ui.checkbox(
            &mut self.view.layer_mode,
            "layer slice (paint one layer in 2D)",
        );
        ui.add(egui::Slider::new(&mut self.view.layer, 0..=top).text("layer z"));
        ui.separator();
        ui.label("Workspace (studs × studs × layers)");
        ui.horizontal(|ui| {
            for v in &mut self.sculpt.size {
                ui.add(egui::DragValue::new(v).range(1..=crate::sculpt::MAX_WORKSPACE));
            }
            if ui.button("Apply").clicked() {
                if let Ok(d) = Dims::new(
                    self.sculpt.size[0],
                    self.sculpt.size[1],
                    self.sculpt.size[2],
                ) {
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

    /// The LEGO colours to paint with: a swatch per catalogue colour and
    /// one that wipes paint off.
    pub(super) fn palette(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            ui.spacing_mut().item_spacing = egui::vec2(2.0, 2.0);
            let none = ui
                .selectable_label(self.sculpt.brush.is_none(), "none")
                .on_hover_text("wipe paint off: the brick takes its kind's colour");
            if none.clicked() {
                self.sculpt.brush = None;
            }
            for c in &brickplan_shared::colour::CATALOGUE {
                let chosen = self.sculpt.brush == Some(c.ldraw);
                let (rect, r) =
                    ui.allocate_exact_size(egui::vec2(16.0, 16.0), egui::Sense::click());
                let [red, g, b] = c.rgb;
                ui.painter()
                    .rect_filled(rect, 2.0, egui::Color32::from_rgb(red, g, b));
                let edge = if chosen {
                    egui::Stroke::new(2.5, egui::Color32::from_rgb(30, 90, 200))
                } else {
                    egui::Stroke::new(1.0, egui::Color32::from_gray(90))
                };
                ui.painter()
                    .rect_stroke(rect, 2.0, edge, egui::StrokeKind::Outside);
                self.mark(format!("swatch:{}", c.ldraw), &r);
                if r.on_hover_text(format!(
                    "{} (LDraw {}, BrickLink {})",
                    c.name, c.ldraw, c.bricklink
                ))
                .clicked()
                {
                    self.sculpt.brush = Some(c.ldraw);
                }
            }
        });
        let name = self
            .sculpt
            .brush
            .and_then(brickplan_shared::colour::by_ldraw)
            .map_or("none (kind colours)", |c| c.name);
        ui.label(format!("brush: {name}"));
    }

    pub(super) fn layer_view(&mut self, ui: &mut egui::Ui) {
        let d = self.session.design.dims();
        let z = self.view.layer.min(d.z.saturating_sub(1));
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
        let stroke = self.sculpt.stroke.as_ref().filter(|s| s.z == z);
        for y in 0..d.y {
            for x in 0..d.x {
                let r = at(x, y).shrink(1.0);
                // A cell the stroke has crossed shows as it will be.
                let painting = self.sculpt.tool == Tool::Paint;
                let voxel = self.session.design.voxels().contains([x, y, z]);
                let filled = match stroke {
                    Some(s) if s.crossed(x, y) && !painting => s.fill,
                    _ => voxel,
                };
                // Its colour: as the stroke will paint it, or as painted.
                let code = match stroke {
                    Some(s) if s.crossed(x, y) && painting => {
                        if s.fill {
                            self.sculpt.brush
                        } else {
                            None
                        }
                    }
                    _ => self.session.design.paint().get([x, y, z]),
                };
                if filled {
                    let fill = code
                        .and_then(brickplan_shared::colour::by_ldraw)
                        .map_or(egui::Color32::from_rgb(158, 173, 199), |c| {
                            egui::Color32::from_rgb(c.rgb[0], c.rgb[1], c.rgb[2])
                        });
                    painter.rect_filled(r, 2.0, fill);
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
        // A stroke: paint with the primary button, erase with the secondary
        // (the other way round with an erasing tool), decided when the
        // button goes down; one edit when it comes up.
        let erase = self.sculpt.tool == Tool::Erase || self.sculpt.tool == Tool::BoxErase;
        let cell_at = |p: egui::Pos2| {
            let x = ((p.x - rect.left()) / cell).floor();
            let y = d.y as f32 - 1.0 - ((p.y - rect.top()) / cell).floor();
            (x >= 0.0 && y >= 0.0 && (x as u32) < d.x && (y as u32) < d.y)
                .then_some((x as u32, y as u32))
        };
        if self.sculpt.stroke.is_none() && response.is_pointer_button_down_on() {
            let secondary = ui.input(|i| i.pointer.secondary_down());
            self.sculpt.stroke = Some(crate::sculpt::Stroke::begin(z, secondary == erase));
        } else if self.sculpt.stroke.is_none()
            && (response.clicked() || response.secondary_clicked())
        {
            // Pressed and released within one frame: a click is a stroke too.
            let secondary = response.secondary_clicked();
            self.sculpt.stroke = Some(crate::sculpt::Stroke::begin(z, secondary == erase));
        }
        let released = response.clicked()
            || response.secondary_clicked()
            || response.drag_stopped()
            || (self.sculpt.stroke.is_some() && !ui.input(|i| i.pointer.any_down()));
        if let Some(s) = self.sculpt.stroke.as_mut() {
            if let Some((x, y)) = response.interact_pointer_pos().and_then(cell_at) {
                s.cross(x, y);
            }
        }
        if let Some((x, y)) = response.hover_pos().and_then(cell_at) {
            ui.label(format!("x {x}  y {y}  z {z}"));
        }
        if released {
            if let Some(s) = self.sculpt.stroke.take() {
                if self.sculpt.tool == Tool::Paint {
                    let cells = s.cells.iter().map(|&(x, y)| [x, y, s.z]).collect();
                    let code = if s.fill { self.sculpt.brush } else { None };
                    if self.session.colour(cells, code) {
                        self.painted();
                    }
                } else if self.session.design.apply_stroke(&s) {
                    self.edited();
                }
            }
        }
        let what = match (self.sculpt.tool, erase) {
            (Tool::Paint, _) => "paint the brush's colour; the right button wipes it",
            (_, true) => "erase; the right button fills",
            _ => "fill; the right button erases",
        };
        ui.weak(format!(
            "layer {z}: drag to {what}; the layer below is shaded"
        ));
    }

    pub(super) fn sculpt_click(&mut self) {
        let Some(c) = self.hover_target() else {
            return;
        };
        let changed = match self.sculpt.tool {
            Tool::Add => self.session.design.add(c),
            Tool::Erase => self.session.design.erase(c),
            Tool::Paint => {
                if self.session.colour(vec![c], self.sculpt.brush) {
                    self.painted();
                }
                false
            }
            Tool::BoxFill | Tool::BoxErase => match self.sculpt.box_corner.take() {
                None => {
                    self.sculpt.box_corner = Some(c);
                    false
                }
                Some(a) => self
                    .session
                    .design
                    .fill_box(a, c, self.sculpt.tool == Tool::BoxFill),
            },
        };
        if changed {
            self.edited();
        }
    }

    /// The cell the hovered face designates for the current tool.
    pub(super) fn hover_target(&self) -> Option<Cell> {
        let hit = self.probe.hover?;
        let dims = self.session.design.dims();
        match (self.mode, self.sculpt.tool) {
            (Mode::Sculpt, Tool::Add | Tool::BoxFill) => hit.add_cell(dims),
            (Mode::Sculpt, _) => match hit {
                Hit::Voxel { cell, .. } => Some(cell),
                Hit::Plate { .. } => None,
            },
            (Mode::Build, _) => hit.add_cell(dims),
        }
    }
}
