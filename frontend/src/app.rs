//! The egui app: pick a shape, plan it in the page, step through the build.

use eframe::egui;

use crate::session::{CellView, Session};

/// The app: a session plus what is selected in the view.
#[derive(Default)]
pub struct App {
    session: Session,
    step: usize,
    layer: u32,
}

impl eframe::App for App {
    fn update(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
        egui::SidePanel::left("controls").show(ctx, |ui| self.controls(ui));
        egui::CentralPanel::default().show(ctx, |ui| self.layer_view(ui));
    }
}

impl App {
    fn controls(&mut self, ui: &mut egui::Ui) {
        ui.heading("brickplan");
        let mut chosen = self.session.current;
        egui::ComboBox::from_label("shape")
            .selected_text(self.session.shape().name.clone())
            .show_ui(ui, |ui| {
                for (i, s) in self.session.shapes.iter().enumerate() {
                    ui.selectable_value(&mut chosen, i, s.name.clone());
                }
            });
        if chosen != self.session.current {
            self.session.select(chosen);
            self.step = 0;
            self.layer = 0;
        }
        egui::ComboBox::from_label("mask")
            .selected_text(self.session.mask.name())
            .show_ui(ui, |ui| {
                for m in brickplan_shared::mask::Mask::ALL {
                    ui.selectable_value(&mut self.session.mask, m, m.name());
                }
            });
        if ui.button("Plan").clicked() {
            self.session.plan();
            self.step = self.session.plan.as_ref().map_or(0, Vec::len);
        }
        if let Some(e) = &self.session.error {
            ui.colored_label(egui::Color32::RED, e);
        }
        let steps = self.session.plan.as_ref().map_or(0, Vec::len);
        ui.add(egui::Slider::new(&mut self.step, 0..=steps).text("step"));
        let top = self.session.shape().dims().z.saturating_sub(1);
        ui.add(egui::Slider::new(&mut self.layer, 0..=top).text("layer"));
        if let Some(Some(score)) = self
            .step
            .checked_sub(1)
            .and_then(|i| self.session.scores.get(i))
        {
            ui.label(format!("weakest brick scores {score:.3}"));
        }
    }

    fn layer_view(&mut self, ui: &mut egui::Ui) {
        let grid = self.session.layer(self.layer, self.step);
        let rows = grid.len().max(1) as f32;
        let cols = grid.first().map_or(1, Vec::len).max(1) as f32;
        let avail = ui.available_size();
        let cell = (avail.x / cols).min(avail.y / rows).clamp(4.0, 48.0);
        let (rect, _) =
            ui.allocate_exact_size(egui::vec2(cell * cols, cell * rows), egui::Sense::hover());
        let painter = ui.painter_at(rect);
        for (y, row) in grid.iter().enumerate() {
            for (x, c) in row.iter().enumerate() {
                let min = rect.min + egui::vec2(x as f32 * cell, (rows - 1.0 - y as f32) * cell);
                let r = egui::Rect::from_min_size(min, egui::vec2(cell, cell)).shrink(1.0);
                match c {
                    Some(CellView::Todo) => {
                        painter.rect_stroke(
                            r,
                            2.0,
                            egui::Stroke::new(1.0, egui::Color32::GRAY),
                            egui::StrokeKind::Inside,
                        );
                    }
                    Some(CellView::Brick { colour, .. }) => {
                        painter.rect_filled(
                            r,
                            2.0,
                            egui::Color32::from_rgb(colour[0], colour[1], colour[2]),
                        );
                    }
                    None => {}
                }
            }
        }
    }
}
