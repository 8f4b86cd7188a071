//! [`Pipeline`]: the stages of a run as typed functions, configured once, and one
//! [`Pipeline::export`] that writes a run's files.
//!
//! Each stage takes data and returns data; none writes a file. The CLI's `tagrasp run`, the
//! GUI's jobs and the end-to-end tests call the same methods, so there is one wiring of render,
//! segment, reason, QD, score and plan. The GUI keeps every intermediate result and calls a stage
//! alone when an edit invalidates it (a new task: [`Pipeline::reason`] then [`Pipeline::score`];
//! new gains: [`Pipeline::score`] on a pipeline with those gains).

use crate::export::ExportError;
use crate::export::figure::{self, GraspScene};
use crate::export::run::{RankingFile, RunFileError, TaskFile};
use crate::export::segmentation::{PlyEncoding, write_annotated_segmentation};
use crate::label::Labeler;
use crate::label::offline::OfflineLabeler;
use crate::plan::{GraspCandidate, Plan, PlanConfig, PlanFileError, plan_first_reachable};
use crate::project::{SegmentStageError, SegmentedObject, segment_and_label};
use crate::qd::{QdConfig, QdError, QdProgress};
use crate::reason::offline::OfflineReasoner;
use crate::reason::{ReasonError, Reasoner};
use crate::run::{PlanSummary, RunSummary, Stage, StageTimer, UnreachableGrasp};
use crate::score::{Ranking, ScoreConfig, ScoreError, score_archive};
use crate::segment::{GeometricSegmenter, Segmenter};
use crate::views::{ViewError, ViewOptions, render_views};
use crate::{Archive, Object, PcaFrame, TaskParts, ViewImage, Vocabulary};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

pub use tagrasp_render::{AdapterPreference, GpuContext, HeadlessRenderer, RenderError};

/// Why a stage, or the export of a run, failed. The message starts with the stage's name.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// No wgpu adapter or renderer for the render stage.
    #[error("render: {0}")]
    Gpu(#[from] RenderError),
    /// The views could not be rendered.
    #[error("render: {0}")]
    Render(#[from] ViewError),
    /// Segmenting, labelling or projecting failed.
    #[error("segment: {0}")]
    Segment(#[from] SegmentStageError),
    /// The reasoner failed.
    #[error("reason: {0}")]
    Reason(#[from] ReasonError),
    /// The grasp search failed.
    #[error("qd: {0}")]
    Qd(#[from] QdError),
    /// Scoring failed.
    #[error("score: {0}")]
    Score(#[from] ScoreError),
    /// The plan stage was given a grasp index outside the archive.
    #[error("plan: grasp {index} is not in the archive ({grasps} grasps)")]
    NoSuchGrasp {
        /// The index asked for.
        index: usize,
        /// Grasps in the archive.
        grasps: usize,
    },
    /// The stage was stopped by the cancel flag.
    #[error("{}: interrupted", .0.name())]
    Cancelled(Stage),
    /// Writing the segmentation files failed.
    #[error("export: {0}")]
    ExportSegmentation(#[from] ExportError),
    /// Writing `task.json`, `grasps.json` or the grasp views failed.
    #[error("export: {0}")]
    ExportRun(#[from] RunFileError),
    /// Writing `archive.json` failed.
    #[error("export: {0}")]
    ExportArchive(#[from] crate::archive::ArchiveError),
    /// Writing `plan.json` failed.
    #[error("export: {0}")]
    ExportPlan(#[from] PlanFileError),
    /// `export` was given outputs whose parts do not fit together.
    #[error("export: {0}")]
    Incomplete(&'static str),
}

/// The render stage's GPU: a wgpu context on the preferred adapter (`WGPU_BACKEND` and
/// `WGPU_ADAPTER_NAME` honoured) and the headless splat renderer on its device.
pub struct GpuRenderer {
    /// The context the renderer's device comes from (kept alive with it).
    pub context: GpuContext,
    /// The renderer [`Pipeline::render`] takes.
    pub renderer: HeadlessRenderer,
}

impl GpuRenderer {
    /// Creates the context on an adapter of the `preference`d kind (a real GPU, or a software
    /// rasteriser such as lavapipe) and the renderer on it.
    pub fn new(preference: AdapterPreference) -> Result<Self, PipelineError> {
        let context = tagrasp_render::create_headless_context(preference)?;
        let renderer = HeadlessRenderer::new(&context)?;
        Ok(Self { context, renderer })
    }
}

/// How a pipeline runs: set once, used by every stage.
#[derive(Clone, Debug, PartialEq)]
pub struct PipelineConfig {
    /// The views rendered and segmented (size and directions).
    pub views: ViewOptions,
    /// The QD search (budget, seed, genome, physics; `physics.table` for a planned run).
    pub qd: QdConfig,
    /// The scoring and its gains.
    pub score: ScoreConfig,
    /// Size of the control group (the paper used 3).
    pub control_group: usize,
    /// Seed of the control group.
    pub seed: u64,
    /// Grasps drawn on `views/<view>_grasps.png`.
    pub top_n_drawn: usize,
    /// The planner and where the object stands.
    pub plan: PlanConfig,
    /// At most this many grasps on L_grasp are tried, in rank order, until one is reachable.
    pub plan_tries: usize,
    /// How `segmentation.ply` is encoded.
    pub ply_encoding: PlyEncoding,
}

impl Default for PipelineConfig {
    /// 512-pixel default views, the default QD search, the default scoring
    /// ([`crate::score::Scoring::Clearance`]), 3 control grasps with seed 0, the 3 best grasps
    /// drawn, the default planner with 20 tries (the plan bench's top 20), binary PLY.
    fn default() -> Self {
        Self {
            views: ViewOptions::with_size(512),
            qd: QdConfig::default(),
            score: ScoreConfig::default(),
            control_group: 3,
            seed: 0,
            top_n_drawn: 3,
            plan: PlanConfig::default(),
            plan_tries: 20,
            ply_encoding: PlyEncoding::BinaryLittleEndian,
        }
    }
}

/// The render stage's output.
#[derive(Clone, Debug)]
pub struct Rendered {
    /// The object's principal axes (the views' frame).
    pub frame: PcaFrame,
    /// The views, in the order of [`PipelineConfig::views`].
    pub views: Vec<ViewImage>,
}

/// The score stage's output.
#[derive(Clone, Debug)]
pub struct Scored {
    /// Every grasp ranked, best first.
    pub ranking: Ranking,
    /// The control group's archive indices.
    pub control_group: Vec<usize>,
}

/// The plan stage's output.
#[derive(Clone, Debug)]
pub struct Planned {
    /// What was tried, what was planned, and why each grasp before it is unreachable.
    pub summary: PlanSummary,
    /// The motion to the planned grasp; `None` when no tried grasp is reachable.
    pub plan: Option<Plan>,
}

/// Where a run's archive came from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ArchiveSource {
    /// Searched by the run's QD stage (exported as `archive.json`).
    #[default]
    Searched,
    /// Given by the caller (not exported).
    Given,
}

/// What a run produced: each stage's output (`None` for the stages not run) and the summary.
#[derive(Clone, Debug, Default)]
pub struct RunOutputs {
    /// What `tagrasp run --json` prints; its `files` are filled by the caller from
    /// [`Pipeline::export`].
    pub summary: RunSummary,
    /// The principal axes (when rendered).
    pub frame: Option<PcaFrame>,
    /// The views.
    pub views: Vec<ViewImage>,
    /// The vocabulary.
    pub vocabulary: Option<Vocabulary>,
    /// L_grasp, L_task.
    pub task_parts: Option<TaskParts>,
    /// The archive.
    pub archive: Option<Archive>,
    /// Where the archive came from.
    pub archive_source: ArchiveSource,
    /// The ranking.
    pub ranking: Option<Ranking>,
    /// The control group.
    pub control_group: Vec<usize>,
    /// The planned motion (when planned and reachable).
    pub plan: Option<Plan>,
}

/// The pipeline: its backends and its configuration.
pub struct Pipeline {
    segmenter: Box<dyn Segmenter>,
    labeler: Box<dyn Labeler>,
    reasoner: Box<dyn Reasoner>,
    config: PipelineConfig,
}

impl Pipeline {
    /// A pipeline with these backends.
    pub fn new(
        segmenter: Box<dyn Segmenter>,
        labeler: Box<dyn Labeler>,
        reasoner: Box<dyn Reasoner>,
        config: PipelineConfig,
    ) -> Self {
        Self {
            segmenter,
            labeler,
            reasoner,
            config,
        }
    }

    /// The offline pipeline: the geometric segmenter, the offline labeler and reasoner (no
    /// network, deterministic).
    pub fn offline(config: PipelineConfig) -> Self {
        Self::new(
            Box::new(GeometricSegmenter::default()),
            Box::new(OfflineLabeler),
            Box::new(OfflineReasoner),
            config,
        )
    }

    /// Its configuration.
    pub fn config(&self) -> &PipelineConfig {
        &self.config
    }

    /// Render: the object's principal axes and its views.
    pub fn render(
        &self,
        renderer: &HeadlessRenderer,
        object: &Object,
    ) -> Result<Rendered, PipelineError> {
        let (frame, views) = render_views(object, &self.config.views, renderer)?;
        Ok(Rendered { frame, views })
    }

    /// Segment: segments, their labels and the projected vocabulary.
    pub fn segment(
        &self,
        object: &Object,
        rendered: &Rendered,
    ) -> Result<SegmentedObject, PipelineError> {
        Ok(segment_and_label(
            object,
            &rendered.frame,
            &rendered.views,
            self.segmenter.as_ref(),
            self.labeler.as_ref(),
        )?)
    }

    /// Reason: L_grasp and L_task for `task` from the vocabulary's labels (sizes break ties).
    pub fn reason(
        &self,
        object: &Object,
        vocabulary: &Vocabulary,
        task: &str,
    ) -> Result<TaskParts, PipelineError> {
        let sizes = vocabulary.points_per_label();
        Ok(self
            .reasoner
            .reason_with_sizes(&object.name, task, &vocabulary.labels, &sizes)?)
    }

    /// QD: the archive of the configured search, progress reported after every batch. When
    /// `cancel` is set the search stops after its current batch and returns what it found.
    pub fn qd(
        &self,
        object: &Object,
        progress: &dyn Fn(&QdProgress),
        cancel: &AtomicBool,
    ) -> Result<Archive, PipelineError> {
        Ok(crate::qd::generate_archive(
            object,
            &self.config.qd,
            progress,
            cancel,
        )?)
    }

    /// Score: the ranking by the configured scoring, and a seeded control group.
    pub fn score(
        &self,
        object: &Object,
        vocabulary: &Vocabulary,
        archive: &Archive,
        parts: &TaskParts,
    ) -> Result<Scored, PipelineError> {
        let ranking = score_archive(
            object,
            vocabulary,
            archive,
            &parts.grasp_label,
            &parts.task_label,
            &self.config.score,
        )?;
        if ranking.best().is_none() {
            tracing::warn!(
                "no successful grasp of the {} grasps lies on {:?}: there is no g*",
                archive.grasps.len(),
                parts.grasp_label
            );
        }
        let control_group =
            ranking.control_group(archive, self.config.control_group, self.config.seed);
        Ok(Scored {
            ranking,
            control_group,
        })
    }

    /// Plan: the arm's motion to g*, or to the next grasp on L_grasp in rank order when g* is
    /// unreachable (at most [`PipelineConfig::plan_tries`] grasps tried).
    pub fn plan(
        &self,
        object: &Object,
        archive: &Archive,
        ranking: &Ranking,
    ) -> Result<Planned, PipelineError> {
        let ranked: Vec<usize> = ranking
            .entries
            .iter()
            .filter(|e| e.score > 0.0)
            .take(self.config.plan_tries)
            .map(|e| e.archive_index)
            .collect();
        self.plan_ranked(object, archive, &ranked)
    }

    /// Plans the grasps `ranked` (archive indices, best first) in order until one is reachable;
    /// each unreachable grasp is logged with the planner's reason and listed in the summary.
    pub fn plan_ranked(
        &self,
        object: &Object,
        archive: &Archive,
        ranked: &[usize],
    ) -> Result<Planned, PipelineError> {
        let candidates = ranked
            .iter()
            .map(|&index| {
                archive
                    .grasps
                    .get(index)
                    .map(|g| GraspCandidate {
                        index,
                        object_from_hand: g.object_from_hand,
                        width_m: g.width_m,
                    })
                    .ok_or(PipelineError::NoSuchGrasp {
                        index,
                        grasps: archive.grasps.len(),
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let (planned, failures) = plan_first_reachable(object, &candidates, &self.config.plan);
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
        let plan = planned.map(|(index, plan)| {
            summary.planned_rank = Some(rank_of(index));
            summary.planned_archive_index = Some(index);
            summary.duration_s = Some(plan.duration_s());
            plan
        });
        Ok(Planned { summary, plan })
    }

    /// Runs every stage up to `until` on `object` for `task`, one log line per stage with its
    /// time. A given `archive` stands in for the QD search. Writes no file: see
    /// [`Self::export`]. A set `cancel` flag stops the run after the stage it interrupts.
    pub fn run(
        &self,
        renderer: &HeadlessRenderer,
        object: &Object,
        task: &str,
        archive: Option<Archive>,
        until: Stage,
        progress: &dyn Fn(&QdProgress),
        cancel: &AtomicBool,
    ) -> Result<RunOutputs, PipelineError> {
        let mut timer = StageTimer::default();
        let mut out = RunOutputs {
            summary: RunSummary::new(&object.name, task),
            ..RunOutputs::default()
        };
        if let Some(warning) = crate::run::unknown_task_warning(task) {
            tracing::warn!("{warning}");
            out.summary.warnings.push(warning);
        }
        let stopped = |stage: Stage| {
            if cancel.load(Ordering::Relaxed) {
                Err(PipelineError::Cancelled(stage))
            } else {
                Ok(())
            }
        };

        let rendered = timer.time(
            "render",
            || self.render(renderer, object),
            |r| format!("{} views", r.views.len()),
        )?;
        out.views = rendered.views.clone();
        out.frame = Some(rendered.frame);
        out.summary.until = Stage::Render;
        stopped(Stage::Render)?;
        if until < Stage::Segment {
            return Ok(finish(out, timer));
        }

        let segmented = timer.time(
            "segment",
            || self.segment(object, &rendered),
            |s| {
                let v = &s.vocabulary;
                format!("{} labels: {}", v.labels.len(), v.labels.join(", "))
            },
        )?;
        let vocabulary = segmented.vocabulary;
        out.summary.labels = vocabulary.labels.clone();
        out.summary.until = Stage::Segment;
        out.vocabulary = Some(vocabulary.clone());
        stopped(Stage::Segment)?;
        if until < Stage::Reason {
            return Ok(finish(out, timer));
        }

        let parts = timer.time(
            "reason",
            || self.reason(object, &vocabulary, task),
            |p| format!("grasp {}, task {}", p.grasp_label, p.task_label),
        )?;
        out.summary.task_parts = Some(parts.clone());
        out.summary.until = Stage::Reason;
        out.task_parts = Some(parts.clone());
        stopped(Stage::Reason)?;
        if until < Stage::Qd {
            return Ok(finish(out, timer));
        }

        out.archive_source = match archive {
            Some(_) => ArchiveSource::Given,
            None => ArchiveSource::Searched,
        };
        let archive = timer.time(
            "qd",
            || match archive {
                Some(given) => Ok(given),
                None => self.qd(object, progress, cancel),
            },
            |a| format!("{} grasps", a.grasps.len()),
        )?;
        stopped(Stage::Qd)?;
        out.summary.grasps = archive.grasps.len();
        out.summary.until = Stage::Qd;
        if until < Stage::Score {
            out.archive = Some(archive);
            return Ok(finish(out, timer));
        }

        let scored = timer.time(
            "score",
            || self.score(object, &vocabulary, &archive, &parts),
            |s| {
                let r = &s.ranking;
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
        out.summary
            .set_ranking(&archive, &scored.ranking, &scored.control_group);
        out.summary.until = Stage::Score;
        if until >= Stage::Plan {
            let planned = timer.time(
                "plan",
                || self.plan(object, &archive, &scored.ranking),
                |p| match p.summary.planned_rank {
                    Some(rank) => format!(
                        "grasp of rank {rank} planned, {} unreachable before it",
                        p.summary.unreachable.len()
                    ),
                    None => format!("none of {} grasps reachable", p.summary.tried),
                },
            )?;
            out.summary.plan = Some(planned.summary);
            out.summary.until = Stage::Plan;
            out.plan = planned.plan;
        }
        out.archive = Some(archive);
        out.ranking = Some(scored.ranking);
        out.control_group = scored.control_group;
        Ok(finish(out, timer))
    }

    /// Writes the files of what `outputs` holds into `dir` and returns their paths:
    /// `segmentation.ply`, `vocabulary.json` and `views/<view>_segments.png` (with a vocabulary),
    /// `task.json` (with task parts), `archive.json` (with a searched archive), `grasps.json` and
    /// `views/<view>_grasps.png` of the views that show enough of the object and `summary.png`
    /// (with a ranking), `plan.json` (with a plan). Each file is
    /// written atomically; the caller makes them one set (`crate::output::OutputDir`).
    pub fn export(
        &self,
        outputs: &RunOutputs,
        object: &Object,
        dir: &Path,
    ) -> Result<Vec<PathBuf>, PipelineError> {
        let mut files = Vec::new();
        if let Some(vocabulary) = &outputs.vocabulary {
            files.extend(write_annotated_segmentation(
                dir,
                object,
                vocabulary,
                &outputs.views,
                self.config.ply_encoding,
            )?);
        }
        if let Some(parts) = &outputs.task_parts {
            let path = dir.join("task.json");
            TaskFile::new(&object.name, parts).write(&path)?;
            files.push(path);
        }
        if let (Some(archive), ArchiveSource::Searched) = (&outputs.archive, outputs.archive_source)
        {
            let path = dir.join("archive.json");
            crate::archive::json::write(archive, &path)?;
            files.push(path);
        }
        if let Some(ranking) = &outputs.ranking {
            let (Some(archive), Some(parts), Some(vocabulary)) =
                (&outputs.archive, &outputs.task_parts, &outputs.vocabulary)
            else {
                return Err(PipelineError::Incomplete(
                    "a ranking needs its archive, task parts and vocabulary",
                ));
            };
            let path = dir.join("grasps.json");
            RankingFile::new(
                &object.name,
                &parts.task,
                archive,
                vocabulary,
                ranking,
                &outputs.control_group,
            )?
            .write(&path)?;
            files.push(path);
            let scene = GraspScene {
                vocabulary,
                parts,
                archive,
                ranking,
                top_n: self.config.top_n_drawn,
            };
            files.extend(figure::write_grasp_views(dir, &outputs.views, &scene)?);
            files.extend(figure::write_summary(
                dir,
                &outputs.views,
                &scene,
                &object.name,
            )?);
        }
        if let Some(plan) = &outputs.plan {
            let path = dir.join("plan.json");
            crate::plan::write_plan(&path, plan)?;
            files.push(path);
        }
        Ok(files)
    }
}

/// The outputs with the stage timings in their summary.
fn finish(mut out: RunOutputs, timer: StageTimer) -> RunOutputs {
    out.summary.timings = timer.timings;
    out
}
