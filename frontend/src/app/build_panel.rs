//! The build panel: step through the plan, play it, probe a placement and
//! why the mask rejects it; the legend.

use super::*;

impl App {
    pub(super) fn build_panel(&mut self, ui: &mut egui::Ui) {
        let lib = self.session.library.clone();
        if self.session.stepper.is_none() {
            ui.weak("Plan the shape to step through its build.");
            return;
        }
        ui.heading("Build");
        if self.session.model.is_some() {
            self.audit_section(ui);
            ui.separator();
        }
        // Instruction steps: a few bricks each, safe in any order.
        let mut regroup = false;
        ui.horizontal(|ui| {
            let was = self.view.instructions;
            ui.checkbox(&mut self.view.instructions, "instruction steps")
                .on_hover_text(
                    "Step through the plan a few bricks at a time, as a booklet shows it: \
                     each step checked to stand in any order its bricks are placed",
                );
            let before = self.view.step_size;
            egui::ComboBox::from_id_salt("step_size")
                .selected_text(size_label(self.view.step_size))
                .show_ui(ui, |ui| {
                    for size in [StepSize::DEFAULT, StepSize { min: 1, max: 3 }] {
                        ui.selectable_value(&mut self.view.step_size, size, size_label(size));
                    }
                });
            regroup = self.view.instructions && (!was || before != self.view.step_size);
        });
        if regroup {
            self.group_instructions();
        }
        let Some(st) = self.session.stepper.as_mut() else {
            return;
        };
        let grouped = st.instruction_steps().map(<[_]>::len);
        if let (true, Some(count)) = (self.view.instructions, grouped) {
            let mut k = st.instruction_step();
            ui.add(egui::Slider::new(&mut k, 0..=count).text("instruction step"));
            ui.horizontal(|ui| {
                if ui.button("⏮").clicked() {
                    k = 0;
                }
                if ui.button("◀").clicked() {
                    k = k.saturating_sub(1);
                }
                if ui.button("▶|").clicked() {
                    k = (k + 1).min(count);
                }
                if ui.button("⏭").clicked() {
                    k = count;
                }
            });
            if k != st.instruction_step() {
                self.playing = false;
                st.go_instruction(k);
            }
            if k > 0 {
                ui.horizontal_wrapped(|ui| {
                    ui.label(format!("step {k} of {count}: add"));
                    for (kind, n) in st.instruction_parts(k) {
                        let kind = lib.kind(kind);
                        legend_swatch(ui, kind.colour);
                        ui.label(format!("{n}× {}", kind.name));
                    }
                });
            }
            ui.horizontal(|ui| {
                ui.label("booklet:");
                for (fmt, label, mime) in [
                    ("html", "HTML", "text/html"),
                    ("pdf", "PDF", "application/pdf"),
                ] {
                    if ui.button(label).clicked() {
                        let palette = if self.view.lego {
                            Palette::Lego
                        } else {
                            Palette::Kind
                        };
                        let r = st
                            .booklet(&lib, fmt, Paper::A4, palette)
                            .and_then(|(name, bytes)| web::download_bytes(&name, &bytes, mime));
                        if let Err(e) = r {
                            self.notice = Some(e);
                        }
                    }
                }
            });
            ui.separator();
        }
        let n = st.len();
        let mut step = st.step;
        ui.add(egui::Slider::new(&mut step, 0..=n).text("brick"));
        ui.horizontal(|ui| {
            if ui.button("⏮").on_hover_text("Home").clicked() {
                step = 0;
            }
            if ui.button("◀").on_hover_text("Left arrow key").clicked() {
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
            if ui.button("▶|").on_hover_text("Right arrow key").clicked() {
                step = (step + 1).min(n);
                self.playing = false;
            }
            if ui.button("⏭").on_hover_text("End").clicked() {
                step = n;
            }
        });
        st.go(step);
        // A slider is one composite widget a wrapping row cannot break, so
        // it has its own line (too wide a row widens every row after it).
        ui.add(
            egui::Slider::new(&mut self.view.play_speed, 0.5..=20.0)
                .logarithmic(true)
                .text("bricks/s"),
        );
        ui.checkbox(
            &mut self.view.keep_in_view,
            "keep the current brick in view",
        );
        ui.horizontal_wrapped(|ui| {
            ui.checkbox(&mut self.view.heat, "stress heat map")
                .on_hover_text(
                    "Bricks coloured by their load; the most loaded one outlined in red",
                );
            ui.checkbox(&mut self.view.ghosts, "ghost later bricks");
            ui.checkbox(&mut self.view.studs, "studs");
            let lego = ui
                .checkbox(&mut self.view.lego, "LEGO colours")
                .on_hover_text(
                "Each brick in its LEGO colour: as painted, else the colour its kind is bought \
                 in (the exports' colours); off: the kinds' colours",
            );
            self.mark("lego_colours", &lego);
        });
        ui.horizontal_wrapped(|ui| {
            ui.checkbox(&mut self.sculpt.paint_bricks, "a click paints the brick")
                .on_hover_text("with the brush below; the plan stays, its exports take the colour");
        });
        if self.sculpt.paint_bricks {
            self.palette(ui);
        }
        let Some(st) = self.session.stepper.as_mut() else {
            return;
        };
        if let Some((i, p)) = st.current() {
            let kind = lib.kind(p.kind);
            let score = st.step_scores.get(i).copied().flatten();
            let painted = st.colour(&lib, i);
            ui.label(format!(
                "step {}: {} {} at ({}, {}, {}){}",
                i + 1,
                brickplan_shared::colour::brick_colour(kind, painted).name,
                kind.name,
                p.x,
                p.y,
                p.z,
                if p.ori == 1 { ", turned" } else { "" }
            ));
            if st.from_below(&lib, i) {
                ui.label("⬆ pressed on from below: it hangs under a brick already built");
            }
            if let Some(s) = score {
                ui.label(format!(
                    "stability after it: the most loaded brick carries {:.0} % of its \
                     knobs' capacity (100 % would break)",
                    s * 100.0
                ))
                .on_hover_text(
                    "StableLego's score of the weakest brick: 0 is no load, 1 the limit",
                );
            }
            if let Some(why) = self
                .session
                .model
                .as_ref()
                .and_then(|m| m.fault_of(&lib, i))
            {
                ui.colored_label(FAULT, format!("this step fails: {why}"));
            }
        } else {
            ui.label("nothing built yet");
        }
        let Some(st) = self.session.stepper.as_mut() else {
            return;
        };
        if self.view.heat {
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
        ui.label("Why not here? (hover the view; a click on a built brick goes to its step)");
        ui.horizontal(|ui| {
            egui::ComboBox::from_id_salt("probe")
                .selected_text(lib.kind(self.probe.kind).name.clone())
                .show_ui(ui, |ui| {
                    for k in 0..lib.len() {
                        ui.selectable_value(&mut self.probe.kind, k, lib.kind(k).name.clone());
                    }
                });
            let orientations = crate::stepper::orientations(&lib, self.probe.kind);
            if !orientations.iter().any(|o| o.0 == self.probe.ori) {
                self.probe.ori = orientations[0].0;
            }
            for (ori, label) in orientations {
                ui.selectable_value(&mut self.probe.ori, ori, label);
            }
        });
        if let Some(w) = &self.probe.why {
            ui.label(w);
        }
        ui.separator();
        ui.horizontal(|ui| {
            for fmt in brickplan_shared::format::export::ExportFormat::ALL {
                if ui.button(fmt.label()).clicked() {
                    let r = self
                        .session
                        .export(fmt)
                        .and_then(|(name, text)| web::download(&name, &text, fmt.media_type()));
                    if let Err(e) = r {
                        self.notice = Some(e);
                    }
                }
            }
        });
    }

    /// The audit of an imported LDraw model: whether the author's order
    /// passes, its first failing brick with the reason (and a button to show
    /// it), every other failure, and the proposed order to step through.
    fn audit_section(&mut self, ui: &mut egui::Ui) {
        let lib = self.session.library.clone();
        let Some(m) = self.session.model.as_ref() else {
            return;
        };
        // What the section shows, taken out first (the widgets below need
        // the app mutably).
        let a = &m.audit;
        let header = format!(
            "{}: {} bricks in {} steps, the author's order",
            m.model.name,
            m.model.plan.steps.len(),
            m.model.steps.len()
        );
        let (valid, mask, showing) = (a.valid(), a.mask, m.showing);
        let incomplete = (a.replayed < a.bricks).then(|| {
            format!(
                "the audit ran out of time after {} of {} bricks (the page gives it {} s; \
                 brickplan audit and POST /api/v1/audit take longer limits)",
                a.replayed,
                a.bricks,
                crate::session::AUDIT_SECONDS
            )
        });
        // Failures of their own (not an earlier failing brick that still
        // fails), listed; the others counted.
        let persisting = a.faults.iter().filter(|f| f.follows.is_some()).count();
        let faults: Vec<(String, usize)> = a
            .faults
            .iter()
            .filter(|f| f.follows.is_none())
            .take(100)
            .map(|f| {
                (
                    brickplan_shared::audit::describe(&m.model, &lib, f),
                    f.brick,
                )
            })
            .collect();
        let count = a.faults.len();
        let proposal = match &a.proposal {
            Some(Ok(p)) => {
                let changed: Vec<String> = p
                    .changed_steps
                    .iter()
                    .map(|s| (s + 1).to_string())
                    .collect();
                Some(Ok(format!(
                    "proposed order: {} of {} bricks moved (steps {} changed); it passes",
                    p.moved.len(),
                    p.plan.steps.len(),
                    changed.join(", ")
                )))
            }
            Some(Err(e)) => Some(Err(format!("no order proposed: {e}"))),
            None => None,
        };
        ui.strong(header);
        let mut go_to = None;
        let mut show = None;
        if valid {
            ui.colored_label(
                egui::Color32::from_rgb(60, 160, 80),
                format!("passes the {mask} mask at every step"),
            );
        } else {
            if let Some(why) = incomplete {
                ui.label(why);
            }
            ui.colored_label(FAULT, format!("{count} of its steps fail the {mask} mask"));
            if let Some((text, brick)) = faults.first() {
                ui.label(format!("first: {text}"));
                let b = ui.button("show the first failing brick");
                self.mark("audit_first", &b);
                if b.clicked() {
                    go_to = Some(brick + 1);
                }
            }
            if count > 1 {
                ui.collapsing(format!("all {count} failures"), |ui| {
                    for (text, brick) in &faults {
                        if ui.link(text).clicked() {
                            go_to = Some(brick + 1);
                        }
                    }
                    if persisting > 0 {
                        ui.label(format!(
                            "and {persisting} steps where a brick that failed before still fails"
                        ));
                    }
                });
            }
            match proposal {
                Some(Ok(text)) => {
                    ui.label(text);
                    ui.horizontal(|ui| {
                        for (order, label, name) in [
                            (Order::Author, "author's order", "order_author"),
                            (Order::Proposal, "proposed order", "order_proposal"),
                        ] {
                            let r = ui.selectable_label(showing == order, label);
                            self.mark(name, &r);
                            if r.clicked() && showing != order {
                                show = Some(order);
                            }
                        }
                    });
                }
                Some(Err(text)) => {
                    ui.label(text);
                }
                None => {}
            }
        }
        let file = self.session.proposal_ldraw();
        let mut again = false;
        ui.horizontal(|ui| {
            again = ui
                .button(format!("audit again ({} mask)", self.session.mask))
                .on_hover_text("the mask is chosen in the Plan panel")
                .clicked();
            if let Some((name, text)) = &file {
                if ui.button("download the proposed .ldr").clicked() {
                    if let Err(e) = web::download(name, text, "text/plain") {
                        self.notice = Some(e);
                    }
                }
            }
        });
        if again {
            self.session.reaudit();
        } else if let Some(order) = show {
            self.session.show_order(order);
        } else if let Some(step) = go_to {
            if showing != Order::Author {
                self.session.show_order(Order::Author);
            }
            if let Some(st) = self.session.stepper.as_mut() {
                st.go(step);
            }
        } else {
            return;
        }
        self.playing = false;
        self.report_audit();
    }

    /// Groups the plan into instruction steps of the chosen size and shows
    /// the one the build is in; reports their number in `#status`.
    pub(super) fn group_instructions(&mut self) {
        let lib = self.session.library.clone();
        let mut budget = self
            .session
            .deadline(crate::session::GROUP_SECONDS, u64::MAX);
        let Some(st) = self.session.stepper.as_mut() else {
            return;
        };
        let at = st.step;
        match st.group(&lib, self.view.step_size, &self.analyzer, budget.as_mut()) {
            Ok((steps, cut_at)) => {
                if let Some(i) = cut_at {
                    self.notice = Some(format!(
                        "grouping took over {} s: from brick {} on, one brick a step, not analysed",
                        crate::session::GROUP_SECONDS,
                        i + 1
                    ));
                }
                let (count, k) = (steps.len(), steps.iter().take_while(|r| r.end < at).count());
                st.go_instruction(k + 1);
                let highlighted = st.highlighted(true);
                self.report(
                    serde_json::json!({ "instruction_steps": count, "highlighted": highlighted }),
                    None,
                );
            }
            Err(e) => {
                self.view.instructions = false;
                self.notice = Some(format!("cannot group the plan: {e}"));
            }
        }
    }

    pub(super) fn legend(&self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            for k in 0..self.session.library.len() {
                let kind = self.session.library.kind(k);
                legend_swatch(ui, kind.colour);
                ui.label(&kind.name);
            }
        });
    }
}

/// The colour of a failing step.
pub(super) const FAULT: egui::Color32 = egui::Color32::from_rgb(230, 80, 40);

fn size_label(size: StepSize) -> String {
    format!("{} to {} bricks", size.min, size.max)
}

pub(super) fn legend_swatch(ui: &mut egui::Ui, c: [u8; 3]) {
    let (r, _) = ui.allocate_exact_size(egui::vec2(12.0, 12.0), egui::Sense::hover());
    ui.painter()
        .rect_filled(r, 2.0, egui::Color32::from_rgb(c[0], c[1], c[2]));
}

pub(super) fn heat_legend(ui: &mut egui::Ui) {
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
