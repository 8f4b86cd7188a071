//! The menu bar and the status bar.

use crate::gui::app::GuiApp;
use std::path::PathBuf;

impl GuiApp {
    pub(crate) fn menu_bar(&mut self, ui: &mut egui::Ui) {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                if ui.button("Open object...").clicked() {
                    self.pick_object_file();
                }
                if ui.button("Open project...").clicked()
                    && let Some(path) = rfd::FileDialog::new()
                        .add_filter("tagrasp project", &["json"])
                        .pick_file()
                {
                    self.open_project(&path);
                }
                if ui.button("Open archive...").clicked()
                    && let Some(path) = rfd::FileDialog::new()
                        .add_filter("tagrasp archive", &["json"])
                        .pick_file()
                {
                    self.open_archive(&path);
                }
                if ui
                    .add_enabled(
                        self.document.archive.is_some(),
                        egui::Button::new("Save archive as..."),
                    )
                    .clicked()
                    && let Some(path) = rfd::FileDialog::new()
                        .set_file_name("archive.json")
                        .save_file()
                    && let Err(err) = self.save_archive(&path)
                {
                    self.error(format!("{err:#}"));
                }
                if ui.button("Save project").clicked() {
                    let path = self
                        .project_path
                        .clone()
                        .or_else(|| {
                            rfd::FileDialog::new()
                                .set_file_name("project.tagrasp.json")
                                .save_file()
                        })
                        .unwrap_or_else(|| PathBuf::from("project.tagrasp.json"));
                    if let Err(err) = self.save_project(&path) {
                        self.error(format!("{err:#}"));
                    }
                }
                if ui.button("Save project as...").clicked()
                    && let Some(path) = rfd::FileDialog::new()
                        .set_file_name("project.tagrasp.json")
                        .save_file()
                    && let Err(err) = self.save_project(&path)
                {
                    self.error(format!("{err:#}"));
                }
            });
            ui.menu_button("Edit", |ui| {
                if ui
                    .add_enabled(self.document.history.can_undo(), egui::Button::new("Undo"))
                    .clicked()
                {
                    self.undo();
                }
                if ui
                    .add_enabled(self.document.history.can_redo(), egui::Button::new("Redo"))
                    .clicked()
                {
                    self.redo();
                }
            });
        });
    }

    pub(crate) fn pick_object_file(&mut self) {
        if let Some(path) = rfd::FileDialog::new()
            .add_filter("mesh or point cloud", &["stl", "obj", "ply", "pcd", "xyz"])
            .pick_file()
        {
            let name = crate::gui::app::object_name_from_path(&path);
            self.open_object_file(path, name);
        }
    }

    pub(crate) fn status_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            let running: Vec<(String, f64, Option<f32>)> = self
                .jobs
                .running()
                .map(|j| {
                    (
                        j.name.clone(),
            if let Some(ms) = self.viewport.frame_time_ms() {
                ui.label(format!("frame {ms:.0} ms"));
            }
                        j.started.elapsed().as_secs_f64(),
                        j.progress.lock().ok().and_then(|p| *p),
                    )
                })
                .collect();
            if running.is_empty() {
                ui.label("idle");
            }
            for (name, elapsed, progress) in running {
                ui.spinner();
                match progress {
                    Some(p) => ui.label(format!("{name} {:.0}% ({elapsed:.1} s)", p * 100.0)),
                    None => ui.label(format!("{name} ({elapsed:.1} s)")),
                };
            }
            ui.separator();
            if let Some(m) = self.messages.last() {
                let colour = if m.is_error {
                    egui::Color32::from_rgb(255, 110, 110)
                } else {
                    ui.visuals().text_color()
                };
                ui.colored_label(colour, &m.text);
                if ui.small_button("x").on_hover_text("dismiss").clicked() {
                    self.messages.pop();
                }
            }
        });
    }
}
