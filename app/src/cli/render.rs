//! `tagrasp render`.

/// Arguments of `tagrasp render`.
#[derive(clap::Args, Debug, Default)]
pub struct Args {}

/// Runs `tagrasp render`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`tagrasp render` is not built yet")
}
