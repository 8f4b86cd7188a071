//! Grasps panel: the plan controls, then the ranking in its own scrolling area; clicking a
//! grasp focuses the viewport on it. Grasps are named by rank (g*, #2, ...).

use crate::gui::app::GuiApp;

/// Height of the ranking table's scrolling area (logical points), so that the panels below it
/// stay in view.
const RANKING_HEIGHT: f32 = 190.0;

impl GuiApp {
    fn plan_controls(&mut self, ui: &mut egui::Ui) {
        let best = self
            .document
            .ranking
            .first()
            .filter(|r| r.score > 0.0)
            .map(|r| r.archive_index);
        let target = self.viewport.focused_grasp.or(best);
        let planning = self.jobs.running().any(|j| j.name.starts_with("planning"));
        ui.horizontal(|ui| {
            let text = match target {
                Some(i) => format!("Plan {}", self.grasp_name(i)),
                None => "Plan g*".to_owned(),
            };
            if ui
                .add_enabled(target.is_some() && !planning, egui::Button::new(text))
                .on_hover_text("plan the arm to the focused grasp, else to g*")
                .clicked()
                && let Some(i) = target
            {
                self.plan_grasp(i);
            }
            if self.document.plan.is_some() {
                let label = if self.panels.plan_playing {
                    "Pause"
                } else {
                    "Play"
                };
                if ui.button(label).clicked() {
                    if !self.panels.plan_playing
                        && self.document.plan.as_ref().is_some_and(|p| {
                            self.document.plan_time_s
                                >= crate::gui::pipeline_jobs::plan_duration_s(p)
                        })
                    {
                        self.set_plan_time(0.0);
                    }
                    self.panels.plan_playing = !self.panels.plan_playing;
                }
                if ui.button("Clear plan").clicked() {
                    self.clear_plan();
                }
            }
        });
        if let Some(plan) = &self.document.plan {
            let duration = crate::gui::pipeline_jobs::plan_duration_s(plan);
            let mut t = self.document.plan_time_s;
            if ui
                .add(egui::Slider::new(&mut t, 0.0..=duration).text("t (s)"))
                .changed()
            {
                self.panels.plan_playing = false;
                self.set_plan_time(t);
            }
        }
    }

    pub(crate) fn grasps_panel(&mut self, ui: &mut egui::Ui) {
        egui::CollapsingHeader::new("Grasps")
            .default_open(true)
            .show(ui, |ui| {
                let Some(archive) = &self.document.archive else {
                    ui.label("no archive: generate one (QD) or open one (File > Open archive)");
                    return;
                };
                let total = archive.grasps.len();
                if let Some(path) = &self.document.archive_path {
                    let name = path
                        .file_name()
                        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
                    ui.label(format!("{total} grasps from {name}"))
                        .on_hover_text(path.display().to_string());
                } else {
                    ui.label(format!("{total} grasps (searched here)"));
                }
                let mut top_k = self.viewport.style.top_k;
                if ui
                    .add(egui::Slider::new(&mut top_k, 1..=total.max(1)).text("top K shown"))
                    .changed()
                {
                    self.viewport.style.top_k = top_k;
                    self.viewport.invalidate();
                }
                self.plan_controls(ui);
                if self.document.ranking.is_empty() {
                    ui.label(format!(
                        "{total} grasps, not ranked yet (needs L_grasp and L_task)"
                    ));
                    return;
                }
                let mut focus = None;
                egui::ScrollArea::vertical()
                    .id_salt("ranking")
                    .max_height(RANKING_HEIGHT)
                    .auto_shrink([false, true])
                    .show(ui, |ui| {
                        egui::Grid::new("ranking").striped(true).show(ui, |ui| {
                            for h in ["#", "score", "label", "F (N)", "d_task (mm)"] {
                                ui.strong(h);
                            }
                            ui.end_row();
                            for (rank, r) in self.document.ranking.iter().take(200).enumerate() {
                                let selected = self.viewport.focused_grasp == Some(r.archive_index);
                                let name = if rank == 0 {
                                    egui::RichText::new("g*").strong().color(
                                        crate::gui::palette::to_egui(
                                            crate::gui::palette::BEST_GRASP,
                                        ),
                                    )
                                } else {
                                    egui::RichText::new(format!("#{}", rank + 1))
                                };
                                if ui.selectable_label(selected, name).clicked() {
                                    focus = Some(r.archive_index);
                                }
                                ui.label(format!("{:.2}", r.score));
                                ui.label(&r.grasped_label);
                                ui.label(format!("{:.1}", r.force_n));
                                ui.label(format!("{:.1}", r.d_task_m * 1e3));
                                ui.end_row();
                            }
                        });
                    });
                if let Some(i) = focus {
                    self.viewport.focus_grasp(&self.document, i);
                }
            });
    }
}
