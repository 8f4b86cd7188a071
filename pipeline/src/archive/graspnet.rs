//! Export to the graspnetAPI layout: `.npy`, N x 17 float32 per grasp:
//! `score, width, height, depth, rotation (3x3, row-major), translation (3), object id`.
//!
//! Axis convention: graspnetAPI's gripper frame has the approach along +x, the closing
//! (width) axis along +y and the height along +z, with the origin at the grasp centre. Our hand
//! frame has the approach along +z and the closing axis along +y. So
//! `object_from_graspnet = object_from_hand * hand_from_graspnet`, where `hand_from_graspnet` maps
//! graspnet x -> hand z, y -> y, z -> -x (a rotation of -90 degrees about y). The translation is
//! the TCP (graspnet's grasp centre lies between the fingertips, as our TCP does); `depth` is
//! the finger length beyond the TCP the pads reach, `height` the pad width; score = robustness.

use super::{Archive, ArchiveError};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion};
use std::path::Path;

/// Floats per grasp.
pub const COLUMNS: usize = 17;

/// `hand_from_graspnet`: graspnet's axes written in the hand frame (columns).
pub fn hand_from_graspnet() -> Rotation3<f32> {
    Rotation3::from_matrix_unchecked(Matrix3::new(
        0.0, 0.0, -1.0, //
        0.0, 1.0, 0.0, //
        1.0, 0.0, 0.0,
    ))
}

/// The rows of the export (row-major, N x 17).
pub fn rows(archive: &Archive, object_id: u32, height: f32, depth: f32) -> Vec<f32> {
    let mut out = Vec::with_capacity(archive.grasps.len() * COLUMNS);
    for g in &archive.grasps {
        let r = g.object_from_hand.rotation.to_rotation_matrix() * hand_from_graspnet();
        let m = r.matrix();
        out.extend_from_slice(&[g.robustness, g.width_m, height, depth]);
        for i in 0..3 {
            for j in 0..3 {
                out.push(m[(i, j)]);
            }
        }
        let t = g.object_from_hand.translation.vector;
        out.extend_from_slice(&[t.x, t.y, t.z, object_id as f32]);
    }
    out
}

/// Writes the `.npy` export atomically.
pub fn write(archive: &Archive, object_id: u32, path: &Path) -> Result<(), ArchiveError> {
    let hand = crate::hand::PandaHand::default();
    let data = rows(archive, object_id, hand.pad_width_m, hand.tip_beyond_tcp_m);
    let mut bytes = Vec::new();
    {
        use npyz::WriterBuilder as _;
        let mut w = npyz::WriteOptions::new()
            .default_dtype()
            .shape(&[archive.grasps.len() as u64, COLUMNS as u64])
            .writer(&mut bytes)
            .begin_nd()
            .map_err(|e| ArchiveError::io(path, e))?;
        w.extend(data.iter().copied())
            .map_err(|e| ArchiveError::io(path, e))?;
        w.finish().map_err(|e| ArchiveError::io(path, e))?;
    }
    crate::write_atomic(path, &bytes).map_err(|e| ArchiveError::io(path, e))
}

/// One grasp read back from a graspnet `.npy`.
#[derive(Clone, Debug, PartialEq)]
pub struct GraspnetGrasp {
    /// Score.
    pub score: f32,
    /// Width (m).
    pub width_m: f32,
    /// Height (m).
    pub height_m: f32,
    /// Depth (m).
    pub depth_m: f32,
    /// `object_from_hand` rotation recovered from graspnet's rotation.
    pub rotation: UnitQuaternion<f32>,
    /// Translation (m).
    pub translation: [f32; 3],
    /// Object id.
    pub object_id: f32,
}

/// Reads a graspnet `.npy` (N x 17 float32) and converts the rotation back to our hand frame.
pub fn read(path: &Path) -> Result<Vec<GraspnetGrasp>, ArchiveError> {
    let bytes = std::fs::read(path).map_err(|e| ArchiveError::io(path, e))?;
    let npy = npyz::NpyFile::new(&bytes[..])
        .map_err(|e| ArchiveError::format(path, format!("not an .npy file: {e}")))?;
    let shape = npy.shape().to_vec();
    if shape.len() != 2 || shape[1] != COLUMNS as u64 {
        return Err(ArchiveError::format(
            path,
            format!("shape {shape:?}, expected (N, 17)"),
        ));
    }
    let data: Vec<f32> = npy
        .into_vec()
        .map_err(|e| ArchiveError::format(path, format!("expected float32 data: {e}")))?;
    Ok(data
        .chunks_exact(COLUMNS)
        .map(|r| {
            let m = Matrix3::new(r[4], r[5], r[6], r[7], r[8], r[9], r[10], r[11], r[12]);
            let object_from_hand =
                Rotation3::from_matrix_unchecked(m) * hand_from_graspnet().inverse();
            GraspnetGrasp {
                score: r[0],
                width_m: r[1],
                height_m: r[2],
                depth_m: r[3],
                rotation: UnitQuaternion::from_rotation_matrix(&object_from_hand),
                translation: [r[13], r[14], r[15]],
                object_id: r[16],
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn axes_map_approach_to_x() {
        let r = hand_from_graspnet();
        assert!((r * Vector3::x() - Vector3::z()).norm() < 1e-6);
        assert!((r * Vector3::y() - Vector3::y()).norm() < 1e-6);
        assert!((r.matrix().determinant() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn npy_round_trip() {
        let archive = crate::archive::json::tests::sample_archive();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("archive.npy");
        write(&archive, 7, &path).unwrap();
        let back = read(&path).unwrap();
        assert_eq!(back.len(), archive.grasps.len());
        for (g, b) in archive.grasps.iter().zip(&back) {
            assert_eq!(
                (b.score, b.width_m, b.object_id),
                (g.robustness, g.width_m, 7.0)
            );
            assert!(b.rotation.angle_to(&g.object_from_hand.rotation) < 1e-4);
            let t = g.object_from_hand.translation.vector;
            assert_eq!(b.translation, [t.x, t.y, t.z]);
            // graspnet's x (approach) is our hand's z in the object frame.
            let m = g.object_from_hand.rotation.to_rotation_matrix() * hand_from_graspnet();
            let approach = g.object_from_hand.rotation * Vector3::z();
            assert!((m * Vector3::x() - approach).norm() < 1e-5);
        }
        std::fs::write(&path, b"not npy").unwrap();
        assert!(read(&path).unwrap_err().to_string().contains("archive.npy"));
    }
}
