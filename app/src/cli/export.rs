//! `tagrasp export`: an existing run folder written in another format: `--mcap OUT.mcap`, the run
//! as one MCAP file with Foxglove's schemas, read from the folder's files.

use anyhow::Context as _;
use std::path::PathBuf;
use tagrasp_pipeline::export::mcap::{McapScene, check_output_path, write_mcap};

/// Arguments of `tagrasp export`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The run folder (`tagrasp run --out`): `segmentation.ply` and `vocabulary.json`, with
    /// `task.json`, `grasps.json` and `plan.json` when the run has them.
    #[arg(long, value_name = "DIR")]
    pub run: PathBuf,
    /// Write the run as one MCAP file at this path.
    #[arg(long, value_name = "PATH")]
    pub mcap: PathBuf,
}

/// Runs `tagrasp export`.
pub fn run(args: Args) -> anyhow::Result<()> {
    check_output_path(&args.mcap).context("--mcap")?;
    let scene = McapScene::from_run_dir(&args.run)
        .with_context(|| format!("cannot read the run folder {}", args.run.display()))?;
    let summary = write_mcap(&args.mcap, &scene).context("--mcap")?;
    eprintln!(
        "wrote {} ({} messages, {} bytes)",
        args.mcap.display(),
        summary.messages,
        summary.bytes
    );
    Ok(())
}
