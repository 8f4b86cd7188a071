//! Vocabulary panel: labels with colours and counts; rename, merge, split off, paint; undo/redo.

use crate::gui::app::{GuiApp, PaintTarget};
use crate::gui::edits::VocabEdit;
use crate::gui::palette;
use crate::gui::viewport::Tool;

impl GuiApp {
    pub(crate) fn vocabulary_panel(&mut self, ui: &mut egui::Ui) {
        egui::CollapsingHeader::new("Vocabulary")
            .default_open(true)
            .show(ui, |ui| {
                let Some(v) = self.document.vocabulary.clone() else {
                    ui.label("no segmentation yet");
                    return;
                };
                let counts = v.points_per_label();
                let mut apply = None;
                for (i, label) in v.labels.iter().enumerate() {
                    ui.horizontal(|ui| {
                        let mut ticked = self.panels.merge_selection.contains(label);
                        let response = ui.checkbox(&mut ticked, "");
                        let name = format!("select {label}");
                        response.widget_info(|| {
                            egui::WidgetInfo::selected(
                                egui::accesskit::Role::CheckBox,
                                true,
                                ticked,
                                &name,
                            )
                        });
                        if response.on_hover_text("select for merging").changed() {
                            if ticked {
                                self.panels.merge_selection.push(label.clone());
                            } else {
                                self.panels.merge_selection.retain(|l| l != label);
                            }
                        }
                        let (swatch, _) =
                            ui.allocate_exact_size(egui::Vec2::splat(14.0), egui::Sense::hover());
                        ui.painter().rect_filled(
                            swatch,
                            2.0,
                            palette::to_egui(palette::label_colour(i)),
                        );
                        match &mut self.panels.renaming {
                            Some((from, text)) if from == label => {
                                let caption = ui.label("Rename to:");
                                let response = ui
                                    .add(
                                        egui::TextEdit::singleline(text)
                                            .desired_width(90.0)
                                            .hint_text(from.as_str()),
                                    )
                                    .labelled_by(caption.id);
                                if self.panels.rename_focus {
                                    response.request_focus();
                                    self.panels.rename_focus = false;
                                }
                                let enter = response.lost_focus()
                                    && ui.input(|i| i.key_pressed(egui::Key::Enter));
                                if ui.button("OK").clicked() || enter {
                                    apply = Some(VocabEdit::Rename {
                                        from: from.clone(),
                                        to: text.trim().to_owned(),
                                    });
                                }
                                if ui.button("Cancel").clicked() {
                                    self.panels.renaming = None;
                                }
                            }
                            _ => {
                                ui.label(format!("{label} ({})", counts[i]));
                                if ui
                                    .small_button("Rename")
                                    .on_hover_text(format!("rename {label}"))
                                    .clicked()
                                {
                                    self.panels.renaming = Some((label.clone(), String::new()));
                                    self.panels.rename_focus = true;
                                }
                                let painting = self.panels.paint_target
                                    == Some(PaintTarget::Existing(label.clone()));
                                if ui
                                    .selectable_label(painting, "Paint")
                                    .on_hover_text(format!("brush or lasso paints {label}"))
                                    .clicked()
                                {
                                    self.panels.paint_target =
                                        Some(PaintTarget::Existing(label.clone()));
                                    if self.viewport.tool == Tool::Navigate {
                                        self.viewport.tool = Tool::Brush;
                                    }
                                }
                            }
                        }
                    });
                }
                if let Some(edit) = apply {
                    self.panels.renaming = None;
                    self.edit(edit);
                    self.viewport.invalidate();
                }
                ui.horizontal(|ui| {
                    let selection = self.panels.merge_selection.clone();
                    let can_merge = selection.len() == 2;
                    let text = if can_merge {
                        format!("Merge {} into {}", selection[1], selection[0])
                    } else {
                        "Merge (tick two)".to_owned()
                    };
                    if ui.add_enabled(can_merge, egui::Button::new(text)).clicked() {
                        self.panels.merge_selection.clear();
                        self.edit(VocabEdit::Merge {
                            keep: selection[0].clone(),
                            absorb: selection[1].clone(),
                        });
                    }
                });
                ui.horizontal(|ui| {
                    let label = ui.label("New label:");
                    ui.add(
                        egui::TextEdit::singleline(&mut self.panels.new_label).desired_width(100.0),
                    )
                    .labelled_by(label.id);
                    let name = self.panels.new_label.trim().to_owned();
                    if ui
                        .add_enabled(!name.is_empty(), egui::Button::new("Split off"))
                        .on_hover_text("brush or lasso points into a new label")
                        .clicked()
                    {
                        self.panels.paint_target = Some(PaintTarget::New(name));
                        if self.viewport.tool == Tool::Navigate {
                            self.viewport.tool = Tool::Lasso;
                        }
                    }
                });
                match &self.panels.paint_target {
                    Some(PaintTarget::Existing(l)) => ui.label(format!("painting: {l}")),
                    Some(PaintTarget::New(l)) => ui.label(format!("splitting off: {l}")),
                    None => ui.label("painting: nothing"),
                };
                ui.horizontal(|ui| {
                    if ui
                        .add_enabled(self.document.history.can_undo(), egui::Button::new("Undo"))
                        .clicked()
                    {
                        self.undo();
                    }
                    if ui
                        .add_enabled(self.document.history.can_redo(), egui::Button::new("Redo"))
                        .clicked()
                    {
                        self.redo();
                    }
                    ui.label(format!("{} edits", self.document.history.edits().len()));
                });
            });
    }
}
