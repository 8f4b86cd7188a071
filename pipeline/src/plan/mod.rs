//! Franka Panda arm: kinematics, inverse kinematics, collision checking, path planning.
//!
//! [`plan_grasp`] plans one grasp of an object standing on a table in front of the robot:
//! home -> pre-grasp (10 cm back along the hand's approach axis) as a joint-space path (straight
//! when it is collision-free at a fine resolution, else RRT-Connect and shortcut smoothing),
//! pre-grasp -> grasp as a straight Cartesian approach, closing the hand, and grasp -> lift
//! (10 cm up in the base frame) with the object held. The result is timed within the joint
//! velocity and acceleration limits and can be written as `plan.json` ([`mod@file`]).
//! [`plan_first_reachable`] walks a ranking until a grasp can be planned.

pub mod collision;
pub mod convert;
pub mod file;
pub mod ik;
pub mod kinematics;
pub mod path;
pub mod rrt;

pub use collision::{Body, BodyShape, CollisionScene, ContactRules, ShapeSpec, arm_body_shapes};
pub use file::{PlanFileError, read_plan, write_plan};
pub use ik::{IkConfig, IkError};
pub use kinematics::{JOINT_NAMES, Joints, Q_HOME, link_poses};
pub use rrt::RrtConfig;

use crate::object::Object;
use collision::MAX_OPENING;
use kinematics::{base_from_tcp, forward, within_limits};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng as _;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::fmt;

/// The part of a plan a waypoint belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Home -> pre-grasp, hand open.
    Transit,
    /// Pre-grasp -> grasp along the approach axis, hand open.
    Approach,
    /// Closing the hand at the grasp pose.
    Grasp,
    /// Grasp -> lift with the object held.
    Lift,
}

/// The poses and segments a planning error can be about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// The home configuration.
    Home,
    /// Home -> pre-grasp.
    Transit,
    /// The pre-grasp pose.
    PreGrasp,
    /// Pre-grasp -> grasp.
    Approach,
    /// The grasp pose.
    Grasp,
    /// Grasp -> lift.
    Lift,
}

impl fmt::Display for Stage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Stage::Home => "home",
            Stage::Transit => "transit",
            Stage::PreGrasp => "pre-grasp",
            Stage::Approach => "approach",
            Stage::Grasp => "grasp",
            Stage::Lift => "lift",
        })
    }
}

/// Why a grasp could not be planned.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// Bad input (non-finite pose, width out of range, empty object).
    #[error("invalid planning input: {0}")]
    InvalidInput(String),
    /// The object has no usable collision geometry.
    #[error(transparent)]
    Scene(#[from] collision::SceneError),
    /// No joint configuration reaches a pose.
    #[error("IK failed for the {stage} pose: {source}")]
    Ik {
        /// Which pose.
        stage: Stage,
        /// The solver's reason.
        source: IkError,
    },
    /// Every configuration that reaches a pose collides (the nearest one's collision is named).
    #[error("collision at the {stage}: {body} hits {other}")]
    Collision {
        /// Where.
        stage: Stage,
        /// The arm body.
        body: Body,
        /// What it hits (another link, the table or the object).
        other: Body,
    },
    /// The straight Cartesian segment cannot be followed continuously within the joint limits.
    #[error("the {stage} cannot be followed as a straight line (stuck at {fraction:.2} of it)")]
    CartesianPath {
        /// Which segment.
        stage: Stage,
        /// The share of the segment that was followed.
        fraction: f64,
    },
    /// RRT-Connect found no collision-free transit path within its iteration limit.
    #[error("no collision-free transit path found within {iterations} RRT-Connect iterations")]
    PlannerTimeout {
        /// The limit that was reached.
        iterations: usize,
    },
}

/// Where the object stands on the table.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectPlacement {
    /// Where the centre of the object's bounding box goes on the table, in the base frame (m).
    pub position_xy: [f32; 2],
    /// Rotation of the object about the base's vertical axis (rad); the object keeps its input
    /// frame's "up" (its +z) vertical.
    pub yaw_rad: f32,
    /// Takes the object pose exactly as given instead (base_from_object).
    pub base_from_object: Option<Isometry3<f32>>,
}

impl Default for ObjectPlacement {
    fn default() -> Self {
        Self {
            position_xy: [0.5, 0.0],
            yaw_rad: 0.0,
            base_from_object: None,
        }
    }
}

/// Settings of the planner.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanConfig {
    /// The object's pose on the table.
    pub placement: ObjectPlacement,
    /// Height of the table top in the base frame (m); the robot's base stands on it.
    pub table_top_z: f32,
    /// Centre of the table in x and y (m).
    pub table_center_xy: [f32; 2],
    /// Half the table's size in x and y (m).
    pub table_half_extents_xy: [f32; 2],
    /// The configuration the arm starts from.
    pub home: Joints,
    /// Pre-grasp: this far back along the approach axis from the grasp (m).
    pub pre_grasp_distance_m: f32,
    /// Lift: this far up in the base frame from the grasp (m).
    pub lift_height_m: f32,
    /// The hand approaches open to the grasp width plus this (m), at most 0.08 m.
    pub opening_margin_m: f32,
    /// The fingers may touch the object in the last part of the approach this long (m).
    pub finger_contact_zone_m: f32,
    /// Spacing of the poses of a straight Cartesian segment (m).
    pub cartesian_step_m: f32,
    /// Largest change of any joint between two consecutive poses of a Cartesian segment (rad).
    pub max_joint_jump_rad: f64,
    /// Share of the velocity limits used.
    pub velocity_scale: f64,
    /// Share of the acceleration limits used.
    pub acceleration_scale: f64,
    /// Time between samples of the timed path (s); the path's vertices are always kept.
    pub sample_dt_s: f64,
    /// Closing speed of the fingers (m/s), for the duration of the grasp phase.
    pub closing_speed_m_per_s: f32,
    /// IK settings.
    pub ik: IkConfig,
    /// Joint-space planner settings.
    pub rrt: RrtConfig,
    /// Seed of the planner's random choices (the IK seeds use `ik.seed`).
    pub seed: u64,
}

impl Default for PlanConfig {
    fn default() -> Self {
        Self {
            placement: ObjectPlacement::default(),
            table_top_z: 0.0,
            table_center_xy: [0.35, 0.0],
            table_half_extents_xy: [0.8, 0.8],
            home: Q_HOME,
            pre_grasp_distance_m: 0.10,
            lift_height_m: 0.10,
            opening_margin_m: 0.02,
            finger_contact_zone_m: 0.02,
            cartesian_step_m: 0.005,
            max_joint_jump_rad: 0.15,
            velocity_scale: 0.5,
            acceleration_scale: 0.5,
            sample_dt_s: 0.05,
            closing_speed_m_per_s: 0.05,
            ik: IkConfig::default(),
            rrt: RrtConfig::default(),
            seed: 0,
        }
    }
}

/// How the transit (home -> pre-grasp) was planned.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TransitPlanner {
    /// The straight joint-space line was collision-free.
    Straight,
    /// RRT-Connect and shortcut smoothing.
    RrtConnect,
}

/// One timed configuration of a plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Waypoint {
    /// Time from the start of the plan (s).
    pub t_s: f64,
    /// Joint angles (rad).
    pub q: Joints,
    /// The phase it belongs to.
    pub phase: Phase,
    /// Commanded opening of the hand (m).
    pub gripper_width_m: f32,
}

/// A planned grasp: poses in the robot base frame and the timed joint path.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The object's pose.
    pub object_in_base: Isometry3<f32>,
    /// The grasp (the hand's TCP frame) in the object frame, as in the archive.
    pub object_from_hand: Isometry3<f32>,
    /// The hand's TCP at the grasp.
    pub grasp_in_base: Isometry3<f32>,
    /// The hand's TCP at the pre-grasp.
    pub pre_grasp_in_base: Isometry3<f32>,
    /// The hand's TCP at the lift.
    pub lift_in_base: Isometry3<f32>,
    /// Opening of the hand during transit and approach (m).
    pub opening_width_m: f32,
    /// Opening of the closed hand on the object (m).
    pub grasp_width_m: f32,
    /// Height of the table top (m).
    pub table_top_z: f32,
    /// How the transit was planned.
    pub transit_planner: TransitPlanner,
    /// The timed path, `t` non-decreasing, starting at the home configuration.
    pub waypoints: Vec<Waypoint>,
}

impl Plan {
    /// Total duration (s).
    pub fn duration_s(&self) -> f64 {
        self.waypoints.last().map_or(0.0, |w| w.t_s)
    }

    /// The configuration at the end of a phase, if the plan has that phase.
    pub fn last_of(&self, phase: Phase) -> Option<&Waypoint> {
        self.waypoints.iter().rev().find(|w| w.phase == phase)
    }

    /// The configuration at time `t` (linear between waypoints, clamped to the plan), with its
    /// phase and hand opening; for the GUI's scrubbing.
    pub fn sample(&self, t: f64) -> Option<Waypoint> {
        let first = self.waypoints.first()?;
        if t <= first.t_s {
            return Some(first.clone());
        }
        let k = self.waypoints.partition_point(|w| w.t_s <= t);
        if k >= self.waypoints.len() {
            return self.waypoints.last().cloned();
        }
        let (a, b) = (&self.waypoints[k - 1], &self.waypoints[k]);
        let f = if b.t_s > a.t_s {
            (t - a.t_s) / (b.t_s - a.t_s)
        } else {
            1.0
        };
        Some(Waypoint {
            t_s: t,
            q: rrt::interpolate(&a.q, &b.q, f),
            phase: b.phase,
            gripper_width_m: a.gripper_width_m + (b.gripper_width_m - a.gripper_width_m) * f as f32,
        })
    }
}

/// A grasp to try, in rank order.
#[derive(Clone, Debug, PartialEq)]
pub struct GraspCandidate {
    /// Its index (in the archive or ranking; reported back as is).
    pub index: usize,
    /// The hand's TCP frame in the object frame.
    pub object_from_hand: Isometry3<f32>,
    /// Finger opening on the object (m).
    pub width_m: f32,
}

/// The object's pose on the table for `placement`: the bounding-box centre of its (yawed) geometry
/// at `position_xy`, its lowest point on the table top.
pub fn object_in_base(object: &Object, cfg: &PlanConfig) -> Result<Isometry3<f32>, PlanError> {
    if let Some(pose) = cfg.placement.base_from_object {
        return Ok(pose);
    }
    let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), cfg.placement.yaw_rad);
    let vertices = object
        .mesh
        .as_ref()
        .filter(|m| !m.vertices.is_empty())
        .map_or(&object.points, |m| &m.vertices);
    let rotated: Vec<_> = vertices.iter().map(|p| yaw * p).collect();
    let (lo, hi) = crate::object::bounds_of(&rotated)
        .ok_or_else(|| PlanError::InvalidInput("the object has no points".into()))?;
    let [x, y] = cfg.placement.position_xy;
    let centre = (lo.coords + hi.coords) * 0.5;
    Ok(Isometry3::from_parts(
        Translation3::new(x - centre.x, y - centre.y, cfg.table_top_z - lo.z),
        yaw,
    ))
}

/// Plans the grasp `object_from_hand` (the hand's TCP frame in the object frame, +z approach)
/// with the fingers closing to `width_m`, the object placed as `cfg.placement` says.
pub fn plan_grasp(
    object: &Object,
    object_from_hand: &Isometry3<f32>,
    width_m: f32,
    cfg: &PlanConfig,
) -> Result<Plan, PlanError> {
    let scene = build_scene(object, cfg)?;
    plan_in_scene(&scene, object_from_hand, width_m, cfg)
}

/// The outcome of [`plan_first_reachable`]: the first plannable grasp (its index and plan), and
/// why each grasp before it failed (index, error).
pub type FirstReachable = (Option<(usize, Plan)>, Vec<(usize, PlanError)>);

/// Plans the grasps in rank order until one succeeds: the first plannable grasp (its index and
/// plan), and why each grasp before it failed.
pub fn plan_first_reachable(
    object: &Object,
    grasps: &[GraspCandidate],
    cfg: &PlanConfig,
) -> FirstReachable {
    let mut failures = Vec::new();
    let scene = match build_scene(object, cfg) {
        Ok(s) => s,
        Err(e) => {
            failures.extend(grasps.iter().map(|g| (g.index, e.clone())));
            return (None, failures);
        }
    };
    for grasp in grasps {
        match plan_in_scene(&scene, &grasp.object_from_hand, grasp.width_m, cfg) {
            Ok(plan) => return (Some((grasp.index, plan)), failures),
            Err(e) => {
                tracing::debug!(index = grasp.index, error = %e, "grasp not plannable");
                failures.push((grasp.index, e));
            }
        }
    }
    (None, failures)
}

/// The collision scene of `cfg` with `object` on the table.
pub fn build_scene(object: &Object, cfg: &PlanConfig) -> Result<CollisionScene, PlanError> {
    let base_from_object = object_in_base(object, cfg)?;
    if !finite_isometry(&base_from_object) {
        return Err(PlanError::InvalidInput(
            "the object pose is not finite".into(),
        ));
    }
    Ok(CollisionScene::new(
        object,
        &base_from_object.cast::<f64>(),
        f64::from(cfg.table_top_z),
        cfg.table_center_xy.map(f64::from),
        cfg.table_half_extents_xy.map(f64::from),
    )?)
}

fn finite_isometry(iso: &Isometry3<f32>) -> bool {
    iso.translation.vector.iter().all(|v| v.is_finite())
        && iso.rotation.coords.iter().all(|v| v.is_finite())
}

/// The configurations of a straight Cartesian segment of the TCP from `q_start` (at `from`) to
/// `to`, each within the IK tolerance, the joint limits, `max_joint_jump_rad` of its predecessor,
/// and collision-free under `rules_at(share of the segment)` at a fine resolution.
fn cartesian_segment(
    scene: &CollisionScene,
    q_start: &Joints,
    from: &Isometry3<f64>,
    to: &Isometry3<f64>,
    width: f64,
    stage: Stage,
    rules_at: &dyn Fn(f64) -> ContactRules,
    cfg: &PlanConfig,
) -> Result<Vec<Joints>, PlanError> {
    let distance = (to.translation.vector - from.translation.vector).norm();
    let steps = (distance / f64::from(cfg.cartesian_step_m)).ceil().max(1.0) as usize;
    let mut path = vec![*q_start];
    let mid = ik::mid_range();
    for k in 1..=steps {
        let s = k as f64 / steps as f64;
        let target = from.lerp_slerp(to, s);
        let previous = path[path.len() - 1];
        // The null space pulls a little towards the middle of the joint ranges, away from the
        // limits, at most 0.05 rad per step.
        let reference: Joints =
            std::array::from_fn(|i| previous[i] + (mid[i] - previous[i]).clamp(-0.05, 0.05));
        let (q, ep, eo) = ik::descend(&target, &previous, &reference, 10, &cfg.ik);
        let jump = q
            .iter()
            .zip(&previous)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let fraction = (k - 1) as f64 / steps as f64;
        if ep > cfg.ik.position_tolerance_m
            || eo > cfg.ik.orientation_tolerance_rad
            || jump > cfg.max_joint_jump_rad
            || !within_limits(&q)
        {
            return Err(PlanError::CartesianPath { stage, fraction });
        }
        let rules = rules_at(s);
        let mut collision = None;
        let free = rrt::segment_free(&previous, &q, cfg.rrt.resolution_rad, &mut |c| {
            collision = scene.first_collision(c, width, &rules);
            collision.is_none()
        });
        if !free {
            let (body, other) = collision.unwrap_or((Body::Hand, Body::Object));
            return Err(PlanError::Collision { stage, body, other });
        }
        path.push(q);
    }
    Ok(path)
}

struct GraspPoses {
    grasp: Isometry3<f64>,
    pre_grasp: Isometry3<f64>,
    lift: Isometry3<f64>,
}

/// Plans one grasp in a scene built once by [`build_scene`] (planning many grasps of one
/// object this way skips rebuilding the object's collision shapes each time).
pub fn plan_in_scene(
    scene: &CollisionScene,
    object_from_hand: &Isometry3<f32>,
    width_m: f32,
    cfg: &PlanConfig,
) -> Result<Plan, PlanError> {
    if !finite_isometry(object_from_hand) {
        return Err(PlanError::InvalidInput(
            "the grasp pose is not finite".into(),
        ));
    }
    if !(width_m.is_finite() && (0.0..=MAX_OPENING).contains(&width_m)) {
        return Err(PlanError::InvalidInput(format!(
            "grasp width {width_m} m is outside the hand's 0..{MAX_OPENING} m"
        )));
    }
    if !within_limits(&cfg.home) {
        return Err(PlanError::InvalidInput(format!(
            "the home configuration {:?} is outside the joint limits",
            cfg.home
        )));
    }
    let opening = f64::from((width_m + cfg.opening_margin_m).min(MAX_OPENING));
    let width = f64::from(width_m);
    let strict = ContactRules::default();
    if let Some((body, other)) = scene.first_collision(&cfg.home, opening, &strict) {
        return Err(PlanError::Collision {
            stage: Stage::Home,
            body,
            other,
        });
    }
    let base_from_object = scene.base_from_object();
    let grasp = base_from_object * object_from_hand.cast::<f64>();
    let poses = GraspPoses {
        grasp,
        pre_grasp: grasp * Translation3::new(0.0, 0.0, -f64::from(cfg.pre_grasp_distance_m)),
        lift: Translation3::new(0.0, 0.0, f64::from(cfg.lift_height_m)) * grasp,
    };

    // Reachability of the three poses, reported as IK failures of the pose concerned.
    let pre_solutions =
        ik::solve_all(&poses.pre_grasp, &cfg.home, &cfg.ik).map_err(|source| PlanError::Ik {
            stage: Stage::PreGrasp,
            source,
        })?;
    // The grasp and the lift, each seeded by the pose before it on the arm's path (pre-grasp ->
    // grasp -> lift), from each pre-grasp solution in turn until one reaches both.
    let mut reach_error = None;
    let reachable = pre_solutions.iter().any(|q_pre| {
        let q_grasp = match ik::solve(&poses.grasp, q_pre, &cfg.ik) {
            Ok(q) => q,
            Err(source) => {
                reach_error.get_or_insert(PlanError::Ik {
                    stage: Stage::Grasp,
                    source,
                });
                return false;
            }
        };
        match ik::solve(&poses.lift, &q_grasp, &cfg.ik) {
            Ok(_) => true,
            Err(source) => {
                reach_error.get_or_insert(PlanError::Ik {
                    stage: Stage::Lift,
                    source,
                });
                false
            }
        }
    });
    if !reachable {
        return Err(reach_error.expect("a failed reachability check records its error"));
    }

    // Try the pre-grasp configurations nearest to home first, until one leads through the
    // approach and the lift.
    let approach_length = f64::from(cfg.pre_grasp_distance_m);
    let contact_from = 1.0 - f64::from(cfg.finger_contact_zone_m) / approach_length.max(1e-9);
    let approach_rules = move |s: f64| ContactRules {
        allow_finger_object: s >= contact_from,
        attached: None,
    };
    let mut first_error = None;
    let mut chosen = None;
    for q_pre in &pre_solutions {
        if let Some((body, other)) = scene.first_collision(q_pre, opening, &strict) {
            first_error.get_or_insert(PlanError::Collision {
                stage: Stage::PreGrasp,
                body,
                other,
            });
            continue;
        }
        let approach = match cartesian_segment(
            scene,
            q_pre,
            &poses.pre_grasp,
            &poses.grasp,
            opening,
            Stage::Approach,
            &approach_rules,
            cfg,
        ) {
            Ok(a) => a,
            Err(e) => {
                first_error.get_or_insert(e);
                continue;
            }
        };
        let q_grasp = approach[approach.len() - 1];
        let grasp_rules = ContactRules {
            allow_finger_object: true,
            attached: None,
        };
        if let Some((body, other)) = scene.first_collision(&q_grasp, width, &grasp_rules) {
            first_error.get_or_insert(PlanError::Collision {
                stage: Stage::Grasp,
                body,
                other,
            });
            continue;
        }
        let hand_from_object = forward(&q_grasp).base_from_hand.inverse() * base_from_object;
        let lift_rules = move |_: f64| ContactRules {
            allow_finger_object: true,
            attached: Some(hand_from_object),
        };
        let grasp_reached = base_from_tcp(&q_grasp);
        match cartesian_segment(
            scene,
            &q_grasp,
            &grasp_reached,
            &poses.lift,
            width,
            Stage::Lift,
            &lift_rules,
            cfg,
        ) {
            Ok(lift) => {
                chosen = Some((*q_pre, approach, lift));
                break;
            }
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    let Some((q_pre, approach, lift)) = chosen else {
        return Err(first_error.unwrap_or(PlanError::Ik {
            stage: Stage::PreGrasp,
            source: IkError::Unreachable {
                best_position_error_m: f64::NAN,
                best_orientation_error_rad: f64::NAN,
            },
        }));
    };

    // Transit: straight if free, else RRT-Connect + shortcuts.
    let mut is_free = |q: &Joints| scene.first_collision(q, opening, &strict).is_none();
    let (transit, transit_planner) =
        if rrt::segment_free(&cfg.home, &q_pre, cfg.rrt.resolution_rad, &mut is_free) {
            (vec![cfg.home, q_pre], TransitPlanner::Straight)
        } else {
            let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
            let raw = rrt::rrt_connect(&cfg.home, &q_pre, &cfg.rrt, &mut rng, &mut is_free).ok_or(
                PlanError::PlannerTimeout {
                    iterations: cfg.rrt.max_iterations,
                },
            )?;
            (
                rrt::shortcut(&raw, &cfg.rrt, &mut rng, &mut is_free),
                TransitPlanner::RrtConnect,
            )
        };

    let mut waypoints = Vec::new();
    let opening_f32 = opening as f32;
    append_phase(&mut waypoints, &transit, Phase::Transit, opening_f32, cfg);
    append_phase(&mut waypoints, &approach, Phase::Approach, opening_f32, cfg);
    let start = waypoints.last().map_or(0.0, |w| w.t_s);
    let q_grasp = approach[approach.len() - 1];
    let closing_s =
        f64::from((opening_f32 - width_m).max(0.0) / cfg.closing_speed_m_per_s.max(1e-3));
    waypoints.push(Waypoint {
        t_s: start + closing_s.max(cfg.sample_dt_s),
        q: q_grasp,
        phase: Phase::Grasp,
        gripper_width_m: width_m,
    });
    append_phase(&mut waypoints, &lift, Phase::Lift, width_m, cfg);
    for w in &mut waypoints {
        w.t_s = quantise(w.t_s);
        w.q = kinematics::clamp_to_limits(&w.q.map(quantise));
    }

    Ok(Plan {
        object_in_base: base_from_object.cast::<f32>(),
        object_from_hand: *object_from_hand,
        grasp_in_base: poses.grasp.cast::<f32>(),
        pre_grasp_in_base: poses.pre_grasp.cast::<f32>(),
        lift_in_base: poses.lift.cast::<f32>(),
        opening_width_m: opening_f32,
        grasp_width_m: width_m,
        table_top_z: cfg.table_top_z,
        transit_planner,
        waypoints,
    })
}

/// `v` rounded to 1e-9: such a value prints as at most nine decimals and parses back to the very
/// same f64, so `plan.json` round trips exactly.
fn quantise(v: f64) -> f64 {
    (v * 1e9).round() / 1e9
}

/// Times `path` and appends it after the last waypoint (its first configuration, equal to the
/// previous waypoint, is not repeated).
fn append_phase(
    waypoints: &mut Vec<Waypoint>,
    path: &[Joints],
    phase: Phase,
    width: f32,
    cfg: &PlanConfig,
) {
    let start = waypoints.last().map_or(0.0, |w| w.t_s);
    let timed = path::time_parametrise(
        path,
        cfg.velocity_scale,
        cfg.acceleration_scale,
        cfg.sample_dt_s,
    );
    let skip = usize::from(!waypoints.is_empty());
    waypoints.extend(timed.into_iter().skip(skip).map(|(t, q)| Waypoint {
        t_s: start + t,
        q,
        phase,
        gripper_width_m: width,
    }));
}
