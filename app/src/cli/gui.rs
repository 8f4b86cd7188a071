//! `tagrasp gui`.

use std::path::PathBuf;

/// Arguments of `tagrasp gui`.
#[derive(clap::Args, Debug, Default)]
pub struct Args {
    /// A bundled object to open, e.g. `mug`.
    #[arg(long)]
    pub object: Option<String>,
    /// A project file to open.
    #[arg(long)]
    pub project: Option<PathBuf>,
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
        project: args.project,
        screenshot: args.screenshot,
        exit_after_screenshot: args.exit_after_screenshot,
    })
}
