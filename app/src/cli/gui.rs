//! `tagrasp gui`.

use std::path::PathBuf;

/// Arguments of `tagrasp gui`.
#[derive(clap::Args, Debug, Default)]
pub struct Args {
    /// A bundled object to open, e.g. `mug`: with its bundled archive, ranked for its first task.
    #[arg(long)]
    pub object: Option<String>,
    /// The task to rank the archive for (instead of the object's first Table I task).
    #[arg(long)]
    pub task: Option<String>,
    /// An archive to open with the object (instead of its bundled one).
    #[arg(long)]
    pub archive: Option<PathBuf>,
    /// A project file to open.
    #[arg(long)]
    pub project: Option<PathBuf>,
    /// Always use the in-window file picker, never the system's dialog.
    #[arg(long)]
    pub builtin_file_dialogs: bool,
    /// Save a screenshot of the window (PNG) once the object is shown.
    #[arg(long)]
    pub screenshot: Option<PathBuf>,
    /// Close the window after saving the screenshot.
    #[arg(long, requires = "screenshot")]
    pub exit_after_screenshot: bool,
}

/// Runs `tagrasp gui`.
pub fn run(args: Args) -> anyhow::Result<()> {
    tagrasp::gui::run(tagrasp::gui::GuiOptions {
        object: args.object,
        task: args.task,
        archive: args.archive,
        project: args.project,
        file_dialogs: if args.builtin_file_dialogs {
            tagrasp::gui::FileDialogs::InWindow
        } else {
            tagrasp::gui::FileDialogs::Native
        },
        screenshot: args.screenshot,
        exit_after_screenshot: args.exit_after_screenshot,
    })
}
