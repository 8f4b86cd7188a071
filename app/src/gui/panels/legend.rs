//! The viewport's legend: what each colour means for the colouring shown (each part with its
//! count, L_grasp and L_task named; or the weight's colour bar), then g* and the rank scale of
//! the grasps drawn. Colours from [`crate::gui::palette`].

use crate::gui::app::GuiApp;
use crate::gui::document::Document;
use crate::gui::palette;
use crate::gui::scene::{ColourMode, SceneStyle};
use egui::{Color32, Sense, Vec2};

/// Width of a colour bar (logical points).
const BAR_WIDTH: f32 = 110.0;

/// A small filled swatch of `colour`.
fn swatch(ui: &mut egui::Ui, colour: Color32, size: Vec2) {
    let (rect, _) = ui.allocate_exact_size(size, Sense::hover());
    ui.painter().rect_filled(rect, 2.0, Color32::BLACK);
    ui.painter().rect_filled(rect.shrink(1.0), 2.0, colour);
}

/// A horizontal colour bar from `colour(0)` to `colour(1)`.
fn colour_bar(ui: &mut egui::Ui, colour: impl Fn(f32) -> [u8; 4]) {
    let (rect, _) = ui.allocate_exact_size(Vec2::new(BAR_WIDTH, 12.0), Sense::hover());
    let steps = 32;
    let w = rect.width() / steps as f32;
    for k in 0..steps {
        let t = k as f32 / (steps - 1) as f32;
        let strip = egui::Rect::from_min_size(
            rect.min + Vec2::new(k as f32 * w, 0.0),
            Vec2::new(w + 0.5, rect.height()),
        );
        ui.painter()
            .rect_filled(strip, 0.0, palette::to_egui(colour(t)));
    }
    ui.painter().rect_stroke(
        rect,
        0.0,
        egui::Stroke::new(1.0, Color32::BLACK),
        egui::StrokeKind::Outside,
    );
}

/// A role tag ("L_grasp", "L_task") next to a part.
fn role(ui: &mut egui::Ui, text: &str, hover: &str) {
    ui.label(
        egui::RichText::new(text)
            .strong()
            .color(Color32::BLACK)
            .background_color(palette::to_egui(palette::BEST_GRASP)),
    )
    .on_hover_text(hover);
}

/// The legend's contents for `document` drawn with `style`.
pub fn legend_contents(ui: &mut egui::Ui, document: &Document, style: &SceneStyle) {
    let parts = document.task_parts.as_ref();
    match style.colour_mode {
        ColourMode::Segment => {
            let Some(v) = &document.vocabulary else {
                ui.label("not segmented yet");
                return;
            };
            ui.label(egui::RichText::new("Parts").strong());
            let counts = v.points_per_label();
            for (i, label) in v.labels.iter().enumerate() {
                ui.horizontal(|ui| {
                    swatch(
                        ui,
                        palette::to_egui(palette::label_colour(i)),
                        Vec2::splat(12.0),
                    );
                    ui.label(format!("{label}  {}", counts[i]));
                    if parts.is_some_and(|p| p.grasp_label == *label) {
                        role(ui, "L_grasp: held", "the part the hand holds");
                    }
                    if parts.is_some_and(|p| p.task_label == *label) {
                        role(ui, "L_task: kept free", "the part that does the task");
                    }
                });
            }
            if style.emphasise_task_parts && parts.is_some() {
                ui.weak("other parts dimmed");
            }
        }
        ColourMode::GraspWeight => {
            ui.label(egui::RichText::new("Grasp weight").strong());
            ui.horizontal(|ui| {
                ui.label("0");
                colour_bar(ui, palette::weight_colour);
                ui.label("1");
            });
            match parts {
                Some(p) => ui.label(format!("1 on L_grasp ({}), 0 elsewhere", p.grasp_label)),
                None => ui.label("no L_grasp yet: all 0"),
            };
        }
        ColourMode::Normal => {
            ui.label(egui::RichText::new("Normals").strong());
            ui.label("x red, y green, z blue (object frame)");
        }
    }
    let Some(archive) = &document.archive else {
        return;
    };
    let shown = if document.ranking.is_empty() {
        0
    } else {
        style.top_k.min(document.ranking.len())
    };
    ui.separator();
    ui.label(egui::RichText::new("Grasps").strong());
    if shown == 0 {
        ui.label(format!("{} grasps, not ranked", archive.grasps.len()));
        return;
    }
    ui.horizontal(|ui| {
        swatch(
            ui,
            palette::to_egui(palette::BEST_GRASP),
            Vec2::new(24.0, 8.0),
        );
        ui.label(egui::RichText::new("g* (best)").strong());
    });
    if shown > 1 {
        ui.horizontal(|ui| {
            ui.label("#2");
            colour_bar(ui, |t| {
                let rank = 1 + (t * (shown - 2) as f32).round() as usize;
                palette::rank_colour(rank, shown)
            });
            ui.label(format!("#{shown}"));
        });
    }
    ui.horizontal(|ui| {
        swatch(
            ui,
            palette::to_egui(palette::FOCUSED_GRASP),
            Vec2::new(24.0, 8.0),
        );
        ui.label("focused in the list");
    });
}

impl GuiApp {
    /// The legend over the viewport's top-left corner.
    pub(crate) fn legend(&self, ui: &mut egui::Ui, rect: egui::Rect) {
        if self.document.object.is_none() || !rect.is_positive() {
            return;
        }
        egui::Area::new(egui::Id::unique("tagrasp viewport legend"))
            .fixed_pos(rect.min + Vec2::new(8.0, 8.0))
            .order(egui::Order::Foreground)
            .show(ui.ctx(), |ui| {
                egui::Frame::popup(ui.style()).show(ui, |ui| {
                    legend_contents(ui, &self.document, &self.viewport.style);
                });
            });
    }
}
