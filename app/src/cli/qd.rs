//! `tagrasp qd`.

/// Arguments of `tagrasp qd`.
#[derive(clap::Args, Debug, Default)]
pub struct Args {}

/// Runs `tagrasp qd`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`tagrasp qd` is not built yet")
}
