//! The operator GUI: an eframe window around the 3D viewport, with panels for the object, the
//! vocabulary, the task, the gains, the ranked grasps, QD generation and export.

pub mod app;
pub mod callback;
pub mod camera;
pub mod document;
pub mod edits;
pub mod glyphs;
pub mod palette;
mod panels;
pub mod pipeline_jobs;
pub mod project_file;
pub mod scene;
pub mod viewport;

pub use app::{FileDialogs, GuiApp, GuiOptions};
pub use panels::file_picker::{FilePicker, PickPurpose};
pub use panels::legend::legend_contents;

/// The window options: wgpu renderer, no depth buffer (the viewport renderer has its own).
pub fn native_options() -> eframe::NativeOptions {
    eframe::NativeOptions {
        renderer: eframe::Renderer::Wgpu,
        viewport: egui::ViewportBuilder::default()
            .with_title("tagrasp")
            .with_inner_size([1400.0, 860.0])
            .with_drag_and_drop(true),
        depth_buffer: 0,
        multisampling: 0,
        ..Default::default()
    }
}

/// Opens the window and runs until it is closed.
pub fn run(options: GuiOptions) -> anyhow::Result<()> {
    eframe::run_native(
        "tagrasp",
        native_options(),
        Box::new(move |cc| Ok(Box::new(GuiApp::new(cc, options)))),
    )
    .map_err(|e| anyhow::anyhow!("the window failed: {e}"))
}
