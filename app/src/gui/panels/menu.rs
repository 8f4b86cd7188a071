//! The menu bar (with each command's shortcut) and the status bar.

use crate::gui::app::{GuiApp, shortcuts};
use crate::gui::panels::file_picker::PickPurpose;
use tagrasp_pipeline::views::ViewKind;

impl GuiApp {
    pub(crate) fn menu_bar(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        let hint = |s: &egui::KeyboardShortcut| ctx.format_shortcut(s);
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                if ui
                    .add(egui::Button::new("Open...").shortcut_text(hint(&shortcuts::OPEN)))
                    .on_hover_text("an object (mesh or cloud), an archive or a project")
                    .clicked()
                {
                    self.pick(PickPurpose::Open);
                }
                if ui.button("Open object...").clicked() {
                    self.pick(PickPurpose::OpenObject);
                }
                if ui.button("Open archive...").clicked() {
                    self.pick(PickPurpose::OpenArchive);
                }
                if ui.button("Open project...").clicked() {
                    self.pick(PickPurpose::OpenProject);
                }
                ui.separator();
                if ui
                    .add(egui::Button::new("Save project").shortcut_text(hint(&shortcuts::SAVE)))
                    .clicked()
                {
                    self.save_project_or_pick();
                }
                if ui.button("Save project as...").clicked() {
                    self.pick(PickPurpose::SaveProject);
                }
                if ui
                    .add_enabled(
                        self.document.archive.is_some(),
                        egui::Button::new("Save archive as..."),
                    )
                    .clicked()
                {
                    self.pick(PickPurpose::SaveArchive);
                }
                ui.separator();
                if ui
                    .add(egui::Button::new("Export").shortcut_text(hint(&shortcuts::EXPORT)))
                    .on_hover_text("the ranking (or the segmentation) into the export folder")
                    .clicked()
                {
                    self.export_now();
                }
            });
            ui.menu_button("Edit", |ui| {
                if ui
                    .add_enabled(
                        self.document.history.can_undo(),
                        egui::Button::new("Undo").shortcut_text(hint(&shortcuts::UNDO)),
                    )
                    .clicked()
                {
                    self.undo();
                }
                if ui
                    .add_enabled(
                        self.document.history.can_redo(),
                        egui::Button::new("Redo").shortcut_text(hint(&shortcuts::REDO)),
                    )
                    .clicked()
                {
                    self.redo();
                }
            });
            ui.menu_button("View", |ui| {
                if ui
                    .add(egui::Button::new("Fit").shortcut_text(hint(&shortcuts::FIT)))
                    .clicked()
                {
                    self.fit_view();
                }
                for (kind, shortcut) in ViewKind::ALL.into_iter().zip(&shortcuts::VIEWS) {
                    if ui
                        .add(egui::Button::new(kind.name()).shortcut_text(hint(shortcut)))
                        .clicked()
                    {
                        self.standard_view(kind);
                    }
                }
            });
        });
    }

    pub(crate) fn status_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            if let Some(ms) = self.viewport.frame_time_ms() {
                ui.label(format!("frame {ms:.0} ms"));
            }
            let running: Vec<(String, f64, Option<f32>)> = self
                .jobs
                .running()
                .map(|j| {
                    (
                        j.name.clone(),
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
                let earlier: Vec<String> = self
                    .messages
                    .iter()
                    .rev()
                    .skip(1)
                    .take(8)
                    .map(|m| m.text.clone())
                    .collect();
                let response = ui.colored_label(colour, &m.text);
                if !earlier.is_empty() {
                    response.on_hover_text(format!("earlier:\n{}", earlier.join("\n")));
                }
                if ui.small_button("x").on_hover_text("dismiss").clicked() {
                    self.messages.pop();
                }
            }
        });
    }
}
