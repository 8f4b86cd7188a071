//! Gains panel: K_force, K_dist and the normalised variant; the ranking follows live.

use crate::gui::app::GuiApp;

impl GuiApp {
    pub(crate) fn gains_panel(&mut self, ui: &mut egui::Ui) {
        egui::CollapsingHeader::new("Gains")
            .default_open(true)
            .show(ui, |ui| {
                let before = self.document.gains;
                let g = &mut self.document.gains;
                ui.add(egui::Slider::new(&mut g.k_force, 0.0..=100.0).text("K_force"));
                ui.add(
                    egui::Slider::new(&mut g.k_dist, 0.0..=1000.0)
                        .logarithmic(true)
                        .text("K_dist"),
                );
                ui.checkbox(
                    &mut g.normalised,
                    "normalised (F / max F, d_task / diagonal)",
                );
                if ui.small_button("paper defaults (10, 1)").clicked() {
                    *g = crate::gui::document::Gains::default();
                }
                if self.document.gains != before {
                    self.document.dirty = true;
                    self.rerank();
                }
            });
    }
}
