//! `tagrasp run`: the arguments, the input checks and the output folder around
//! [`Pipeline::run`] and [`Pipeline::export`].

use super::common::{
    Interrupted, LabelerKind, LlmArgs, ObjectArgs, cancel_on_ctrl_c, gpu_renderer, parse_scoring,
};
use anyhow::Context as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use tagrasp_pipeline::export::mcap;
use tagrasp_pipeline::output::OutputDir;
use tagrasp_pipeline::plan::{ObjectPlacement, PlanConfig};
use tagrasp_pipeline::qd::QdConfig;
use tagrasp_pipeline::reason::{ReasonerSpec, check_task};
use tagrasp_pipeline::run::{PlanSummary, Stage};
use tagrasp_pipeline::score::{ScoreConfig, Scoring};
use tagrasp_pipeline::segment::GeometricSegmenter;
use tagrasp_pipeline::views::ViewOptions;
use tagrasp_pipeline::{Archive, Object, Pipeline, PipelineConfig};

/// The last stage to run.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Until {
    /// Views only.
    Render,
    /// Up to the vocabulary.
    Segment,
    /// Up to L_grasp / L_task.
    Reason,
    /// Up to the QD archive (searched, or --archive).
    Qd,
    /// Up to the ranking and g*.
    Score,
}

impl Until {
    /// The pipeline's stage.
    fn stage(self) -> Stage {
        match self {
            Self::Render => Stage::Render,
            Self::Segment => Stage::Segment,
            Self::Reason => Stage::Reason,
            Self::Qd => Stage::Qd,
            Self::Score => Stage::Score,
        }
    }
}

/// Arguments of `tagrasp run`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The object.
    #[command(flatten)]
    pub object: ObjectArgs,
    /// The task, e.g. "pour" or "hand over".
    #[arg(long)]
    pub task: String,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// A grasp archive instead of generating one: `archive.json`, or a QD-Grasp-6DoF success
    /// archive (`.npz`, read for the Panda hand with 1 cm cells).
    #[arg(long, conflicts_with = "evals")]
    pub archive: Option<PathBuf>,
    /// Use --archive even when it names another object or its grasps lie off this object's
    /// surface (by default such an archive is refused).
    #[arg(long, requires = "archive")]
    pub force_archive: bool,
    /// QD evaluations when generating the archive.
    #[arg(long, default_value_t = 20_000)]
    pub evals: u64,
    /// The labeler.
    #[arg(long, value_enum, default_value_t = LabelerKind::Offline)]
    pub labeler: LabelerKind,
    /// The reasoner: `offline` or `openai[:model]` (the server, model and cache of
    /// --labeler openai; `:model` overrides the model).
    #[arg(long, default_value = "offline")]
    pub reasoner: String,
    /// The model server of --labeler openai and --reasoner openai.
    #[command(flatten)]
    pub llm: LlmArgs,
    /// K_force.
    #[arg(long, default_value_t = 10.0)]
    pub k_force: f32,
    /// K_dist.
    #[arg(long, default_value_t = 1.0)]
    pub k_dist: f32,
    /// Use the normalised score (F / max F, d_task / object diagonal).
    #[arg(long)]
    pub normalize: bool,
    /// The ranking: `clearance` (the default: the finger pads on L_grasp alone, force as a
    /// threshold, then the distance from L_task), `paper` (the paper's C(g,T) = K_force F +
    /// K_dist d_task, weighed by --k-force, --k-dist and --normalize), `threshold` (force as a
    /// threshold, then distance) or `lexicographic` (distance, then force).
    #[arg(long, value_name = "SCORING", default_value = "clearance", value_parser = parse_scoring)]
    pub score: Scoring,
    /// Stop after this stage.
    #[arg(long, value_enum, default_value_t = Until::Score)]
    pub until: Until,
    /// Side of the views in pixels.
    #[arg(long, default_value_t = 512)]
    pub view_size: u32,
    /// Plan the arm's motion to g* (the next grasp in rank when g* is unreachable), writing
    /// `plan.json`; needs every stage up to score.
    #[arg(long)]
    pub plan: bool,
    /// With --plan: try at most this many grasps on L_grasp, best first.
    #[arg(long, default_value_t = PipelineConfig::default().plan_tries, value_name = "N")]
    pub plan_tries: usize,
    /// With --plan: where the centre of the object's bounding box stands on the table, in the
    /// robot base frame (m).
    #[arg(long, value_name = "X,Y", default_value = "0.5,0", value_parser = parse_xy, allow_hyphen_values = true)]
    pub object_xy: [f32; 2],
    /// With --plan: the object's turn about the vertical axis on the table (degrees), e.g. 180
    /// to face a mug's handle (its +x) towards the arm.
    #[arg(
        long,
        default_value_t = 0.0,
        value_name = "DEG",
        allow_negative_numbers = true
    )]
    pub object_yaw_deg: f32,
    /// Print the run summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Also write the run as one MCAP file (Foxglove schemas: the labelled points, the parts,
    /// the ranked grasps, g*'s hand and the plan over time) at this path; needs the segment
    /// stage.
    #[arg(long, value_name = "PATH")]
    pub mcap: Option<PathBuf>,
}

/// `--object-xy`'s value: two finite numbers `X,Y` (metres).
fn parse_xy(text: &str) -> Result<[f32; 2], String> {
    let numbers: Vec<f32> = text
        .split(',')
        .map(|t| t.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{e}: give two numbers, X,Y in metres"))?;
    match numbers[..] {
        [x, y] if x.is_finite() && y.is_finite() => Ok([x, y]),
        [_, _] => Err("X and Y must be finite".to_owned()),
        _ => Err(format!(
            "{} numbers: give two, X,Y in metres",
            numbers.len()
        )),
    }
}

/// Reads `--archive` (an `archive.json` or a QD-Grasp-6DoF `.npz`) and checks that it fits
/// `object` unless `force`.
fn read_archive(path: &Path, object: &Object, force: bool) -> anyhow::Result<Archive> {
    let is_npz = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("npz"));
    let archive = if is_npz {
        let gripper = tagrasp_pipeline::hand::PandaHand::default().spec();
        tagrasp_pipeline::archive::npz::read(path, &gripper, 0.01)
    } else {
        tagrasp_pipeline::archive::json::read(path)
    }?;
    if let Err(mismatch) = archive.check_fits(object) {
        if !force {
            anyhow::bail!(
                "{}: {mismatch} (--force-archive uses it anyway)",
                path.display()
            );
        }
        tracing::warn!(archive = %path.display(), "{mismatch}; used anyway (--force-archive)");
    }
    Ok(archive)
}

/// Runs `tagrasp run`. Every input (task, output folder, archive, model server, plan
/// placement) is checked before the first stage; the run's files land as one set.
pub fn run(args: Args) -> anyhow::Result<()> {
    check_task(&args.task).context("--task")?;
    if args.plan && args.until != Until::Score {
        anyhow::bail!("--plan needs every stage up to score (drop --until)");
    }
    let [x, y] = args.object_xy;
    if !args.object_yaw_deg.is_finite() {
        anyhow::bail!("--object-yaw-deg must be a finite number");
    }
    if let Some(path) = &args.mcap {
        if args.until == Until::Render {
            anyhow::bail!("--mcap needs the segment stage (drop --until render)");
        }
        mcap::check_output_path(path).context("--mcap")?;
    }
    let output = OutputDir::begin(&args.out)?;
    let object = args.object.load()?;
    let given_archive = match &args.archive {
        Some(path) => Some(read_archive(path, &object, args.force_archive)?),
        None => None,
    };
    let llm = args.llm.config()?;
    let labeler = args.labeler.build(&llm)?;
    let reasoner = ReasonerSpec::parse(&args.reasoner, &llm)?.build()?;
    let cancel = cancel_on_ctrl_c();
    let renderer = gpu_renderer()?;
    let seed = args.object.seed;
    let mut qd = QdConfig {
        evaluations: args.evals,
        seed,
        ..QdConfig::default()
    };
    // A plan puts the object on a table: search only grasps the arm can approach.
    qd.physics.table = args.plan;
    let config = PipelineConfig {
        views: ViewOptions::with_size(args.view_size),
        qd,
        score: ScoreConfig {
            scoring: args.score,
            k_force: args.k_force,
            k_dist: args.k_dist,
            normalized: args.normalize,
        },
        seed,
        plan: PlanConfig {
            seed,
            placement: ObjectPlacement {
                position_xy: [x, y],
                yaw_rad: args.object_yaw_deg.to_radians(),
                base_from_object: None,
            },
            ..PlanConfig::default()
        },
        plan_tries: args.plan_tries,
        ..PipelineConfig::default()
    };
    let pipeline = Pipeline::new(
        Box::new(GeometricSegmenter::default()),
        labeler,
        reasoner,
        config,
    );
    let until = if args.plan {
        Stage::Plan
    } else {
        args.until.stage()
    };
    let outcome = pipeline.run(
        &renderer.renderer,
        &object,
        &args.task,
        given_archive,
        until,
        &|_| {},
        cancel,
    );
    if cancel.load(Ordering::Relaxed) {
        return Err(Interrupted {
            detail: format!("; the previous files in {} were kept", args.out.display()),
        }
        .into());
    }
    let mut outputs = outcome.with_context(|| format!("run of {:?}", object.name))?;
    let files = pipeline
        .export(&outputs, &object, output.dir())
        .with_context(|| format!("run of {:?}", object.name))?;
    outputs.summary.add_files(output.dir(), &files);
    output.commit()?;
    if let Some(path) = &args.mcap {
        mcap::write_run_mcap(path, &outputs, &object)
            .with_context(|| format!("run of {:?}: --mcap", object.name))?;
        if !args.json {
            eprintln!("wrote {}", path.display());
        }
    }
    let summary = outputs.summary;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        for f in &summary.files {
            eprintln!("wrote {}", args.out.join(f).display());
        }
    }
    if let Some(plan) = &summary.plan {
        report_plan(plan, &args.out)?;
    }
    Ok(())
}

/// Prints the plan stage's outcome on stderr: each unreachable grasp and why, then the planned
/// one; an error when no tried grasp is reachable.
fn report_plan(plan: &PlanSummary, out: &Path) -> anyhow::Result<()> {
    for u in &plan.unreachable {
        eprintln!(
            "grasp of rank {} (archive #{}) unreachable: {}",
            u.rank, u.archive_index, u.reason
        );
    }
    match (plan.planned_rank, plan.planned_archive_index) {
        (Some(rank), Some(index)) => {
            eprintln!(
                "planned grasp of rank {rank} (archive #{index}), {:.2} s of motion: {}",
                plan.duration_s.unwrap_or(0.0),
                out.join("plan.json").display()
            );
            Ok(())
        }
        _ if plan.tried == 0 => anyhow::bail!("no grasp on L_grasp to plan (no g*)"),
        _ => anyhow::bail!(
            "none of the {} best grasps on L_grasp is reachable (see above); no plan.json",
            plan.tried
        ),
    }
}
