//! The viewport's toolbar: fit, standard views, tools, colour mode, point size.

use crate::gui::app::GuiApp;
use crate::gui::scene::ColourMode;
use crate::gui::viewport::{StandardView, Tool};

impl GuiApp {
    pub(crate) fn viewport_toolbar(&mut self, ui: &mut egui::Ui) {
        let before = self.viewport.style;
        ui.horizontal_wrapped(|ui| {
            if ui.button("Fit").clicked() {
                self.viewport.fit(&self.document);
            }
            for view in StandardView::ALL {
                if ui.small_button(view.name()).clicked() {
                    self.viewport.standard_view(&self.document, view);
                }
            }
            ui.separator();
            let tool = &mut self.viewport.tool;
            ui.selectable_value(tool, Tool::Navigate, "Navigate");
            ui.selectable_value(tool, Tool::Brush, "Brush");
            ui.selectable_value(tool, Tool::Lasso, "Lasso");
            if self.viewport.tool == Tool::Brush {
                ui.add(
                    egui::Slider::new(&mut self.viewport.brush_radius, 2.0..=60.0).text("brush"),
                );
            }
            ui.separator();
            let style = &mut self.viewport.style;
            egui::ComboBox::from_label("colour")
                .selected_text(match style.colour_mode {
                    ColourMode::Segment => "segment",
                    ColourMode::Normal => "normal",
                    ColourMode::GraspWeight => "grasp weight",
                })
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut style.colour_mode, ColourMode::Segment, "segment");
                    ui.selectable_value(&mut style.colour_mode, ColourMode::Normal, "normal");
                    ui.selectable_value(
                        &mut style.colour_mode,
                        ColourMode::GraspWeight,
                        "grasp weight",
                    );
                });
            ui.add(egui::Slider::new(&mut style.point_size, 1.0..=12.0).text("point size"));
            ui.checkbox(&mut style.emphasise_task_parts, "emphasise task parts");
            ui.checkbox(&mut style.show_table, "table");
            ui.checkbox(&mut style.show_axes, "axes");
        });
        if self.viewport.style != before {
            self.viewport.invalidate();
        }
    }
}
