//! The full pipeline run: render, segment, label, reason, QD, score, plan, export.
//!
//! Each stage is a plain function of data (so the GUI re-runs only what an edit invalidates: a
//! new task re-runs [`reason_stage`] and [`score_stage`], new gains only [`score_stage`]).
//! [`StageTimer`] records one line per stage with its wall time, and [`RunSummary`] is what
//! `tagrasp run --json` prints.

use crate::export::run::{RankingFile, RunFileError, TaskFile, write_grasp_views};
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
    /// Per-stage wall times.
    pub timings: Vec<StageTiming>,
    /// Files written, relative to the output folder, sorted.
    pub files: Vec<String>,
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
            timings: Vec::new(),
            files: Vec::new(),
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
