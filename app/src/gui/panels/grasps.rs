//! Grasps panel: the ranked list; clicking a grasp focuses the viewport on it.

use crate::gui::app::GuiApp;

impl GuiApp {
    pub(crate) fn grasps_panel(&mut self, ui: &mut egui::Ui) {
        egui::CollapsingHeader::new("Grasps")
            .default_open(true)
            .show(ui, |ui| {
                let Some(archive) = &self.document.archive else {
                    ui.label("no archive: generate one (QD) or open a project with one");
                    return;
                };
                let total = archive.grasps.len();
                let mut top_k = self.viewport.style.top_k;
                if ui
                    .add(egui::Slider::new(&mut top_k, 1..=total.max(1)).text("top K shown"))
                    .changed()
                {
                    self.viewport.style.top_k = top_k;
                    self.viewport.invalidate();
                }
                let mut focus = None;
                egui::Grid::new("ranking").striped(true).show(ui, |ui| {
                    for h in ["#", "score", "label", "F (N)", "d_task (mm)"] {
                        ui.strong(h);
                    }
                    ui.end_row();
                    for (rank, r) in self.document.ranking.iter().take(200).enumerate() {
                        let selected = self.viewport.focused_grasp == Some(r.archive_index);
                        let name = if rank == 0 {
                            "g*".to_owned()
                        } else {
                            format!("{}", rank + 1)
                        };
                        if ui.selectable_label(selected, name).clicked() {
                            focus = Some(r.archive_index);
                        }
                        ui.label(format!("{:.2}", r.score));
                        ui.label(&r.grasped_label);
                        ui.label(format!("{:.1}", r.force));
                        ui.label(format!("{:.1}", r.d_task * 1e3));
                        ui.end_row();
                    }
                });
                if self.document.ranking.is_empty() {
                    ui.label(format!(
                        "{total} grasps, not ranked yet (needs L_grasp and L_task)"
                    ));
                }
                if let Some(i) = focus {
                    self.viewport.focus_grasp(&self.document, i);
                }
            });
    }
}
