//! Running a shard: each of its jobs in manifest order through [`crate::Pipeline`], skipping the
//! jobs that are done, recording each run's end in its status record, and going on after a job
//! fails.
//!
//! A QD job searches its object's archive (on a table, as a planned run does) and writes
//! `archive.json` and `archive.npy`; a task job ranks that archive for its task and plans the
//! arm's motion ([`crate::Pipeline::run`] up to the plan stage, with the archive given) and
//! writes the run folder of [`crate::Pipeline::export`]. Each job's files, `result.json` last,
//! are staged and land as one set.

use super::{
    BatchError, Job, JobCheck, JobKind, JobResult, JobState, Manifest, RESULT_FILE, Shard,
    StatusRecord, TaskOutcome, check_job, ds_path, read_status, write_json, write_status,
};
use crate::archive::{graspnet, json};
use crate::output::OutputDir;
use crate::qd::QdProgress;
use crate::run::Stage;
use crate::{HeadlessRenderer, Pipeline, Pose, RunOutputs};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

/// What a shard runs and with what.
pub struct ShardRun<'a> {
    /// The dataset folder.
    pub ds: &'a Path,
    /// Its manifest.
    pub manifest: &'a Manifest,
    /// Which share of the jobs.
    pub shard: Shard,
    /// The render stage's renderer.
    pub renderer: &'a HeadlessRenderer,
    /// The QD search's worker threads (`None`: all cores; the archives do not depend on it).
    pub threads: Option<usize>,
    /// Set to stop after the current stage of the current job; that job is not recorded.
    pub cancel: &'a AtomicBool,
}

/// What happened to a job.
#[derive(Clone, Debug, PartialEq)]
pub enum JobEventKind {
    /// Its outputs check out: not run.
    Skipped,
    /// It starts; `rerun` says why outputs that are there do not count.
    Started {
        /// Why existing outputs are not trusted (a corrupt file, another key).
        rerun: Option<String>,
    },
    /// It wrote its outputs.
    Done {
        /// Seconds it took.
        elapsed_s: f64,
    },
    /// It failed (recorded) and the shard goes on.
    Failed {
        /// Seconds it ran.
        elapsed_s: f64,
        /// The error, its causes on one line.
        error: String,
    },
}

/// A job's event, for progress reports.
#[derive(Clone, Debug)]
pub struct JobEvent<'a> {
    /// Its place in the shard, from 1.
    pub position: usize,
    /// The shard's jobs.
    pub total: usize,
    /// The job.
    pub job: &'a Job,
    /// What happened.
    pub kind: JobEventKind,
}

/// What a shard did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ShardReport {
    /// The shard's jobs.
    pub jobs: usize,
    /// Jobs skipped (done before).
    pub skipped: usize,
    /// Jobs run and done.
    pub done: usize,
    /// Jobs that failed: id and error.
    pub failed: Vec<(String, String)>,
    /// Whether the cancel flag stopped the shard (the jobs after it were not run).
    pub cancelled: bool,
}

/// Runs the shard's jobs (see the module documentation); `on_event` hears of each, `progress`
/// of each QD batch. An error is returned only when a status record cannot be written; a job's
/// own failure is recorded and the next job runs.
pub fn run_shard(
    run: &ShardRun,
    on_event: &dyn Fn(&JobEvent),
    progress: &dyn Fn(&Job, &QdProgress),
) -> Result<ShardReport, BatchError> {
    let jobs = run.shard.jobs(run.manifest);
    let mut report = ShardReport {
        jobs: jobs.len(),
        ..ShardReport::default()
    };
    for (i, job) in jobs.iter().enumerate() {
        let event = |kind| JobEvent {
            position: i + 1,
            total: jobs.len(),
            job,
            kind,
        };
        if run.cancel.load(Ordering::Relaxed) {
            report.cancelled = true;
            break;
        }
        let rerun = match check_job(run.ds, job) {
            JobCheck::Done(_) => {
                report.skipped += 1;
                on_event(&event(JobEventKind::Skipped));
                continue;
            }
            JobCheck::Missing => None,
            JobCheck::Invalid(reason) => Some(reason),
        };
        on_event(&event(JobEventKind::Started { rerun }));
        let started_unix_s = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64());
        let start = Instant::now();
        let job_progress = |p: &QdProgress| progress(job, p);
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            run_job(run, job, &job_progress)
        }))
        .unwrap_or_else(|panic| {
            let message = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_owned()))
                .unwrap_or_default();
            Err(BatchError::Settings(format!("the job panicked: {message}")))
        });
        let elapsed_s = start.elapsed().as_secs_f64();
        if matches!(outcome, Err(BatchError::Cancelled)) {
            report.cancelled = true;
            break;
        }
        let (state, error) = match &outcome {
            Ok(()) => (JobState::Done, None),
            Err(e) => (JobState::Failed, Some(crate::error_chain(e))),
        };
        write_status(
            run.ds,
            job,
            &StatusRecord {
                format: super::STATUS_FORMAT.to_owned(),
                job: job.id.clone(),
                key: job.key.clone(),
                state,
                error: error.clone(),
                started_unix_s,
                elapsed_s,
                shard: run.shard.to_string(),
                host: host_name(),
                slurm_job: slurm_job(),
                threads: run.threads,
            },
        )?;
        match error {
            None => {
                report.done += 1;
                on_event(&event(JobEventKind::Done { elapsed_s }));
            }
            Some(error) => {
                report.failed.push((job.id.clone(), error.clone()));
                on_event(&event(JobEventKind::Failed { elapsed_s, error }));
            }
        }
    }
    Ok(report)
}

/// Runs one job, writing its files as one set.
fn run_job(run: &ShardRun, job: &Job, progress: &dyn Fn(&QdProgress)) -> Result<(), BatchError> {
    let manifest = run.manifest;
    let entry = manifest.object(&job.object).ok_or_else(|| {
        BatchError::invalid(
            &run.ds.join(super::MANIFEST_FILE),
            format!("job {} names no object of the manifest", job.id),
        )
    })?;
    let pipeline = Pipeline::offline(manifest.settings.pipeline_config(run.threads));
    let dir = ds_path(run.ds, &job.dir());
    match job.kind {
        JobKind::Qd => {
            let object = manifest.load_object(run.ds, entry)?;
            let mut archive = pipeline.qd(&object, progress, run.cancel)?;
            if run.cancel.load(Ordering::Relaxed) {
                return Err(BatchError::Cancelled);
            }
            // The time is the status record's: the archive is a function of the job's inputs.
            archive.elapsed_s = 0.0;
            let output = OutputDir::begin(&dir)?;
            json::write(&archive, &output.dir().join("archive.json"))?;
            graspnet::write(&archive, 0, &output.dir().join("archive.npy"))?;
            commit(job, output, None)
        }
        JobKind::Task => {
            let task = job.task.as_deref().ok_or_else(|| {
                BatchError::invalid(
                    &run.ds.join(super::MANIFEST_FILE),
                    format!("task job {} has no task", job.id),
                )
            })?;
            let archive = qd_archive(run.ds, manifest, job)?;
            let object = manifest.load_object(run.ds, entry)?;
            let outputs = pipeline.run(
                run.renderer,
                &object,
                task,
                Some(archive),
                Stage::Plan,
                progress,
                run.cancel,
            );
            if run.cancel.load(Ordering::Relaxed) {
                return Err(BatchError::Cancelled);
            }
            let outputs = outputs?;
            let output = OutputDir::begin(&dir)?;
            pipeline.export(&outputs, &object, output.dir())?;
            commit(job, output, Some(task_outcome(&outputs)))
        }
    }
}

/// Hashes the staged files into `result.json`, then puts the set in place.
fn commit(job: &Job, output: OutputDir, outcome: Option<TaskOutcome>) -> Result<(), BatchError> {
    let result = JobResult::of_folder(job, output.dir(), outcome)?;
    write_json(&output.dir().join(RESULT_FILE), &result)?;
    output.commit()?;
    Ok(())
}

/// The archive of a task job's object, once its QD job checks out.
fn qd_archive(ds: &Path, manifest: &Manifest, job: &Job) -> Result<crate::Archive, BatchError> {
    let qd_id = job.qd_job_id();
    let no_archive = |reason: String| BatchError::NoArchive {
        qd_job: qd_id.clone(),
        reason,
    };
    let qd_job = manifest
        .job(&qd_id)
        .ok_or_else(|| no_archive("not in the manifest".into()))?;
    match check_job(ds, qd_job) {
        JobCheck::Done(_) => {}
        JobCheck::Missing => {
            let reason = match read_status(ds, qd_job) {
                Some(StatusRecord {
                    error: Some(error), ..
                }) => format!("it failed: {error}"),
                _ => "it has not run".into(),
            };
            return Err(no_archive(reason));
        }
        JobCheck::Invalid(reason) => return Err(no_archive(reason)),
    }
    Ok(json::read(
        &ds_path(ds, &qd_job.dir()).join("archive.json"),
    )?)
}

/// A task job's index fields from its run's outputs.
fn task_outcome(outputs: &RunOutputs) -> TaskOutcome {
    let summary = &outputs.summary;
    let parts = summary.task_parts.as_ref();
    let plan = summary.plan.as_ref();
    let planned_index = plan.and_then(|p| p.planned_archive_index);
    TaskOutcome {
        labels: summary.labels.clone(),
        grasp_label: parts.map(|p| p.grasp_label.clone()).unwrap_or_default(),
        task_label: parts.map(|p| p.task_label.clone()).unwrap_or_default(),
        rationale: parts.map(|p| p.rationale.clone()).unwrap_or_default(),
        grasps: summary.grasps,
        on_grasp_part: summary.on_grasp_part,
        best: summary.best.clone(),
        reachable: planned_index.is_some(),
        planned_rank: plan.and_then(|p| p.planned_rank),
        planned_pose: planned_index.and_then(|i| {
            outputs
                .archive
                .as_ref()
                .and_then(|a| a.grasps.get(i))
                .map(|g| Pose::from(&g.object_from_hand))
        }),
        plan_duration_s: plan.and_then(|p| p.duration_s),
        warnings: summary.warnings.clone(),
    }
}

/// This machine's name.
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .or_else(|| std::env::var("COMPUTERNAME").ok())
        .map(|h| h.trim().to_owned())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

/// The Slurm job running this process: `<array job>_<task>` in an array, else the job id.
fn slurm_job() -> Option<String> {
    let var = |name| std::env::var(name).ok().filter(|v| !v.is_empty());
    match (var("SLURM_ARRAY_JOB_ID"), var("SLURM_ARRAY_TASK_ID")) {
        (Some(array), Some(task)) => Some(format!("{array}_{task}")),
        _ => var("SLURM_JOB_ID"),
    }
}
