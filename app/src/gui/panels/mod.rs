//! The window's panels, one per file, each an `impl GuiApp` block drawing one part.

mod export;
pub mod file_picker;
mod gains;
mod grasps;
pub mod legend;
mod menu;
mod object;
mod qd;
mod task;
mod toolbar;
mod vocabulary;
