//! `tagrasp run`.

/// Arguments of `tagrasp run`.
#[derive(clap::Args, Debug, Default)]
pub struct Args {}

/// Runs `tagrasp run`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`tagrasp run` is not built yet")
}
