//! The files of a run that come from reasoning and scoring: `task.json`, `grasps.json` and
//! `views/<view>_grasps.png` (the top grasps drawn on the render, g* highlighted).

use crate::score::Ranking;
use crate::{Archive, Pose, TaskParts, ViewImage, Vocabulary};
use image::{Rgba, RgbaImage};
use nalgebra::{Isometry3, Point3};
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
    pub d_task: f32,
    /// F (N).
    pub force: f32,
    /// p_g (object frame, m).
    pub contact: [f32; 3],
    /// `object_from_hand`.
    pub pose: Pose,
    /// Finger opening (m).
    pub width: f32,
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
                    d_task: e.d_task,
                    force: g.force,
                    contact: [g.contact.x, g.contact.y, g.contact.z],
                    pose: Pose::from(&g.object_from_hand),
                    width: g.width,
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
            max_force: ranking.max_force,
            diagonal: ranking.diagonal,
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

/// Length of a Panda finger drawn in the grasp glyphs (m).
const FINGER_LENGTH_M: f32 = 0.045;

/// Colour of the grasp at `rank` of `shown`: g* green, the others from yellow (2nd) to red.
fn rank_colour(rank: usize, shown: usize) -> Rgba<u8> {
    if rank == 0 {
        return Rgba([20, 200, 60, 255]);
    }
    let t = if shown > 2 {
        (rank - 1) as f32 / (shown - 2) as f32
    } else {
        0.0
    };
    Rgba([255, (220.0 * (1.0 - t)) as u8, 30, 230])
}

fn blend(img: &mut RgbaImage, x: i64, y: i64, c: Rgba<u8>) {
    if x < 0 || y < 0 || x >= i64::from(img.width()) || y >= i64::from(img.height()) {
        return;
    }
    let p = img.get_pixel_mut(x as u32, y as u32);
    let a = f32::from(c.0[3]) / 255.0;
    for k in 0..3 {
        p.0[k] = (f32::from(c.0[k]) * a + f32::from(p.0[k]) * (1.0 - a)).round() as u8;
    }
    p.0[3] = 255;
}

fn disc(img: &mut RgbaImage, cx: f32, cy: f32, radius: f32, c: Rgba<u8>) {
    let r = radius.max(0.5);
    let (x0, x1) = ((cx - r).floor() as i64, (cx + r).ceil() as i64);
    let (y0, y1) = ((cy - r).floor() as i64, (cy + r).ceil() as i64);
    for y in y0..=y1 {
        for x in x0..=x1 {
            let (dx, dy) = (x as f32 + 0.5 - cx, y as f32 + 0.5 - cy);
            if dx * dx + dy * dy <= r * r {
                blend(img, x, y, c);
            }
        }
    }
}

fn line(img: &mut RgbaImage, a: (f32, f32), b: (f32, f32), radius: f32, c: Rgba<u8>) {
    let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
    if !len.is_finite() || len > 1e5 {
        return;
    }
    let steps = (len / 0.5).ceil().max(1.0) as usize;
    // Each pixel is blended once per line, so translucent lines stay even.
    let mut done = std::collections::BTreeSet::new();
    let r = radius.max(0.5);
    for i in 0..=steps {
        let t = i as f32 / steps as f32;
        let (cx, cy) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        for y in (cy - r).floor() as i64..=(cy + r).ceil() as i64 {
            for x in (cx - r).floor() as i64..=(cx + r).ceil() as i64 {
                let (dx, dy) = (x as f32 + 0.5 - cx, y as f32 + 0.5 - cy);
                if dx * dx + dy * dy <= r * r && done.insert((x, y)) {
                    blend(img, x, y, c);
                }
            }
        }
    }
}

/// The segments of a Panda-hand glyph in the object frame: two fingers along the approach axis,
/// the palm between them, and the wrist back to the flange.
pub fn hand_glyph(
    object_from_hand: &Isometry3<f32>,
    width: f32,
    flange_to_tcp: f32,
) -> Vec<(Point3<f32>, Point3<f32>)> {
    let half = (width * 0.5).max(0.005);
    let p = |y: f32, z: f32| object_from_hand * Point3::new(0.0, y, z);
    let palm_z = -FINGER_LENGTH_M;
    let flange_z = -flange_to_tcp.max(FINGER_LENGTH_M + 0.01);
    vec![
        (p(half, 0.0), p(half, palm_z)),
        (p(-half, 0.0), p(-half, palm_z)),
        (p(half, palm_z), p(-half, palm_z)),
        (p(0.0, palm_z), p(0.0, flange_z)),
    ]
}

/// The render of `view` with the best `top_n` grasps of `ranking` drawn on it (hand glyphs and
/// contact points; worse grasps first so that g* is on top, g* green and thicker).
pub fn draw_grasps(
    view: &ViewImage,
    archive: &Archive,
    ranking: &Ranking,
    top_n: usize,
) -> RgbaImage {
    let (w, h) = (view.width(), view.height());
    let mut img = RgbaImage::from_raw(w, h, view.rgba.clone())
        .unwrap_or_else(|| RgbaImage::from_pixel(w, h, Rgba([255, 255, 255, 255])));
    let shown: Vec<_> = ranking
        .entries
        .iter()
        .take(top_n)
        .filter(|e| e.score > 0.0)
        .collect();
    let scale = (w.min(h) as f32 / 512.0).max(1.0);
    for (rank, e) in shown.iter().enumerate().rev() {
        let Some(g) = archive.grasps.get(e.archive_index) else {
            continue;
        };
        let colour = rank_colour(rank, shown.len());
        let radius = if rank == 0 { 2.0 * scale } else { 1.0 * scale };
        let project = |p: &Point3<f32>| {
            let (u, v, _) = view.camera.project(p);
            (u, v)
        };
        for (a, b) in hand_glyph(&g.object_from_hand, g.width, archive.gripper.flange_to_tcp) {
            line(&mut img, project(&a), project(&b), radius, colour);
        }
        let (cx, cy) = project(&g.contact);
        disc(&mut img, cx, cy, radius + 1.5 * scale, colour);
    }
    img
}

/// Writes `views/<view>_grasps.png` for every view.
pub fn write_grasp_views(
    dir: &Path,
    views: &[ViewImage],
    archive: &Archive,
    ranking: &Ranking,
    top_n: usize,
) -> Result<Vec<std::path::PathBuf>, RunFileError> {
    let mut written = Vec::new();
    for view in views {
        let path = dir.join("views").join(format!("{}_grasps.png", view.name));
        let img = draw_grasps(view, archive, ranking, top_n);
        let mut bytes = Vec::new();
        img.write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .map_err(|e| RunFileError::Write {
            path: path.display().to_string(),
            cause: std::io::Error::other(e),
        })?;
        crate::write_atomic(&path, &bytes).map_err(|cause| RunFileError::Write {
            path: path.display().to_string(),
            cause,
        })?;
        written.push(path);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::score::{ScoreConfig, score_archive};
    use crate::{Grasp, GripperSpec, Object, OrthoCamera};
    use nalgebra::Vector3;

    fn setup() -> (Object, Vocabulary, Archive) {
        let points: Vec<Point3<f32>> = (0..=100)
            .map(|i| Point3::new(i as f32 * 0.002, 0.0, 0.0))
            .collect();
        let point_label = points.iter().map(|p| u32::from(p.x >= 0.1)).collect();
        let grasps = [0.02f32, 0.05, 0.15]
            .iter()
            .map(|&x| Grasp {
                object_from_hand: Isometry3::translation(x, 0.0, 0.0),
                width: 0.02,
                contact: Point3::new(x, 0.0, 0.0),
                force: 50.0,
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
                    max_width: 0.08,
                    flange_to_tcp: 0.1034,
                    max_force: 70.0,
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

    #[test]
    fn grasps_are_drawn_where_they_project() {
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
        // Looking down -z at the rod, 0.25 m wide image.
        let camera = OrthoCamera {
            camera_from_object: Isometry3::translation(-0.1, 0.0, -1.0),
            half_extent_m: [0.125, 0.125],
            near_m: 0.1,
            far_m: 2.0,
            width: 128,
            height: 128,
        };
        let view = ViewImage {
            name: "front".into(),
            camera,
            rgba: vec![255; 128 * 128 * 4],
            depth: vec![f32::INFINITY; 128 * 128],
            point_id: vec![crate::view::NO_POINT; 128 * 128],
        };
        let img = draw_grasps(&view, &archive, &ranking, 10);
        let best = archive.grasps[ranking.best().unwrap().archive_index].contact;
        let (u, v) = view.camera.pixel_of(&best).unwrap();
        assert_eq!(img.get_pixel(u, v).0, [20, 200, 60, 255]);
        // The grasp on the head scores 0 and is not drawn.
        let (u, v) = view.camera.pixel_of(&archive.grasps[2].contact).unwrap();
        assert_eq!(img.get_pixel(u, v).0, [255, 255, 255, 255]);
        let dir = tempfile::tempdir().unwrap();
        let files = write_grasp_views(dir.path(), &[view], &archive, &ranking, 10).unwrap();
        assert!(files[0].ends_with("views/front_grasps.png"));
        let read = image::open(&files[0]).unwrap().to_rgba8();
        assert_eq!(read, img);
    }
}
