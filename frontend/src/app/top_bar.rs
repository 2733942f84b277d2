//! The top bar: open, examples, save and export, mode, size; keyboard
//! shortcuts.

use super::*;

impl App {
    pub(super) fn shortcuts(&mut self, ctx: &egui::Context) {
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
        if ctx.input(|i| i.key_pressed(egui::Key::Questionmark)) {
            self.help = !self.help;
        }
        if undo {
            self.undo_redo(true);
        }
        if redo {
            self.undo_redo(false);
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

    pub(super) fn top_bar(&mut self, ui: &mut egui::Ui) {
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
            if ui.button("Import…").on_hover_text("LDraw model (.ldr, .mpd: its build order audited), shape JSON, StableLego task graph or MagicaVoxel .vox (or drop a file on the page)").clicked() {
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
            // Clicks inside (the name field) keep the menu open; its
            // buttons close it.
            let (menu, _) = egui::containers::menu::MenuButton::new("Save / open")
                .config(
                    egui::containers::menu::MenuConfig::new()
                        .close_behavior(egui::PopupCloseBehavior::CloseOnClickOutside),
                )
                .ui(ui, |ui| self.storage_menu(ui));
            self.mark("save_open", &menu);
            ui.separator();
            if ui
                .add_enabled(self.session.design.can_undo(), egui::Button::new("Undo"))
                .on_hover_text("Undo (Ctrl+Z)")
                .clicked()
            {
                self.undo_redo(true);
            }
            if ui
                .add_enabled(self.session.design.can_redo(), egui::Button::new("Redo"))
                .on_hover_text("Redo (Ctrl+Shift+Z, Ctrl+Y)")
                .clicked()
            {
                self.undo_redo(false);
            }
            if ui.button("?").on_hover_text("Keyboard and mouse (?)").clicked() {
                self.help = !self.help;
            }
            ui.separator();
            ui.label(format!(
                "{}: {} voxels",
                self.session.design.name,
                self.session.design.voxels().len()
            ));
            if self.hooks.frame_ms > 0.0 {
                ui.weak(format!("{:.1} ms/frame", self.hooks.frame_ms));
            }
        });
    }

    /// The keyboard and mouse help (`?`).
    pub(super) fn help_window(&mut self, ctx: &egui::Context) {
        let mut open = self.help;
        egui::Window::new("Keyboard and mouse")
            .open(&mut open)
            .collapsible(false)
            .resizable(false)
            .show(ctx, |ui| {
                egui::Grid::new("keys").num_columns(2).show(ui, |ui| {
                    for (key, what) in HELP {
                        ui.strong(*key);
                        ui.label(*what);
                        ui.end_row();
                    }
                });
            });
        self.help = open;
    }

    pub(super) fn storage_menu(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.label("name");
            let field = ui.text_edit_singleline(&mut self.session.design.name);
            self.mark("name_field", &field);
        });
        let local = web::local_designs();
        let taken = local.contains_key(&self.session.design.name);
        if taken {
            ui.colored_label(
                egui::Color32::from_rgb(200, 120, 40),
                "a design of this name is kept in this browser: saving replaces it",
            );
        }
        let save = if taken {
            "Replace it in this browser"
        } else {
            "Save in this browser"
        };
        let save_button = ui.button(save);
        self.mark(
            if taken { "replace_local" } else { "save_local" },
            &save_button,
        );
        if save_button.clicked() {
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
        let save_server = ui.button("Save on the server");
        self.mark("save_server", &save_server);
        if save_server.clicked() {
            match self.session.shape_json() {
                Ok(t) => web::save_on_server(self.session.design.name.clone(), t, &self.inbox),
                Err(e) => self.notice = Some(e),
            }
            ui.close();
        }
        ui.separator();
        ui.label("In this browser (open, rename to the name above, delete):");
        let mut open = None;
        let field = self.session.design.name.trim().to_string();
        for (name, v) in &local {
            ui.horizontal(|ui| {
                if ui.button(name).clicked() {
                    open = Some(v.to_string());
                }
                let can_rename = !field.is_empty() && field != *name;
                let rename = ui
                    .add_enabled(can_rename, egui::Button::new("rename"))
                    .on_hover_text(format!("rename {name} to {field}"));
                self.mark(format!("rename:{name}"), &rename);
                if rename.clicked() {
                    self.notice = Some(match web::rename_local(name, &field) {
                        Ok(()) => format!("{name} is now {field} in this browser"),
                        Err(e) => e,
                    });
                }
                let delete = ui.button("delete");
                self.mark(format!("delete:{name}"), &delete);
                if delete.clicked() {
                    self.notice = Some(match web::delete_local(name) {
                        Ok(()) => format!("{name} deleted from this browser"),
                        Err(e) => e,
                    });
                }
            });
        }
        if local.is_empty() {
            ui.weak("(none yet)");
        }
        ui.separator();
        let list = ui.button("List the server's designs");
        self.mark("list_server", &list);
        if list.clicked() {
            web::list_server_designs(&self.inbox);
        }
        for (id, name) in self.server_designs.clone() {
            ui.horizontal(|ui| {
                if ui.button(format!("#{id} {name}")).clicked() {
                    web::open_server_design(id, &self.inbox);
                    ui.close();
                }
                let can_rename = !field.is_empty() && field != name;
                let rename = ui
                    .add_enabled(can_rename, egui::Button::new("rename"))
                    .on_hover_text(format!("rename #{id} to {field}"));
                self.mark(format!("server_rename:{id}"), &rename);
                if rename.clicked() {
                    web::rename_server_design(id, field.clone(), &self.inbox);
                }
                let delete = ui.button("delete");
                self.mark(format!("server_delete:{id}"), &delete);
                if delete.clicked() {
                    web::delete_server_design(id, &self.inbox);
                }
            });
        }
        if let Some(text) = open {
            match self.session.import("design.json", text.as_bytes()) {
                Ok(_) => self.after_open(),
                Err(e) => self.notice = Some(e),
            }
            ui.close();
        }
    }
}

/// What the help window lists: the shortcuts `shortcuts` handles and what
/// the mouse does in the views.
const HELP: &[(&str, &str)] = &[
    ("?", "show or hide this help"),
    ("Ctrl+Z", "undo (the design, its name and its plan)"),
    ("Ctrl+Shift+Z, Ctrl+Y", "redo"),
    ("Left / Right arrow", "one brick back / forward"),
    ("Space", "play or pause the build"),
    ("Home / End", "nothing built / the whole build"),
    ("left drag", "turn the view"),
    ("right or middle drag", "pan"),
    ("wheel, pinch", "zoom"),
    (
        "click (Sculpt)",
        "add or erase a voxel with the chosen tool",
    ),
    (
        "drag (layer slice)",
        "paint the cells crossed; the right button erases",
    ),
    ("hover (Build)", "why a brick cannot go there"),
    (
        "click (Build)",
        "go to the step of the brick clicked (or paint it)",
    ),
    (
        "click (Paint)",
        "paint the voxel with the brush's LEGO colour",
    ),
    (
        "drop a file",
        "open an LDraw model (.ldr, .mpd), a shape, task graph or .vox",
    ),
];
