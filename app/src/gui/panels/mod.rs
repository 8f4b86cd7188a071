//! The window's panels, one per file, each an `impl GuiApp` block drawing one part.

mod export;
mod gains;
mod grasps;
mod menu;
mod object;
mod qd;
mod task;
mod toolbar;
mod vocabulary;
