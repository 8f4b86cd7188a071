//! `archive.json` (format `tagrasp-archive/1`), as specified in DESIGN.md.

use super::{Archive, ArchiveError, Grasp, GripperSpec};
use crate::pose::Pose;
use nalgebra::Point3;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The value of the `format` key.
pub const FORMAT: &str = "tagrasp-archive/1";

#[derive(Serialize, Deserialize)]
struct FileGrasp {
    pose: Pose,
    width: f32,
    contact: [f32; 3],
    force: f32,
    success: bool,
    robustness: f32,
    cell: [i32; 3],
}

#[derive(Serialize, Deserialize)]
struct FileArchive {
    format: String,
    object: String,
    seed: u64,
    evaluations: u64,
    elapsed_s: f64,
    gripper: GripperSpec,
    grasps: Vec<FileGrasp>,
}

/// The archive as JSON text.
pub fn to_json(archive: &Archive) -> String {
    let file = FileArchive {
        format: FORMAT.to_owned(),
        object: archive.object.clone(),
        seed: archive.seed,
        evaluations: archive.evaluations,
        elapsed_s: archive.elapsed_s,
        gripper: archive.gripper.clone(),
        grasps: archive
            .grasps
            .iter()
            .map(|g| FileGrasp {
                pose: Pose::from(&g.object_from_hand),
                width: g.width_m,
                contact: [g.contact.x, g.contact.y, g.contact.z],
                force: g.force_n,
                success: g.success,
                robustness: g.robustness,
                cell: g.cell,
            })
            .collect(),
    };
    serde_json::to_string_pretty(&file).expect("archive serialises")
}

/// Parses archive JSON; `path` only names the source in errors.
pub fn from_json(text: &str, path: &Path) -> Result<Archive, ArchiveError> {
    let file: FileArchive = serde_json::from_str(text)
        .map_err(|e| ArchiveError::format(path, format!("not a tagrasp archive: {e}")))?;
    if file.format != FORMAT {
        return Err(ArchiveError::format(
            path,
            format!("format {:?}, expected {FORMAT:?}", file.format),
        ));
    }
    let max_width = file.gripper.max_width_m;
    if !(max_width.is_finite() && max_width > 0.0 && max_width <= super::MAX_GRIPPER_WIDTH) {
        return Err(ArchiveError::format(
            path,
            format!(
                "gripper {:?}: max_width {max_width} m is not a parallel-jaw hand's opening (0 to {} m)",
                file.gripper.name,
                super::MAX_GRIPPER_WIDTH
            ),
        ));
    }
    let mut grasps = Vec::with_capacity(file.grasps.len());
    for (i, g) in file.grasps.into_iter().enumerate() {
        let object_from_hand = g.pose.to_isometry().ok_or_else(|| {
            ArchiveError::format(path, format!("grasp {i}: invalid pose {:?}", g.pose))
        })?;
        let finite = [g.width, g.force, g.robustness]
            .iter()
            .chain(g.contact.iter())
            .all(|v| v.is_finite());
        if !finite || !(0.0..=1.0).contains(&g.robustness) || g.width < 0.0 {
            return Err(ArchiveError::format(
                path,
                format!("grasp {i}: width, force, contact must be finite, robustness in [0, 1]"),
            ));
        }
        if g.force < 0.0 {
            return Err(ArchiveError::format(
                path,
                format!("grasp {i}: force {} N is negative", g.force),
            ));
        }
        if g.width > max_width + super::WIDTH_TOLERANCE {
            return Err(ArchiveError::format(
                path,
                format!(
                    "grasp {i}: width {} m is wider than the gripper opens ({max_width} m)",
                    g.width
                ),
            ));
        }
        grasps.push(Grasp {
            object_from_hand,
            width_m: g.width,
            contact: Point3::from(g.contact),
            force_n: g.force,
            success: g.success,
            robustness: g.robustness,
            cell: g.cell,
        });
    }
    Ok(Archive {
        object: file.object,
        seed: file.seed,
        evaluations: file.evaluations,
        elapsed_s: file.elapsed_s,
        gripper: file.gripper,
        grasps,
    })
}

/// Writes `archive.json` atomically.
pub fn write(archive: &Archive, path: &Path) -> Result<(), ArchiveError> {
    crate::write_atomic(path, to_json(archive).as_bytes()).map_err(|e| ArchiveError::io(path, e))
}

/// Reads `archive.json`.
pub fn read(path: &Path) -> Result<Archive, ArchiveError> {
    let text = std::fs::read_to_string(path).map_err(|e| ArchiveError::io(path, e))?;
    from_json(&text, path)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use nalgebra::{Isometry3, Vector3};

    pub(crate) fn sample_archive() -> Archive {
        Archive {
            object: "mug".into(),
            seed: 3,
            evaluations: 200,
            elapsed_s: 1.5,
            gripper: crate::hand::PandaHand::default().spec(),
            grasps: (0..3)
                .map(|i| Grasp {
                    object_from_hand: Isometry3::new(
                        Vector3::new(0.01 * i as f32, 0.02, -0.03),
                        Vector3::new(0.1, 0.2 * i as f32, 0.3),
                    ),
                    width_m: 0.02 + 0.001 * i as f32,
                    contact: Point3::new(0.001, 0.002 * i as f32, 0.003),
                    force_n: 70.0 - i as f32,
                    success: true,
                    robustness: 0.25 * i as f32,
                    cell: [i, -i, 2],
                })
                .collect(),
        }
    }

    #[test]
    fn round_trip_and_errors() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("archive.json");
        let archive = sample_archive();
        write(&archive, &path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("\"format\": \"tagrasp-archive/1\""));
        let back = read(&path).unwrap();
        assert_eq!(back.grasps.len(), 3);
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
            assert_eq!(
                (a.width_m, a.force_n, a.robustness, a.cell, a.contact),
                (b.width_m, b.force_n, b.robustness, b.cell, b.contact)
            );
        }
        assert_eq!(back.gripper, archive.gripper);
        // Errors name the file.
        let bad = dir.path().join("bad.json");
        std::fs::write(&bad, text.replace("tagrasp-archive/1", "other/2")).unwrap();
        let err = read(&bad).unwrap_err().to_string();
        assert!(err.contains("bad.json") && err.contains("other/2"), "{err}");
        std::fs::write(&bad, &text[..text.len() / 2]).unwrap();
        assert!(read(&bad).unwrap_err().to_string().contains("bad.json"));
        let err = read(&dir.path().join("missing.json"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("missing.json"), "{err}");
        std::fs::write(
            &bad,
            text.replacen("\"robustness\": 0.0", "\"robustness\": 7.0", 1),
        )
        .unwrap();
        assert!(read(&bad).unwrap_err().to_string().contains("robustness"));
    }

    #[test]
    fn forces_widths_and_grippers_out_of_range_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let bad = dir.path().join("bad.json");
        let edited = |edit: &dyn Fn(&mut serde_json::Value)| -> String {
            let mut v: serde_json::Value =
                serde_json::from_str(&to_json(&sample_archive())).unwrap();
            edit(&mut v);
            std::fs::write(&bad, v.to_string()).unwrap();
            read(&bad).unwrap_err().to_string()
        };
        let err = edited(&|v| v["grasps"][1]["force"] = (-5.0).into());
        assert!(err.contains("grasp 1: force -5 N is negative"), "{err}");
        let err = edited(&|v| v["grasps"][2]["width"] = 5.0.into());
        assert!(err.contains("grasp 2: width 5 m is wider"), "{err}");
        let err = edited(&|v| v["gripper"]["max_width"] = 5.0.into());
        assert!(err.contains("max_width 5 m"), "{err}");
        assert!(err.contains("bad.json"), "{err}");
    }
}
