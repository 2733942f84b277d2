//! Training a policy on the server from the page: the form, the job's
//! status and reward curve, and planning with the stored policy.

use super::*;

impl App {
    /// A training job's end: the stored policy (and, with `?plan=policy`,
    /// a plan with it), or why there is none.
    pub(super) fn trained(&mut self, answer: &str) {
        self.train.job = None;
        let (status, curve) = training::read_end(answer);
        if !curve.points.is_empty() {
            self.train.curve = curve;
        }
        if let TrainStatus::Done {
            policy_id, builds, ..
        } = status
        {
            self.report(
                serde_json::json!({ "trained": true, "policy_id": policy_id,
                                    "builds": builds, "curve_points": self.train.curve.points.len() }),
                Some("brickplan: trained"),
            );
            if std::mem::take(&mut self.hooks.auto_policy_plan) {
                self.plan_with_policy(policy_id);
            }
        } else if let TrainStatus::Failed(why) = &status {
            self.report(
                serde_json::json!({ "trained": false, "error": why }),
                Some("brickplan: not trained"),
            );
        }
        self.train.status = status;
    }

    pub(super) fn start_training(&mut self) {
        if let Some(t) = self.train.job.take() {
            t.cancel();
        }
        let mask = (!self.train.vanilla).then_some(self.session.mask);
        let req = self.session.shape_json().and_then(|shape| {
            training::train_request(
                &shape,
                mask,
                self.train.steps,
                training::NETWORKS[self.train.network],
            )
        });
        match req {
            Ok(r) => {
                self.train.curve = Curve::default();
                self.train.status = TrainStatus::Running;
                self.train.job = Some(ServerJob::train(r, &self.inbox));
            }
            Err(e) => self.notice = Some(e),
        }
    }

    /// Training a policy on the server, with its reward curve.
    pub(super) fn train_section(&mut self, ui: &mut egui::Ui) {
        let mut plan_policy = None;
        egui::CollapsingHeader::new("Train a policy (server)").show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.label("steps");
                ui.add(
                    egui::DragValue::new(&mut self.train.steps)
                        .range(1..=brickplan_shared::limits::TRAIN_STEPS_MAX)
                        .speed(256),
                );
                egui::ComboBox::from_id_salt("network")
                    .selected_text(training::NETWORKS[self.train.network])
                    .show_ui(ui, |ui| {
                        for (i, n) in training::NETWORKS.iter().enumerate() {
                            ui.selectable_value(&mut self.train.network, i, *n);
                        }
                    });
            });
            ui.checkbox(&mut self.train.vanilla, "vanilla RL (no mask, penalties)")
                .on_hover_text("otherwise PPO with the mask chosen above");
            let running = self.train.job.is_some();
            ui.horizontal(|ui| {
                if ui
                    .add_enabled(!running, egui::Button::new("▶ Train"))
                    .on_hover_text("PPO on the server; stops once the policy builds the shape")
                    .clicked()
                {
                    self.start_training();
                }
                if running && ui.button("Cancel").clicked() {
                    if let Some(t) = self.train.job.take() {
                        t.cancel();
                    }
                    self.train.status = TrainStatus::Failed("cancelled".into());
                }
            });
            match &self.train.status {
                TrainStatus::Idle => {}
                TrainStatus::Running => {
                    ui.label(format!(
                        "training: {} updates",
                        self.train.curve.points.len()
                    ));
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
                        .on_hover_text("the server follows the policy's most likely valid action, then samples it")
                        .clicked()
                    {
                        plan_policy = Some(id);
                    }
                }
                TrainStatus::Failed(why) => {
                    ui.colored_label(egui::Color32::from_rgb(230, 90, 80), format!("✖ {why}"));
                }
            }
            if !self.train.curve.points.is_empty() {
                curve_plot(ui, &self.train.curve);
            }
        });
        if let Some(id) = plan_policy {
            self.plan_with_policy(id);
        }
    }

    /// Plans the design on the server with the stored policy `policy_id`.
    pub(super) fn plan_with_policy(&mut self, policy_id: i64) {
        self.cancel_plan();
        let req = self
            .session
            .start_planning(Planner::Server)
            .and_then(|r| training::with_policy(&r, policy_id));
        match req {
            Ok(r) => {
                self.running = Some(Running::Server(ServerPlan::start(r, &self.inbox)));
                self.hooks.plan_started_ms = web::now_ms();
            }
            Err(e) => self.session.finish_planning(&web::fail_body("no plan", e)),
        }
    }
}

/// The reward curve: mean return over environment steps, with the first
/// update after which deployment built the shape marked.
pub(super) fn curve_plot(ui: &mut egui::Ui, curve: &Curve) {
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
