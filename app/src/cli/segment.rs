//! `tagrasp segment`: segment an object into labelled subparts and export the annotated
//! segmentation (`segmentation.ply`, `vocabulary.json`, `views/<view>_segments.png`), written
//! as one set like every output folder.

use super::common::{LabelerKind, LlmArgs, ObjectArgs, gpu_renderer};
use anyhow::Context as _;
use std::path::PathBuf;
use tagrasp_pipeline::export::segmentation::{PlyEncoding, write_annotated_segmentation};
use tagrasp_pipeline::output::OutputDir;
use tagrasp_pipeline::pipeline::{Pipeline, PipelineConfig};
use tagrasp_pipeline::reason::offline::OfflineReasoner;
use tagrasp_pipeline::segment::{GeometricSegmenter, Segmenter};
use tagrasp_pipeline::views::ViewOptions;

/// Which segmenter to use.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SegmenterKind {
    /// The geometric default: no weights, no network.
    #[default]
    Default,
    /// SAM / MobileSAM on the views (needs the `sam` feature and --sam-weights).
    Sam,
}

/// The SAM model of `--sam-weights`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SamModel {
    /// MobileSAM (tiny ViT): fast on a CPU.
    #[default]
    Mobile,
    /// SAM ViT-B.
    VitB,
}

/// Arguments of `tagrasp segment`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The object.
    #[command(flatten)]
    pub object: ObjectArgs,
    /// Output folder.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The segmenter.
    #[arg(long, value_enum, default_value_t = SegmenterKind::Default)]
    pub segmenter: SegmenterKind,
    /// SAM or MobileSAM weights (.safetensors) for --segmenter sam.
    #[arg(long, value_name = "PATH")]
    pub sam_weights: Option<PathBuf>,
    /// Which SAM model the weights are for.
    #[arg(long, value_enum, default_value_t = SamModel::Mobile)]
    pub sam_model: SamModel,
    /// The labeler.
    #[arg(long, value_enum, default_value_t = LabelerKind::Offline)]
    pub labeler: LabelerKind,
    /// The model server of --labeler openai.
    #[command(flatten)]
    pub llm: LlmArgs,
    /// Write segmentation.ply as ascii instead of binary little endian.
    #[arg(long)]
    pub ascii: bool,
    /// Size of the views in pixels.
    #[arg(long, value_name = "PX", default_value_t = 512)]
    pub view_size: u32,
}

/// The segmenter the arguments ask for.
fn segmenter(args: &Args) -> anyhow::Result<Box<dyn Segmenter>> {
    match args.segmenter {
        SegmenterKind::Default => Ok(Box::new(GeometricSegmenter::default())),
        SegmenterKind::Sam => {
            let weights = args
                .sam_weights
                .as_ref()
                .context("--segmenter sam needs --sam-weights PATH (a SAM ViT-B or MobileSAM .safetensors file)")?;
            sam_segmenter(weights, args.sam_model)
        }
    }
}

#[cfg(feature = "sam")]
fn sam_segmenter(weights: &std::path::Path, model: SamModel) -> anyhow::Result<Box<dyn Segmenter>> {
    use tagrasp_pipeline::segment::sam::{SamOptions, SamSegmenter, SamVariant};
    let variant = match model {
        SamModel::Mobile => SamVariant::MobileSam,
        SamModel::VitB => SamVariant::VitB,
    };
    Ok(Box::new(SamSegmenter::load(
        weights,
        variant,
        SamOptions::default(),
    )?))
}

#[cfg(not(feature = "sam"))]
fn sam_segmenter(
    weights: &std::path::Path,
    _model: SamModel,
) -> anyhow::Result<Box<dyn Segmenter>> {
    anyhow::bail!(
        "--segmenter sam with {}: this build has no SAM backend (rebuild with `--features sam`)",
        weights.display()
    )
}

/// Runs `tagrasp segment`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let segmenter = segmenter(&args)?;
    let labeler = args.labeler.build(&args.llm.config()?)?;
    let output = OutputDir::begin(&args.out)?;
    let object = args.object.load()?;
    let renderer = gpu_renderer()?;
    let pipeline = Pipeline::new(
        segmenter,
        labeler,
        Box::new(OfflineReasoner),
        PipelineConfig {
            views: ViewOptions::with_size(args.view_size),
            ..PipelineConfig::default()
        },
    );
    let rendered = pipeline
        .render(&renderer.renderer, &object)
        .with_context(|| format!("cannot render the views of {:?}", object.name))?;
    let outcome = pipeline
        .segment(&object, &rendered)
        .with_context(|| format!("cannot segment {:?}", object.name))?;
    let encoding = if args.ascii {
        PlyEncoding::Ascii
    } else {
        PlyEncoding::BinaryLittleEndian
    };
    let written = write_annotated_segmentation(
        output.dir(),
        &object,
        &outcome.vocabulary,
        &rendered.views,
        encoding,
    )
    .with_context(|| format!("cannot write the segmentation into {}", args.out.display()))?;
    let written: Vec<PathBuf> = written
        .iter()
        .map(|p| args.out.join(p.strip_prefix(output.dir()).unwrap_or(p)))
        .collect();
    output.commit()?;
    println!("views rendered on {}", renderer.context.info);
    let counts = outcome.vocabulary.points_per_label();
    for (label, count) in outcome.vocabulary.labels.iter().zip(&counts) {
        println!("{label}: {count} points");
    }
    for path in written {
        println!("wrote {}", path.display());
    }
    Ok(())
}
