//! The dataset's index (`DS/index.jsonl`: one JSON line per task done, in manifest order) and
//! its summary (`DS/summary.md`: a table of every object and task, then the failed and pending
//! jobs). The index holds only what the jobs' inputs determine (no time, no absolute path), so
//! two runs of one manifest give the same bytes.

use super::{
    BatchError, DatasetStatus, JobCheck, JobKind, JobResult, JobStatus, Manifest, TaskOutcome,
    check_job, dataset_status,
};
use crate::Pose;
use crate::run::BestGrasp;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The index's file name inside the dataset folder.
pub const INDEX_FILE: &str = "index.jsonl";
/// The summary's file name inside the dataset folder.
pub const SUMMARY_FILE: &str = "summary.md";

/// Where a task's files are, relative to the dataset folder.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IndexPaths {
    /// The task's run folder.
    pub run: String,
    /// `task.json` (L_grasp, L_task, the rationale).
    pub task: Option<String>,
    /// `grasps.json` (the ranking).
    pub grasps: Option<String>,
    /// `plan.json` (when a grasp is reachable).
    pub plan: Option<String>,
    /// `segmentation.ply` (the labelled points).
    pub segmentation: Option<String>,
    /// The object's `archive.json`.
    pub archive: Option<String>,
}

/// One line of the index: a task done.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IndexLine {
    /// The object's name in the dataset.
    pub object: String,
    /// Its category.
    pub category: String,
    /// SHA-256 of its mesh file.
    pub mesh_sha256: String,
    /// The task.
    pub task: String,
    /// L_grasp.
    pub grasp_label: String,
    /// L_task.
    pub task_label: String,
    /// Grasps in the object's archive.
    pub grasps: usize,
    /// Grasps on L_grasp.
    pub on_grasp_part: usize,
    /// g*: archive index, score, force, d_task and `object_from_hand` pose.
    pub g_star: Option<BestGrasp>,
    /// Whether the arm reaches a grasp on L_grasp.
    pub reachable: bool,
    /// Rank of the planned grasp (0 = g*).
    pub planned_rank: Option<usize>,
    /// The planned grasp's `object_from_hand` pose.
    pub planned_pose: Option<Pose>,
    /// The task's files.
    pub paths: IndexPaths,
}

/// What [`merge`] wrote and found.
#[derive(Clone, Debug, PartialEq)]
pub struct MergeReport {
    /// The index written.
    pub index: PathBuf,
    /// The summary written.
    pub summary: PathBuf,
    /// Task jobs in the manifest.
    pub tasks: usize,
    /// Lines of the index (tasks done).
    pub indexed: usize,
    /// Jobs failed: id and error.
    pub failed: Vec<(String, String)>,
    /// Jobs not done.
    pub pending: Vec<String>,
}

impl MergeReport {
    /// Whether every job is done.
    pub fn complete(&self) -> bool {
        self.failed.is_empty() && self.pending.is_empty()
    }
}

/// Writes the index and the summary of the dataset `ds` from its jobs' results (each checked;
/// a job whose outputs do not check out counts as pending). Both files are written
/// atomically, whatever is done so far.
pub fn merge(ds: &Path, manifest: &Manifest) -> Result<MergeReport, BatchError> {
    let status = dataset_status(ds, manifest);
    let mut lines = Vec::new();
    let mut rows = Vec::new();
    for job in manifest.jobs.iter().filter(|j| j.kind == JobKind::Task) {
        let entry = manifest.object(&job.object).ok_or_else(|| {
            BatchError::invalid(
                &ds.join(super::MANIFEST_FILE),
                format!("job {} names no object of the manifest", job.id),
            )
        })?;
        let task = job.task.clone().unwrap_or_default();
        let state = status
            .jobs
            .iter()
            .find(|(id, _)| *id == job.id)
            .map(|(_, s)| s.clone())
            .unwrap_or(JobStatus::Pending { reason: None });
        let outcome = match check_job(ds, job) {
            JobCheck::Done(result) => {
                let JobResult { outcome, files, .. } = *result;
                outcome.map(|o| (o, files))
            }
            _ => None,
        };
        let Some((outcome, files)) = outcome else {
            rows.push(Row::other(&entry.name, &task, &state));
            continue;
        };
        let run_dir = job.dir();
        let file = |name: &str| {
            files
                .iter()
                .any(|f| f.path == name)
                .then(|| format!("{run_dir}/{name}"))
        };
        let qd_job = manifest.job(&job.qd_job_id());
        let archive = qd_job
            .filter(|q| check_job(ds, q).is_done())
            .map(|q| format!("{}/archive.json", q.dir()));
        rows.push(Row::done(&entry.name, &task, &outcome));
        lines.push(IndexLine {
            object: entry.name.clone(),
            category: entry.category.clone(),
            mesh_sha256: entry.mesh_sha256.clone(),
            task,
            grasp_label: outcome.grasp_label,
            task_label: outcome.task_label,
            grasps: outcome.grasps,
            on_grasp_part: outcome.on_grasp_part,
            g_star: outcome.best,
            reachable: outcome.reachable,
            planned_rank: outcome.planned_rank,
            planned_pose: outcome.planned_pose,
            paths: IndexPaths {
                task: file("task.json"),
                grasps: file("grasps.json"),
                plan: file("plan.json"),
                segmentation: file("segmentation.ply"),
                archive,
                run: run_dir,
            },
        });
    }
    let mut index = String::new();
    for line in &lines {
        let text = serde_json::to_string(line).map_err(|e| {
            BatchError::invalid(&ds.join(INDEX_FILE), format!("cannot serialise: {e}"))
        })?;
        index.push_str(&text);
        index.push('\n');
    }
    let index_path = ds.join(INDEX_FILE);
    crate::write_atomic(&index_path, index.as_bytes())
        .map_err(BatchError::io(&index_path, "cannot write"))?;
    let summary_path = ds.join(SUMMARY_FILE);
    crate::write_atomic(&summary_path, summary_text(&status, &rows).as_bytes())
        .map_err(BatchError::io(&summary_path, "cannot write"))?;
    let failed = status
        .jobs
        .iter()
        .filter_map(|(id, s)| match s {
            JobStatus::Failed { error } => Some((id.clone(), error.clone())),
            _ => None,
        })
        .collect();
    let pending = status
        .jobs
        .iter()
        .filter(|(_, s)| matches!(s, JobStatus::Pending { .. }))
        .map(|(id, _)| id.clone())
        .collect();
    Ok(MergeReport {
        index: index_path,
        summary: summary_path,
        tasks: rows.len(),
        indexed: lines.len(),
        failed,
        pending,
    })
}

/// A row of the summary's table.
struct Row {
    cells: [String; 7],
}

impl Row {
    fn done(object: &str, task: &str, o: &TaskOutcome) -> Self {
        let yes_no = |b: bool| if b { "yes" } else { "no" };
        Self {
            cells: [
                object.to_owned(),
                task.to_owned(),
                o.grasp_label.clone(),
                o.task_label.clone(),
                o.best
                    .as_ref()
                    .map_or_else(|| "no g*".to_owned(), |b| format!("{:.3}", b.score)),
                yes_no(o.reachable).to_owned(),
                "done".to_owned(),
            ],
        }
    }

    fn other(object: &str, task: &str, state: &JobStatus) -> Self {
        let state = match state {
            JobStatus::Failed { .. } => "failed",
            JobStatus::Done { .. } => "done (no outcome)",
            JobStatus::Pending { .. } => "pending",
        };
        Self {
            cells: [
                object.to_owned(),
                task.to_owned(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
                state.to_owned(),
            ],
        }
    }
}

/// A table cell's text: `|` escaped, on one line.
fn cell(text: &str) -> String {
    text.replace('|', "\\|").replace('\n', " ")
}

fn summary_text(status: &DatasetStatus, rows: &[Row]) -> String {
    let mut out = String::from("# Dataset summary\n\n");
    out.push_str(&format!(
        "{} jobs: {} done, {} failed, {} pending.\n\n",
        status.jobs.len(),
        status.done(),
        status.failed(),
        status.pending()
    ));
    out.push_str("| object | task | L_grasp | L_task | g* score | reachable | state |\n");
    out.push_str("|---|---|---|---|---|---|---|\n");
    for row in rows {
        let cells: Vec<String> = row.cells.iter().map(|c| cell(c)).collect();
        out.push_str(&format!("| {} |\n", cells.join(" | ")));
    }
    let failed: Vec<String> = status
        .jobs
        .iter()
        .filter_map(|(id, s)| match s {
            JobStatus::Failed { error } => Some(format!("- `{id}`: {}\n", cell(error))),
            _ => None,
        })
        .collect();
    if !failed.is_empty() {
        out.push_str("\n## Failed\n\n");
        out.extend(failed);
    }
    let pending: Vec<String> = status
        .jobs
        .iter()
        .filter_map(|(id, s)| match s {
            JobStatus::Pending { reason: Some(r) } => Some(format!("- `{id}` ({})\n", cell(r))),
            JobStatus::Pending { reason: None } => Some(format!("- `{id}`\n")),
            _ => None,
        })
        .collect();
    if !pending.is_empty() {
        out.push_str("\n## Pending\n\n");
        out.extend(pending);
    }
    out
}
