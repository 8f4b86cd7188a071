//! `plan.json` (`tagrasp-plan/1`): the planned grasp in the robot base frame and the timed joint
//! path, written atomically and read back with errors that name the file.

use super::kinematics::{JOINT_COUNT, JOINT_NAMES, Q_MAX, Q_MIN, VELOCITY_MAX};
use super::{Phase, Plan, TransitPlanner, Waypoint};
use crate::pose::Pose;
use nalgebra::{Isometry3, Quaternion, UnitQuaternion};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The `format` key of `plan.json`.
pub const PLAN_FORMAT: &str = "tagrasp-plan/1";

/// Why `plan.json` could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum PlanFileError {
    /// Reading or writing failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not a valid plan.
    #[error("{path}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

#[derive(Serialize, Deserialize)]
struct WaypointFile {
    t: f64,
    q: Vec<f64>,
    phase: Phase,
    gripper_width: f32,
}

#[derive(Serialize, Deserialize)]
struct PlanFile {
    format: String,
    robot: String,
    joint_names: Vec<String>,
    object_in_base: Pose,
    object_from_hand: Pose,
    grasp_in_base: Pose,
    pre_grasp_in_base: Pose,
    lift_in_base: Pose,
    hand_opening: f32,
    grasp_width: f32,
    table_top_z: f32,
    transit_planner: TransitPlanner,
    duration_s: f64,
    waypoints: Vec<WaypointFile>,
}

impl Plan {
    /// The plan as `plan.json` text (pretty-printed, deterministic).
    pub fn to_json(&self) -> String {
        let file = PlanFile {
            format: PLAN_FORMAT.to_owned(),
            robot: "franka_panda".to_owned(),
            joint_names: JOINT_NAMES.iter().map(|s| (*s).to_owned()).collect(),
            object_in_base: Pose::from(&self.object_in_base),
            object_from_hand: Pose::from(&self.object_from_hand),
            grasp_in_base: Pose::from(&self.grasp_in_base),
            pre_grasp_in_base: Pose::from(&self.pre_grasp_in_base),
            lift_in_base: Pose::from(&self.lift_in_base),
            hand_opening: self.opening_width_m,
            grasp_width: self.grasp_width_m,
            table_top_z: self.table_top_z,
            transit_planner: self.transit_planner,
            duration_s: self.duration_s(),
            waypoints: self
                .waypoints
                .iter()
                .map(|w| WaypointFile {
                    t: w.t_s,
                    q: w.q.to_vec(),
                    phase: w.phase,
                    gripper_width: w.gripper_width_m,
                })
                .collect(),
        };
        let mut text = serde_json::to_string_pretty(&file).unwrap_or_default();
        text.push('\n');
        text
    }

    /// Parses `plan.json` text and checks it: the format key, the joint names, finite poses,
    /// seven finite angles within the joint limits per waypoint, non-decreasing times.
    pub fn from_json(text: &str) -> Result<Plan, String> {
        let file: PlanFile = serde_json::from_str(text).map_err(|e| format!("not a plan: {e}"))?;
        if file.format != PLAN_FORMAT {
            return Err(format!(
                "format is {:?}, expected {PLAN_FORMAT:?}",
                file.format
            ));
        }
        if file.joint_names != JOINT_NAMES {
            return Err(format!(
                "joint_names are {:?}, expected {JOINT_NAMES:?}",
                file.joint_names
            ));
        }
        let pose = |name: &str, p: &Pose| -> Result<Isometry3<f32>, String> {
            let iso = p
                .to_isometry()
                .ok_or_else(|| format!("{name} is not a finite pose with a non-zero quaternion"))?;
            // A quaternion written by us is unit to f32 precision: keep it exactly as written so
            // that a plan read back writes the same bytes.
            let [x, y, z, w] = p.orientation;
            let raw = Quaternion::new(w, x, y, z);
            if (raw.norm() - 1.0).abs() < 1e-6 {
                return Ok(Isometry3::from_parts(
                    iso.translation,
                    UnitQuaternion::new_unchecked(raw),
                ));
            }
            Ok(iso)
        };
        let mut waypoints = Vec::with_capacity(file.waypoints.len());
        let mut last_t = f64::NEG_INFINITY;
        for (i, w) in file.waypoints.iter().enumerate() {
            let q: [f64; JOINT_COUNT] = w.q.as_slice().try_into().map_err(|_| {
                format!(
                    "waypoint {i} has {} joint angles, expected {JOINT_COUNT}",
                    w.q.len()
                )
            })?;
            // 1e-6 rad of slack for the decimal round trip.
            if let Some(j) = (0..JOINT_COUNT)
                .find(|&j| !q[j].is_finite() || q[j] < Q_MIN[j] - 1e-6 || q[j] > Q_MAX[j] + 1e-6)
            {
                return Err(format!(
                    "waypoint {i}: {} = {} is outside its limits [{}, {}]",
                    JOINT_NAMES[j], q[j], Q_MIN[j], Q_MAX[j]
                ));
            }
            if !w.t.is_finite() || w.t < last_t {
                return Err(format!(
                    "waypoint {i}: time {} is not after the previous one",
                    w.t
                ));
            }
            if !w.gripper_width.is_finite() {
                return Err(format!("waypoint {i}: gripper_width is not finite"));
            }
            last_t = w.t;
            waypoints.push(Waypoint {
                t_s: w.t,
                q,
                phase: w.phase,
                gripper_width_m: w.gripper_width,
            });
        }
        Ok(Plan {
            object_in_base: pose("object_in_base", &file.object_in_base)?,
            object_from_hand: pose("object_from_hand", &file.object_from_hand)?,
            grasp_in_base: pose("grasp_in_base", &file.grasp_in_base)?,
            pre_grasp_in_base: pose("pre_grasp_in_base", &file.pre_grasp_in_base)?,
            lift_in_base: pose("lift_in_base", &file.lift_in_base)?,
            opening_width_m: file.hand_opening,
            grasp_width_m: file.grasp_width,
            table_top_z: file.table_top_z,
            transit_planner: file.transit_planner,
            waypoints,
        })
    }

    /// The largest joint speed between consecutive waypoints as a share of the joint's velocity
    /// limit (at most 1 for a valid plan).
    pub fn peak_velocity_ratio(&self) -> f64 {
        self.waypoints
            .windows(2)
            .map(|w| {
                let dt = w[1].t_s - w[0].t_s;
                (0..JOINT_COUNT)
                    .map(|j| {
                        let dq = (w[1].q[j] - w[0].q[j]).abs();
                        if dq == 0.0 {
                            0.0
                        } else if dt <= 0.0 {
                            f64::INFINITY
                        } else {
                            dq / dt / VELOCITY_MAX[j]
                        }
                    })
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max)
    }
}

/// Writes `plan` to `path` atomically.
pub fn write_plan(path: &Path, plan: &Plan) -> Result<(), PlanFileError> {
    crate::write_atomic(path, plan.to_json().as_bytes()).map_err(|source| PlanFileError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Reads and checks `plan.json` at `path`.
pub fn read_plan(path: &Path) -> Result<Plan, PlanFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| PlanFileError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    Plan::from_json(&text).map_err(|message| PlanFileError::Invalid {
        path: path.to_path_buf(),
        message,
    })
}
