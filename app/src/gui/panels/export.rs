//! Export panel: the annotated segmentation, the ranking, an MCAP file, a PNG of the viewport.

use crate::gui::app::GuiApp;
use std::path::PathBuf;

impl GuiApp {
    pub(crate) fn export_panel(&mut self, ui: &mut egui::Ui) {
        egui::CollapsingHeader::new("Export")
            .default_open(true)
            .show(ui, |ui| {
                ui.horizontal(|ui| {
                    let label = ui.label("Folder:");
                    ui.text_edit_singleline(&mut self.panels.export_dir)
                        .labelled_by(label.id);
                });
                let dir = PathBuf::from(self.panels.export_dir.trim());
                if ui.button("Export segmentation").clicked() {
                    match self.export_segmentation(&dir) {
                        Ok(files) => self.notice(format!("wrote {files}")),
                        Err(err) => self.error(format!("{err:#}")),
                    }
                }
                if ui.button("Export ranking").clicked() {
                    match self.export_ranking(&dir) {
                        Ok(files) => self.notice(format!("wrote {files}")),
                        Err(err) => self.error(format!("{err:#}")),
                    }
                }
                if ui
                    .button("Export MCAP")
                    .on_hover_text("run.mcap: points by part, grasps and the plan, for Foxglove")
                    .clicked()
                {
                    let path = dir.join("run.mcap");
                    match crate::gui::pipeline_jobs::export_mcap(&path, &self.document) {
                        Ok(what) => self.notice(format!("wrote {what}")),
                        Err(err) => self.error(format!("{err:#}")),
                    }
                }
                if ui.button("Save viewport PNG").clicked() {
                    let path = dir.join("viewport.png");
                    match self.save_viewport_png(&path) {
                        Ok(()) => self.notice(format!("wrote {}", path.display())),
                        Err(err) => self.error(format!("{err:#}")),
                    }
                }
            });
    }

    /// Writes the annotated segmentation into `dir`; returns what was written.
    pub fn export_segmentation(&self, dir: &std::path::Path) -> anyhow::Result<String> {
        let (Some(object), Some(vocabulary)) = (&self.document.object, &self.document.vocabulary)
        else {
            anyhow::bail!("nothing to export: no segmented object");
        };
        crate::gui::pipeline_jobs::export_segmentation(dir, object, vocabulary)
    }

    /// Writes the ranking into `dir`; returns what was written.
    pub fn export_ranking(&self, dir: &std::path::Path) -> anyhow::Result<String> {
        crate::gui::pipeline_jobs::export_ranking(dir, &self.document)
    }
}
