//! Task panel: free text and the object's Table I tasks; L_grasp / L_task, rationale, reasoner,
//! and a manual override.

use crate::gui::app::GuiApp;

impl GuiApp {
    pub(crate) fn task_panel(&mut self, ui: &mut egui::Ui) {
        egui::CollapsingHeader::new("Task")
            .default_open(true)
            .show(ui, |ui| {
                let mut apply = None;
                ui.horizontal(|ui| {
                    let label = ui.label("Task:");
                    let response = ui
                        .add(
                            egui::TextEdit::singleline(&mut self.panels.task_text)
                                .desired_width(140.0),
                        )
                        .labelled_by(label.id);
                    let enter =
                        response.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                    if ui.button("Apply task").clicked() || enter {
                        apply = Some(self.panels.task_text.clone());
                    }
                });
                if !self.document.catalogue_tasks.is_empty() {
                    ui.horizontal_wrapped(|ui| {
                        for t in &self.document.catalogue_tasks {
                            if ui.selectable_label(self.document.task == *t, t).clicked() {
                                apply = Some(t.clone());
                            }
                        }
                    });
                }
                if let Some(task) = apply {
                    self.apply_task(&task);
                }
                let labels = self
                    .document
                    .vocabulary
                    .as_ref()
                    .map(|v| v.labels.clone())
                    .unwrap_or_default();
                let (mut grasp, mut task_label) = self
                    .document
                    .task_parts
                    .as_ref()
                    .map(|p| (p.grasp_label.clone(), p.task_label.clone()))
                    .unwrap_or_default();
                let (before_grasp, before_task) = (grasp.clone(), task_label.clone());
                egui::ComboBox::from_label("L_grasp")
                    .selected_text(grasp.clone())
                    .show_ui(ui, |ui| {
                        for l in &labels {
                            ui.selectable_value(&mut grasp, l.clone(), l);
                        }
                    });
                egui::ComboBox::from_label("L_task")
                    .selected_text(task_label.clone())
                    .show_ui(ui, |ui| {
                        for l in &labels {
                            ui.selectable_value(&mut task_label, l.clone(), l);
                        }
                    });
                if (grasp != before_grasp || task_label != before_task)
                    && !grasp.is_empty()
                    && !task_label.is_empty()
                {
                    self.override_task_parts(grasp, task_label);
                }
                if let Some(p) = &self.document.task_parts {
                    ui.label(format!("reasoner: {}", p.reasoner));
                    ui.label(egui::RichText::new(&p.rationale).italics());
                }
            });
    }
}
