//! The files of a run that come from reasoning and scoring: `task.json` and `grasps.json` (the
//! pictures of the ranking are drawn by [`super::figure`]).

use crate::score::Ranking;
use crate::{Archive, Pose, TaskParts, Vocabulary};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Why a run file could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum RunFileError {
    /// Writing failed.
    #[error("cannot write {path}: {cause}")]
    Write {
        /// The file.
        path: String,
        /// The cause.
        cause: std::io::Error,
    },
    /// Reading failed.
    #[error("cannot read {path}: {cause}")]
    Read {
        /// The file.
        path: String,
        /// The cause.
        cause: std::io::Error,
    },
    /// The file is not what it should be.
    #[error("{path} is not a valid {format} file: {problem}")]
    Invalid {
        /// The file.
        path: String,
        /// The expected format.
        format: &'static str,
        /// What is wrong.
        problem: String,
    },
    /// The ranking does not fit the archive or vocabulary.
    #[error("the ranking does not fit: {0}")]
    Mismatch(String),
}

/// `task.json` (format `tagrasp-task/1`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskFile {
    /// `"tagrasp-task/1"`.
    pub format: String,
    /// Object name.
    pub object: String,
    /// Task.
    pub task: String,
    /// L_grasp.
    pub grasp_label: String,
    /// L_task.
    pub task_label: String,
    /// The reasoner's rationale.
    pub rationale: String,
    /// Which reasoner answered.
    pub reasoner: String,
}

impl TaskFile {
    /// The file for an object's answer.
    pub fn new(object: &str, parts: &TaskParts) -> Self {
        Self {
            format: "tagrasp-task/1".to_owned(),
            object: object.to_owned(),
            task: parts.task.clone(),
            grasp_label: parts.grasp_label.clone(),
            task_label: parts.task_label.clone(),
            rationale: parts.rationale.clone(),
            reasoner: parts.reasoner.clone(),
        }
    }

    /// The answer it holds.
    pub fn task_parts(&self) -> TaskParts {
        TaskParts {
            task: self.task.clone(),
            grasp_label: self.grasp_label.clone(),
            task_label: self.task_label.clone(),
            rationale: self.rationale.clone(),
            reasoner: self.reasoner.clone(),
        }
    }

    /// Writes it atomically.
    pub fn write(&self, path: &Path) -> Result<(), RunFileError> {
        write_json(path, self)
    }

    /// Reads and checks a `task.json`.
    pub fn read(path: &Path) -> Result<Self, RunFileError> {
        read_json(path, "tagrasp-task/1", |f: &Self| &f.format)
    }
}

/// One entry of `grasps.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RankedGraspEntry {
    /// 0 for g*.
    pub rank: usize,
    /// Index into the archive.
    pub archive_index: usize,
    /// C(g, T).
    pub score: f32,
    /// L_g.
    pub grasped_label: String,
    /// Distance to L_task (m).
    #[serde(rename = "d_task")]
    pub d_task_m: f32,
    /// F (N).
    #[serde(rename = "force")]
    pub force_n: f32,
    /// p_g (object frame, m).
    pub contact: [f32; 3],
    /// `object_from_hand`.
    pub pose: Pose,
    /// Finger opening (m).
    #[serde(rename = "width")]
    pub width_m: f32,
    /// Held after the shake.
    pub success: bool,
    /// Share of noisy replays that held.
    pub robustness: f32,
}

/// `grasps.json` (format `tagrasp-ranking/1`): the ranking, best first.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RankingFile {
    /// `"tagrasp-ranking/1"`.
    pub format: String,
    /// Object name.
    pub object: String,
    /// Task.
    pub task: String,
    /// L_grasp.
    pub grasp_label: String,
    /// L_task.
    pub task_label: String,
    /// K_force.
    pub k_force: f32,
    /// K_dist.
    pub k_dist: f32,
    /// Whether the normalised score was used.
    pub normalized: bool,
    /// Which scoring ranked the grasps (`paper`, `clearance`, ...; files without it were ranked
    /// by the paper's score).
    #[serde(default = "crate::score::Scoring::unnamed")]
    pub scoring: crate::score::Scoring,
    /// max F over the successful grasps (N).
    pub max_force: f32,
    /// Object bounding-box diagonal (m).
    pub diagonal: f32,
    /// Archive index of g*, if some grasp scored above 0.
    pub best: Option<usize>,
    /// Number of grasps on L_grasp (score > 0).
    pub on_grasp_part: usize,
    /// Archive indices of the control group (successful grasps with C = 0).
    pub control_group: Vec<usize>,
    /// Every grasp, best first.
    pub ranking: Vec<RankedGraspEntry>,
}

impl RankingFile {
    /// The file for a ranking of `archive`.
    pub fn new(
        object: &str,
        task: &str,
        archive: &Archive,
        vocabulary: &Vocabulary,
        ranking: &Ranking,
        control_group: &[usize],
    ) -> Result<Self, RunFileError> {
        let entries = ranking
            .entries
            .iter()
            .enumerate()
            .map(|(rank, e)| {
                let g = archive.grasps.get(e.archive_index).ok_or_else(|| {
                    RunFileError::Mismatch(format!(
                        "grasp {} of the ranking is not in the archive of {} grasps",
                        e.archive_index,
                        archive.grasps.len()
                    ))
                })?;
                let grasped_label = vocabulary
                    .labels
                    .get(e.grasped_label as usize)
                    .cloned()
                    .ok_or_else(|| {
                        RunFileError::Mismatch(format!(
                            "label index {} is not in the vocabulary",
                            e.grasped_label
                        ))
                    })?;
                Ok(RankedGraspEntry {
                    rank,
                    archive_index: e.archive_index,
                    score: e.score,
                    grasped_label,
                    d_task_m: e.d_task_m,
                    force_n: g.force_n,
                    contact: [g.contact.x, g.contact.y, g.contact.z],
                    pose: Pose::from(&g.object_from_hand),
                    width_m: g.width_m,
                    success: g.success,
                    robustness: g.robustness,
                })
            })
            .collect::<Result<Vec<_>, RunFileError>>()?;
        Ok(Self {
            format: "tagrasp-ranking/1".to_owned(),
            object: object.to_owned(),
            task: task.to_owned(),
            grasp_label: ranking.grasp_label.clone(),
            task_label: ranking.task_label.clone(),
            k_force: ranking.config.k_force,
            k_dist: ranking.config.k_dist,
            normalized: ranking.config.normalized,
            scoring: ranking.config.scoring,
            max_force: ranking.max_force_n,
            diagonal: ranking.diagonal_m,
            best: ranking.best().map(|b| b.archive_index),
            on_grasp_part: ranking.num_on_grasp_part(),
            control_group: control_group.to_vec(),
            ranking: entries,
        })
    }

    /// Writes it atomically.
    pub fn write(&self, path: &Path) -> Result<(), RunFileError> {
        write_json(path, self)
    }

    /// Reads and checks a `grasps.json`.
    pub fn read(path: &Path) -> Result<Self, RunFileError> {
        let file: Self = read_json(path, "tagrasp-ranking/1", |f: &Self| &f.format)?;
        if file
            .ranking
            .windows(2)
            .any(|w| w[0].score < w[1].score || w[1].rank != w[0].rank + 1)
        {
            return Err(invalid(
                path,
                "tagrasp-ranking/1",
                "the ranking is not sorted best first".to_owned(),
            ));
        }
        Ok(file)
    }
}

fn invalid(path: &Path, format: &'static str, problem: String) -> RunFileError {
    RunFileError::Invalid {
        path: path.display().to_string(),
        format,
        problem,
    }
}

fn write_json(path: &Path, value: &impl Serialize) -> Result<(), RunFileError> {
    let mut text = serde_json::to_string_pretty(value).map_err(|e| RunFileError::Write {
        path: path.display().to_string(),
        cause: std::io::Error::other(e),
    })?;
    text.push('\n');
    crate::write_atomic(path, text.as_bytes()).map_err(|cause| RunFileError::Write {
        path: path.display().to_string(),
        cause,
    })
}

/// Reads a JSON file and checks that its `format` field (read by `format_of`) is `format`.
fn read_json<T: serde::de::DeserializeOwned>(
    path: &Path,
    format: &'static str,
    format_of: impl Fn(&T) -> &str,
) -> Result<T, RunFileError> {
    let text = std::fs::read_to_string(path).map_err(|cause| RunFileError::Read {
        path: path.display().to_string(),
        cause,
    })?;
    let file: T = serde_json::from_str(&text).map_err(|e| invalid(path, format, e.to_string()))?;
    let found = format_of(&file);
    if found != format {
        return Err(invalid(path, format, format!("format is {found:?}")));
    }
    Ok(file)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::score::{ScoreConfig, score_archive};
    use crate::{Grasp, GripperSpec, Object};
    use nalgebra::Vector3;
    use nalgebra::{Isometry3, Point3};

    fn setup() -> (Object, Vocabulary, Archive) {
        rod(nalgebra::UnitQuaternion::identity())
    }

    /// A rod along x of 101 points (handle x < 0.1, head beyond) and three successful grasps at
    /// x = 0.02, 0.05 and 0.15 with the hand turned by `hand_rotation`; shared with the figure
    /// tests.
    pub(crate) fn rod(
        hand_rotation: nalgebra::UnitQuaternion<f32>,
    ) -> (Object, Vocabulary, Archive) {
        let points: Vec<Point3<f32>> = (0..=100)
            .map(|i| Point3::new(i as f32 * 0.002, 0.0, 0.0))
            .collect();
        let point_label = points.iter().map(|p| u32::from(p.x >= 0.1)).collect();
        let grasps = [0.02f32, 0.05, 0.15]
            .iter()
            .map(|&x| Grasp {
                object_from_hand: Isometry3::from_parts(
                    nalgebra::Translation3::new(x, 0.0, 0.0),
                    hand_rotation,
                ),
                width_m: 0.02,
                contact: Point3::new(x, 0.0, 0.0),
                force_n: 50.0,
                success: true,
                robustness: 0.8,
                cell: [0, 0, 0],
            })
            .collect();
        (
            Object {
                name: "rod".into(),
                normals: vec![Vector3::z(); points.len()],
                points,
                ..Default::default()
            },
            Vocabulary {
                labels: vec!["handle".into(), "head".into()],
                point_label,
            },
            Archive {
                object: "rod".into(),
                seed: 1,
                evaluations: 3,
                elapsed_s: 0.0,
                gripper: GripperSpec {
                    name: "franka_panda_hand".into(),
                    max_width_m: 0.08,
                    flange_to_tcp_m: 0.1034,
                    max_force_n: 70.0,
                },
                grasps,
            },
        )
    }

    #[test]
    fn task_and_ranking_files_round_trip() {
        let (object, vocabulary, archive) = setup();
        let ranking = score_archive(
            &object,
            &vocabulary,
            &archive,
            "handle",
            "head",
            &ScoreConfig::default(),
        )
        .unwrap();
        let dir = tempfile::tempdir().unwrap();
        let parts = TaskParts {
            task: "hammer".into(),
            grasp_label: "handle".into(),
            task_label: "head".into(),
            rationale: "r".into(),
            reasoner: "offline".into(),
        };
        let task_file = TaskFile::new("rod", &parts);
        task_file.write(&dir.path().join("task.json")).unwrap();
        let back = TaskFile::read(&dir.path().join("task.json")).unwrap();
        assert_eq!(back, task_file);
        assert_eq!(back.task_parts(), parts);
        let file =
            RankingFile::new("rod", "hammer", &archive, &vocabulary, &ranking, &[2]).unwrap();
        assert_eq!(file.best, Some(0));
        assert_eq!(file.ranking[0].grasped_label, "handle");
        assert_eq!(file.ranking[2].grasped_label, "head");
        let path = dir.path().join("grasps.json");
        file.write(&path).unwrap();
        assert_eq!(RankingFile::read(&path).unwrap(), file);
        // A bad file is a clear error naming it.
        std::fs::write(&path, "{\"format\": \"tagrasp-ranking/1\"}").unwrap();
        let e = RankingFile::read(&path).unwrap_err().to_string();
        assert!(e.contains("grasps.json"), "{e}");
    }
}
