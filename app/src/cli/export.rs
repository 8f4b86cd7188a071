//! `tagrasp export`: an existing run folder written in another format: `--mcap OUT.mcap`, the run
//! as one MCAP file with Foxglove's schemas, read from the folder's files.

use anyhow::Context as _;
use std::path::PathBuf;
use tagrasp_pipeline::catalogue::resolve_object;
use tagrasp_pipeline::export::mcap::{McapScene, check_output_path, write_mcap};
use tagrasp_pipeline::input::{LengthUnit, LoadOptions};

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
    /// The run's object, for its mesh (a run folder holds none): a bundled object, or with
    /// --mesh the name the run gave it.
    #[arg(long, value_name = "NAME")]
    pub object: Option<String>,
    /// The mesh file the run read (with --object).
    #[arg(long, value_name = "PATH", requires = "object")]
    pub mesh: Option<PathBuf>,
    /// The length unit of the --mesh file, as given to the run.
    #[arg(long, value_name = "UNIT", default_value_t = LengthUnit::Metre, requires = "mesh")]
    pub units: LengthUnit,
}

/// Runs `tagrasp export`.
pub fn run(args: Args) -> anyhow::Result<()> {
    check_output_path(&args.mcap).context("--mcap")?;
    let mut scene = McapScene::from_run_dir(&args.run)
        .with_context(|| format!("cannot read the run folder {}", args.run.display()))?;
    if let Some(name) = &args.object {
        let options = LoadOptions {
            unit: args.units,
            ..LoadOptions::default()
        };
        let object = resolve_object(name, args.mesh.as_deref(), &options)
            .with_context(|| format!("cannot load object {name:?}"))?;
        anyhow::ensure!(
            object.mesh.is_some(),
            "object {name:?} has no mesh (a point cloud): drop --object"
        );
        scene.mesh = object.mesh;
    }
    let summary = write_mcap(&args.mcap, &scene).context("--mcap")?;
    eprintln!(
        "wrote {} ({} messages, {} bytes)",
        args.mcap.display(),
        summary.messages,
        summary.bytes
    );
    Ok(())
}
