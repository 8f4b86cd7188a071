//! `tagrasp eval`: the paper's evaluation against ground truth in the formats of `gt/README.md`.

use super::common::gpu_renderer;
use anyhow::{Context as _, bail};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tagrasp_pipeline::archive::json;
use tagrasp_pipeline::catalogue::Catalogue;
use tagrasp_pipeline::eval::{self, Preferences};
use tagrasp_pipeline::input::{LoadOptions, load_object};
use tagrasp_pipeline::pipeline::{GpuRenderer, Pipeline, PipelineConfig};
use tagrasp_pipeline::reason::ReasonerSpec;
use tagrasp_pipeline::score::Scoring;
use tagrasp_pipeline::{Object, Vocabulary};

/// Which segmentation the predicted grasp regions come from.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SegmentationSource {
    /// The pipeline's default segment stage (geometric segmenter, offline labeler, projection
    /// of the wgpu renderer's views), as `tagrasp segment` does.
    #[default]
    Pipeline,
    /// The ground-truth parts themselves: measures the reasoner alone.
    Gt,
}

/// Arguments of `tagrasp eval`.
#[derive(clap::Args, Debug, Default)]
pub struct Args {
    /// Folder with `parts.json` and `tasks.json`, and any `<prefix>-parts.json` /
    /// `<prefix>-tasks.json` pairs beside them (the development set's `extra-*.json`), merged
    /// (default: `$TAGRASP_GT_DIR`, else `assets/gt`, the repository's copy of the development
    /// set, 41 combinations).
    #[arg(long)]
    pub gt: Option<PathBuf>,
    /// Folder of the ground truth's meshes (the YCB files named in `parts.json`); default the
    /// bundled `assets/ycb`.
    #[arg(long)]
    pub meshes: Option<PathBuf>,
    /// Only these objects (comma-separated); all of the ground truth by default.
    #[arg(long, value_delimiter = ',')]
    pub objects: Vec<String>,
    /// Where the segmentation comes from.
    #[arg(long, value_enum, default_value_t = SegmentationSource::Pipeline)]
    pub segmentation: SegmentationSource,
    /// The reasoner: `offline` or `openai[:model]`.
    #[arg(long, default_value = "offline")]
    pub reasoner: String,
    /// Ask the reasoner this many times per combination and average (the paper used 10).
    #[arg(long, default_value_t = 1)]
    pub runs: usize,
    /// Cache folder for the openai reasoner's replies (default: $TAGRASP_CACHE_DIR, else
    /// ~/.cache/tagrasp).
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// Points sampled per mesh.
    #[arg(long, default_value_t = 20_000)]
    pub points: usize,
    /// Seed of the sampling.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// A `tagrasp-preferences/1` file: adds the one-sided binomial test of each study.
    #[arg(long)]
    pub preferences: Option<PathBuf>,
    /// Also rank each object's archive (`<archives>/<object>.json`) with every scoring and
    /// check g* against the grasp region: the share of combinations whose g*'s finger pads
    /// close on points of weight at least 0.5, and g*'s distance from L_task.
    #[arg(long)]
    pub grasps: bool,
    /// With --grasps: the folder of the archives (default: the bundled `assets/archives`).
    #[arg(long, value_name = "DIR")]
    pub archives: Option<PathBuf>,
    /// Print the report as JSON (`tagrasp-eval/1`) instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The ground-truth folder to use.
pub fn gt_dir(given: Option<&Path>) -> anyhow::Result<PathBuf> {
    if let Some(d) = given {
        return Ok(d.to_path_buf());
    }
    let mut candidates = Vec::new();
    if let Ok(d) = std::env::var("TAGRASP_GT_DIR") {
        candidates.push(PathBuf::from(d));
    }
    if let Ok(assets) = Catalogue::assets_dir() {
        candidates.push(assets.join("gt"));
    }
    candidates.push(PathBuf::from("assets/gt"));
    candidates
        .iter()
        .find(|d| d.join("tasks.json").is_file())
        .cloned()
        .with_context(|| format!("no ground truth found (looked in {candidates:?}); give --gt DIR"))
}

/// The offline pipeline's render and segment stages on the wgpu renderer's views.
fn segment_default(object: &Object, renderer: &GpuRenderer) -> Result<Vocabulary, String> {
    let pipeline = Pipeline::offline(PipelineConfig::default());
    let rendered = pipeline
        .render(&renderer.renderer, object)
        .map_err(|e| e.to_string())?;
    pipeline
        .segment(object, &rendered)
        .map(|s| s.vocabulary)
        .map_err(|e| e.to_string())
}

/// Runs `tagrasp eval`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let gt = gt_dir(args.gt.as_deref())?;
    let eval::GroundTruth { parts, tasks } = eval::load_dir(&gt)?;
    let mut llm = tagrasp_pipeline::llm::LlmConfig::from_env()?;
    if let Some(cache) = &args.cache {
        llm.cache_dir = Some(cache.clone());
    }
    let spec = ReasonerSpec::parse(&args.reasoner, &llm)?;
    let reasoner = spec.build()?;
    let load = LoadOptions {
        num_points: args.points,
        seed: args.seed,
        ..LoadOptions::default()
    };
    let meshes = match &args.meshes {
        Some(d) => d.clone(),
        None => Catalogue::assets_dir()?.join("ycb"),
    };
    let segmentation = match args.segmentation {
        SegmentationSource::Gt => "ground truth",
        SegmentationSource::Pipeline => "pipeline (geometric segmenter, offline labeler)",
    };
    let renderer = match args.segmentation {
        SegmentationSource::Gt => None,
        SegmentationSource::Pipeline => Some(gpu_renderer()?),
    };
    let mut prepared: BTreeMap<String, (Object, Vocabulary)> = BTreeMap::new();
    let mut report = eval::run_eval(
        &parts,
        &tasks,
        &args.objects,
        segmentation,
        reasoner.as_ref(),
        args.runs,
        |name, gt_object| {
            let mesh = meshes.join(&gt_object.mesh);
            let object = load_object(&mesh, name, &load).map_err(|e| e.to_string())?;
            let vocabulary = match args.segmentation {
                SegmentationSource::Gt => eval::gt_vocabulary(gt_object, &object.points),
                SegmentationSource::Pipeline => match &renderer {
                    Some(r) => segment_default(&object, r)?,
                    None => return Err("no renderer for the pipeline segmentation".to_owned()),
                },
            };
            tracing::info!(
                "{name}: {} labels {:?}",
                vocabulary.labels.len(),
                vocabulary.labels
            );
            let points = object.points.clone();
            prepared.insert(name.to_owned(), (object, vocabulary.clone()));
            Ok((points, vocabulary))
        },
    )?;
    if args.grasps {
        let archives = match &args.archives {
            Some(d) => d.clone(),
            None => Catalogue::assets_dir()?.join("archives"),
        };
        let grasps = eval::run_grasp_eval(
            &parts,
            &tasks,
            &args.objects,
            segmentation,
            reasoner.as_ref(),
            &Scoring::ALL,
            |name, _| {
                let (object, vocabulary) = prepared
                    .remove(name)
                    .ok_or_else(|| "not segmented".to_owned())?;
                let path = archives.join(format!("{name}.json"));
                let archive = json::read(&path).map_err(|e| e.to_string())?;
                Ok((object, vocabulary, archive))
            },
        )
        .context("ranking the archives")?;
        report.grasps = Some(grasps);
    }
    if let Some(path) = &args.preferences {
        report.preferences = Preferences::load(path)?.test();
    }
    if report.combinations.is_empty() {
        bail!("no object-task combination to evaluate in {}", gt.display());
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.table());
        if let Some(grasps) = &report.grasps {
            print!("{}", grasps.table());
        }
    }
    Ok(())
}
