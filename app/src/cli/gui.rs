//! `tagrasp gui`.

/// Arguments of `tagrasp gui`.
#[derive(clap::Args, Debug, Default)]
pub struct Args {}

/// Runs `tagrasp gui`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`tagrasp gui` is not built yet")
}
