//! The plan panel: mask, inventory and where to plan (page or server).

use super::build_panel::legend_swatch;
use super::*;

impl App {
    pub(super) fn plan_panel(&mut self, ui: &mut egui::Ui) {
        ui.heading("Plan");
        let shown = self.session.mask.describe();
        egui::ComboBox::from_label("mask")
            .selected_text(self.session.mask.name())
            .show_ui(ui, |ui| {
                for m in Mask::PRESETS {
                    ui.selectable_value(&mut self.session.mask, m, m.name())
                        .on_hover_text(m.describe());
                }
            })
            .response
            .on_hover_text(shown);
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
                ui.colored_label(egui::Color32::from_rgb(230, 90, 80), format!("✖ {why}"));
            }
        }
    }
}
