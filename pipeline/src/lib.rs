//! tagrasp's algorithms, free of any GUI code.
//!
//! The data path (see `ARCHITECTURE.md`): an [`Object`] is rendered along its principal axes
//! ([`views`]), segmented and labelled into a [`Vocabulary`] ([`segment`], [`label`], [`project`]),
//! a [`reason`]er names the grasp and task parts ([`TaskParts`]), a Quality-Diversity [`qd`] archive
//! of Panda-hand grasps ([`Archive`]) is ranked by the paper's score ([`score`]), and the best grasp
//! is planned for the arm ([`plan`]). Every stage is a plain function from data to data; [`Pipeline`]
//! strings them together and [`Pipeline::export`] writes a run's files; [`batch`] runs it over
//! datasets of objects, resumably, locally or as a Slurm job array.

pub mod archive;
pub mod batch;
pub mod catalogue;
pub mod eval;
pub mod export;
pub mod generate;
pub mod hand;
pub mod input;
pub mod label;
pub mod llm;
pub mod object;
pub mod output;
pub mod pca;
pub mod pipeline;
pub mod plan;
pub mod pose;
pub mod project;
pub mod qd;
pub mod reason;
pub mod run;
pub mod sampling;
pub mod score;
pub mod segment;
pub mod task;
pub mod view;
pub mod views;
pub mod vocabulary;

pub use archive::{Archive, Grasp, GripperSpec};
pub use object::{Object, TriMesh};
pub use pca::PcaFrame;
pub use pipeline::{
    AdapterPreference, GpuRenderer, HeadlessRenderer, Pipeline, PipelineConfig, PipelineError,
    RunOutputs,
};
pub use pose::Pose;
pub use task::TaskParts;
pub use view::{ImagePoint, OrthoCamera, ViewImage};
pub use vocabulary::Vocabulary;

/// The error and its causes on one line; a cause whose text its context already quotes
/// (thiserror's `{0}`) is said once.
pub fn error_chain(err: &dyn std::error::Error) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut next: Option<&dyn std::error::Error> = Some(err);
    while let Some(e) = next {
        let text = e.to_string();
        if !text.is_empty() && !parts.last().is_some_and(|p| p.contains(&text)) {
            parts.push(text);
        }
        next = e.source();
    }
    parts.join(": ")
}

/// Atomically writes `bytes` to `path`: a temporary file in the same folder, then a rename, so a
/// reader never sees a half-written file.
pub fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write as _;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir)?;
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".to_owned());
    let tmp = dir.join(format!(".{file_name}.tmp-{}", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}
