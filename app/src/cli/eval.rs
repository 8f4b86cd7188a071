//! `tagrasp eval`.

/// Arguments of `tagrasp eval`.
#[derive(clap::Args, Debug, Default)]
pub struct Args {}

/// Runs `tagrasp eval`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`tagrasp eval` is not built yet")
}
