//! A run as one MCAP file with Foxglove's well-known schemas, for Foxglove, rerun or any MCAP
//! reader: JSON messages (`json`) with `jsonschema` schemas, zstd-compressed chunks.
//!
//! | topic | schema | messages |
//! |---|---|---|
//! | `/object/points` | `foxglove.PointCloud` | 1: x, y, z (float32), red, green, blue, alpha (uint8), label (uint32), in `object` |
//! | `/object/mesh` | `foxglove.SceneUpdate` | 1 when the object has a mesh: a triangle list in `object` |
//! | `/object/parts` | `foxglove.SceneUpdate` | 1: each part's name at its centroid (L_grasp, L_task marked) and a legend |
//! | `/grasps` | `foxglove.PosesInFrame` | 1 with a ranking: every grasp's `object_from_hand`, best first |
//! | `/grasps/best` | `foxglove.SceneUpdate` | 1 with a g*: the Panda hand (the Franka meshes as triangle lists, glyph lines) in `object` |
//! | `/tf` | `foxglove.FrameTransforms` | 1 per plan waypoint: `panda_link0` -> `object`, the link chain to `panda_hand_tcp` and the fingers |
//! | `/plan/arm` | `foxglove.SceneUpdate` | 1 per plan waypoint: the arm's links as a line strip, the hand at its opening |
//! | `/plan/targets` | `foxglove.PosesInFrame` | 1 with a plan: pre-grasp, grasp and lift TCP poses in `panda_link0` |
//!
//! Static topics are logged at time 0, waypoint `k` at its plan time (nanoseconds, strictly
//! increasing), so the motion plays on Foxglove's timeline. Frames are named as in ROS's
//! `franka_description`; quaternions are `x, y, z, w`; units are metres. The same scene gives
//! the same bytes.

mod schemas;

pub use schemas::{FRAME_TRANSFORMS, POINT_CLOUD, POSES_IN_FRAME, SCENE_UPDATE, schema_text};

use super::label_colour;
use super::palette::BEST_GRASP;
use super::run::{RankingFile, TaskFile};
use super::segmentation::{SegmentationCloud, read_vocabulary};
use crate::hand::PandaHand;
use crate::pipeline::RunOutputs;
use crate::plan::kinematics::{FLANGE_D, FLANGE_TO_TCP, JOINT_COUNT, flange_from_hand, forward};
use crate::plan::{Plan, read_plan};
use crate::{Object, TriMesh};
use base64::Engine as _;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The object's frame (the input frame of every run file).
pub const OBJECT_FRAME: &str = "object";
/// The robot base frame.
pub const BASE_FRAME: &str = "panda_link0";
/// The hand's TCP frame.
pub const TCP_FRAME: &str = "panda_hand_tcp";

/// Topic of the labelled point cloud.
pub const TOPIC_POINTS: &str = "/object/points";
/// Topic of the object's mesh.
pub const TOPIC_MESH: &str = "/object/mesh";
/// Topic of the part names and the legend.
pub const TOPIC_PARTS: &str = "/object/parts";
/// Topic of the ranked grasps.
pub const TOPIC_GRASPS: &str = "/grasps";
/// Topic of g*'s hand model.
pub const TOPIC_BEST: &str = "/grasps/best";
/// Topic of the frame transforms over the plan.
pub const TOPIC_TF: &str = "/tf";
/// Topic of the arm and hand drawn over the plan.
pub const TOPIC_ARM: &str = "/plan/arm";
/// Topic of the plan's TCP targets.
pub const TOPIC_TARGETS: &str = "/plan/targets";

/// Bytes per point in the point cloud: x, y, z (f32), red, green, blue, alpha (u8), label (u32).
pub const POINT_STRIDE: usize = 20;

/// Why an MCAP file could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum McapError {
    /// A run file could not be read or is not what it should be.
    #[error("{path}: {reason}")]
    Input {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The output path cannot take the file.
    #[error("cannot write {path}: {reason}")]
    Path {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Writing failed.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The scene is inconsistent (labels and points, the ranking and the vocabulary).
    #[error("cannot export MCAP: {0}")]
    Invalid(String),
    /// The MCAP writer failed.
    #[error("cannot encode MCAP: {0}")]
    Encode(String),
}

/// L_grasp and L_task of a run, with its task.
#[derive(Clone, Debug, PartialEq)]
pub struct McapTask {
    /// The task.
    pub task: String,
    /// L_grasp.
    pub grasp_label: String,
    /// L_task.
    pub task_label: String,
}

/// One ranked grasp.
#[derive(Clone, Debug, PartialEq)]
pub struct McapGrasp {
    /// Index into the archive.
    pub archive_index: usize,
    /// The hand's TCP frame in the object frame.
    pub object_from_hand: Isometry3<f32>,
    /// Finger opening (m).
    pub width_m: f32,
    /// Its score.
    pub score: f32,
}

/// What goes into the MCAP file: the parts of a run it shows, from a run's outputs
/// ([`McapScene::from_outputs`]) or its folder ([`McapScene::from_run_dir`]).
#[derive(Clone, Debug, PartialEq)]
pub struct McapScene {
    /// The object's name.
    pub object: String,
    /// Points in the object frame (m).
    pub points: Vec<Point3<f32>>,
    /// Label index of each point.
    pub point_label: Vec<u32>,
    /// The vocabulary's labels.
    pub labels: Vec<String>,
    /// The object's mesh, when it has one.
    pub mesh: Option<TriMesh>,
    /// The task and its parts, when reasoned.
    pub task: Option<McapTask>,
    /// The ranked grasps, best first.
    pub grasps: Vec<McapGrasp>,
    /// Rank of g* in `grasps`, when some grasp scored above 0.
    pub best: Option<usize>,
    /// The planned motion.
    pub plan: Option<Plan>,
}

/// What was written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct McapSummary {
    /// Size of the file (bytes).
    pub bytes: usize,
    /// Messages written.
    pub messages: usize,
    /// Topics written, in order.
    pub topics: Vec<&'static str>,
}

impl McapScene {
    /// The scene of a run's outputs; needs the vocabulary (the segment stage).
    pub fn from_outputs(outputs: &RunOutputs, object: &Object) -> Result<Self, McapError> {
        let vocabulary = outputs.vocabulary.as_ref().ok_or_else(|| {
            McapError::Invalid("the run has no vocabulary (it stopped before segment)".into())
        })?;
        vocabulary
            .validate(object.points.len())
            .map_err(|e| McapError::Invalid(e.to_string()))?;
        let task = outputs.task_parts.as_ref().map(|p| McapTask {
            task: p.task.clone(),
            grasp_label: p.grasp_label.clone(),
            task_label: p.task_label.clone(),
        });
        let (grasps, best) = match (&outputs.ranking, &outputs.archive) {
            (Some(ranking), Some(archive)) => {
                let task_text = task.as_ref().map_or("", |t| t.task.as_str());
                let file = RankingFile::new(
                    &object.name,
                    task_text,
                    archive,
                    vocabulary,
                    ranking,
                    &outputs.control_group,
                )
                .map_err(|e| McapError::Invalid(e.to_string()))?;
                grasps_of(&file).map_err(McapError::Invalid)?
            }
            _ => (Vec::new(), None),
        };
        Ok(Self {
            object: object.name.clone(),
            points: object.points.clone(),
            point_label: vocabulary.point_label.clone(),
            labels: vocabulary.labels.clone(),
            mesh: object.mesh.clone(),
            task,
            grasps,
            best,
            plan: outputs.plan.clone(),
        })
    }

    /// The scene of a run folder: `segmentation.ply` and `vocabulary.json` (needed), `task.json`,
    /// `grasps.json` and `plan.json` (when there). A run folder holds no mesh.
    pub fn from_run_dir(dir: &Path) -> Result<Self, McapError> {
        let input = |path: &Path, reason: String| McapError::Input {
            path: path.to_path_buf(),
            reason,
        };
        if !dir.is_dir() {
            return Err(input(dir, "not a run folder (no such folder)".into()));
        }
        let ply = dir.join("segmentation.ply");
        let cloud = SegmentationCloud::read(&ply).map_err(|e| input(&ply, strip(&e, &ply)))?;
        let vocabulary_path = dir.join("vocabulary.json");
        let vocabulary = read_vocabulary(&vocabulary_path)
            .map_err(|e| input(&vocabulary_path, strip(&e, &vocabulary_path)))?;
        let point_label = cloud
            .labels
            .iter()
            .map(|&l| {
                u32::try_from(l)
                    .ok()
                    .filter(|&l| (l as usize) < vocabulary.labels.len())
                    .ok_or_else(|| {
                        input(
                            &ply,
                            format!(
                                "label {l} is not one of the {} labels of vocabulary.json",
                                vocabulary.labels.len()
                            ),
                        )
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let task_path = dir.join("task.json");
        let task = if task_path.exists() {
            let file =
                TaskFile::read(&task_path).map_err(|e| input(&task_path, strip(&e, &task_path)))?;
            Some(McapTask {
                task: file.task,
                grasp_label: file.grasp_label,
                task_label: file.task_label,
            })
        } else {
            None
        };
        let grasps_path = dir.join("grasps.json");
        let (grasps, best) = if grasps_path.exists() {
            let file = RankingFile::read(&grasps_path)
                .map_err(|e| input(&grasps_path, strip(&e, &grasps_path)))?;
            grasps_of(&file).map_err(|reason| input(&grasps_path, reason))?
        } else {
            (Vec::new(), None)
        };
        let plan_path = dir.join("plan.json");
        let plan = if plan_path.exists() {
            Some(read_plan(&plan_path).map_err(|e| input(&plan_path, strip(&e, &plan_path)))?)
        } else {
            None
        };
        Ok(Self {
            object: vocabulary.object,
            points: cloud.points,
            point_label,
            labels: vocabulary.labels,
            mesh: None,
            task,
            grasps,
            best,
            plan,
        })
    }

    /// Checks that the labels fit the points and the vocabulary, and g* the grasps.
    fn validate(&self) -> Result<(), McapError> {
        if self.point_label.len() != self.points.len() {
            return Err(McapError::Invalid(format!(
                "{} labels for {} points",
                self.point_label.len(),
                self.points.len()
            )));
        }
        if let Some(l) = self
            .point_label
            .iter()
            .find(|&&l| l as usize >= self.labels.len())
        {
            return Err(McapError::Invalid(format!(
                "label index {l} is not in the vocabulary of {} labels",
                self.labels.len()
            )));
        }
        if let Some(b) = self.best.filter(|&b| b >= self.grasps.len()) {
            return Err(McapError::Invalid(format!(
                "g* is rank {b} of {} grasps",
                self.grasps.len()
            )));
        }
        if let Some(mesh) = &self.mesh
            && let Some(t) = mesh
                .triangles
                .iter()
                .find(|t| t.iter().any(|&i| i as usize >= mesh.vertices.len()))
        {
            return Err(McapError::Invalid(format!(
                "mesh triangle {t:?} indexes past its {} vertices",
                mesh.vertices.len()
            )));
        }
        Ok(())
    }
}

/// An error's text without the path it starts with (the caller names the file once).
fn strip(err: &dyn std::fmt::Display, path: &Path) -> String {
    let text = err.to_string();
    let prefix = format!("{}: ", path.display());
    match text.strip_prefix(&prefix) {
        Some(rest) => rest.to_owned(),
        None => text,
    }
}

/// The grasps of a ranking file and the rank of g*.
fn grasps_of(file: &RankingFile) -> Result<(Vec<McapGrasp>, Option<usize>), String> {
    let grasps = file
        .ranking
        .iter()
        .map(|e| {
            let object_from_hand = e.pose.to_isometry().ok_or_else(|| {
                format!(
                    "grasp of rank {} has no finite pose with a non-zero quaternion",
                    e.rank
                )
            })?;
            Ok(McapGrasp {
                archive_index: e.archive_index,
                object_from_hand,
                width_m: e.width_m,
                score: e.score,
            })
        })
        .collect::<Result<Vec<_>, String>>()?;
    let best = match file.best {
        Some(index) => Some(
            grasps
                .iter()
                .position(|g| g.archive_index == index)
                .ok_or_else(|| format!("g* (archive #{index}) is not in the ranking"))?,
        ),
        None => None,
    };
    Ok((grasps, best))
}

/// Checks before a run that `path` can take the MCAP file: not a folder, and its nearest
/// existing ancestor a folder (missing folders are created).
pub fn check_output_path(path: &Path) -> Result<(), McapError> {
    let bad = |reason: &str| McapError::Path {
        path: path.to_path_buf(),
        reason: reason.to_owned(),
    };
    if path.as_os_str().is_empty() || path.file_name().is_none() {
        return Err(bad("not a file name"));
    }
    if path.is_dir() {
        return Err(bad("it is a folder"));
    }
    let mut ancestor = path.parent();
    while let Some(a) = ancestor {
        let a = if a.as_os_str().is_empty() {
            Path::new(".")
        } else {
            a
        };
        if a.exists() {
            if !a.is_dir() {
                return Err(McapError::Path {
                    path: path.to_path_buf(),
                    reason: format!("{} is not a folder", a.display()),
                });
            }
            return Ok(());
        }
        ancestor = a.parent();
    }
    Ok(())
}

/// Writes `scene` to `path` atomically (temporary file and rename, like every run file).
pub fn write_mcap(path: &Path, scene: &McapScene) -> Result<McapSummary, McapError> {
    check_output_path(path)?;
    let (bytes, mut summary) = encode(scene)?;
    crate::write_atomic(path, &bytes).map_err(|source| McapError::Write {
        path: path.to_path_buf(),
        source,
    })?;
    summary.bytes = bytes.len();
    Ok(summary)
}

/// Writes a run's outputs as an MCAP file at `path` (for the GUI's export panel and the CLI).
pub fn write_run_mcap(
    path: &Path,
    outputs: &RunOutputs,
    object: &Object,
) -> Result<McapSummary, McapError> {
    write_mcap(path, &McapScene::from_outputs(outputs, object)?)
}

/// The MCAP bytes of `scene` and what they hold.
pub fn encode(scene: &McapScene) -> Result<(Vec<u8>, McapSummary), McapError> {
    scene.validate()?;
    let mut out = McapOut::new()?;
    out.message(TOPIC_POINTS, POINT_CLOUD, 0, &point_cloud(scene))?;
    if let Some(mesh) = &scene.mesh {
        out.message(TOPIC_MESH, SCENE_UPDATE, 0, &mesh_update(mesh))?;
    }
    out.message(TOPIC_PARTS, SCENE_UPDATE, 0, &parts_update(scene))?;
    if !scene.grasps.is_empty() {
        let poses: Vec<Value> = scene
            .grasps
            .iter()
            .map(|g| pose_json(&g.object_from_hand))
            .collect();
        out.message(
            TOPIC_GRASPS,
            POSES_IN_FRAME,
            0,
            &json!({"timestamp": stamp(0), "frame_id": OBJECT_FRAME, "poses": poses}),
        )?;
    }
    if let Some(rank) = scene.best {
        out.message(
            TOPIC_BEST,
            SCENE_UPDATE,
            0,
            &best_update(&scene.grasps[rank], rank),
        )?;
    }
    if let Some(plan) = &scene.plan {
        let targets = [
            plan.pre_grasp_in_base,
            plan.grasp_in_base,
            plan.lift_in_base,
        ];
        out.message(
            TOPIC_TARGETS,
            POSES_IN_FRAME,
            0,
            &json!({
                "timestamp": stamp(0),
                "frame_id": BASE_FRAME,
                "poses": targets.iter().map(pose_json).collect::<Vec<_>>(),
            }),
        )?;
        let mut last: Option<u64> = None;
        for w in &plan.waypoints {
            // Plan times never decrease; equal ones are spread by a nanosecond so that each
            // waypoint has its own place on the timeline.
            let mut t = (w.t_s.max(0.0) * 1e9).round() as u64;
            if let Some(prev) = last
                && t <= prev
            {
                t = prev + 1;
            }
            last = Some(t);
            out.message(
                TOPIC_TF,
                FRAME_TRANSFORMS,
                t,
                &frame_transforms(plan, &w.q, w.gripper_width_m, t),
            )?;
            out.message(
                TOPIC_ARM,
                SCENE_UPDATE,
                t,
                &arm_update(&w.q, w.gripper_width_m, t),
            )?;
        }
    }
    out.finish()
}

/// The MCAP writer with a channel per topic, added as first written.
struct McapOut {
    writer: ::mcap::Writer<std::io::Cursor<Vec<u8>>>,
    schemas: BTreeMap<&'static str, u16>,
    channels: Vec<(&'static str, u16, u32)>,
    messages: usize,
}

impl McapOut {
    fn new() -> Result<Self, McapError> {
        let writer = ::mcap::WriteOptions::new()
            .compression(Some(::mcap::Compression::Zstd))
            // One thread: the same bytes on every machine.
            .compression_threads(0)
            .library(format!("tagrasp {}", env!("CARGO_PKG_VERSION")))
            .create(std::io::Cursor::new(Vec::new()))
            .map_err(encode_error)?;
        Ok(Self {
            writer,
            schemas: BTreeMap::new(),
            channels: Vec::new(),
            messages: 0,
        })
    }

    fn message(
        &mut self,
        topic: &'static str,
        schema: &'static str,
        log_time: u64,
        message: &Value,
    ) -> Result<(), McapError> {
        let schema_id = match self.schemas.get(schema) {
            Some(&id) => id,
            None => {
                let text = schema_text(schema)
                    .ok_or_else(|| McapError::Encode(format!("no schema {schema}")))?;
                let id = self
                    .writer
                    .add_schema(schema, "jsonschema", text.as_bytes())
                    .map_err(encode_error)?;
                self.schemas.insert(schema, id);
                id
            }
        };
        let slot = match self.channels.iter().position(|(t, _, _)| *t == topic) {
            Some(slot) => slot,
            None => {
                let id = self
                    .writer
                    .add_channel(schema_id, topic, "json", &BTreeMap::new())
                    .map_err(encode_error)?;
                self.channels.push((topic, id, 0));
                self.channels.len() - 1
            }
        };
        let (_, channel_id, sequence) = &mut self.channels[slot];
        let header = ::mcap::records::MessageHeader {
            channel_id: *channel_id,
            sequence: *sequence,
            log_time,
            publish_time: log_time,
        };
        *sequence += 1;
        let data = serde_json::to_vec(message).map_err(|e| McapError::Encode(e.to_string()))?;
        self.writer
            .write_to_known_channel(&header, &data)
            .map_err(encode_error)?;
        self.messages += 1;
        Ok(())
    }

    fn finish(mut self) -> Result<(Vec<u8>, McapSummary), McapError> {
        self.writer.finish().map_err(encode_error)?;
        let bytes = self.writer.into_inner().into_inner();
        let summary = McapSummary {
            bytes: bytes.len(),
            messages: self.messages,
            topics: self.channels.iter().map(|(t, _, _)| *t).collect(),
        };
        Ok((bytes, summary))
    }
}

fn encode_error(e: ::mcap::McapError) -> McapError {
    McapError::Encode(e.to_string())
}

/// A Foxglove time `{sec, nsec}` of `ns` nanoseconds.
fn stamp(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

fn vec3(v: &Vector3<f32>) -> Value {
    json!({"x": v.x, "y": v.y, "z": v.z})
}

fn point(p: &Point3<f32>) -> Value {
    json!({"x": p.x, "y": p.y, "z": p.z})
}

fn quat(q: &UnitQuaternion<f32>) -> Value {
    let c = q.quaternion().coords; // [i, j, k, w]
    json!({"x": c.x, "y": c.y, "z": c.z, "w": c.w})
}

fn pose_json(iso: &Isometry3<f32>) -> Value {
    json!({"position": vec3(&iso.translation.vector), "orientation": quat(&iso.rotation)})
}

fn identity_pose() -> Value {
    pose_json(&Isometry3::identity())
}

fn rgba(c: [u8; 3], a: f32) -> Value {
    json!({
        "r": f32::from(c[0]) / 255.0,
        "g": f32::from(c[1]) / 255.0,
        "b": f32::from(c[2]) / 255.0,
        "a": a,
    })
}

/// A scene entity with no primitives; the caller fills them.
fn entity(
    id: &str,
    frame: &str,
    ns: u64,
    frame_locked: bool,
    metadata: &[(&str, String)],
) -> Value {
    json!({
        "timestamp": stamp(ns),
        "frame_id": frame,
        "id": id,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": frame_locked,
        "metadata": metadata
            .iter()
            .map(|(k, v)| json!({"key": k, "value": v}))
            .collect::<Vec<_>>(),
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [],
        "triangles": [], "texts": [], "models": [],
    })
}

fn scene_update(entities: Vec<Value>) -> Value {
    json!({"deletions": [], "entities": entities})
}

fn point_cloud(scene: &McapScene) -> Value {
    let mut data = Vec::with_capacity(scene.points.len() * POINT_STRIDE);
    for (p, &l) in scene.points.iter().zip(&scene.point_label) {
        for v in [p.x, p.y, p.z] {
            data.extend_from_slice(&v.to_le_bytes());
        }
        data.extend_from_slice(&label_colour(l as usize));
        data.push(255);
        data.extend_from_slice(&l.to_le_bytes());
    }
    const UINT8: u8 = 1;
    const UINT32: u8 = 5;
    const FLOAT32: u8 = 7;
    let fields = [
        ("x", 0, FLOAT32),
        ("y", 4, FLOAT32),
        ("z", 8, FLOAT32),
        ("red", 12, UINT8),
        ("green", 13, UINT8),
        ("blue", 14, UINT8),
        ("alpha", 15, UINT8),
        ("label", 16, UINT32),
    ];
    json!({
        "timestamp": stamp(0),
        "frame_id": OBJECT_FRAME,
        "pose": identity_pose(),
        "point_stride": POINT_STRIDE,
        "fields": fields
            .iter()
            .map(|(name, offset, ty)| json!({"name": name, "offset": offset, "type": ty}))
            .collect::<Vec<_>>(),
        "data": base64::engine::general_purpose::STANDARD.encode(&data),
    })
}

fn mesh_update(mesh: &TriMesh) -> Value {
    let mut e = entity("mesh", OBJECT_FRAME, 0, false, &[]);
    e["triangles"] = json!([{
        "pose": identity_pose(),
        "points": mesh.vertices.iter().map(point).collect::<Vec<_>>(),
        "color": rgba([200, 200, 200], 0.35),
        "colors": [],
        "indices": mesh.triangles.iter().flatten().collect::<Vec<_>>(),
    }]);
    scene_update(vec![e])
}

fn text(at: &Point3<f32>, words: &str, colour: [u8; 3], size: f32) -> Value {
    json!({
        "pose": pose_json(&Isometry3::from_parts(at.coords.into(), UnitQuaternion::identity())),
        "billboard": true,
        "font_size": size,
        "scale_invariant": true,
        "color": rgba(colour, 1.0),
        "text": words,
    })
}

/// Each part's name at its centroid, marked L_grasp / L_task, and a legend above the object.
fn parts_update(scene: &McapScene) -> Value {
    let n = scene.labels.len();
    let mut sums = vec![Vector3::<f64>::zeros(); n];
    let mut counts = vec![0usize; n];
    for (p, &l) in scene.points.iter().zip(&scene.point_label) {
        sums[l as usize] += p.coords.cast::<f64>();
        counts[l as usize] += 1;
    }
    let role = |name: &str| -> &'static str {
        match &scene.task {
            Some(t) if t.grasp_label == name && t.task_label == name => " (L_grasp, L_task)",
            Some(t) if t.grasp_label == name => " (L_grasp)",
            Some(t) if t.task_label == name => " (L_task)",
            _ => "",
        }
    };
    let mut entities = Vec::new();
    for (i, name) in scene.labels.iter().enumerate() {
        if counts[i] == 0 {
            continue;
        }
        let centroid = Point3::from((sums[i] / counts[i] as f64).cast::<f32>());
        let mut e = entity(
            &format!("part/{i}"),
            OBJECT_FRAME,
            0,
            false,
            &[
                ("label", name.clone()),
                ("label_index", i.to_string()),
                ("points", counts[i].to_string()),
            ],
        );
        e["texts"] = json!([text(
            &centroid,
            &format!("{name}{}", role(name)),
            label_colour(i),
            14.0
        )]);
        entities.push(e);
    }
    // The legend: one line per label above the object's top, the task first.
    let (lo, hi) =
        crate::object::bounds_of(&scene.points).unwrap_or((Point3::origin(), Point3::origin()));
    let step = ((hi - lo).norm() * 0.06).max(0.005);
    let mut lines: Vec<(String, [u8; 3])> = Vec::new();
    match &scene.task {
        Some(t) => {
            lines.push((format!("{}: {}", scene.object, t.task), [255, 255, 255]));
            lines.push((format!("L_grasp: {}", t.grasp_label), [255, 255, 255]));
            lines.push((format!("L_task: {}", t.task_label), [255, 255, 255]));
        }
        None => lines.push((scene.object.clone(), [255, 255, 255])),
    }
    for (i, name) in scene.labels.iter().enumerate() {
        lines.push((
            format!("{i}: {name} ({} points)", counts[i]),
            label_colour(i),
        ));
    }
    let top = lines.len();
    let mut legend = entity("legend", OBJECT_FRAME, 0, false, &[]);
    legend["texts"] = Value::Array(
        lines
            .iter()
            .enumerate()
            .map(|(k, (words, colour))| {
                let at = Point3::new(hi.x, hi.y, hi.z + step * (top - k) as f32);
                text(&at, words, *colour, 12.0)
            })
            .collect(),
    );
    entities.push(legend);
    scene_update(entities)
}

/// The Panda hand at opening `width` as the Franka description's meshes (housing, finger +y,
/// finger -y: one triangle list each), in the frame of `frame_from_hand`, as the GUI and the
/// pictures draw it.
fn hand_triangles(frame_from_hand: &Isometry3<f32>, width: f32, colour: [u8; 3]) -> Vec<Value> {
    PandaHand::default()
        .collision_meshes(width)
        .iter()
        .map(|mesh| {
            json!({
                "pose": identity_pose(),
                "points": mesh
                    .vertices
                    .iter()
                    .map(|p| point(&(frame_from_hand * p)))
                    .collect::<Vec<_>>(),
                "color": rgba(colour, 1.0),
                "colors": [],
                "indices": mesh.triangles.iter().flatten().collect::<Vec<_>>(),
            })
        })
        .collect()
}

/// The hand as line segments in the frame of `frame_from_hand`: the two fingers from their
/// tips to the housing, the housing's bar between them, the wrist back to the flange.
fn hand_lines(frame_from_hand: &Isometry3<f32>, width: f32) -> Vec<(Point3<f32>, Point3<f32>)> {
    let hand = PandaHand::default();
    let half = 0.5 * width.clamp(0.0, hand.max_width_m);
    let p = |y: f32, z: f32| frame_from_hand * Point3::new(0.0, y, z);
    let (tip, base, flange) = (
        hand.tip_beyond_tcp_m,
        hand.finger_base_z(),
        -hand.flange_to_tcp_m,
    );
    vec![
        (p(half, tip), p(half, base)),
        (p(-half, tip), p(-half, base)),
        (p(half, base), p(-half, base)),
        (p(0.0, base), p(0.0, flange)),
    ]
}

fn best_update(g: &McapGrasp, rank: usize) -> Value {
    let gold = [BEST_GRASP[0], BEST_GRASP[1], BEST_GRASP[2]];
    let mut e = entity(
        "g*",
        OBJECT_FRAME,
        0,
        false,
        &[
            ("rank", rank.to_string()),
            ("archive_index", g.archive_index.to_string()),
            ("score", g.score.to_string()),
            ("width", g.width_m.to_string()),
        ],
    );
    e["triangles"] = Value::Array(hand_triangles(&g.object_from_hand, g.width_m, gold));
    let glyph = hand_lines(&g.object_from_hand, g.width_m);
    e["lines"] = json!([{
        "type": 2,
        "pose": identity_pose(),
        "thickness": 3.0,
        "scale_invariant": true,
        "points": glyph.iter().flat_map(|(a, b)| [point(a), point(b)]).collect::<Vec<_>>(),
        "color": rgba(gold, 1.0),
        "colors": [],
        "indices": [],
    }]);
    scene_update(vec![e])
}

fn transform(parent: &str, child: &str, ns: u64, iso: &Isometry3<f32>) -> Value {
    json!({
        "timestamp": stamp(ns),
        "parent_frame_id": parent,
        "child_frame_id": child,
        "translation": vec3(&iso.translation.vector),
        "rotation": quat(&iso.rotation),
    })
}

/// The arm's frames at configuration `q`, named as in `franka_description`: the object in the
/// base, each link in the one before it, the flange (`panda_link8`), the hand, its TCP and the
/// fingers at opening `width`.
fn frame_transforms(plan: &Plan, q: &[f64; JOINT_COUNT], width: f32, ns: u64) -> Value {
    let frames = forward(q);
    let links = &frames.base_from_link;
    let mut transforms = vec![transform(
        BASE_FRAME,
        OBJECT_FRAME,
        ns,
        &plan.object_in_base,
    )];
    for i in 1..links.len() {
        let rel = (links[i - 1].inverse() * links[i]).cast::<f32>();
        transforms.push(transform(
            &format!("panda_link{}", i - 1),
            &format!("panda_link{i}"),
            ns,
            &rel,
        ));
    }
    let flange = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, FLANGE_D as f32),
        UnitQuaternion::identity(),
    );
    transforms.push(transform("panda_link7", "panda_link8", ns, &flange));
    transforms.push(transform(
        "panda_link8",
        "panda_hand",
        ns,
        &flange_from_hand().cast::<f32>(),
    ));
    let tcp = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, FLANGE_TO_TCP as f32),
        UnitQuaternion::identity(),
    );
    transforms.push(transform("panda_hand", TCP_FRAME, ns, &tcp));
    let finger_z = PandaHand::default().palm_height_m;
    for (name, side) in [("panda_leftfinger", 1.0f32), ("panda_rightfinger", -1.0)] {
        let at = Isometry3::from_parts(
            Translation3::new(0.0, side * 0.5 * width, finger_z),
            UnitQuaternion::identity(),
        );
        transforms.push(transform("panda_hand", name, ns, &at));
    }
    json!({"transforms": transforms})
}

/// The arm at `q`: its link origins as a line strip in the base frame, and the hand at opening
/// `width` locked to the TCP frame.
fn arm_update(q: &[f64; JOINT_COUNT], width: f32, ns: u64) -> Value {
    const GREY: [u8; 3] = [230, 230, 235];
    let frames = forward(q);
    let mut origins: Vec<Value> = frames
        .base_from_link
        .iter()
        .map(|l| point(&Point3::from(l.translation.vector.cast::<f32>())))
        .collect();
    origins.push(point(&Point3::from(
        frames.base_from_flange.translation.vector.cast::<f32>(),
    )));
    let mut arm = entity("arm", BASE_FRAME, ns, false, &[]);
    arm["lines"] = json!([{
        "type": 0,
        "pose": identity_pose(),
        "thickness": 0.03,
        "scale_invariant": false,
        "points": origins,
        "color": rgba(GREY, 1.0),
        "colors": [],
        "indices": [],
    }]);
    let mut hand = entity("hand", TCP_FRAME, ns, true, &[("width", width.to_string())]);
    hand["triangles"] = Value::Array(hand_triangles(&Isometry3::identity(), width, GREY));
    scene_update(vec![arm, hand])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::kinematics::Q_HOME;
    use crate::plan::{Phase, TransitPlanner, Waypoint};

    fn scene(with_plan: bool) -> McapScene {
        let points: Vec<Point3<f32>> = (0..100)
            .map(|i| Point3::new(i as f32 * 0.001, 0.0, 0.01))
            .collect();
        let point_label = (0..100).map(|i| u32::from(i >= 60)).collect();
        let grasp = |i: usize| McapGrasp {
            archive_index: 10 + i,
            object_from_hand: Isometry3::new(
                Vector3::new(0.01 * i as f32, 0.02, 0.03),
                Vector3::new(0.0, 0.3, 0.0),
            ),
            width_m: 0.03,
            score: 1.0 - i as f32 * 0.1,
        };
        let plan = with_plan.then(|| Plan {
            object_in_base: Isometry3::translation(0.5, 0.0, 0.0),
            object_from_hand: grasp(0).object_from_hand,
            grasp_in_base: Isometry3::translation(0.5, 0.0, 0.1),
            pre_grasp_in_base: Isometry3::translation(0.5, 0.0, 0.2),
            lift_in_base: Isometry3::translation(0.5, 0.0, 0.3),
            opening_width_m: 0.05,
            grasp_width_m: 0.03,
            table_top_z: 0.0,
            transit_planner: TransitPlanner::Straight,
            waypoints: (0..5)
                .map(|k| Waypoint {
                    // Two waypoints share a time.
                    t_s: [0.0, 0.1, 0.1, 0.3, 0.4][k],
                    q: Q_HOME,
                    phase: Phase::Transit,
                    gripper_width_m: 0.05,
                })
                .collect(),
        });
        McapScene {
            object: "mug".into(),
            points,
            point_label,
            labels: vec!["body".into(), "handle".into()],
            mesh: Some(TriMesh {
                vertices: vec![
                    Point3::origin(),
                    Point3::new(0.01, 0.0, 0.0),
                    Point3::new(0.0, 0.01, 0.0),
                ],
                triangles: vec![[0, 1, 2]],
            }),
            task: Some(McapTask {
                task: "pour".into(),
                grasp_label: "handle".into(),
                task_label: "body".into(),
            }),
            grasps: (0..3).map(grasp).collect(),
            best: Some(0),
            plan,
        }
    }

    #[test]
    fn topics_and_counts_follow_the_scene() {
        let (bytes, summary) = encode(&scene(true)).unwrap();
        assert_eq!(&bytes[..8], b"\x89MCAP0\r\n");
        assert_eq!(
            summary.topics,
            [
                TOPIC_POINTS,
                TOPIC_MESH,
                TOPIC_PARTS,
                TOPIC_GRASPS,
                TOPIC_BEST,
                TOPIC_TARGETS,
                TOPIC_TF,
                TOPIC_ARM
            ]
        );
        // 6 static messages, 2 per waypoint.
        assert_eq!(summary.messages, 6 + 2 * 5);
        let mut bare = scene(false);
        bare.mesh = None;
        bare.grasps.clear();
        bare.best = None;
        let (_, summary) = encode(&bare).unwrap();
        assert_eq!(summary.topics, [TOPIC_POINTS, TOPIC_PARTS]);
    }

    #[test]
    fn the_same_scene_gives_the_same_bytes() {
        assert_eq!(
            encode(&scene(true)).unwrap().0,
            encode(&scene(true)).unwrap().0
        );
    }

    #[test]
    fn inconsistent_scenes_are_refused() {
        let mut s = scene(false);
        s.point_label[3] = 7;
        let err = encode(&s).unwrap_err().to_string();
        assert!(err.contains("label index 7"), "{err}");
        let mut s = scene(false);
        s.best = Some(9);
        assert!(encode(&s).unwrap_err().to_string().contains("g* is rank 9"));
        let mut s = scene(false);
        s.points.pop();
        assert!(
            encode(&s)
                .unwrap_err()
                .to_string()
                .contains("100 labels for 99 points")
        );
    }

    #[test]
    fn a_bad_path_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let err = write_mcap(dir.path(), &scene(false))
            .unwrap_err()
            .to_string();
        assert!(err.contains(&dir.path().display().to_string()), "{err}");
        assert!(err.contains("it is a folder"), "{err}");
        let file = dir.path().join("plain");
        std::fs::write(&file, b"x").unwrap();
        let under = file.join("run.mcap");
        let err = write_mcap(&under, &scene(false)).unwrap_err().to_string();
        assert!(
            err.starts_with(&format!("cannot write {}", under.display())),
            "{err}"
        );
        assert!(err.contains("is not a folder"), "{err}");
    }

    #[test]
    fn the_file_is_replaced_by_a_rename() {
        // A hard link shares the old file's inode: a write in place would change both names,
        // a temporary file renamed over the path leaves the other name as it was.
        let dir = tempfile::tempdir().unwrap();
        let keep = dir.path().join("keep.mcap");
        let path = dir.path().join("run.mcap");
        std::fs::write(&keep, b"old").unwrap();
        std::fs::hard_link(&keep, &path).unwrap();
        let summary = write_mcap(&path, &scene(true)).unwrap();
        assert_eq!(std::fs::read(&keep).unwrap(), b"old");
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(bytes.len(), summary.bytes);
        assert_eq!(&bytes[..8], b"\x89MCAP0\r\n");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names.len(), 2, "a temporary file was left: {names:?}");
    }
}
