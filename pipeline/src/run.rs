//! The full pipeline run: render, segment, label, reason, QD, score, plan, export.
//!
//! Each stage is a plain function of data (so the GUI re-runs only what an edit invalidates: a
//! new task re-runs [`reason_stage`] and [`score_stage`], new gains only [`score_stage`]).
//! [`StageTimer`] records one line per stage with its wall time, and [`RunSummary`] is what
//! `tagrasp run --json` prints.

use crate::export::run::{RankingFile, RunFileError, TaskFile, write_grasp_views};
use crate::plan::{GraspCandidate, PlanConfig, plan_first_reachable, write_plan};
use crate::reason::{ReasonError, Reasoner};
use crate::score::{Ranking, ScoreConfig, ScoreError, score_archive};
use crate::{Archive, Object, Pose, TaskParts, ViewImage, Vocabulary};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The stages, in order; `--until` stops after one of them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Stage {
    /// PCA views.
    Render,
    /// Segments, labels and the projected vocabulary.
    Segment,
    /// L_grasp and L_task.
    Reason,
    /// The QD archive (generated or loaded).
    Qd,
    /// C(g, T), the ranking and g*.
    Score,
    /// Arm motion to g*.
    Plan,
}

impl Stage {
    /// Lower-case name, as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Render => "render",
            Self::Segment => "segment",
            Self::Reason => "reason",
            Self::Qd => "qd",
            Self::Score => "score",
            Self::Plan => "plan",
        }
    }
}

/// Why a stage failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Reasoning failed.
    #[error("reason: {0}")]
    Reason(#[from] ReasonError),
    /// Scoring failed.
    #[error("score: {0}")]
    Score(#[from] ScoreError),
    /// Writing or reading a run file failed.
    #[error("export: {0}")]
    Files(#[from] RunFileError),
    /// Another stage failed (its message).
    #[error("{stage}: {message}")]
    Stage {
        /// The stage.
        stage: &'static str,
        /// What failed.
        message: String,
    },
}

/// Wall time of one stage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageTiming {
    /// Stage name.
    pub stage: String,
    /// Seconds.
    pub seconds: f64,
    /// A short note (e.g. "20000 points, 3 labels").
    pub note: String,
}

/// Times stages and logs one line per stage.
#[derive(Debug, Default)]
pub struct StageTimer {
    /// The stages timed so far.
    pub timings: Vec<StageTiming>,
}

impl StageTimer {
    /// Runs `f` as stage `stage`; logs `<stage> <seconds> s <note>`; `note` describes the output.
    pub fn time<T, E>(
        &mut self,
        stage: &str,
        f: impl FnOnce() -> Result<T, E>,
        note: impl FnOnce(&T) -> String,
    ) -> Result<T, E> {
        let start = Instant::now();
        let out = f()?;
        let seconds = start.elapsed().as_secs_f64();
        let note = note(&out);
        tracing::info!("{stage:<8} {seconds:>8.3} s  {note}");
        self.timings.push(StageTiming {
            stage: stage.to_owned(),
            seconds,
            note,
        });
        Ok(out)
    }
}

/// The reason stage: L_grasp and L_task from the vocabulary's labels (sizes break ties).
pub fn reason_stage(
    reasoner: &dyn Reasoner,
    object: &Object,
    vocabulary: &Vocabulary,
    task: &str,
) -> Result<TaskParts, RunError> {
    let sizes = vocabulary.points_per_label();
    let parts = reasoner.reason_with_sizes(&object.name, task, &vocabulary.labels, &sizes)?;
    Ok(parts)
}

/// The score stage: the ranking and a seeded control group of `control_group` grasps.
pub fn score_stage(
    object: &Object,
    vocabulary: &Vocabulary,
    archive: &Archive,
    parts: &TaskParts,
    config: &ScoreConfig,
    control_group: usize,
    seed: u64,
) -> Result<(Ranking, Vec<usize>), RunError> {
    let ranking = score_archive(
        object,
        vocabulary,
        archive,
        &parts.grasp_label,
        &parts.task_label,
        config,
    )?;
    if ranking.best().is_none() {
        tracing::warn!(
            "no successful grasp of the {} grasps lies on {:?}: there is no g*",
            archive.grasps.len(),
            parts.grasp_label
        );
    }
    let control = ranking.control_group(archive, control_group, seed);
    Ok((ranking, control))
}

/// Writes `task.json`.
pub fn export_task(dir: &Path, object: &Object, parts: &TaskParts) -> Result<PathBuf, RunError> {
    let path = dir.join("task.json");
    TaskFile::new(&object.name, parts).write(&path)?;
    Ok(path)
}

/// Writes `grasps.json` and `views/<view>_grasps.png` (the best `top_n` grasps drawn).
pub fn export_ranking(
    dir: &Path,
    object: &Object,
    parts: &TaskParts,
    archive: &Archive,
    vocabulary: &Vocabulary,
    ranking: &Ranking,
    control: &[usize],
    views: &[ViewImage],
    top_n: usize,
) -> Result<Vec<PathBuf>, RunError> {
    let path = dir.join("grasps.json");
    RankingFile::new(
        &object.name,
        &parts.task,
        archive,
        vocabulary,
        ranking,
        control,
    )?
    .write(&path)?;
    let mut files = vec![path];
    files.extend(write_grasp_views(dir, views, archive, ranking, top_n)?);
    Ok(files)
}

/// g* as the summary shows it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BestGrasp {
    /// Index in the archive.
    pub archive_index: usize,
    /// C(g*, T).
    pub score: f32,
    /// Contact force (N).
    pub force: f32,
    /// Distance to L_task (m).
    pub d_task: f32,
    /// `object_from_hand`.
    pub pose: Pose,
}

/// A grasp the plan stage tried and could not reach.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UnreachableGrasp {
    /// Its rank (0 = g*).
    pub rank: usize,
    /// Its index in the archive.
    pub archive_index: usize,
    /// Why it cannot be planned (the planner's error).
    pub reason: String,
}

/// The plan stage's outcome: the planned grasp (g* or the next reachable one in rank order), and
/// why each grasp ranked before it failed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanSummary {
    /// Grasps tried (in rank order, on L_grasp only).
    pub tried: usize,
    /// Rank of the planned grasp (0 = g*); `None` when no tried grasp is reachable.
    pub planned_rank: Option<usize>,
    /// Archive index of the planned grasp.
    pub planned_archive_index: Option<usize>,
    /// Duration of the planned motion (s).
    pub duration_s: Option<f64>,
    /// The grasps before the planned one (or all tried) that cannot be reached, and why.
    pub unreachable: Vec<UnreachableGrasp>,
}

/// What `tagrasp run --json` prints (format `tagrasp-run/1`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// `"tagrasp-run/1"`.
    pub format: String,
    /// Object name.
    pub object: String,
    /// Task.
    pub task: String,
    /// The last stage run.
    pub until: Stage,
    /// Vocabulary labels (when segmented).
    pub labels: Vec<String>,
    /// The reasoner's answer (when reasoned).
    pub task_parts: Option<TaskParts>,
    /// Grasps in the archive (when scored).
    pub grasps: usize,
    /// Grasps on L_grasp (score > 0).
    pub on_grasp_part: usize,
    /// g*.
    pub best: Option<BestGrasp>,
    /// The control group's archive indices.
    pub control_group: Vec<usize>,
    /// The score's configuration.
    pub score: Option<ScoreConfig>,
    /// The plan stage's outcome (when planned).
    #[serde(default)]
    pub plan: Option<PlanSummary>,
    /// Per-stage wall times.
    pub timings: Vec<StageTiming>,
    /// Files written, relative to the output folder, sorted.
    pub files: Vec<String>,
    /// What the user should know about the inputs (an unknown task, ...), also logged.
    #[serde(default)]
    pub warnings: Vec<String>,
}

impl RunSummary {
    /// A summary with nothing run yet.
    pub fn new(object: &str, task: &str) -> Self {
        Self {
            format: "tagrasp-run/1".to_owned(),
            object: object.to_owned(),
            task: task.to_owned(),
            until: Stage::Render,
            labels: Vec::new(),
            task_parts: None,
            grasps: 0,
            on_grasp_part: 0,
            best: None,
            control_group: Vec::new(),
            score: None,
            plan: None,
            timings: Vec::new(),
            files: Vec::new(),
            warnings: Vec::new(),
        }
    }

    /// Records the ranking's outcome.
    pub fn set_ranking(&mut self, archive: &Archive, ranking: &Ranking, control: &[usize]) {
        self.grasps = archive.grasps.len();
        self.on_grasp_part = ranking.num_on_grasp_part();
        self.control_group = control.to_vec();
        self.score = Some(ranking.config);
        self.best = ranking.best().and_then(|b| {
            archive.grasps.get(b.archive_index).map(|g| BestGrasp {
                archive_index: b.archive_index,
                score: b.score,
                force: g.force,
                d_task: b.d_task,
                pose: Pose::from(&g.object_from_hand),
            })
        });
    }

    /// Records written files relative to `dir` (sorted, no duplicates).
    pub fn add_files(&mut self, dir: &Path, files: &[PathBuf]) {
        for f in files {
            let rel = f.strip_prefix(dir).unwrap_or(f).display().to_string();
            if !self.files.contains(&rel) {
                self.files.push(rel);
            }
        }
        self.files.sort();
    }
}

/// What a run does after reasoning, and how it scores.
#[derive(Clone, Debug, PartialEq)]
pub struct RunConfig {
    /// The task, e.g. `"pour"`.
    pub task: String,
    /// The last stage to run.
    pub until: Stage,
    /// Gains of the score.
    pub score: ScoreConfig,
    /// Size of the control group (the paper used 3).
    pub control_group: usize,
    /// Seed of the control group.
    pub seed: u64,
    /// Grasps drawn on `views/<view>_grasps.png`.
    pub top_n_drawn: usize,
    /// Plan the arm's motion to g* (only with `until` = [`Stage::Plan`]).
    pub plan: bool,
    /// At most this many grasps on L_grasp are tried, in rank order, until one is reachable.
    pub plan_tries: usize,
}

impl RunConfig {
    /// The defaults for a task: every stage up to score, the default scoring
    /// ([`crate::score::Scoring::Clearance`]; the paper's gains for `paper`), 3 control grasps,
    /// seed 0, the 10 best grasps drawn.
    pub fn new(task: &str) -> Self {
        Self {
            task: task.to_owned(),
            until: Stage::Score,
            score: ScoreConfig::default(),
            control_group: 3,
            seed: 0,
            top_n_drawn: 10,
            plan: false,
            plan_tries: 10,
        }
    }
}

/// The render stage's function: the views of an object.
pub type RenderFn<'a> = &'a dyn Fn(&Object) -> Result<Vec<ViewImage>, String>;
/// The segment stage's function: the vocabulary and the files written into the folder.
pub type SegmentFn<'a> =
    &'a dyn Fn(&Object, &[ViewImage], &Path) -> Result<(Vocabulary, Vec<PathBuf>), String>;
/// The QD stage's function: the archive (generated or loaded) and the files written.
pub type ArchiveFn<'a> = &'a dyn Fn(&Object, &Path) -> Result<(Archive, Vec<PathBuf>), String>;
/// The plan stage's function: given archive indices in rank order, plans the first reachable one
/// (writing `plan.json`); returns the outcome and the files written. [`plan_stage`] is the one the
/// CLI uses.
pub type PlanFn<'a> =
    &'a dyn Fn(&Object, &Archive, &[usize], &Path) -> Result<(PlanSummary, Vec<PathBuf>), String>;

/// The plan stage: plans the grasps `ranked` (archive indices, best first) in order until one is
/// reachable, writes its plan to `out/plan.json`, and logs each unreachable grasp with its reason.
/// No file is written when none is reachable (the summary says why for each).
pub fn plan_stage(
    object: &Object,
    archive: &Archive,
    ranked: &[usize],
    cfg: &PlanConfig,
    out: &Path,
) -> Result<(PlanSummary, Vec<PathBuf>), RunError> {
    let candidates = ranked
        .iter()
        .map(|&i| {
            archive
                .grasps
                .get(i)
                .map(|g| GraspCandidate {
                    index: i,
                    object_from_hand: g.object_from_hand,
                    width_m: g.width,
                })
                .ok_or_else(|| RunError::Stage {
                    stage: "plan",
                    message: format!(
                        "grasp {i} is not in the archive ({} grasps)",
                        archive.grasps.len()
                    ),
                })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let (planned, failures) = plan_first_reachable(object, &candidates, cfg);
    let rank_of = |index: usize| ranked.iter().position(|&i| i == index).unwrap_or(0);
    let unreachable: Vec<UnreachableGrasp> = failures
        .into_iter()
        .map(|(index, error)| {
            let grasp = UnreachableGrasp {
                rank: rank_of(index),
                archive_index: index,
                reason: error.to_string(),
            };
            tracing::warn!(
                rank = grasp.rank,
                archive_index = index,
                reason = %grasp.reason,
                "grasp unreachable"
            );
            grasp
        })
        .collect();
    let mut summary = PlanSummary {
        tried: unreachable.len() + usize::from(planned.is_some()),
        planned_rank: None,
        planned_archive_index: None,
        duration_s: None,
        unreachable,
    };
    let mut files = Vec::new();
    if let Some((index, plan)) = planned {
        let path = out.join("plan.json");
        write_plan(&path, &plan).map_err(|e| RunError::Stage {
            stage: "plan",
            message: e.to_string(),
        })?;
        summary.planned_rank = Some(rank_of(index));
        summary.planned_archive_index = Some(index);
        summary.duration_s = Some(plan.duration_s());
        files.push(path);
    }
    Ok((summary, files))
}

/// The stages a run delegates: each returns its output and the files it wrote (in `out`).
/// Errors are messages (each stage has its own error type; the run names the stage).
pub struct StageFns<'a> {
    /// Render the views.
    pub render: RenderFn<'a>,
    /// Segment, label and project; may write `segmentation.ply`, `vocabulary.json`, view PNGs.
    pub segment: SegmentFn<'a>,
    /// Generate or load the archive (may write `archive.json`).
    pub archive: ArchiveFn<'a>,
    /// Plan the approach to a grasp of the archive (writes `plan.json`).
    pub plan: Option<PlanFn<'a>>,
}

/// What a run produced (everything the GUI needs to show it).
#[derive(Clone, Debug, Default)]
pub struct RunOutputs {
    /// The views.
    pub views: Vec<ViewImage>,
    /// The vocabulary.
    pub vocabulary: Option<Vocabulary>,
    /// L_grasp, L_task.
    pub task_parts: Option<TaskParts>,
    /// The archive.
    pub archive: Option<Archive>,
    /// The ranking.
    pub ranking: Option<Ranking>,
    /// The control group.
    pub control_group: Vec<usize>,
}

/// A warning for a task the offline reasoner's lexicon does not know (it then falls back to
/// general rules), naming the tasks it knows; `None` for a known task.
pub fn unknown_task_warning(task: &str) -> Option<String> {
    use crate::reason::lexicon::{TASK_LEXICON, classify_task};
    if classify_task(task).1 {
        return None;
    }
    let mut known: Vec<&str> = TASK_LEXICON.iter().map(|(_, sense)| sense.verb).collect();
    known.sort_unstable();
    known.dedup();
    let shown: String = task.chars().take(60).collect();
    Some(format!(
        "unknown task {shown:?}: the offline reasoner falls back to its general rules; it knows {}",
        known.join(", ")
    ))
}

/// Runs the pipeline on `object` up to `config.until`, writing each stage's files into `out`,
/// one log line per stage with its time. Returns the outputs and the summary.
pub fn run_pipeline(
    object: &Object,
    reasoner: &dyn Reasoner,
    stages: &StageFns<'_>,
    config: &RunConfig,
    out: &Path,
) -> Result<(RunOutputs, RunSummary), RunError> {
    let mut timer = StageTimer::default();
    let mut summary = RunSummary::new(&object.name, &config.task);
    if let Some(warning) = unknown_task_warning(&config.task) {
        tracing::warn!("{warning}");
        summary.warnings.push(warning);
    }
    let mut outputs = RunOutputs::default();
    let stage_err = |stage: &'static str| move |message: String| RunError::Stage { stage, message };
    std::fs::create_dir_all(out).map_err(|e| RunError::Stage {
        stage: "export",
        message: format!("cannot create {}: {e}", out.display()),
    })?;

    outputs.views = timer.time(
        "render",
        || (stages.render)(object).map_err(stage_err("render")),
        |v| format!("{} views", v.len()),
    )?;
    summary.until = Stage::Render;
    if config.until > Stage::Render {
        let (vocabulary, files) = timer.time(
            "segment",
            || (stages.segment)(object, &outputs.views, out).map_err(stage_err("segment")),
            |(v, _)| format!("{} labels: {}", v.labels.len(), v.labels.join(", ")),
        )?;
        summary.add_files(out, &files);
        summary.labels = vocabulary.labels.clone();
        summary.until = Stage::Segment;
        outputs.vocabulary = Some(vocabulary);
    }
    if let (true, Some(vocabulary)) = (config.until >= Stage::Reason, &outputs.vocabulary) {
        let parts = timer.time(
            "reason",
            || reason_stage(reasoner, object, vocabulary, &config.task),
            |p| format!("grasp {}, task {}", p.grasp_label, p.task_label),
        )?;
        summary.add_files(out, &[export_task(out, object, &parts)?]);
        summary.task_parts = Some(parts.clone());
        summary.until = Stage::Reason;
        outputs.task_parts = Some(parts);
    }
    if let (true, Some(vocabulary), Some(parts)) = (
        config.until >= Stage::Score,
        &outputs.vocabulary,
        &outputs.task_parts,
    ) {
        let (archive, files) = timer.time(
            "qd",
            || (stages.archive)(object, out).map_err(stage_err("qd")),
            |(a, _)| format!("{} grasps", a.grasps.len()),
        )?;
        summary.add_files(out, &files);
        let (ranking, control) = timer.time(
            "score",
            || {
                score_stage(
                    object,
                    vocabulary,
                    &archive,
                    parts,
                    &config.score,
                    config.control_group,
                    config.seed,
                )
            },
            |(r, _)| {
                let best = r.best().map_or_else(
                    || "no g*".to_owned(),
                    |b| format!("g* = grasp {}", b.archive_index),
                );
                format!(
                    "{} of {} grasps on {}, {best}",
                    r.num_on_grasp_part(),
                    r.entries.len(),
                    r.grasp_label,
                )
            },
        )?;
        let files = export_ranking(
            out,
            object,
            parts,
            &archive,
            vocabulary,
            &ranking,
            &control,
            &outputs.views,
            config.top_n_drawn,
        )?;
        summary.add_files(out, &files);
        summary.set_ranking(&archive, &ranking, &control);
        summary.until = Stage::Score;
        if let (true, Some(plan)) = (config.plan && config.until >= Stage::Plan, stages.plan) {
            let ranked: Vec<usize> = ranking
                .entries
                .iter()
                .filter(|e| e.score > 0.0)
                .take(config.plan_tries)
                .map(|e| e.archive_index)
                .collect();
            let (plan_summary, files) = timer.time(
                "plan",
                || plan(object, &archive, &ranked, out).map_err(stage_err("plan")),
                |(p, _)| match p.planned_rank {
                    Some(rank) => format!(
                        "grasp of rank {rank} planned, {} unreachable before it",
                        p.unreachable.len()
                    ),
                    None => format!("none of {} grasps reachable", p.tried),
                },
            )?;
            summary.add_files(out, &files);
            summary.plan = Some(plan_summary);
            summary.until = Stage::Plan;
        }
        outputs.archive = Some(archive);
        outputs.ranking = Some(ranking);
        outputs.control_group = control;
    }
    summary.timings = timer.timings;
    Ok((outputs, summary))
}
