//! A Quality-Diversity grasp archive: elite grasps of a parallel-jaw hand on one object.

use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};

/// The gripper an archive was made for (written into `archive.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GripperSpec {
    /// E.g. `"franka_panda_hand"`.
    pub name: String,
    /// Largest opening between the fingers (m).
    #[serde(rename = "max_width")]
    pub max_width_m: f32,
    /// Distance from the flange to the TCP along the approach axis (m).
    #[serde(rename = "flange_to_tcp")]
    pub flange_to_tcp_m: f32,
    /// Grasp force limit (N).
    #[serde(rename = "max_force")]
    pub max_force_n: f32,
}

/// One grasp. The pose is `object_from_hand`: the hand frame (origin at the TCP, +z approach,
/// +y closing axis) in the object's input frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Grasp {
    /// Hand pose in the object frame.
    pub object_from_hand: Isometry3<f32>,
    /// Finger opening after closing on the object (m).
    pub width_m: f32,
    /// p_g: mean of the finger-object contact points after closing (object frame, m).
    pub contact: Point3<f32>,
    /// F: contact force summed over the finger contacts after the shake (N).
    pub force_n: f32,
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

/// The widest opening an archive's gripper may declare (m): wider than any parallel-jaw hand.
pub const MAX_GRIPPER_WIDTH: f32 = 0.5;
/// How far a grasp's width may exceed its gripper's opening (m), for rounding in other tools.
pub const WIDTH_TOLERANCE: f32 = 0.001;
/// A grasp's contact point farther than this from every point of the object is off its
/// surface (m): the archive was made for another object or in another frame.
pub const MAX_CONTACT_OFFSET: f32 = 0.01;

/// Why an archive does not fit the object it is used on.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ArchiveMismatch {
    /// The archive names another object.
    #[error("the archive was made for {archive:?}, not {object:?}")]
    OtherObject {
        /// The archive's object.
        archive: String,
        /// The object it is used on.
        object: String,
    },
    /// Grasps lie away from the object's surface.
    #[error(
        "{off} of {total} grasps have their contact point more than half their opening plus {:.0} mm from the object's surface (farthest {farthest:.3} m, grasp {worst}): the archive is for another object or in another frame",
        limit * 1000.0
    )]
    OffSurface {
        /// Grasps off the surface.
        off: usize,
        /// Grasps in the archive.
        total: usize,
        /// The largest distance beyond half the grasp's opening (m).
        farthest: f32,
        /// The index of the farthest grasp.
        worst: usize,
        /// The distance allowed (m).
        limit: f32,
    },
}

impl Archive {
    /// The Panda hand that made these grasps: the default hand with the archive's TCP offset,
    /// for drawing them where the hand stood.
    pub fn hand(&self) -> crate::hand::PandaHand {
        crate::hand::PandaHand {
            flange_to_tcp_m: self.gripper.flange_to_tcp_m,
            ..crate::hand::PandaHand::default()
        }
    }

    /// Checks that the archive fits `object`: made for an object of the same name (compared
    /// without case, spaces, `_` or `-`), and every grasp's contact point within
    /// half the grasp's opening plus [`MAX_CONTACT_OFFSET`] (or three point spacings of a sparse
    /// cloud) of the object's points: p_g is the mean of the two fingers' contacts, so it lies
    /// between the pads, at most half the opening from the surface they touched.
    pub fn check_fits(&self, object: &crate::Object) -> Result<(), ArchiveMismatch> {
        let key = |s: &str| -> String {
            s.chars()
                .filter(|c| c.is_alphanumeric())
                .flat_map(char::to_lowercase)
                .collect()
        };
        if !self.object.trim().is_empty() && key(&self.object) != key(&object.name) {
            return Err(ArchiveMismatch::OtherObject {
                archive: self.object.clone(),
                object: object.name.clone(),
            });
        }
        if self.grasps.is_empty() || object.points.is_empty() {
            return Ok(());
        }
        let mut tree: kiddo::KdTree<f32, 3> = kiddo::KdTree::with_capacity(object.points.len());
        for (i, p) in object.points.iter().enumerate() {
            tree.add(&[p.x, p.y, p.z], i as u64);
        }
        // A sparse cloud's points are far apart: allow a few point spacings.
        let step = (object.points.len() / 256).max(1);
        let mut spacings: Vec<f32> = object
            .points
            .iter()
            .step_by(step)
            .filter_map(|p| {
                tree.nearest_n::<kiddo::SquaredEuclidean>(&[p.x, p.y, p.z], 2)
                    .get(1)
                    .map(|n| n.distance.sqrt())
            })
            .collect();
        spacings.sort_by(f32::total_cmp);
        let spacing = spacings.get(spacings.len() / 2).copied().unwrap_or(0.0);
        let limit = MAX_CONTACT_OFFSET.max(3.0 * spacing);
        let mut off = 0;
        let (mut farthest, mut worst) = (0.0f32, 0);
        for (i, g) in self.grasps.iter().enumerate() {
            let c = g.contact;
            let d = tree
                .nearest_one::<kiddo::SquaredEuclidean>(&[c.x, c.y, c.z])
                .distance
                .sqrt();
            // p_g is the mean of both fingers' contacts: between the pads, up to half the
            // opening inside a thick part.
            if d > limit + 0.5 * g.width_m.max(0.0) {
                off += 1;
            }
            let beyond = d - 0.5 * g.width_m.max(0.0);
            if beyond > farthest {
                (farthest, worst) = (beyond, i);
            }
        }
        if off > 0 {
            return Err(ArchiveMismatch::OffSurface {
                off,
                total: self.grasps.len(),
                farthest,
                worst,
                limit,
            });
        }
        Ok(())
    }
}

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

#[cfg(test)]
mod fit_tests {
    use super::*;
    use nalgebra::Isometry3;

    fn sphere(name: &str) -> crate::Object {
        let points: Vec<Point3<f32>> = (0..2000)
            .map(|i| {
                let t = i as f32 * 2.399_963;
                let z = 1.0 - 2.0 * (i as f32 + 0.5) / 2000.0;
                let r = (1.0 - z * z).sqrt();
                Point3::new(0.05 * r * t.cos(), 0.05 * r * t.sin(), 0.05 * z)
            })
            .collect();
        let normals = points.iter().map(|p| p.coords.normalize()).collect();
        crate::Object {
            name: name.into(),
            points,
            normals,
            ..crate::Object::default()
        }
    }

    fn archive_with(object: &str, contacts: &[Point3<f32>]) -> Archive {
        Archive {
            object: object.into(),
            seed: 0,
            evaluations: 1,
            elapsed_s: 0.0,
            gripper: crate::hand::PandaHand::default().spec(),
            grasps: contacts
                .iter()
                .map(|c| Grasp {
                    object_from_hand: Isometry3::translation(c.x, c.y, c.z),
                    width_m: 0.03,
                    contact: *c,
                    force_n: 50.0,
                    success: true,
                    robustness: 1.0,
                    cell: [0; 3],
                })
                .collect(),
        }
    }

    #[test]
    fn an_archive_fits_its_own_object_only() {
        let ball = sphere("ball");
        let on_surface = [Point3::new(0.05, 0.0, 0.0), Point3::new(0.0, -0.05, 0.0)];
        assert_eq!(archive_with("Ball", &on_surface).check_fits(&ball), Ok(()));
        assert!(matches!(
            archive_with("knife", &on_surface).check_fits(&ball),
            Err(ArchiveMismatch::OtherObject { .. })
        ));
        let far = [on_surface[0], Point3::new(100.0, 0.0, 0.0)];
        let e = archive_with("ball", &far).check_fits(&ball).unwrap_err();
        assert!(
            matches!(
                e,
                ArchiveMismatch::OffSurface {
                    off: 1,
                    total: 2,
                    worst: 1,
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(e.to_string().contains("1 of 2 grasps"), "{e}");
        let inside = [Point3::new(0.0, 0.0, 0.0)];
        assert!(archive_with("ball", &inside).check_fits(&ball).is_err());
        // A wide pinch: p_g between the pads, up to half the opening from the surface.
        let mut pinch = archive_with("ball", &[Point3::new(0.02, 0.0, 0.0)]);
        pinch.grasps[0].width_m = 0.06;
        assert_eq!(pinch.check_fits(&ball), Ok(()));
    }
}
