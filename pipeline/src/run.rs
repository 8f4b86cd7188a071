//! What a run reports: its stages ([`Stage`]), their wall times ([`StageTimer`]) and the summary
//! that `tagrasp run --json` prints ([`RunSummary`]). The stages themselves are
//! [`crate::pipeline::Pipeline`]'s methods.

use crate::score::{Ranking, ScoreConfig};
use crate::{Archive, Pose, TaskParts};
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

/// Wall time of one stage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageTiming {
    /// Stage name.
    pub stage: String,
    /// Seconds.
    #[serde(rename = "seconds")]
    pub elapsed_s: f64,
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
            elapsed_s: seconds,
            note,
        });
        Ok(out)
    }
}

/// g* as the summary shows it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BestGrasp {
    /// Index in the archive.
    pub archive_index: usize,
    /// C(g*, T).
    pub score: f32,
    /// Contact force (N).
    #[serde(rename = "force")]
    pub force_n: f32,
    /// Distance to L_task (m).
    #[serde(rename = "d_task")]
    pub d_task_m: f32,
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
    /// Grasps in the archive (from the qd stage on).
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

impl Default for RunSummary {
    /// A summary of no object, with nothing run yet.
    fn default() -> Self {
        Self::new("", "")
    }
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
                force_n: g.force_n,
                d_task_m: b.d_task_m,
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

/// A warning for a task the offline reasoner's lexicon does not know (it then falls back to
/// general rules), naming the tasks it knows; `None` for a known task.
pub fn unknown_task_warning(task: &str) -> Option<String> {
    use crate::reason::lexicon::{TASK_LEXICON, classify_task};
    if classify_task(task).known {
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
