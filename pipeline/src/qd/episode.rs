//! One grasp episode in rapier3d: pre-checks with parry, close the coupled fingers under the
//! force limit on the free object, then lift and shake with gravity on.
//!
//! The episode is simulated in the hand's frame ([`super::frame`]): the palm is fixed, the
//! driven finger slides on its one free axis under the gripper's motor, and the lift and shake
//! reach the object as the moving frame's inertial forces. The fingers close in a world
//! stepped finely; the closed grasp is then carried, bodies and velocities, into a world with
//! longer steps for the lift and shake.

use super::contact::finger_query_dispatcher;
use super::convert::{
    isometry_from_pose, point_from_vec, pose_from_isometry, rotation_from_quat, vec_from_point,
    vec_from_vector, vector_from_vec,
};
use super::frame::{FrameStep, HandMotion};
use super::model::ObjectModel;
use crate::hand::{HandBox, PandaHand};
use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3};
use rapier3d::geometry::NEW_CONTACT_BIT;
use rapier3d::parry::query;
use rapier3d::parry::shape::Cuboid;
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

/// Settings of the simulated episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhysicsConfig {
    /// Time step while the fingers close (s): short, so that a closing finger moves less
    /// than [`Self::prediction_distance`] and more per step.
    pub dt: f32,
    /// Solver substeps per closing step. The outcome of a grasp is only trusted once it no
    /// longer changes with more: with the defaults, the grasps held are 95 % of those held
    /// with ten times the substeps (knife and mug; see BENCHMARKS.md).
    pub substeps: usize,
    /// Time step of the lift and shake (s). The closed grasp is carried into a world of its
    /// own for them: the shake reaches the object as the hand frame's inertial forces,
    /// smooth over a step, so longer steps than the closing fingers need keep the outcomes.
    #[serde(default = "shake_dt_default")]
    pub shake_dt: f32,
    /// Solver substeps per step of the lift and shake.
    #[serde(default = "shake_substeps_default")]
    pub shake_substeps: usize,
    /// Whether the solver merges a finger's contact manifolds of nearly the same normal into
    /// one of at most four points (rapier's contact clustering). A pad pressed on a mesh has
    /// one manifold per triangle under it, each one a sequential constraint on the object;
    /// merged, a substep costs about half as much, and converged outcomes agree with the
    /// unmerged ones as closely as two converged unmerged runs agree with each other.
    #[serde(default = "contact_clustering_default")]
    pub contact_clustering: bool,
    /// Relaxation passes per substep after the position-correcting one (rapier's stabilization
    /// iterations): they converge the velocities of the squeezed object within a substep, at
    /// a fraction of a substep's cost.
    #[serde(default = "stabilization_iterations_default")]
    pub stabilization_iterations: usize,
    /// Whether friction is solved in the position-correcting pass of each substep as well as
    /// in the relaxation passes. Off (rapier's default), the pads press the object back into
    /// place without friction, and a pinched object creeps a little each substep: with it on,
    /// the outcomes come nearer those of a solver given many more substeps.
    #[serde(default = "friction_in_bias_pass_default")]
    pub friction_in_bias_pass: bool,
    /// Whether a finger meets only the mesh triangles that can touch it this step
    /// ([`super::contact::FingerMeshDispatcher`]) instead of every triangle in its bounding
    /// box grown by a tenth (parry's default): the same contacts, fewer box-triangle tests.
    #[serde(default = "tight_finger_triangles_default")]
    pub tight_finger_triangles: bool,
    /// Natural frequency of the contact constraints (Hz); stiff so that 70 N fingers do not
    /// pass through thin walls or squeeze a 1.5 mm wall (at 300 Hz, with the solver converged,
    /// the pads sank 0.3-0.4 mm into it each).
    pub contact_hz: f32,
    /// Damping ratio of the contact constraints.
    pub contact_damping: f32,
    /// Object density (kg/m³).
    pub density: f32,
    /// Least mass the simulated object gets (kg): a lighter object is simulated with this
    /// mass (same centre of mass, inertia scaled alike). Rapier's contacts are soft in
    /// proportion to the mass, and 70 N fingers squeezed through a few grams of thin plate;
    /// the heavier object only makes the shake harder to survive.
    pub min_mass: f32,
    /// Gravity in the object's input frame (m/s²), switched on after closing.
    pub gravity: [f32; 3],
    /// Longest closing phase (s).
    pub close_time_s: f32,
    /// Linear and angular damping of the object while the fingers close (1/s): the support it
    /// rests on, so that a finger touching first pushes it only while it pushes (quasi-static
    /// closing) instead of sending it drifting in zero gravity. Off for the shake.
    pub closing_damping: f32,
    /// Lift distance along -gravity before the shake (m).
    pub lift: f32,
    /// Duration of the lift (s).
    pub lift_time_s: f32,
    /// Amplitude of the translational shake along each world axis (m).
    pub shake_translation: f32,
    /// Duration of one translational shake (s).
    pub shake_translation_period_s: f32,
    /// Amplitude of the rotational shake about each hand axis (rad).
    pub shake_rotation: f32,
    /// Duration of one rotational shake (s).
    pub shake_rotation_period_s: f32,
    /// Distance within which rapier generates (speculative) contacts (m).
    pub prediction_distance: f32,
    /// A contact pair whose relative pose moved less than this since its last full update keeps
    /// its contacts (m; 0 disables recycling). Small, so that closing fingers are re-examined
    /// every step or two while a steady grasp is not recomputed from scratch.
    pub contact_recycle_distance: f32,
    /// Closing steps ([`Self::dt`]) without any finger contact after which the object counts
    /// as lost during the shake (the shake's steps are counted for as long).
    pub lost_steps: u32,
    /// Distance of the pre-grasp pose back along the approach (m): with [`Self::table`], the
    /// open hand must come straight in from there, as the arm's plan does.
    pub approach_distance: f32,
    /// Whether the object stands on a table (off by default, as in QD-Grasp-6DoF, whose object
    /// floats): a plane through its lowest point (along gravity)
    /// that the open hand must stay above, so that every grasp can be reached by an arm
    /// (grasps from below the object are rejected as [`GraspStatus::Table`]).
    pub table: bool,
    /// Deepest finger-object penetration still trusted (m); deeper contacts mark the episode
    /// as an anomaly (not a success).
    pub max_penetration: f32,
}

fn shake_dt_default() -> f32 {
    PhysicsConfig::default().shake_dt
}

fn shake_substeps_default() -> usize {
    PhysicsConfig::default().shake_substeps
}

fn contact_clustering_default() -> bool {
    PhysicsConfig::default().contact_clustering
}

fn stabilization_iterations_default() -> usize {
    PhysicsConfig::default().stabilization_iterations
}

fn friction_in_bias_pass_default() -> bool {
    PhysicsConfig::default().friction_in_bias_pass
}

fn tight_finger_triangles_default() -> bool {
    PhysicsConfig::default().tight_finger_triangles
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        Self {
            dt: 1.0 / 120.0,
            substeps: 12,
            shake_dt: 1.0 / 60.0,
            shake_substeps: 24,
            contact_clustering: true,
            stabilization_iterations: 2,
            friction_in_bias_pass: true,
            tight_finger_triangles: true,
            contact_hz: 600.0,
            contact_damping: 1.0,
            density: 700.0,
            min_mass: 0.1,
            gravity: [0.0, 0.0, -9.81],
            close_time_s: 0.6,
            closing_damping: 20.0,
            lift: 0.05,
            lift_time_s: 0.1,
            shake_translation: 0.005,
            shake_translation_period_s: 0.1,
            shake_rotation: 0.1,
            shake_rotation_period_s: 0.15,
            prediction_distance: 0.0005,
            contact_recycle_distance: 0.0,
            lost_steps: 10,
            table: false,
            approach_distance: 0.1,
            max_penetration: 0.0015,
        }
    }
}

/// How an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum GraspStatus {
    /// The open hand intersects the object: rejected before simulation.
    Collision,
    /// The hand starts inside the object: rejected before simulation.
    Inside,
    /// The open hand reaches below the table the object stands on: rejected before simulation.
    Table,
    /// The open hand cannot come straight in along its approach from the pre-grasp pose
    /// without touching the object (checked with the table): rejected before simulation.
    Approach,
    /// Nothing of the object lies between the fingers, or in the volume they sweep when
    /// closing: rejected before simulation.
    Miss,
    /// The fingers closed without both touching the object.
    NoContact,
    /// The object was lost during the shake.
    Dropped,
    /// Rapier reported a finger penetrating the object deeper than trusted.
    Anomaly,
    /// The shake was stopped once the object had slipped as far as the episode's slip limit
    /// (the elite of its cell): whether it would have held is not known.
    Outclassed,
    /// The object is still between the fingers after the shake.
    Held,
}

/// The outcome of one episode.
#[derive(Clone, Debug, PartialEq)]
pub struct GraspOutcome {
    /// How it ended.
    pub status: GraspStatus,
    /// Finger opening after closing (m).
    pub width: f32,
    /// p_g: mean finger-object contact point after closing, in the object frame.
    pub contact: Point3<f32>,
    /// Clamping force after the shake (N): the finger contact forces (impulse / dt, summed over
    /// both fingers' contacts) divided by the two jaws.
    pub force: f32,
    /// Largest drift of the object relative to the hand during the shake (m); smaller is steadier.
    pub slip: f32,
    /// Simulation steps run.
    pub steps: u32,
}

impl GraspOutcome {
    /// Whether the grasp held.
    pub fn success(&self) -> bool {
        self.status == GraspStatus::Held
    }

    /// Whether the fingers closed on the object (a candidate parent for the search).
    pub fn touched(&self) -> bool {
        matches!(
            self.status,
            GraspStatus::Held
                | GraspStatus::Dropped
                | GraspStatus::Anomaly
                | GraspStatus::Outclassed
        )
    }

    /// The outcome of a grasp rejected by the pre-checks, before simulation.
    pub(crate) fn rejected(status: GraspStatus) -> Self {
        Self {
            status,
            width: 0.0,
            contact: Point3::origin(),
            force: 0.0,
            slip: 0.0,
            steps: 0,
        }
    }
}

fn cuboid(b: &HandBox) -> Cuboid {
    Cuboid::new(Vector::new(
        b.half_extents.x,
        b.half_extents.y,
        b.half_extents.z,
    ))
}

fn box_pose(world_from_hand: &Isometry3<f32>, b: &HandBox) -> Pose {
    pose_from_isometry(&(world_from_hand * Translation3::from(b.center.coords)))
}

/// The parry checks before any simulation: `None` when the episode must be simulated.
pub fn precheck(
    model: &ObjectModel,
    hand: &PandaHand,
    world_from_object: &Isometry3<f32>,
    world_from_hand: &Isometry3<f32>,
) -> Option<GraspStatus> {
    let object_pose = pose_from_isometry(world_from_object);
    let object_from_hand = world_from_object.inverse() * world_from_hand;
    if model.solid {
        // The TCP lies inside the object in a grasp; the hand's own parts must not.
        let probes = [
            hand.palm_box().center,
            hand.finger_box(hand.max_width, 1.0).center,
            hand.finger_box(hand.max_width, -1.0).center,
        ];
        if probes.iter().any(|p| {
            model
                .exact_shape
                .contains_local_point(vec_from_point(&(object_from_hand * p)))
        }) {
            return Some(GraspStatus::Inside);
        }
    }
    let shape = model.shape.as_ref();
    let [palm, fingers @ ..] = hand.boxes(hand.max_width);
    let checks =
        std::iter::once((palm, model.hull.as_ref())).chain(fingers.into_iter().map(|b| (b, shape)));
    for (b, against) in checks {
        let hit = query::intersection_test(
            &box_pose(world_from_hand, &b),
            &cuboid(&b),
            &object_pose,
            against,
        )
        .map(|r| r.intersecting)
        .unwrap_or(true);
        if hit {
            return Some(GraspStatus::Collision);
        }
    }
    let region = hand.closing_region(hand.max_width);
    let touches = query::intersection_test(
        &box_pose(world_from_hand, &region),
        &cuboid(&region),
        &object_pose,
        shape,
    )
    .map(|r| r.intersecting)
    .unwrap_or(true);
    if !touches {
        // The object could still lie wholly inside the closing region.
        let hand_from_object = object_from_hand.inverse();
        let p = hand_from_object * model.points[0];
        let d = p - region.center;
        let h = region.half_extents;
        if !(d.x.abs() <= h.x && d.y.abs() <= h.y && d.z.abs() <= h.z) {
            return Some(GraspStatus::Miss);
        }
    }
    None
}

/// Whether any corner of the open hand (`object_from_hand`, nominal object frame) lies below
/// the table: the plane through the object's lowest bounding-box corner along gravity.
pub fn below_table(
    model: &ObjectModel,
    hand: &PandaHand,
    physics: &PhysicsConfig,
    object_from_hand: &Isometry3<f32>,
) -> bool {
    let g = Vector3::from(physics.gravity);
    let Some(down) = g.try_normalize(1e-9) else {
        return false;
    };
    let (lo, hi) = model.bounds;
    let floor = (0..8)
        .map(|i| {
            let c = Vector3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            );
            c.dot(&down)
        })
        .fold(f32::MIN, f32::max);
    hand.boxes(hand.max_width).iter().any(|b| {
        b.corners()
            .iter()
            .any(|c| (object_from_hand * c).coords.dot(&down) > floor)
    })
}

/// Whether [`PhysicsConfig::table`] rejects the grasp `object_from_hand` (nominal object frame):
/// the open hand at the grasp or at the pre-grasp reaches below the table. A few corner checks,
/// cheap enough for the search to draw another genome instead.
pub fn table_rejects(
    model: &ObjectModel,
    hand: &PandaHand,
    physics: &PhysicsConfig,
    object_from_hand: &Isometry3<f32>,
) -> bool {
    if !physics.table {
        return false;
    }
    below_table(model, hand, physics, object_from_hand)
        || below_table(model, hand, physics, &pre_grasp(physics, object_from_hand))
}

/// The pre-grasp pose: `approach_distance` back along the approach (hand -z) from `grasp`.
fn pre_grasp(physics: &PhysicsConfig, grasp: &Isometry3<f32>) -> Isometry3<f32> {
    grasp * Translation3::new(0.0, 0.0, -physics.approach_distance)
}

/// Whether the open hand, moved straight along its approach (hand +z) from
/// `approach_distance` back to the grasp pose, touches the object's collision mesh on the way.
pub fn approach_blocked(
    model: &ObjectModel,
    hand: &PandaHand,
    physics: &PhysicsConfig,
    world_from_object: &Isometry3<f32>,
    world_from_hand: &Isometry3<f32>,
) -> bool {
    let object_pose = pose_from_isometry(world_from_object);
    let start = pre_grasp(physics, world_from_hand);
    let direction = world_from_hand.rotation * Vector3::z();
    // Stop short of the grasp pose by the contact margin: the pads start right at the object.
    let travel = (physics.approach_distance - SWEEP_MARGIN).max(0.0);
    hand.boxes(hand.max_width).iter().any(|b| {
        let options = query::ShapeCastOptions {
            max_time_of_impact: travel,
            stop_at_penetration: true,
            ..Default::default()
        };
        query::cast_shapes(
            &box_pose(&start, b),
            Vector::new(direction.x, direction.y, direction.z),
            &cuboid(b),
            &object_pose,
            Vector::ZERO,
            model.shape.as_ref(),
            options,
        )
        .map(|hit| hit.is_some())
        .unwrap_or(true)
    })
}

/// The exact sweep of the closing fingers: how far (m) each finger (+y, -y) travels from the
/// open hand towards the other side before its box first touches the object, `None` where
/// it meets nothing over its whole travel (half the stroke). A finger only moves along the
/// closing axis until it touches the object, so these distances are where the simulated
/// closing would first make contact.
pub fn finger_sweep(
    model: &ObjectModel,
    hand: &PandaHand,
    world_from_object: &Isometry3<f32>,
    world_from_hand: &Isometry3<f32>,
) -> [Option<f32>; 2] {
    let object_pose = pose_from_isometry(world_from_object);
    SIDES.map(|side| {
        let b = hand.finger_box(hand.max_width, side);
        let direction = world_from_hand.rotation * Vector3::y() * (-side);
        let options = query::ShapeCastOptions {
            max_time_of_impact: hand.finger_travel(),
            stop_at_penetration: true,
            ..Default::default()
        };
        query::cast_shapes(
            &box_pose(world_from_hand, &b),
            Vector::new(direction.x, direction.y, direction.z),
            &cuboid(&b),
            &object_pose,
            Vector::ZERO,
            model.shape.as_ref(),
            options,
        )
        .ok()
        .flatten()
        .map(|hit| hit.time_of_impact)
    })
}

/// Narrowest opening that still holds something between the pads (m).
const MIN_WIDTH: f32 = 2e-4;

/// Steps both fingers must press with the opening within [`STALL_RANGE`] for the closing to
/// end (50 ms at the default step).
const STALL_STEPS: usize = 6;

/// Largest change of the opening (m) over [`STALL_STEPS`] pressed steps that counts as stalled.
const STALL_RANGE: f32 = 3.0e-4;

/// Clearance kept when the fingers are started at their first contact (m).
const SWEEP_MARGIN: f32 = 0.001;

/// The object's collision shape for one episode, and its pose in the object's frame
/// (`object_from_collider`).
///
/// With [`PhysicsConfig::tight_finger_triangles`], the model's own shape, shared: the finger
/// dispatcher prunes the mesh's BVH by the finger's oriented box, wherever the mesh is turned.
/// Otherwise rapier finds the triangles a finger may touch from the finger's bounding box in
/// the mesh's frame, where a tilted finger's box is loose and holds hundreds of triangles (each
/// one a cuboid-triangle manifold per step): the mesh is copied with its vertices in the hand's
/// frame at the grasp pose, where the box is tight. A convex shape (no mesh) is used as it is.
fn episode_shape(
    model: &ObjectModel,
    physics: &PhysicsConfig,
    object_from_hand: &Isometry3<f32>,
) -> (Isometry3<f32>, SharedShape) {
    match model.shape.as_trimesh() {
        Some(mesh) if !physics.tight_finger_triangles => {
            let mut mesh = mesh.clone();
            mesh.transform_vertices(&pose_from_isometry(&object_from_hand.inverse()));
            (*object_from_hand, SharedShape::new(mesh))
        }
        _ => (Isometry3::identity(), model.shape.clone()),
    }
}

/// Collision groups per episode: four (fingers, object mesh, palm, object hull), so eight
/// slots have groups of their own; slot `k` shares those of slot `k % 8`, 16 m away along x,
/// beyond the reach of the broad phase.
const GROUPS_PER_SLOT: u32 = 4;

/// Slots with collision groups of their own.
const GROUP_SLOTS: usize = (32 / GROUPS_PER_SLOT) as usize;

/// Most episodes [`simulate_batch`] shakes side by side in one world.
pub const MAX_LANES: usize = GROUP_SLOTS;

/// Episodes closing side by side for each one shaking. Most closings end before the shake, or
/// take fewer steps than it: on the mug, 46 % of the random 6-DoF poses that pass the
/// pre-checks reach the shake, after about 36 closing steps, for 57 steps of shake. With as many
/// lanes closing as shaking, the shaking world was starved (5.2 of 8 lanes filled); with twice
/// as many, 2,048 such poses take 9 % fewer instructions (BENCHMARKS.md, "QD archive").
pub const CLOSING_LANES_PER_LANE: usize = 2;

/// A world with the episode's solver settings, in the hands' frames: no gravity of its own
/// (each object gets gravity, turned into its hand's axes, with the hand's inertial loads once
/// its shake begins).
fn new_world(physics: &PhysicsConfig, dt: f32, substeps: usize) -> PhysicsWorld {
    let mut world = PhysicsWorld::new();
    if physics.tight_finger_triangles {
        world.narrow_phase = NarrowPhase::with_query_dispatcher(finger_query_dispatcher());
    }
    world.gravity = Vector::ZERO;
    let p = &mut world.integration_parameters;
    p.dt = dt;
    p.num_solver_iterations = substeps.max(1);
    p.max_ccd_substeps = 0;
    p.contact_softness = SpringCoefficients::new(physics.contact_hz, physics.contact_damping);
    p.static_contact_softness = p.contact_softness;
    p.normalized_prediction_distance = physics.prediction_distance;
    p.contact_recycling = physics.contact_recycle_distance > 0.0;
    p.normalized_contact_recycle_distance = physics.contact_recycle_distance;
    p.normalized_allowed_linear_error = 0.001;
    p.contact_clustering = physics.contact_clustering;
    p.num_internal_stabilization_iterations = physics.stabilization_iterations;
    p.friction_in_bias_pass = physics.friction_in_bias_pass;
    world
}

/// An episode's bodies as they move, in the hand's frame: what is needed to build them in a
/// world (at the start, or to carry a closed grasp into the world that shakes it).
#[derive(Clone)]
struct SceneState {
    hand_from_object: Isometry3<f32>,
    /// The object's collision shape for the episode and its pose in the object's frame
    /// ([`episode_shape`], made on first insertion, then shared).
    collision_shape: Option<(Isometry3<f32>, SharedShape)>,
    /// Velocity of the object's centre of mass (m/s) and its angular velocity (rad/s).
    object_linvel: Vector3<f32>,
    object_angvel: Vector3<f32>,
    /// Opening of each finger (m), as [`Scene::finger_openings`].
    openings: [f32; 2],
    /// Closing speed of the driven finger (m/s).
    finger_closing_speed: f32,
    friction: f32,
    /// Whether the fingers are closing (the object damped by its support) or it is held.
    closing: bool,
}

/// The bodies of one episode in a (possibly shared) world, simulated in the hand's frame: the
/// palm is fixed at the slot's origin, the object moves relative to it.
struct Scene {
    object: RigidBodyHandle,
    object_collider: ColliderHandle,
    palm: RigidBodyHandle,
    fingers: [RigidBodyHandle; 2],
    finger_colliders: [ColliderHandle; 2],
    /// The hand's pose in the world: the slot's origin, axis-aligned.
    world_from_hand: Isometry3<f32>,
    /// The object's collision shape as [`SceneState::collision_shape`].
    collision_shape: (Isometry3<f32>, SharedShape),
}

const SIDES: [f32; 2] = [1.0, -1.0];

/// Distance between the hands of two slots along the world's x axis (m): farther than any
/// object the hand holds, so that the broad phase never pairs two slots' bodies (those of
/// slots that share collision groups are 16 m apart).
const SLOT_SPACING: f32 = 2.0;

impl Scene {
    /// Inserts the hand at the origin of `slot` with its fingers at `state`'s openings and the
    /// object at `state`'s pose relative to it, in the collision groups of `slot`.
    fn insert(
        world: &mut PhysicsWorld,
        slot: usize,
        model: &ObjectModel,
        hand: &PandaHand,
        physics: &PhysicsConfig,
        state: &SceneState,
    ) -> Self {
        let hand_from_object = &state.hand_from_object;
        let friction = state.friction;
        // Fingers meet the object's collision mesh; the palm meets its convex hull; nothing
        // meets another slot's bodies.
        let base = (slot % GROUP_SLOTS) as u32 * GROUPS_PER_SLOT;
        let bit = |k: u32| Group::from_bits_retain(1 << (base + k));
        let groups =
            |member, filter| InteractionGroups::new(member, filter, InteractionTestMode::And);
        let finger_groups = groups(bit(0), bit(1));
        let object_groups = groups(bit(1), bit(0));
        let palm_groups = groups(bit(2), bit(3));
        let hull_groups = groups(bit(3), bit(2));
        let world_from_hand = Isometry3::from_parts(
            Translation3::new(slot as f32 * SLOT_SPACING, 0.0, 0.0),
            UnitQuaternion::identity(),
        );

        let mut mass_properties = model.mass_properties;
        if mass_properties.mass() < physics.min_mass {
            mass_properties.set_mass(physics.min_mass, true);
        }
        let damping = if state.closing {
            physics.closing_damping
        } else {
            0.0
        };
        let object_body = RigidBodyBuilder::dynamic()
            .pose(pose_from_isometry(&(world_from_hand * hand_from_object)))
            .additional_mass_properties(mass_properties)
            .linvel(vec_from_vector(&state.object_linvel))
            .angvel(vec_from_vector(&state.object_angvel))
            .linear_damping(damping)
            .angular_damping(damping)
            .can_sleep(false)
            .build();
        let (object_from_collider, shape) = state
            .collision_shape
            .clone()
            .unwrap_or_else(|| episode_shape(model, physics, &hand_from_object.inverse()));
        let object_col = ColliderBuilder::new(shape)
            .position(pose_from_isometry(&object_from_collider))
            .density(0.0)
            .friction(friction)
            .collision_groups(object_groups)
            .build();
        let (object, object_collider) = world.insert(object_body, object_col);
        let hull_col = ColliderBuilder::new(model.hull.clone())
            .density(0.0)
            .friction(friction)
            .collision_groups(hull_groups)
            .build();
        world.insert_collider(hull_col, Some(object));

        let palm_box = hand.palm_box();
        let palm_body = RigidBodyBuilder::fixed()
            .pose(pose_from_isometry(&world_from_hand))
            .build();
        let palm_col = ColliderBuilder::cuboid(
            palm_box.half_extents.x,
            palm_box.half_extents.y,
            palm_box.half_extents.z,
        )
        .translation(vec_from_point(&palm_box.center))
        .friction(friction)
        .collision_groups(palm_groups)
        .build();
        let (palm, _) = world.insert(palm_body, palm_col);

        // The Panda's fingers are coupled by a rack and pinion: one opening, shared. Finger +y
        // is a dynamic body free to slide along the closing axis only (every other axis
        // locked, as the hand's guide holds it), driven by the gripper's motor; finger -y
        // mirrors its opening kinematically every step. The squeeze is force-limited while
        // the pair cannot slide sideways together, as with the real mechanism.
        let mut fingers = [palm; 2];
        let mut finger_colliders = [object_collider; 2];
        for (k, side) in SIDES.into_iter().enumerate() {
            let b = hand.finger_box(2.0 * state.openings[k], side);
            let pose = pose_from_isometry(&(world_from_hand * Translation3::from(b.center.coords)));
            let body = if k == 0 {
                RigidBodyBuilder::dynamic()
                    .linvel(Vector::new(0.0, -side * state.finger_closing_speed, 0.0))
                    .locked_axes(
                        LockedAxes::ROTATION_LOCKED
                            | LockedAxes::TRANSLATION_LOCKED_X
                            | LockedAxes::TRANSLATION_LOCKED_Z,
                    )
            } else {
                RigidBodyBuilder::kinematic_position_based()
            }
            .pose(pose)
            .can_sleep(false)
            .build();
            let col = ColliderBuilder::cuboid(b.half_extents.x, b.half_extents.y, b.half_extents.z)
                .mass(hand.finger_mass)
                .friction(friction)
                .collision_groups(finger_groups)
                .build();
            let (finger, finger_col) = world.insert(body, col);
            fingers[k] = finger;
            finger_colliders[k] = finger_col;
            if k == 0 {
                // The gripper's motor and end stops, on the one axis the finger is free on:
                // closing at the hand's speed with at most the force limit. The body's locked
                // axes hold the rest, so the joint has no locked rows.
                let closed = hand.finger_box(0.0, side);
                let motor = GenericJointBuilder::new(JointAxesMask::empty())
                    .local_anchor1(vec_from_point(&closed.center))
                    .local_anchor2(Vector::ZERO)
                    .limits(JointAxis::LinY, [0.0, hand.finger_travel()])
                    .motor_model(JointAxis::LinY, MotorModel::ForceBased)
                    .motor_velocity(JointAxis::LinY, -hand.finger_speed, 1.0e4)
                    .motor_max_force(JointAxis::LinY, hand.max_force)
                    .contacts_enabled(false)
                    .build();
                world.insert_impulse_joint(palm, finger, motor);
            }
        }
        // Rapier derives a new body's mass and inertia from its colliders during its first
        // step; the loads of that step (`Scene::load`) need them now.
        let colliders = &world.colliders;
        for body in [object, fingers[0]] {
            if let Some(body) = world.bodies.get_mut(body) {
                body.recompute_mass_properties_from_colliders(colliders);
            }
        }
        Self {
            object,
            object_collider,
            palm,
            fingers,
            finger_colliders,
            world_from_hand,
            collision_shape: (
                object_from_collider,
                world.colliders[object_collider].shared_shape().clone(),
            ),
        }
    }

    /// The bodies' state, to rebuild them in another world.
    fn state(&self, world: &PhysicsWorld, hand: &PandaHand, friction: f32) -> SceneState {
        let object = &world.bodies[self.object];
        SceneState {
            hand_from_object: self.world_from_hand.inverse() * self.object_pose(world),
            collision_shape: Some(self.collision_shape.clone()),
            object_linvel: vector_from_vec(object.linvel()),
            object_angvel: vector_from_vec(object.angvel()),
            openings: self.finger_openings(world, hand),
            finger_closing_speed: -SIDES[0] * world.bodies[self.fingers[0]].linvel().y,
            friction,
            closing: false,
        }
    }

    /// Takes the episode's bodies and colliders out of `world`.
    fn remove(&self, world: &mut PhysicsWorld) {
        for body in [self.object, self.palm, self.fingers[0], self.fingers[1]] {
            world.remove_body(body);
        }
    }

    fn palm_pose(&self, world: &PhysicsWorld) -> Isometry3<f32> {
        isometry_from_pose(world.bodies[self.palm].position())
    }

    fn object_pose(&self, world: &PhysicsWorld) -> Isometry3<f32> {
        isometry_from_pose(world.bodies[self.object].position())
    }

    /// Opening of each finger (m): its pad's distance from the TCP plane.
    fn finger_openings(&self, world: &PhysicsWorld, hand: &PandaHand) -> [f32; 2] {
        let palm = world.bodies[self.palm].position();
        let mut out = [0.0; 2];
        for (k, side) in SIDES.into_iter().enumerate() {
            let p = palm.inverse_transform_point(world.bodies[self.fingers[k]].translation());
            out[k] = side * p.y - 0.5 * hand.finger_thickness;
        }
        out
    }

    /// Moves the mirrored finger to the mean of the two openings, less the step the driven
    /// finger closes by while it presses nothing (`driven_presses`: the caller knows, since a
    /// grasp just carried into a world has no contacts there yet).
    ///
    /// The rack and pinion keeps both openings equal. Copying the driven finger's opening
    /// (one step late) made an object held off-centre by `c` sit at `-c` after the next step, and
    /// at `c` again after the one after: a two-step oscillation that never decays (the openings
    /// swapped between 0.4 and 1.2 mm each step on a 1.5 mm blade, the force between 40 and
    /// 70 N). The mean centres the pair within a step; the free closing step keeps the mirror
    /// level with the driven finger while it closes on air.
    fn drive(&self, world: &mut PhysicsWorld, hand: &PandaHand, driven_presses: bool) {
        let [driven, mirrored] = self.finger_openings(world, hand);
        let free_step = if driven_presses {
            0.0
        } else {
            hand.finger_speed * world.integration_parameters.dt
        };
        let q = (0.5 * (driven + mirrored) - free_step).max(0.0);
        let b = hand.finger_box(2.0 * q, SIDES[1]);
        let target = self.world_from_hand * Translation3::from(b.center.coords);
        if let Some(body) = world.bodies.get_mut(self.fingers[1]) {
            body.set_next_kinematic_position(pose_from_isometry(&target));
        }
    }

    /// Sets the hand's inertial loads of the next step (`frame`; none while the fingers close
    /// with the hand at rest and gravity off) on the object and the driven finger.
    fn load(&self, world: &mut PhysicsWorld, frame: Option<&FrameStep>) {
        let origin = self.world_from_hand.translation.vector.cast::<f64>();
        let inertial = |body: &RigidBody| {
            let com = vector_from_vec(body.center_of_mass()).cast::<f64>() - origin;
            let velocity = vector_from_vec(body.linvel()).cast::<f64>();
            (com, velocity)
        };
        if let Some(body) = world.bodies.get_mut(self.fingers[0]) {
            let force = frame.map_or(Vector3::zeros(), |frame| {
                let (com, velocity) = inertial(body);
                frame
                    .force(f64::from(body.mass()), &com, &velocity)
                    .cast::<f32>()
            });
            body.reset_forces(false);
            body.add_force(vec_from_vector(&force), false);
        }
        if let Some(body) = world.bodies.get_mut(self.object) {
            body.reset_forces(false);
            body.reset_torques(false);
            if let Some(frame) = frame {
                let (com, velocity) = inertial(body);
                let mprops = &body.mass_properties().local_mprops;
                let principal = vector_from_vec(mprops.principal_inertia()).cast::<f64>();
                let world_from_principal = (rotation_from_quat(body.rotation())
                    * rotation_from_quat(&mprops.principal_inertia_local_frame))
                .cast::<f64>()
                .to_rotation_matrix();
                let inertia = world_from_principal.matrix()
                    * Matrix3::from_diagonal(&principal)
                    * world_from_principal.matrix().transpose();
                let angvel = vector_from_vec(body.angvel()).cast::<f64>();
                let mass = f64::from(body.mass());
                body.add_force(
                    vec_from_vector(&frame.force(mass, &com, &velocity).cast::<f32>()),
                    false,
                );
                body.add_torque(
                    vec_from_vector(&frame.torque(&inertia, &angvel).cast::<f32>()),
                    false,
                );
            }
        }
    }

    fn pair<'w>(&self, world: &'w PhysicsWorld, k: usize) -> Option<&'w ContactPair> {
        world.contact_pair(self.object_collider, self.finger_colliders[k])
    }

    /// Force (N) a finger presses the object with along the closing axis: the normal impulses
    /// of the contacts the solver used this step (summed over its substeps), as vectors along
    /// their manifold normals, divided by the step, projected on the hand's closing axis.
    ///
    /// Only the points that are solver contacts this step count: a manifold can hold more
    /// points than the solver takes, and rapier leaves the impulse of a point it skipped at
    /// the value of the last step it was solved (`ContactPair::total_impulse` adds those stale
    /// impulses, which read 4-10 % above the motor limit on a test box). Summing magnitudes
    /// instead of vectors would count the oblique contacts at the edges of the object's convex
    /// pieces more than once.
    fn finger_force(&self, world: &PhysicsWorld, k: usize) -> f32 {
        let Some(pair) = self.pair(world, k) else {
            return 0.0;
        };
        let closing = world.bodies[self.palm].rotation().mul_vec3(Vector::Y);
        let mut impulse = Vector::ZERO;
        for m in pair.solver_manifolds() {
            for c in &m.data.solver_contacts {
                let id = (c.contact_id[0] & !NEW_CONTACT_BIT) as usize;
                if let Some(point) = m.points.get(id) {
                    impulse += m.data.normal * point.data.impulse;
                }
            }
        }
        impulse.dot(closing).abs() / world.integration_parameters.dt
    }

    fn pressing(&self, world: &PhysicsWorld, k: usize) -> bool {
        self.finger_force(world, k) > 1e-3
    }

    /// World contact points of finger `k` on the object (finger side).
    fn contact_points(&self, world: &PhysicsWorld, k: usize, out: &mut Vec<Vector>) {
        let Some(pair) = self.pair(world, k) else {
            return;
        };
        let finger_col = self.finger_colliders[k];
        let finger_is_1 = pair.collider1 == finger_col;
        let pose = *world.colliders[finger_col].position();
        for m in pair.manifolds() {
            for c in &m.points {
                if c.dist <= 0.001 {
                    let local = if finger_is_1 { c.local_p1 } else { c.local_p2 };
                    out.push(pose.transform_point(local));
                }
            }
        }
    }

    fn deepest(&self, world: &PhysicsWorld, k: usize) -> f32 {
        self.pair(world, k)
            .and_then(|p| p.find_deepest_contact().map(|(_, c)| c.dist))
            .unwrap_or(0.0)
    }

    /// Rapier's penetration against parry's own distance: both a too-deep contact and a deep
    /// contact that parry says is apart are untrusted.
    fn penetration_anomaly(
        &self,
        world: &PhysicsWorld,
        hand: &PandaHand,
        physics: &PhysicsConfig,
    ) -> bool {
        for k in 0..2 {
            if self.deepest(world, k) < -physics.max_penetration {
                return true;
            }
            // Parry: the finger shrunk by the tolerance must not overlap the object.
            let b = hand.finger_box(0.0, SIDES[k]);
            let shrunk = Cuboid::new(Vector::new(
                (b.half_extents.x - physics.max_penetration).max(1e-4),
                (b.half_extents.y - physics.max_penetration).max(1e-4),
                (b.half_extents.z - physics.max_penetration).max(1e-4),
            ));
            let finger_pose = world.bodies[self.fingers[k]].position();
            // Checked against the collision mesh the solver used: this guards against the
            // solver and parry's geometry disagreeing, not against the decimation error.
            let object = &world.colliders[self.object_collider];
            let overlap =
                query::intersection_test(finger_pose, &shrunk, object.position(), object.shape())
                    .map(|r| r.intersecting)
                    .unwrap_or(false);
            if overlap {
                return true;
            }
        }
        false
    }
}

/// The pre-checks of an episode, without simulating it: the status it is rejected with (table,
/// inside, open-hand collision, blocked approach, fingers that sweep past the object), or how
/// far the first finger travels before it touches the object (m, exact sweep).
///
/// [`simulate_batch`] runs them itself; a caller that runs them first can fill the worlds'
/// lanes with the episodes that pass.
pub fn first_touch(
    model: &ObjectModel,
    hand: &PandaHand,
    physics: &PhysicsConfig,
    spec: &EpisodeSpec,
) -> Result<f32, GraspStatus> {
    let lab_from_hand = spec.object_from_hand;
    let lab_from_object = &spec.world_from_object;
    if table_rejects(model, hand, physics, &lab_from_hand) {
        return Err(GraspStatus::Table);
    }
    if let Some(status) = precheck(model, hand, lab_from_object, &lab_from_hand) {
        return Err(status);
    }
    if physics.table && approach_blocked(model, hand, physics, lab_from_object, &lab_from_hand) {
        return Err(GraspStatus::Approach);
    }
    // Exact sweep: a grasp whose fingers meet nothing over their travel closes on air. Else
    // the fingers start (moving) where the first of them touches, less a margin: until then
    // nothing touches the free object in zero gravity, so the skipped free travel changes
    // nothing but the time it takes.
    let sweep = finger_sweep(model, hand, lab_from_object, &lab_from_hand);
    sweep
        .iter()
        .flatten()
        .copied()
        .reduce(f32::min)
        .ok_or(GraspStatus::Miss)
}

/// One grasp to simulate: the grasp `object_from_hand` in the object's nominal frame (the hand
/// goes there in the world), the object placed at `world_from_object` (identity for the nominal
/// episode, a perturbed pose for a noisy replay), and the friction coefficient.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeSpec {
    /// The grasp, in the object's nominal frame.
    pub object_from_hand: Isometry3<f32>,
    /// Where the object is in the world.
    pub world_from_object: Isometry3<f32>,
    /// Friction coefficient of every contact.
    pub friction: f32,
    /// The shake stops, [`GraspStatus::Outclassed`], once the object has slipped this far (m):
    /// the grasp can no longer beat the elite it would replace. Infinite to shake to the end.
    pub slip_limit: f32,
}

/// Length of the hold at the end of the shake over which F is averaged (s).
const HOLD_TIME_S: f32 = 0.1;

/// Where an episode is between two steps of its world.
enum Phase {
    /// The fingers close; `step` steps of at most the closing time are done.
    Closing {
        step: u32,
        /// Widths of the last STALL_STEPS steps while both fingers pressed (a ring).
        pressed_widths: [f32; STALL_STEPS],
        pressed_steps: usize,
    },
    /// Lift, shake and hold with gravity on.
    Shaking {
        motion: Box<HandMotion>,
        hand_from_object0: Isometry3<f32>,
        /// Time since the lift began (s), at the start of the next step.
        t: f64,
        lost: u32,
        hold: u32,
        hold_force: f32,
    },
}

/// A grasp whose fingers have closed on the object, between the world that closes the hand
/// and the world that shakes it.
struct Closed {
    state: SceneState,
    lab_from_hand: Isometry3<f32>,
    slip_limit: f32,
    outcome: GraspOutcome,
}

/// What a step did to an episode.
enum Progress {
    /// It goes on in this world.
    Running,
    /// The fingers have closed on the object: the shake goes on in the shaking world.
    Closed(Box<Closed>),
    /// It is over.
    Done(GraspOutcome),
}

/// One grasp episode as a state machine over the steps of a world it may share with others:
/// [`Episode::start`] sets up the first closing step, [`Episode::resume`] the first shaking
/// step of a closed grasp, and [`Episode::after_step`] reads a step's result and sets up the
/// next one, until the outcome is known.
struct Episode {
    scene: Scene,
    /// The grasp: the hand's pose in the lab, where the object is at `world_from_object`.
    lab_from_hand: Isometry3<f32>,
    friction: f32,
    slip_limit: f32,
    phase: Phase,
    outcome: GraspOutcome,
}

impl Episode {
    /// Runs the pre-checks; a grasp rejected by them returns its outcome, else its bodies are
    /// inserted in `slot` of `world`, ready for the first closing step.
    fn start(
        world: &mut PhysicsWorld,
        slot: usize,
        model: &ObjectModel,
        hand: &PandaHand,
        physics: &PhysicsConfig,
        spec: &EpisodeSpec,
    ) -> Result<Self, GraspOutcome> {
        let lab_from_hand = spec.object_from_hand;
        let lab_from_object = &spec.world_from_object;
        let first = first_touch(model, hand, physics, spec).map_err(GraspOutcome::rejected)?;
        let opening = (hand.finger_travel() - (first - SWEEP_MARGIN).max(0.0)).max(0.0);
        let state = SceneState {
            hand_from_object: lab_from_hand.inverse() * lab_from_object,
            collision_shape: None,
            object_linvel: Vector3::zeros(),
            object_angvel: Vector3::zeros(),
            openings: [opening; 2],
            finger_closing_speed: hand.finger_speed,
            friction: spec.friction,
            closing: true,
        };
        let scene = Scene::insert(world, slot, model, hand, physics, &state);
        scene.drive(world, hand, false);
        scene.load(world, None);
        Ok(Self {
            scene,
            lab_from_hand,
            friction: spec.friction,
            slip_limit: spec.slip_limit,
            phase: Phase::Closing {
                step: 0,
                pressed_widths: [0.0; STALL_STEPS],
                pressed_steps: 0,
            },
            outcome: GraspOutcome {
                status: GraspStatus::NoContact,
                width: 0.0,
                contact: Point3::origin(),
                force: 0.0,
                slip: 0.0,
                steps: 0,
            },
        })
    }

    /// Inserts a closed grasp in `slot` of the shaking `world`, ready for the first step of
    /// its lift.
    fn resume(
        world: &mut PhysicsWorld,
        slot: usize,
        model: &ObjectModel,
        hand: &PandaHand,
        physics: &PhysicsConfig,
        closed: &Closed,
    ) -> Result<Self, GraspOutcome> {
        let scene = Scene::insert(world, slot, model, hand, physics, &closed.state);
        let mut episode = Self {
            phase: Phase::Shaking {
                motion: Box::new(HandMotion::new(physics, &closed.lab_from_hand.rotation)),
                hand_from_object0: closed.state.hand_from_object,
                t: 0.0,
                lost: 0,
                hold: 0,
                hold_force: 0.0,
            },
            scene,
            lab_from_hand: closed.lab_from_hand,
            friction: closed.state.friction,
            slip_limit: closed.slip_limit,
            outcome: closed.outcome.clone(),
        };
        match episode.prepare_shake_step(world, hand, physics) {
            Some(outcome) => {
                episode.scene.remove(world);
                Err(outcome)
            }
            None => Ok(episode),
        }
    }

    /// Reads the result of the step the world just took and sets up the next one.
    fn after_step(
        &mut self,
        world: &mut PhysicsWorld,
        hand: &PandaHand,
        physics: &PhysicsConfig,
    ) -> Progress {
        self.outcome.steps += 1;
        let scene = &self.scene;
        match &mut self.phase {
            Phase::Closing {
                step,
                pressed_widths,
                pressed_steps,
            } => {
                *step += 1;
                let q = scene.finger_openings(world, hand);
                let both_press = scene.pressing(world, 0) && scene.pressing(world, 1);
                let width = q[0] + q[1];
                let close_steps = (physics.close_time_s / physics.dt).ceil() as u32;
                // Closed on nothing: the pads meet (a thin part squeezed at the impact can read
                // a small width for a step or two, but then it is pressed).
                let mut closed = width < MIN_WIDTH && !both_press;
                // Stalled: both fingers have pressed for STALL_STEPS steps and the opening
                // stayed within STALL_RANGE over them (the pair may still sway sideways with
                // the object). A window rather than a speed: the pressed opening trembles by a
                // tenth of a millimetre from step to step.
                if !closed {
                    if both_press {
                        pressed_widths[*pressed_steps % STALL_STEPS] = width;
                        *pressed_steps += 1;
                        if *pressed_steps >= STALL_STEPS {
                            let (lo, hi) = pressed_widths
                                .iter()
                                .fold((f32::MAX, f32::MIN), |(lo, hi), &w| (lo.min(w), hi.max(w)));
                            closed = hi - lo < STALL_RANGE;
                        }
                    } else {
                        *pressed_steps = 0;
                    }
                }
                if closed || *step >= close_steps {
                    return self.finish_closing(world, hand, physics);
                }
                scene.drive(world, hand, scene.pressing(world, 0));
                Progress::Running
            }
            Phase::Shaking {
                hand_from_object0,
                lost,
                ..
            } => {
                let hand_from_object = scene.palm_pose(world).inverse() * scene.object_pose(world);
                self.outcome.slip = self.outcome.slip.max(
                    (hand_from_object.translation.vector - hand_from_object0.translation.vector)
                        .norm(),
                );
                if scene.pressing(world, 0) || scene.pressing(world, 1) {
                    *lost = 0;
                } else {
                    *lost += 1;
                }
                // Lost after as long without contact as `lost_steps` closing steps last.
                let lost_steps = (physics.lost_steps as f32 * physics.dt / physics.shake_dt)
                    .ceil()
                    .max(1.0) as u32;
                if *lost >= lost_steps || self.outcome.slip > 0.1 {
                    self.outcome.status = GraspStatus::Dropped;
                    return Progress::Done(self.outcome.clone());
                }
                if self.outcome.slip >= self.slip_limit {
                    self.outcome.status = GraspStatus::Outclassed;
                    return Progress::Done(self.outcome.clone());
                }
                match self.prepare_shake_step(world, hand, physics) {
                    Some(outcome) => Progress::Done(outcome),
                    None => Progress::Running,
                }
            }
        }
    }

    /// The fingers have stopped: records width and p_g, and hands the grasp over to the
    /// shaking world (or ends the episode if the fingers do not hold it).
    fn finish_closing(
        &mut self,
        world: &mut PhysicsWorld,
        hand: &PandaHand,
        physics: &PhysicsConfig,
    ) -> Progress {
        let scene = &self.scene;
        let q = scene.finger_openings(world, hand);
        let width = q[0] + q[1];
        self.outcome.width = width;
        if width < MIN_WIDTH || !(scene.pressing(world, 0) && scene.pressing(world, 1)) {
            return Progress::Done(self.outcome.clone());
        }
        // p_g: the midpoint of the two fingers' mean contact points (so that a finger with more
        // contact points does not pull it to its side).
        let mut centroids = [Vector::ZERO; 2];
        let mut points = Vec::new();
        for (k, c) in centroids.iter_mut().enumerate() {
            points.clear();
            scene.contact_points(world, k, &mut points);
            if points.is_empty() {
                return Progress::Done(self.outcome.clone());
            }
            *c = points.iter().fold(Vector::ZERO, |a, p| a + *p) / points.len() as f32;
        }
        let mean = 0.5 * (centroids[0] + centroids[1]);
        self.outcome.contact = scene.object_pose(world).inverse() * point_from_vec(mean);
        if scene.penetration_anomaly(world, hand, physics) {
            self.outcome.status = GraspStatus::Anomaly;
            return Progress::Done(self.outcome.clone());
        }
        Progress::Closed(Box::new(Closed {
            state: scene.state(world, hand, self.friction),
            lab_from_hand: self.lab_from_hand,
            slip_limit: self.slip_limit,
            outcome: self.outcome.clone(),
        }))
    }

    /// Sets up the next step of the lift and shake; after it, holds still for
    /// [`HOLD_TIME_S`] averaging F, then judges the grasp.
    fn prepare_shake_step(
        &mut self,
        world: &mut PhysicsWorld,
        hand: &PandaHand,
        physics: &PhysicsConfig,
    ) -> Option<GraspOutcome> {
        let scene = &self.scene;
        let Phase::Shaking {
            motion,
            t,
            hold,
            hold_force,
            ..
        } = &mut self.phase
        else {
            return None;
        };
        // A grasp just carried into this world has no contacts yet, but it closed with both
        // fingers pressing.
        let driven_presses = *t == 0.0 || scene.pressing(world, 0);
        let dt = f64::from(physics.shake_dt);
        let hold_steps = (HOLD_TIME_S / physics.shake_dt).round().max(1.0) as u32;
        let frame = if *t < motion.duration_s() {
            let frame = motion.step(*t, dt);
            *t += dt;
            frame
        } else {
            if *hold > 0 {
                *hold_force += 0.5 * (scene.finger_force(world, 0) + scene.finger_force(world, 1));
            }
            *hold += 1;
            if *hold > hold_steps {
                let hold_force = *hold_force / hold_steps as f32;
                return Some(self.judge(world, hand, physics, hold_force));
            }
            motion.at_rest()
        };
        scene.drive(world, hand, driven_presses);
        scene.load(world, Some(&frame));
        None
    }

    /// The outcome after the hold: held if both fingers still press the object, with F the
    /// clamping force averaged over the hold (`hold_force`).
    fn judge(
        &self,
        world: &PhysicsWorld,
        hand: &PandaHand,
        physics: &PhysicsConfig,
        hold_force: f32,
    ) -> GraspOutcome {
        let scene = &self.scene;
        let mut outcome = self.outcome.clone();
        let q = scene.finger_openings(world, hand);
        let held = scene.pressing(world, 0) && scene.pressing(world, 1) && q[0] + q[1] > MIN_WIDTH;
        if !held {
            outcome.status = GraspStatus::Dropped;
        } else if scene.penetration_anomaly(world, hand, physics) {
            outcome.status = GraspStatus::Anomaly;
        } else {
            outcome.force = hold_force;
            outcome.status = GraspStatus::Held;
        }
        outcome
    }
}

/// Simulates one grasp. `world_from_object` places the object (identity for the nominal
/// episode, a perturbed pose for a noisy replay); `object_from_hand` is the grasp, given in the
/// object's nominal frame, so the hand goes to `object_from_hand` in the world.
pub fn simulate(
    model: &ObjectModel,
    hand: &PandaHand,
    physics: &PhysicsConfig,
    object_from_hand: &Isometry3<f32>,
    world_from_object: &Isometry3<f32>,
    friction: f32,
) -> GraspOutcome {
    let spec = EpisodeSpec {
        object_from_hand: *object_from_hand,
        world_from_object: *world_from_object,
        friction,
        slip_limit: f32::INFINITY,
    };
    simulate_batch(model, hand, physics, &[spec], 1)
        .pop()
        .expect("one outcome per episode")
}

/// Episodes side by side in one world, one per slot, each with the index of its spec.
type Slots = Vec<Option<(usize, Episode)>>;

/// Steps `world` once if any slot holds an episode, and empties the slots whose episodes ended
/// or left the world, closed; `end` takes each one's index and how it left.
fn step_slots(
    world: &mut PhysicsWorld,
    slots: &mut Slots,
    hand: &PandaHand,
    physics: &PhysicsConfig,
    mut end: impl FnMut(usize, Progress),
) {
    if slots.iter().all(Option::is_none) {
        return;
    }
    world.step();
    for entry in slots.iter_mut() {
        let Some((i, episode)) = entry else { continue };
        match episode.after_step(world, hand, physics) {
            Progress::Running => {}
            left => {
                episode.scene.remove(world);
                end(*i, left);
                *entry = None;
            }
        }
    }
}

/// Simulates grasps side by side, each in its own slot so that they never touch; an episode
/// that ends makes room for the next. The fingers close in a world stepped at
/// [`PhysicsConfig::dt`], [`CLOSING_LANES_PER_LANE`] times `lanes` at a time; each closed grasp
/// queues for one of `lanes` slots (at most [`MAX_LANES`]) of a second world, stepped at
/// [`PhysicsConfig::shake_dt`], where it is lifted and shaken.
///
/// Why side by side: rapier packs contact constraints that share no body into SIMD lanes. One
/// episode's contacts all act on its object, so alone they fill one lane in four; side by
/// side, the episodes fill them. Each outcome is the same physics as [`simulate`]'s, but the
/// solver's order differs with the neighbours, so a grasp at the edge of holding can end
/// differently (as it can between two substep counts). For a given list and `lanes` the
/// outcomes are deterministic.
pub fn simulate_batch(
    model: &ObjectModel,
    hand: &PandaHand,
    physics: &PhysicsConfig,
    specs: &[EpisodeSpec],
    lanes: usize,
) -> Vec<GraspOutcome> {
    let lanes = lanes.clamp(1, MAX_LANES);
    let closing_lanes = CLOSING_LANES_PER_LANE * lanes;
    let mut outcomes: Vec<Option<GraspOutcome>> = vec![None; specs.len()];
    let mut closing_world = new_world(physics, physics.dt, physics.substeps);
    let mut shaking_world = new_world(physics, physics.shake_dt, physics.shake_substeps);
    let mut closing: Slots = (0..closing_lanes).map(|_| None).collect();
    let mut shaking: Slots = (0..lanes).map(|_| None).collect();
    // Closed grasps waiting for a slot of the shaking world, in the order they closed.
    let mut waiting: std::collections::VecDeque<(usize, Box<Closed>)> = Default::default();
    let mut next = 0;
    loop {
        for (slot, entry) in closing.iter_mut().enumerate() {
            while entry.is_none() && next < specs.len() {
                match Episode::start(&mut closing_world, slot, model, hand, physics, &specs[next]) {
                    Ok(episode) => *entry = Some((next, episode)),
                    Err(outcome) => outcomes[next] = Some(outcome),
                }
                next += 1;
            }
        }
        for (slot, entry) in shaking.iter_mut().enumerate() {
            while entry.is_none() {
                let Some((i, grasp)) = waiting.pop_front() else {
                    break;
                };
                match Episode::resume(&mut shaking_world, slot, model, hand, physics, &grasp) {
                    Ok(episode) => *entry = Some((i, episode)),
                    Err(outcome) => outcomes[i] = Some(outcome),
                }
            }
        }
        if closing.iter().chain(&shaking).all(Option::is_none) {
            break;
        }
        // Both worlds step in the same pass, so that one's last few episodes run while the
        // other is full.
        step_slots(
            &mut closing_world,
            &mut closing,
            hand,
            physics,
            |i, left| match left {
                Progress::Done(outcome) => outcomes[i] = Some(outcome),
                Progress::Closed(grasp) => waiting.push_back((i, grasp)),
                Progress::Running => {}
            },
        );
        step_slots(
            &mut shaking_world,
            &mut shaking,
            hand,
            physics,
            |i, left| {
                if let Progress::Done(outcome) = left {
                    outcomes[i] = Some(outcome);
                }
            },
        );
    }
    outcomes
        .into_iter()
        .map(|o| o.expect("every episode ends with an outcome"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qd::testutil::{box_mesh, object_from_mesh, top_down};

    /// Steps `world` and `episode` until the fingers have closed on the object.
    fn close(
        world: &mut PhysicsWorld,
        episode: &mut Episode,
        hand: &PandaHand,
        physics: &PhysicsConfig,
    ) -> Box<Closed> {
        loop {
            world.step();
            match episode.after_step(world, hand, physics) {
                Progress::Running => {}
                Progress::Closed(closed) => return closed,
                Progress::Done(outcome) => panic!("did not close: {outcome:?}"),
            }
        }
    }

    /// A slab out of the fingers' reach, at rest in the lab while the hand lifts and shakes
    /// (gravity off): seen from the hand it moves and turns by the frame's loads alone, and
    /// when the hand is back at its start orientation, lifted, the slab must be where it was
    /// in the lab, to the first-order error of loads evaluated once per step. Rapier turns it
    /// with its own gyroscopic torque; counting that torque again in the loads left it 0.27
    /// rad off at 1/60 s and 0.23 rad at 1/240 s. Loads read from the body before its first
    /// step (when rapier has not yet given it its colliders' mass) were zero for that step.
    #[test]
    fn a_body_turning_in_the_hand_frame_stays_put_in_the_lab() {
        // Three different moments of inertia, so that its gyroscopic torque is not zero.
        let object = object_from_mesh("slab", box_mesh(0.05, 0.02, 0.008), 500);
        let hand = PandaHand::default();
        // Beside the palm, 12 cm from the hand's origin (the TCP), tilted.
        let hand_from_object0 = Isometry3::from_parts(
            Translation3::new(0.12, 0.0, -0.02),
            UnitQuaternion::from_euler_angles(0.3, -0.7, 1.2),
        );
        // (angle off, distance off, largest turn relative to the hand) stepping at `dt`.
        let run = |dt: f32| {
            let physics = PhysicsConfig {
                gravity: [0.0; 3],
                shake_dt: dt,
                ..PhysicsConfig::default()
            };
            let model = ObjectModel::new(&object, physics.density).unwrap();
            let mut world = new_world(&physics, physics.shake_dt, physics.shake_substeps);
            let state = SceneState {
                hand_from_object: hand_from_object0,
                collision_shape: None,
                object_linvel: Vector3::zeros(),
                object_angvel: Vector3::zeros(),
                openings: [hand.finger_travel(); 2],
                finger_closing_speed: 0.0,
                friction: 1.0,
                closing: false,
            };
            let scene = Scene::insert(&mut world, 0, &model, &hand, &physics, &state);
            let motion = HandMotion::new(&physics, &UnitQuaternion::identity());
            let mut t = 0.0;
            let mut turned: f32 = 0.0;
            while t < motion.duration_s() {
                scene.load(&mut world, Some(&motion.step(t, f64::from(dt))));
                world.step();
                t += f64::from(dt);
                let hand_from_object = scene.world_from_hand.inverse() * scene.object_pose(&world);
                turned = turned.max(
                    hand_from_object0
                        .rotation
                        .angle_to(&hand_from_object.rotation),
                );
                assert!(world.contact_pairs().all(|p| !p.has_any_active_contact()));
            }
            let lift = Vector3::new(0.0, 0.0, physics.lift);
            let expected = Translation3::from(-lift) * hand_from_object0;
            let got = scene.world_from_hand.inverse() * scene.object_pose(&world);
            (
                expected.rotation.angle_to(&got.rotation),
                (expected.translation.vector - got.translation.vector).norm(),
                turned,
            )
        };
        let (angle, offset, turned) = run(1.0 / 60.0);
        let (finer_angle, finer_offset, _) = run(1.0 / 240.0);
        // The hand turned it by the shake's 0.1 rad.
        assert!(turned > 0.08, "turned by {turned} rad relative to the hand");
        // Measured: 0.026 rad and 15 mm at 1/60 s, 0.0027 rad and 2.6 mm at 1/240 s.
        assert!(angle < 0.05, "{angle} rad off at 1/60 s");
        assert!(
            finer_angle < 0.3 * angle,
            "{finer_angle} rad off at 1/240 s"
        );
        assert!(offset < 0.03, "{offset} m off at 1/60 s");
        assert!(
            finer_offset < 0.3 * offset,
            "{finer_offset} m off at 1/240 s"
        );
        assert!(
            finer_angle < 0.005 && finer_offset < 0.004,
            "{finer_angle} rad, {finer_offset} m"
        );
    }

    /// A grasp carried from the closing world into the shaking world has no contacts there
    /// before its first step: the mirrored finger must still take the mean of the openings,
    /// not close a free step on the object (1.7 mm at 1/60 s, a shove that set the object
    /// rocking).
    #[test]
    fn a_closed_grasp_enters_the_shaking_world_without_a_closing_step() {
        let object = object_from_mesh("box", box_mesh(0.02, 0.05, 0.03), 3000);
        let physics = PhysicsConfig::default();
        let model = ObjectModel::new(&object, physics.density).unwrap();
        let hand = PandaHand::default();
        // Top down, closing across the 40 mm width, TCP 15 mm below the top face.
        let spec = EpisodeSpec {
            object_from_hand: top_down(0.015, true),
            world_from_object: Isometry3::identity(),
            friction: 1.0,
            slip_limit: f32::INFINITY,
        };
        let mut closing_world = new_world(&physics, physics.dt, physics.substeps);
        let mut episode = Episode::start(&mut closing_world, 0, &model, &hand, &physics, &spec)
            .unwrap_or_else(|outcome| panic!("rejected: {outcome:?}"));
        let closed = close(&mut closing_world, &mut episode, &hand, &physics);
        let mut shaking_world = new_world(&physics, physics.shake_dt, physics.shake_substeps);
        let resumed = Episode::resume(&mut shaking_world, 0, &model, &hand, &physics, &closed)
            .unwrap_or_else(|outcome| panic!("not resumed: {outcome:?}"));
        let scene = &resumed.scene;
        let [driven, mirrored] = scene.finger_openings(&shaking_world, &hand);
        let palm = shaking_world.bodies[scene.palm].position();
        let target = shaking_world.bodies[scene.fingers[1]].next_position();
        let target_opening = SIDES[1] * palm.inverse_transform_point(target.translation).y
            - 0.5 * hand.finger_thickness;
        let mean = 0.5 * (driven + mirrored);
        assert!(
            (target_opening - mean).abs() < 1e-5,
            "mirror target {target_opening} m, mean opening {mean} m"
        );
    }
}
