//! A Quality-Diversity grasp archive: elite grasps of a parallel-jaw hand on one object.

use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};

/// The gripper an archive was made for (written into `archive.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GripperSpec {
    /// E.g. `"franka_panda_hand"`.
    pub name: String,
    /// Largest opening between the fingers (m).
    pub max_width: f32,
    /// Distance from the flange to the TCP along the approach axis (m).
    pub flange_to_tcp: f32,
    /// Grasp force limit (N).
    pub max_force: f32,
}

/// One grasp. The pose is `object_from_hand`: the hand frame (origin at the TCP, +z approach,
/// +y closing axis) in the object's input frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Grasp {
    /// Hand pose in the object frame.
    pub object_from_hand: Isometry3<f32>,
    /// Finger opening after closing on the object (m).
    pub width: f32,
    /// p_g: mean of the finger-object contact points after closing (object frame, m).
    pub contact: Point3<f32>,
    /// F: contact force summed over the finger contacts after the shake (N).
    pub force: f32,
    /// Whether the object was still held after the shake.
    pub success: bool,
    /// Share of noisy replays that also held, in [0, 1].
    pub robustness: f32,
    /// The archive cell (1 cm voxel of the grasp position).
    pub cell: [i32; 3],
}

/// An archive of grasps for one object.
#[derive(Clone, Debug, PartialEq)]
pub struct Archive {
    /// Object name.
    pub object: String,
    /// Seed of the search that made it.
    pub seed: u64,
    /// Number of evaluations spent.
    pub evaluations: u64,
    /// Wall time of the search (s).
    pub elapsed_s: f64,
    /// The gripper.
    pub gripper: GripperSpec,
    /// The elites, in archive order (ties in the ranking go to the earlier one).
    pub grasps: Vec<Grasp>,
}

pub mod graspnet;
pub mod json;
pub mod npz;

/// Errors reading or writing archive files; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum ArchiveError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not in the expected format.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong.
        message: String,
    },
}

impl ArchiveError {
    pub(crate) fn format(path: &std::path::Path, message: impl Into<String>) -> Self {
        Self::Format {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }

    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        Self::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
