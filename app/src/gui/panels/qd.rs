//! QD panel: budget and seed, start, progress, cancel.

use crate::gui::app::GuiApp;

impl GuiApp {
    pub(crate) fn qd_panel(&mut self, ui: &mut egui::Ui) {
        egui::CollapsingHeader::new("QD")
            .default_open(true)
            .show(ui, |ui| {
                let running = self.jobs.running().any(|j| j.name.starts_with("QD"));
                ui.horizontal(|ui| {
                    let budget = ui.label("budget");
                    ui.add(
                        egui::DragValue::new(&mut self.panels.qd_budget).range(100..=10_000_000),
                    )
                    .labelled_by(budget.id);
                    let seed = ui.label("seed");
                    ui.add(egui::DragValue::new(&mut self.panels.qd_seed))
                        .labelled_by(seed.id);
                });
                ui.horizontal(|ui| {
                    if ui
                        .add_enabled(!running, egui::Button::new("Generate"))
                        .clicked()
                    {
                        self.start_qd();
                    }
                    if ui
                        .add_enabled(running, egui::Button::new("Cancel"))
                        .clicked()
                    {
                        self.jobs.cancel("QD");
                    }
                });
                if let Some(p) = self.panels.qd_progress {
                    let fraction = p.evaluations as f32 / p.budget.max(1) as f32;
                    ui.add(egui::ProgressBar::new(fraction).text(format!(
                        "{} / {} evaluations, {} successes, {} cells",
                        p.evaluations, p.budget, p.successes, p.cells
                    )));
                }
            });
    }
}
