//! QD-Grasp-6DoF success archives (`success_archives/individuals_<i>.npz`).
//!
//! Arrays: `inds` (N x genes, the genomes), `behavior_descriptors` (N x 3, the cells'
//! coordinates), `fitnesses` (N), `infos` (N x 11, columns named by `infos_keys`:
//! `is_success, is_valid, is_obj_touched, is_robust_grasp, xyz_pose_x, xyz_pose_y, xyz_pose_z,
//! quat_1, quat_2, quat_3, quat_4`, the quaternion in pybullet's order x y z w), and the scalars
//! `nevals`, `elapsed_time`. The pose is taken as `object_from_hand` as stored (QD-Grasp-6DoF
//! places the object at its own frame's origin); width, contact and force are not in these
//! files: the width is unknown (0), the contact is set to the grasp position and the force to 0.

use super::{Archive, ArchiveError, Grasp, GripperSpec};
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};
use std::io::{Read, Seek};
use std::path::Path;

/// The column names of `infos`, in QD-Grasp-6DoF's order.
pub const INFOS_KEYS: [&str; 11] = [
    "is_success",
    "is_valid",
    "is_obj_touched",
    "is_robust_grasp",
    "xyz_pose_x",
    "xyz_pose_y",
    "xyz_pose_z",
    "quat_1",
    "quat_2",
    "quat_3",
    "quat_4",
];

fn read_floats<R: Read + Seek>(
    npz: &mut npyz::npz::NpzArchive<R>,
    name: &str,
    path: &Path,
) -> Result<(Vec<u64>, Vec<f64>), ArchiveError> {
    let missing = || ArchiveError::format(path, format!("no array {name:?}"));
    let npy = npz
        .by_name(name)
        .map_err(|e| ArchiveError::format(path, format!("array {name:?}: {e}")))?
        .ok_or_else(missing)?;
    let shape = npy.shape().to_vec();
    let dtype = npy.dtype().descr().trim_matches('\'').to_owned();
    let data = if dtype.ends_with("f8") {
        npy.into_vec::<f64>()
    } else if dtype.ends_with("f4") {
        npy.into_vec::<f32>()
            .map(|v| v.into_iter().map(f64::from).collect())
    } else if dtype.ends_with("i8") {
        npy.into_vec::<i64>()
            .map(|v| v.into_iter().map(|x| x as f64).collect())
    } else {
        return Err(ArchiveError::format(
            path,
            format!("array {name:?} has dtype {dtype}, expected floats"),
        ));
    }
    .map_err(|e| ArchiveError::format(path, format!("array {name:?}: {e}")))?;
    Ok((shape, data))
}

/// Reads a QD-Grasp-6DoF success archive into an [`Archive`] for `gripper`; grasps keep the
/// file's order; `cell_size` (m) gives each grasp its cell from its position.
pub fn read(path: &Path, gripper: &GripperSpec, cell_size: f32) -> Result<Archive, ArchiveError> {
    let mut npz = npyz::npz::NpzArchive::open(path)
        .map_err(|e| ArchiveError::format(path, format!("not an .npz archive: {e}")))?;
    let keys: Vec<String> = {
        let npy = npz
            .by_name("infos_keys")
            .map_err(|e| ArchiveError::format(path, format!("array \"infos_keys\": {e}")))?
            .ok_or_else(|| ArchiveError::format(path, "no array \"infos_keys\""))?;
        npy.into_vec::<String>()
            .map_err(|e| ArchiveError::format(path, format!("infos_keys must be strings: {e}")))?
    };
    let (shape, infos) = read_floats(&mut npz, "infos", path)?;
    if shape.len() != 2 || shape[1] as usize != keys.len() {
        return Err(ArchiveError::format(
            path,
            format!("infos has shape {shape:?}, expected (N, {})", keys.len()),
        ));
    }
    let col = |name: &str| {
        keys.iter()
            .position(|k| k == name)
            .ok_or_else(|| ArchiveError::format(path, format!("infos_keys lacks {name:?}")))
    };
    let c: Vec<usize> = INFOS_KEYS
        .iter()
        .map(|k| col(k))
        .collect::<Result<_, _>>()?;
    let width = keys.len();
    let scalar = |npz: &mut npyz::npz::NpzArchive<_>, name: &str| -> f64 {
        read_floats(npz, name, path)
            .ok()
            .and_then(|(_, v)| v.first().copied())
            .unwrap_or(0.0)
    };
    let nevals = scalar(&mut npz, "nevals");
    let elapsed = scalar(&mut npz, "elapsed_time");
    let mut grasps = Vec::with_capacity(shape[0] as usize);
    for (i, row) in infos.chunks_exact(width).enumerate() {
        let v = |k: usize| row[c[k]] as f32;
        let q = Quaternion::new(v(10), v(7), v(8), v(9));
        let p = [v(4), v(5), v(6)];
        if !(q.norm() > 1e-6
            && q.coords.iter().all(|x| x.is_finite())
            && p.iter().all(|x| x.is_finite()))
        {
            return Err(ArchiveError::format(
                path,
                format!("grasp {i}: invalid pose"),
            ));
        }
        let pose = Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            UnitQuaternion::from_quaternion(q),
        );
        let position = Point3::from(p);
        grasps.push(Grasp {
            object_from_hand: pose,
            width_m: 0.0,
            contact: position,
            force_n: 0.0,
            success: v(0) > 0.5,
            robustness: v(3).clamp(0.0, 1.0),
            cell: crate::qd::search::cell_of(&position, cell_size),
        });
    }
    let object = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    Ok(Archive {
        object,
        seed: 0,
        evaluations: nevals.max(0.0) as u64,
        elapsed_s: elapsed,
        gripper: gripper.clone(),
        grasps,
    })
}

/// Writes an archive in QD-Grasp-6DoF's success-archive layout (genomes are not known, so
/// `inds` holds the 7-vector position + quaternion; fitness = robustness).
pub fn write(archive: &Archive, path: &Path) -> Result<(), ArchiveError> {
    use npyz::WriterBuilder as _;
    let io = |e: std::io::Error| ArchiveError::io(path, e);
    let n = archive.grasps.len() as u64;
    let mut bytes = std::io::Cursor::new(Vec::new());
    {
        let mut npz = npyz::npz::NpzWriter::new(&mut bytes);
        let mut infos = Vec::with_capacity(archive.grasps.len() * 11);
        let mut inds = Vec::with_capacity(archive.grasps.len() * 7);
        let mut bds = Vec::with_capacity(archive.grasps.len() * 3);
        let mut fit = Vec::with_capacity(archive.grasps.len());
        for g in &archive.grasps {
            let t = g.object_from_hand.translation.vector;
            let q = g.object_from_hand.rotation.quaternion().coords; // x y z w
            let s = f64::from(u8::from(g.success));
            infos.extend_from_slice(&[s, 1.0, 1.0, f64::from(g.robustness)]);
            let pose = [t.x, t.y, t.z, q.x, q.y, q.z, q.w].map(f64::from);
            infos.extend_from_slice(&pose);
            inds.extend_from_slice(&pose);
            bds.extend_from_slice(&g.cell.map(f64::from));
            fit.push(f64::from(g.robustness));
        }
        let mut put = |name: &str, shape: &[u64], data: &[f64]| -> std::io::Result<()> {
            let mut w = npz
                .array::<f64>(name, Default::default())?
                .default_dtype()
                .shape(shape)
                .begin_nd()?;
            w.extend(data.iter().copied())?;
            w.finish()
        };
        put("infos", &[n, 11], &infos).map_err(io)?;
        put("inds", &[n, 7], &inds).map_err(io)?;
        put("behavior_descriptors", &[n, 3], &bds).map_err(io)?;
        put("fitnesses", &[n], &fit).map_err(io)?;
        put("nevals", &[], &[archive.evaluations as f64]).map_err(io)?;
        put("elapsed_time", &[], &[archive.elapsed_s]).map_err(io)?;
        let dtype = npyz::DType::Plain("<U16".parse::<npyz::TypeStr>().expect("valid type string"));
        let mut w = npz
            .array::<str>("infos_keys", Default::default())
            .map_err(io)?
            .dtype(dtype)
            .shape(&[INFOS_KEYS.len() as u64])
            .begin_nd()
            .map_err(io)?;
        for k in INFOS_KEYS {
            w.push(k).map_err(io)?;
        }
        w.finish().map_err(io)?;
        npz.zip_writer()
            .finish()
            .map_err(|e| io(std::io::Error::other(e)))?;
    }
    crate::write_atomic(path, &bytes.into_inner()).map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npz_round_trip_and_errors() {
        let archive = crate::archive::json::tests::sample_archive();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("individuals_0.npz");
        write(&archive, &path).unwrap();
        let back = read(&path, &archive.gripper, 0.01).unwrap();
        assert_eq!(back.grasps.len(), archive.grasps.len());
        assert_eq!(back.evaluations, archive.evaluations);
        for (a, b) in archive.grasps.iter().zip(&back.grasps) {
            assert!(
                (a.object_from_hand.translation.vector - b.object_from_hand.translation.vector)
                    .norm()
                    < 1e-6
            );
            assert!(
                a.object_from_hand
                    .rotation
                    .angle_to(&b.object_from_hand.rotation)
                    < 1e-5
            );
            assert_eq!(a.robustness, b.robustness);
            assert!(b.success);
        }
        std::fs::write(&path, b"PK garbage").unwrap();
        let err = read(&path, &archive.gripper, 0.01).unwrap_err().to_string();
        assert!(err.contains("individuals_0.npz"), "{err}");
    }
}
