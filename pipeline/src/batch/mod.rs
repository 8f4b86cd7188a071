//! Batch runs over a dataset of objects, resumable and shardable, for a workstation or a Slurm
//! job array.
//!
//! A dataset folder `DS` holds:
//!
//! ```text
//! DS/manifest.json                     the jobs (format tagrasp-batch/1)       manifest.rs
//! DS/jobs/<object>/qd/                 archive.json, archive.npy, result.json  job.rs, check.rs
//! DS/jobs/<object>/<task>/             a run folder (Pipeline::export) + result.json
//! DS/status/<object>/<qd|task>.json    done or failed, the error, times, host  status.rs
//! DS/index.jsonl, DS/summary.md        one line per task; the table            merge.rs
//! DS/slurm/                            shards.sbatch, merge.sbatch, submit.sh  slurm.rs
//! ```
//!
//! [`Manifest::plan`] turns a folder of meshes or an objects file into jobs: one QD job per
//! object (its archive is reused by all of its tasks) and one task job per object and task, each
//! with a key, the SHA-256 of everything its outputs depend on (the mesh's bytes, the settings,
//! the seed, the task, the tagrasp version). [`run_shard`] runs a [`Shard`]'s jobs (an object's
//! jobs always share a shard) through [`crate::Pipeline`], skipping those whose outputs check out
//! ([`check_job`]: `result.json` names the job's key and the SHA-256 of every output file), so a
//! corrupt or half-copied output is run again, never trusted. [`merge`] writes the index and the
//! summary; [`slurm_scripts`] the `sbatch` scripts.
//!
//! Invariants:
//! - A job's outputs are a pure function of its key: no time, host or absolute path is written
//!   into them (a batch archive's `elapsed_s` is 0; the time is in the status record), so a
//!   local run and a Slurm run of the same manifest give byte-identical indexes.
//! - Every file is written atomically, and a job's files land as one set
//!   ([`crate::output::OutputDir`]) with `result.json` among them: a shard killed at any point
//!   loses at most the job it was running.
//! - Paths in the index and the results are relative to `DS`, with `/` separators.
//! - A job that fails is recorded (`status/`) and the shard goes on with the next one.

mod check;
mod job;
mod manifest;
mod merge;
mod shard;
mod slurm;
mod status;

pub use check::{
    FileHash, JobCheck, JobResult, RESULT_FILE, RESULT_FORMAT, TaskOutcome, check_job,
};
pub use job::{JobEvent, JobEventKind, ShardReport, ShardRun, run_shard};
pub use manifest::{
    BatchSettings, Job, JobKind, MANIFEST_FILE, MANIFEST_FORMAT, Manifest, OBJECTS_FORMAT,
    ObjectEntry, slug,
};
pub use merge::{INDEX_FILE, IndexLine, IndexPaths, MergeReport, SUMMARY_FILE, merge};
pub use shard::Shard;
pub use slurm::{SLURM_DIR, SlurmOptions, SlurmScripts, slurm_scripts, write_slurm_scripts};
pub use status::{
    DatasetStatus, JobState, JobStatus, STATUS_FORMAT, StatusRecord, dataset_status, read_status,
    write_status,
};

use std::path::{Path, PathBuf};

/// Why a batch command or one of its jobs failed; each names the file or the job concerned.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    /// A file or folder could not be read or written.
    #[error("{}: {what}: {source}", .path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What was being done.
        what: &'static str,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A file's content is not what it should be (bad JSON, wrong format, a duplicate name).
    #[error("{}: {message}", .path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A setting or argument is not usable.
    #[error("{0}")]
    Settings(String),
    /// The bundled catalogue could not be read, or an object not loaded.
    #[error(transparent)]
    Catalogue(#[from] crate::catalogue::CatalogueError),
    /// The mesh's bytes are not those the manifest was planned with.
    #[error(
        "{}: the mesh changed since the plan (SHA-256 {found}, planned {planned}): plan the dataset again",
        .path.display()
    )]
    MeshChanged {
        /// The mesh file.
        path: PathBuf,
        /// Its hash in the manifest.
        planned: String,
        /// Its hash now.
        found: String,
    },
    /// A task job's QD archive is not there or does not check out.
    #[error("the QD job {qd_job} has no usable archive ({reason})")]
    NoArchive {
        /// The QD job's id.
        qd_job: String,
        /// Why (failed, not run, corrupt).
        reason: String,
    },
    /// A stage of the pipeline failed.
    #[error(transparent)]
    Pipeline(#[from] crate::PipelineError),
    /// Reading or writing an archive failed.
    #[error(transparent)]
    Archive(#[from] crate::archive::ArchiveError),
    /// A job's output folder could not be staged or committed.
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    /// The job was stopped by the cancel flag; nothing of it was kept.
    #[error("interrupted")]
    Cancelled,
}

impl BatchError {
    /// An [`BatchError::Io`] maker for `map_err`.
    pub(crate) fn io(path: &Path, what: &'static str) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.to_path_buf();
        move |source| Self::Io { path, what, source }
    }

    /// An [`BatchError::Invalid`] for `path`.
    pub(crate) fn invalid(path: &Path, message: impl Into<String>) -> Self {
        Self::Invalid {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

/// The SHA-256 of `bytes`, as lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest as _;
    let digest = sha2::Sha256::digest(bytes);
    let mut hex = String::with_capacity(64);
    for b in digest {
        hex.push_str(&format!("{b:02x}"));
    }
    hex
}

/// The SHA-256 of a file's bytes.
pub fn sha256_file(path: &Path) -> Result<String, BatchError> {
    let bytes = std::fs::read(path).map_err(BatchError::io(path, "cannot read"))?;
    Ok(sha256_hex(&bytes))
}

/// `path` relative to `base` with `/` separators (for the index and the results).
pub(crate) fn relative_slash(path: &Path, base: &Path) -> String {
    let rel = path.strip_prefix(base).unwrap_or(path);
    rel.components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join("/")
}

/// A path of the dataset from its `/`-separated relative form.
pub(crate) fn ds_path(ds: &Path, relative: &str) -> PathBuf {
    relative.split('/').fold(ds.to_path_buf(), |p, c| p.join(c))
}

/// Writes `value` as pretty JSON (with a final newline) to `path`, atomically.
pub(crate) fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), BatchError> {
    let mut text = serde_json::to_string_pretty(value)
        .map_err(|e| BatchError::invalid(path, format!("cannot serialise: {e}")))?;
    text.push('\n');
    crate::write_atomic(path, text.as_bytes()).map_err(BatchError::io(path, "cannot write"))
}

/// Reads JSON from `path`; `None` when the file does not exist.
pub(crate) fn read_json<T: serde::de::DeserializeOwned>(
    path: &Path,
) -> Result<Option<T>, BatchError> {
    let text = match std::fs::read_to_string(path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(BatchError::io(path, "cannot read")(e)),
    };
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| BatchError::invalid(path, format!("not valid JSON here: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_of_abc_is_the_standard_one() {
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn relative_paths_use_slashes() {
        let ds = Path::new("data/ds");
        assert_eq!(
            relative_slash(&ds.join("jobs").join("mug").join("qd"), ds),
            "jobs/mug/qd"
        );
        assert_eq!(ds_path(ds, "jobs/mug/qd"), ds.join("jobs/mug/qd"));
    }
}
