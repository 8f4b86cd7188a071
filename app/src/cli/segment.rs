//! `tagrasp segment`.

/// Arguments of `tagrasp segment`.
#[derive(clap::Args, Debug, Default)]
pub struct Args {}

/// Runs `tagrasp segment`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`tagrasp segment` is not built yet")
}
