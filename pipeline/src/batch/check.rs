//! A job's `result.json` (format `tagrasp-batch-result/1`) and the check that decides whether a
//! job is done: the result names the job and its key, and every file it lists is there with
//! the SHA-256 it lists. Anything else (no result, bad JSON, another key, a missing or altered
//! file) means the job runs again.

use super::{BatchError, Job, ds_path, sha256_file};
use crate::Pose;
use crate::run::BestGrasp;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The file, inside a job's folder, that says what the job made.
pub const RESULT_FILE: &str = "result.json";
/// Its `format`.
pub const RESULT_FORMAT: &str = "tagrasp-batch-result/1";

/// One output file and its hash.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileHash {
    /// Relative to the job's folder, `/` separators.
    pub path: String,
    /// SHA-256 of its bytes.
    pub sha256: String,
}

/// What a task job found: the fields of its index line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskOutcome {
    /// The vocabulary's labels.
    pub labels: Vec<String>,
    /// L_grasp.
    pub grasp_label: String,
    /// L_task.
    pub task_label: String,
    /// The reasoner's rationale.
    pub rationale: String,
    /// Grasps in the archive.
    pub grasps: usize,
    /// Grasps on L_grasp.
    pub on_grasp_part: usize,
    /// g* (none when no successful grasp lies on L_grasp).
    pub best: Option<BestGrasp>,
    /// Whether the arm reaches a grasp on L_grasp (g* or the next in rank).
    pub reachable: bool,
    /// Rank of the planned grasp (0 = g*).
    pub planned_rank: Option<usize>,
    /// The planned grasp's pose (`object_from_hand`).
    pub planned_pose: Option<Pose>,
    /// Duration of the planned motion (s).
    pub plan_duration_s: Option<f64>,
    /// Warnings about the inputs (an unknown task, ...).
    pub warnings: Vec<String>,
}

/// What a job made, as recorded in its `result.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JobResult {
    /// [`RESULT_FORMAT`].
    pub format: String,
    /// The job's id.
    pub job: String,
    /// The job's key when it ran.
    pub key: String,
    /// Every output file but `result.json`, sorted.
    pub files: Vec<FileHash>,
    /// A task job's findings.
    pub outcome: Option<TaskOutcome>,
}

impl JobResult {
    /// A result of `job` listing the files of `dir` (a job's staged folder), hashed.
    pub(crate) fn of_folder(
        job: &Job,
        dir: &Path,
        outcome: Option<TaskOutcome>,
    ) -> Result<Self, BatchError> {
        let mut files = Vec::new();
        for path in files_under(dir)? {
            let rel = super::relative_slash(&path, dir);
            if rel == RESULT_FILE {
                continue;
            }
            files.push(FileHash {
                sha256: sha256_file(&path)?,
                path: rel,
            });
        }
        files.sort_by(|a, b| a.path.cmp(&b.path));
        Ok(Self {
            format: RESULT_FORMAT.to_owned(),
            job: job.id.clone(),
            key: job.key.clone(),
            files,
            outcome,
        })
    }
}

/// The files under `dir`, recursively (temporaries of [`crate::write_atomic`], whose names
/// start with `.`, left out).
fn files_under(dir: &Path) -> Result<Vec<std::path::PathBuf>, BatchError> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).map_err(BatchError::io(&d, "cannot list"))? {
            let entry = entry.map_err(BatchError::io(&d, "cannot list"))?;
            if entry.file_name().to_string_lossy().starts_with('.') {
                continue;
            }
            let kind = entry
                .file_type()
                .map_err(BatchError::io(&entry.path(), "cannot stat"))?;
            if kind.is_dir() {
                stack.push(entry.path());
            } else {
                out.push(entry.path());
            }
        }
    }
    Ok(out)
}

/// Whether a job is done.
#[derive(Clone, Debug, PartialEq)]
pub enum JobCheck {
    /// Its outputs are there and check out.
    Done(Box<JobResult>),
    /// It has no result yet.
    Missing,
    /// It has a result that does not check out, and why.
    Invalid(String),
}

impl JobCheck {
    /// Whether the job is done.
    pub fn is_done(&self) -> bool {
        matches!(self, Self::Done(_))
    }
}

/// Checks `job`'s outputs in the dataset folder `ds` (see the module documentation).
pub fn check_job(ds: &Path, job: &Job) -> JobCheck {
    let dir = ds_path(ds, &job.dir());
    let path = dir.join(RESULT_FILE);
    let text = match std::fs::read_to_string(&path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return JobCheck::Missing,
        Err(e) => return JobCheck::Invalid(format!("{RESULT_FILE}: cannot read: {e}")),
    };
    let result: JobResult = match serde_json::from_str(&text) {
        Ok(r) => r,
        Err(e) => return JobCheck::Invalid(format!("{RESULT_FILE}: not a result: {e}")),
    };
    if result.format != RESULT_FORMAT {
        return JobCheck::Invalid(format!("{RESULT_FILE}: format {:?}", result.format));
    }
    if result.job != job.id {
        return JobCheck::Invalid(format!("{RESULT_FILE} is job {:?}'s", result.job));
    }
    if result.key != job.key {
        return JobCheck::Invalid("made with other inputs or settings (another key)".into());
    }
    if result.files.is_empty() {
        return JobCheck::Invalid(format!("{RESULT_FILE} lists no file"));
    }
    for file in &result.files {
        match sha256_file(&ds_path(&dir, &file.path)) {
            Ok(hash) if hash == file.sha256 => {}
            Ok(_) => return JobCheck::Invalid(format!("{}: SHA-256 differs", file.path)),
            Err(_) => return JobCheck::Invalid(format!("{}: missing", file.path)),
        }
    }
    JobCheck::Done(Box::new(result))
}
