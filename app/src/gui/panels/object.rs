//! Object panel: the bundled Table I objects, a file dialog, a typed path (a mesh or cloud, or a
//! `.json` archive or project).

use crate::gui::app::GuiApp;
use crate::gui::document::ObjectSource;
use crate::gui::panels::file_picker::PickPurpose;
use std::path::PathBuf;
use tagrasp_pipeline::input::LengthUnit;

impl GuiApp {
    pub(crate) fn object_panel(&mut self, ui: &mut egui::Ui) {
        egui::CollapsingHeader::new("Object")
            .default_open(true)
            .show(ui, |ui| {
                let current = self.document.object_name().to_owned();
                let mut chosen = None;
                ui.horizontal_wrapped(|ui| {
                    for o in &self.bundled {
                        if ui.selectable_label(o.name == current, &o.name).clicked() {
                            chosen = Some(o.name.clone());
                        }
                    }
                });
                if let Some(name) = chosen {
                    self.open_object(ObjectSource::Bundled(name));
                }
                ui.horizontal(|ui| {
                    if ui
                        .button("Open file...")
                        .on_hover_text("a mesh or cloud, an archive or a project (.json)")
                        .clicked()
                    {
                        self.pick(PickPurpose::Open);
                    }
                    ui.label("or drop a file on the window");
                });
                ui.horizontal(|ui| {
                    let label = ui.label("Path:");
                    ui.add(
                        egui::TextEdit::singleline(&mut self.panels.open_path)
                            .hint_text("mesh, cloud, archive or project"),
                    )
                    .labelled_by(label.id);
                });
                ui.horizontal(|ui| {
                    let label = ui.label("Name:");
                    ui.text_edit_singleline(&mut self.panels.open_name)
                        .labelled_by(label.id);
                    if ui.button("Open").clicked() && !self.panels.open_path.trim().is_empty() {
                        let path = PathBuf::from(self.panels.open_path.trim());
                        let is_json = path
                            .extension()
                            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
                        if is_json {
                            self.open_json(&path);
                        } else {
                            let name = if self.panels.open_name.trim().is_empty() {
                                crate::gui::app::object_name_from_path(&path)
                            } else {
                                self.panels.open_name.trim().to_owned()
                            };
                            self.open_object_file(path, name);
                        }
                    }
                });
                ui.horizontal(|ui| {
                    ui.label("File units:");
                    let combo = egui::ComboBox::from_id_salt("file units")
                        .selected_text(self.panels.open_unit.symbol())
                        .show_ui(ui, |ui| {
                            for unit in LengthUnit::ALL {
                                ui.selectable_value(
                                    &mut self.panels.open_unit,
                                    unit,
                                    unit.symbol(),
                                );
                            }
                        });
                    combo.response.widget_info(|| {
                        egui::WidgetInfo::labeled(egui::Role::ComboBox, true, "file units")
                    });
                });
                if let Some(o) = &self.document.object {
                    ui.label(format!(
                        "{}: {} points, {:.0} mm across",
                        o.name,
                        o.points.len(),
                        o.diagonal() * 1e3
                    ));
                }
            });
    }
}
