//! Export of a run: segmentation.ply, vocabulary.json, task.json, grasps.json, view PNGs.

pub mod draw;
pub mod figure;
pub mod mcap;
pub mod palette;
pub mod run;
pub mod segmentation;

/// Why an export failed.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// A file could not be written or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A file read back is not in the expected format.
    #[error("{path}: {reason}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
    /// The data to export is inconsistent.
    #[error("cannot export: {0}")]
    Invalid(String),
    /// An image could not be encoded.
    #[error("{path}: cannot encode PNG: {reason}")]
    Image {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
}

pub use palette::label_colour;
