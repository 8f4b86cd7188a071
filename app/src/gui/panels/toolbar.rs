//! The viewport's toolbar, two rows: fit, the paper's principal-axis views and the tools (with
//! the brush radius); then the colouring, point size and what else is drawn. Each label sits next
//! to the control it names: before a drop-down, after a slider (as egui draws sliders).

use crate::gui::app::{GuiApp, shortcuts};
use crate::gui::scene::ColourMode;
use crate::gui::viewport::Tool;
use tagrasp_pipeline::views::ViewKind;

impl GuiApp {
    pub(crate) fn viewport_toolbar(&mut self, ui: &mut egui::Ui) {
        let before = self.viewport.style;
        let ctx = ui.ctx().clone();
        ui.horizontal_wrapped(|ui| {
            if ui
                .button("Fit")
                .on_hover_text(format!(
                    "frame the object ({})",
                    ctx.format_shortcut(&shortcuts::FIT)
                ))
                .clicked()
            {
                self.fit_view();
            }
            for (kind, shortcut) in ViewKind::ALL.into_iter().zip(&shortcuts::VIEWS) {
                if ui
                    .small_button(kind.name())
                    .on_hover_text(format!(
                        "the paper's {} view along a principal axis ({})",
                        kind.name(),
                        ctx.format_shortcut(shortcut)
                    ))
                    .clicked()
                {
                    self.standard_view(kind);
                }
            }
            ui.separator();
            let tool = &mut self.viewport.tool;
            ui.selectable_value(tool, Tool::Navigate, "Navigate");
            ui.selectable_value(tool, Tool::Brush, "Brush");
            ui.selectable_value(tool, Tool::Lasso, "Lasso");
            if self.viewport.tool == Tool::Brush {
                ui.add(
                    egui::Slider::new(&mut self.viewport.brush_radius_pt, 2.0..=60.0)
                        .text("brush radius"),
                );
            }
        });
        ui.horizontal_wrapped(|ui| {
            let style = &mut self.viewport.style;
            ui.label("Colour by:");
            let combo = egui::ComboBox::from_id_salt("colour mode")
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
            combo
                .response
                .widget_info(|| egui::WidgetInfo::labeled(egui::Role::ComboBox, true, "colour by"));
            ui.separator();
            ui.add(egui::Slider::new(&mut style.point_size_pt, 1.0..=12.0).text("point size"));
            ui.separator();
            ui.checkbox(&mut style.emphasise_task_parts, "emphasise task parts");
            ui.checkbox(&mut style.show_table, "table");
            ui.checkbox(&mut style.show_axes, "axes");
        });
        if self.viewport.style != before {
            self.viewport.invalidate();
        }
    }
}
