//! Status records (`DS/status/<job>.json`, format `tagrasp-batch-status/1`): how each job's
//! last run ended, with its error and its times. They are what `batch status` reports; whether
//! a job is done is decided by its outputs ([`super::check_job`]), never by its record alone.

use super::{BatchError, Job, JobCheck, Manifest, check_job, ds_path, read_json, write_json};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `format` of a status record.
pub const STATUS_FORMAT: &str = "tagrasp-batch-status/1";

/// How a job's run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JobState {
    /// Its outputs were written.
    Done,
    /// It failed; the record holds the error.
    Failed,
}

/// One job's last run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StatusRecord {
    /// [`STATUS_FORMAT`].
    pub format: String,
    /// The job's id.
    pub job: String,
    /// The job's key when it ran.
    pub key: String,
    /// How it ended.
    pub state: JobState,
    /// The error of a failed run, its causes on one line.
    pub error: Option<String>,
    /// When it started (seconds since 1970, UTC).
    pub started_unix_s: f64,
    /// How long it ran (s).
    pub elapsed_s: f64,
    /// The shard that ran it, `I/N`.
    pub shard: String,
    /// The machine that ran it.
    pub host: String,
    /// The Slurm job (`<array job>_<task>`, or the job id) when run under Slurm.
    pub slurm_job: Option<String>,
    /// The QD search's worker threads (`None`: all cores).
    pub threads: Option<usize>,
}

/// Writes `record` as `job`'s status record (atomically).
pub fn write_status(ds: &Path, job: &Job, record: &StatusRecord) -> Result<(), BatchError> {
    write_json(&ds_path(ds, &job.status_file()), record)
}

/// `job`'s status record; `None` when there is none, or when it is unreadable or of another
/// job or key (a warning says which).
pub fn read_status(ds: &Path, job: &Job) -> Option<StatusRecord> {
    let path = ds_path(ds, &job.status_file());
    match read_json::<StatusRecord>(&path) {
        Ok(Some(record)) if record.job == job.id && record.key == job.key => Some(record),
        Ok(Some(_)) => None,
        Ok(None) => None,
        Err(e) => {
            tracing::warn!("{e}; the record is ignored");
            None
        }
    }
}

/// Where a job stands.
#[derive(Clone, Debug, PartialEq)]
pub enum JobStatus {
    /// Its outputs check out; the time of its run when recorded.
    Done {
        /// Seconds its run took (from its status record).
        elapsed_s: Option<f64>,
    },
    /// Its last run failed with this error (and its outputs do not check out).
    Failed {
        /// The error.
        error: String,
    },
    /// Not run yet, or its outputs do not check out (the reason, when there are outputs).
    Pending {
        /// Why outputs that are there do not count.
        reason: Option<String>,
    },
}

/// The status of every job of a dataset, in manifest order.
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetStatus {
    /// Each job's id and status.
    pub jobs: Vec<(String, JobStatus)>,
}

impl DatasetStatus {
    /// Jobs done.
    pub fn done(&self) -> usize {
        self.count(|s| matches!(s, JobStatus::Done { .. }))
    }

    /// Jobs failed.
    pub fn failed(&self) -> usize {
        self.count(|s| matches!(s, JobStatus::Failed { .. }))
    }

    /// Jobs pending.
    pub fn pending(&self) -> usize {
        self.count(|s| matches!(s, JobStatus::Pending { .. }))
    }

    /// Seconds spent on the jobs done, as their records say.
    pub fn done_seconds(&self) -> f64 {
        let total: f64 = self
            .jobs
            .iter()
            .filter_map(|(_, s)| match s {
                JobStatus::Done { elapsed_s } => *elapsed_s,
                _ => None,
            })
            .sum();
        // An empty sum is -0.0, which would print as "-0.0 s".
        total + 0.0
    }

    fn count(&self, f: impl Fn(&JobStatus) -> bool) -> usize {
        self.jobs.iter().filter(|(_, s)| f(s)).count()
    }
}

/// Where each job of `manifest` stands in `ds` (every output is checked).
pub fn dataset_status(ds: &Path, manifest: &Manifest) -> DatasetStatus {
    let jobs = manifest
        .jobs
        .iter()
        .map(|job| {
            let record = read_status(ds, job);
            let status = match check_job(ds, job) {
                JobCheck::Done(_) => JobStatus::Done {
                    elapsed_s: record
                        .filter(|r| r.state == JobState::Done)
                        .map(|r| r.elapsed_s),
                },
                check => match record {
                    Some(StatusRecord {
                        state: JobState::Failed,
                        error,
                        ..
                    }) => JobStatus::Failed {
                        error: error.unwrap_or_default(),
                    },
                    _ => JobStatus::Pending {
                        reason: match check {
                            JobCheck::Invalid(reason) => Some(reason),
                            _ => None,
                        },
                    },
                },
            };
            (job.id.clone(), status)
        })
        .collect();
    DatasetStatus { jobs }
}
