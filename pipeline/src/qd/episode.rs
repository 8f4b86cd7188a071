//! One grasp episode in rapier3d: pre-checks with parry, close the coupled fingers under the
//! force limit on the free object, then lift and shake with gravity on.

use super::contact::finger_query_dispatcher;
use super::convert::{isometry_from_pose, point_from_vec, pose_from_isometry, vec_from_point};
use super::model::ObjectModel;
use crate::hand::{HandBox, PandaHand};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rapier3d::geometry::NEW_CONTACT_BIT;
use rapier3d::parry::query;
use rapier3d::parry::shape::Cuboid;
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

/// Settings of the simulated episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhysicsConfig {
    /// Time step (s).
    pub dt: f32,
    /// Solver substeps per step. The outcome of a grasp is only trusted once it no longer
    /// changes with more: at 8, a third to two thirds of the grasps that hold at 32 or 64
    /// were dropped (the pinched object kept sliding while the solver had not converged).
    /// With [`Self::friction_in_bias_pass`] and two [`Self::stabilization_iterations`], 16
    /// hold nine in ten of the grasps that 64 hold, at the cost of 24 without them.
    pub substeps: usize,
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
    /// Steps without any finger contact after which the object counts as lost.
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
            substeps: 16,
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
            GraspStatus::Held | GraspStatus::Dropped | GraspStatus::Anomaly
        )
    }

    fn rejected(status: GraspStatus) -> Self {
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

/// The object's collision shape for one episode, with its vertices expressed in the hand's
/// frame at the grasp pose, and that frame relative to the object (`object_from_collider`).
///
/// Rapier finds the triangles a finger may touch from the finger's bounding box in the mesh's
/// frame: in the object's frame a tilted finger's box is loose and held hundreds of triangles
/// (each one a cuboid-triangle manifold per step), in the hand's frame it is tight. A convex
/// shape (no mesh) is used as it is.
fn hand_aligned_shape(
    model: &ObjectModel,
    object_from_hand: &Isometry3<f32>,
) -> (Isometry3<f32>, SharedShape) {
    match model.shape.as_trimesh() {
        Some(mesh) => {
            let mut mesh = mesh.clone();
            mesh.transform_vertices(&pose_from_isometry(&object_from_hand.inverse()));
            (*object_from_hand, SharedShape::new(mesh))
        }
        None => (Isometry3::identity(), model.shape.clone()),
    }
}

/// Collision groups per episode: four (fingers, object mesh, palm, object hull), so at most
/// eight episodes share a world without touching each other.
const GROUPS_PER_SLOT: u32 = 4;

/// Most episodes [`simulate_batch`] runs side by side in one world.
pub const MAX_LANES: usize = (32 / GROUPS_PER_SLOT) as usize;

/// A world with the episode's solver settings; gravity is on, and each object feels it only
/// once its shake begins (its gravity scale goes from 0 to 1).
fn new_world(physics: &PhysicsConfig) -> PhysicsWorld {
    let mut world = PhysicsWorld::new();
    if physics.tight_finger_triangles {
        world.narrow_phase = NarrowPhase::with_query_dispatcher(finger_query_dispatcher());
    }
    let g = physics.gravity;
    world.gravity = Vector::new(g[0], g[1], g[2]);
    let p = &mut world.integration_parameters;
    p.dt = physics.dt;
    p.num_solver_iterations = physics.substeps.max(1);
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

/// The bodies of one episode in a (possibly shared) world.
struct Scene {
    object: RigidBodyHandle,
    object_collider: ColliderHandle,
    palm: RigidBodyHandle,
    fingers: [RigidBodyHandle; 2],
    finger_colliders: [ColliderHandle; 2],
}

const SIDES: [f32; 2] = [1.0, -1.0];

impl Scene {
    /// Inserts the object and the open hand into `world`, in the collision groups of `slot`.
    #[expect(clippy::too_many_arguments)]
    fn insert(
        world: &mut PhysicsWorld,
        slot: usize,
        model: &ObjectModel,
        hand: &PandaHand,
        physics: &PhysicsConfig,
        world_from_object: &Isometry3<f32>,
        world_from_hand: &Isometry3<f32>,
        friction: f32,
        width: f32,
    ) -> Self {
        // Fingers meet the object's collision mesh; the palm meets its convex hull; nothing
        // meets another slot's bodies.
        let base = slot as u32 * GROUPS_PER_SLOT;
        let bit = |k: u32| Group::from_bits_retain(1 << (base + k));
        let groups =
            |member, filter| InteractionGroups::new(member, filter, InteractionTestMode::And);
        let finger_groups = groups(bit(0), bit(1));
        let object_groups = groups(bit(1), bit(0));
        let palm_groups = groups(bit(2), bit(3));
        let hull_groups = groups(bit(3), bit(2));

        let mut mass_properties = model.mass_properties;
        if mass_properties.mass() < physics.min_mass {
            mass_properties.set_mass(physics.min_mass, true);
        }
        let object_body = RigidBodyBuilder::dynamic()
            .pose(pose_from_isometry(world_from_object))
            .additional_mass_properties(mass_properties)
            .linear_damping(physics.closing_damping)
            .angular_damping(physics.closing_damping)
            .gravity_scale(0.0)
            .can_sleep(false)
            .build();
        let (object_from_collider, shape) =
            hand_aligned_shape(model, &(world_from_object.inverse() * world_from_hand));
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
        let palm_body = RigidBodyBuilder::kinematic_position_based()
            .pose(pose_from_isometry(world_from_hand))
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
        // is a dynamic body on a prismatic joint whose motor closes at the hand's speed with
        // at most the force limit; finger -y mirrors its opening kinematically every step. The
        // squeeze is force-limited while the pair cannot slide sideways together, as with the
        // real mechanism.
        let mut fingers = [palm; 2];
        let mut finger_colliders = [object_collider; 2];
        for (k, side) in SIDES.into_iter().enumerate() {
            let b = hand.finger_box(width, side);
            let v = world_from_hand.rotation * Vector3::y() * (-side * hand.finger_speed);
            let pose = pose_from_isometry(&(world_from_hand * Translation3::from(b.center.coords)));
            let body = if k == 0 {
                RigidBodyBuilder::dynamic()
                    .linvel(Vector::new(v.x, v.y, v.z))
                    .gravity_scale(0.0)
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
                let closed = hand.finger_box(0.0, side);
                let prismatic = PrismaticJointBuilder::new(Vector::Y * side)
                    .local_anchor1(vec_from_point(&closed.center))
                    .local_anchor2(Vector::ZERO)
                    .limits([0.0, hand.finger_travel()])
                    .motor_model(MotorModel::ForceBased)
                    .motor_velocity(-hand.finger_speed, 1.0e4)
                    .motor_max_force(hand.max_force)
                    .contacts_enabled(false)
                    .build();
                world.insert_impulse_joint(palm, finger, prismatic);
            }
        }
        Self {
            object,
            object_collider,
            palm,
            fingers,
            finger_colliders,
        }
    }

    /// Takes the episode's bodies, colliders and joint out of `world`.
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

    /// Moves the mirrored finger, relative to where the palm will be after the next step
    /// (`palm_target`), to the mean of the two openings, less the step the driven finger closes
    /// by while it presses nothing.
    ///
    /// The rack and pinion keeps both openings equal. Copying the driven finger's opening
    /// (one step late) made an object held off-centre by `c` sit at `-c` after the next step, and
    /// at `c` again after the one after: a two-step oscillation that never decays (the openings
    /// swapped between 0.4 and 1.2 mm each step on a 1.5 mm blade, the force between 40 and
    /// 70 N). The mean centres the pair within a step; the free closing step keeps the mirror
    /// level with the driven finger while it closes on air.
    fn drive(&self, world: &mut PhysicsWorld, hand: &PandaHand, palm_target: &Isometry3<f32>) {
        let [driven, mirrored] = self.finger_openings(world, hand);
        let free_step = if self.pressing(world, 0) {
            0.0
        } else {
            hand.finger_speed * world.integration_parameters.dt
        };
        let q = (0.5 * (driven + mirrored) - free_step).max(0.0);
        let b = hand.finger_box(2.0 * q, SIDES[1]);
        let target = palm_target * Translation3::from(b.center.coords);
        if let Some(body) = world.bodies.get_mut(self.fingers[1]) {
            body.set_next_kinematic_position(pose_from_isometry(&target));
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

/// A smooth bump on [0, 1]: zero value and zero slope at both ends.
fn window(s: f32) -> f32 {
    let w = (std::f32::consts::PI * s).sin();
    w * w
}

/// The hand's pose during the shake, `t` seconds after it began, relative to `start`.
fn shake_pose(
    physics: &PhysicsConfig,
    start: &Isometry3<f32>,
    up: &Vector3<f32>,
    t: f32,
) -> Option<Isometry3<f32>> {
    let lift_time = physics.lift_time_s.max(1e-3);
    let tt = physics.shake_translation_period_s;
    let tr = physics.shake_rotation_period_s;
    let tau = std::f32::consts::TAU;
    let lift_s = (t / lift_time).min(1.0);
    let lift = up * (physics.lift * 0.5 * (1.0 - (std::f32::consts::PI * lift_s).cos()));
    let lifted = Translation3::from(lift) * start;
    let mut u = t - lift_time;
    if u < 0.0 {
        return Some(lifted);
    }
    let axes = [Vector3::x(), Vector3::y(), Vector3::z()];
    for axis in &axes {
        if u < tt {
            let s = u / tt;
            let d = axis * (physics.shake_translation * (tau * s).sin() * window(s) * 2.0);
            return Some(Translation3::from(d) * lifted);
        }
        u -= tt;
    }
    for axis in &axes {
        if u < tr {
            let s = u / tr;
            let a = physics.shake_rotation * (tau * s).sin() * window(s) * 2.0;
            let r = UnitQuaternion::from_scaled_axis(axis * a);
            return Some(lifted * r);
        }
        u -= tr;
    }
    None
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
}

/// Steps of the hold at the end of the shake over which F is averaged.
const HOLD_STEPS: u32 = 12;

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
        start: Isometry3<f32>,
        up: Vector3<f32>,
        hand_from_object0: Isometry3<f32>,
        t: f32,
        lost: u32,
        hold: u32,
        hold_force: f32,
    },
}

/// One grasp episode as a state machine over the steps of a world it may share with others:
/// [`Episode::start`] sets up the first step, [`Episode::after_step`] reads a step's result and
/// sets up the next one, until the outcome is known.
struct Episode {
    scene: Scene,
    world_from_hand: Isometry3<f32>,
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
        let world_from_hand = spec.object_from_hand;
        let world_from_object = &spec.world_from_object;
        if table_rejects(model, hand, physics, &world_from_hand) {
            return Err(GraspOutcome::rejected(GraspStatus::Table));
        }
        if let Some(status) = precheck(model, hand, world_from_object, &world_from_hand) {
            return Err(GraspOutcome::rejected(status));
        }
        if physics.table
            && approach_blocked(model, hand, physics, world_from_object, &world_from_hand)
        {
            return Err(GraspOutcome::rejected(GraspStatus::Approach));
        }
        // Exact sweep: a grasp whose fingers meet nothing over their travel closes on air. Else
        // the fingers start (moving) where the first of them touches, less a margin: until then
        // nothing touches the free object in zero gravity, so the skipped free travel changes
        // nothing but the time it takes.
        let sweep = finger_sweep(model, hand, world_from_object, &world_from_hand);
        let Some(first) = sweep.iter().flatten().copied().reduce(f32::min) else {
            return Err(GraspOutcome::rejected(GraspStatus::Miss));
        };
        let advance = (first - SWEEP_MARGIN).max(0.0);
        let width0 = (hand.max_width - 2.0 * advance).max(0.0);
        let scene = Scene::insert(
            world,
            slot,
            model,
            hand,
            physics,
            world_from_object,
            &world_from_hand,
            spec.friction,
            width0,
        );
        scene.drive(world, hand, &world_from_hand);
        Ok(Self {
            scene,
            world_from_hand,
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

    /// Reads the result of the step the world just took; returns the outcome once the episode
    /// is over, else sets up its next step.
    fn after_step(
        &mut self,
        world: &mut PhysicsWorld,
        hand: &PandaHand,
        physics: &PhysicsConfig,
    ) -> Option<GraspOutcome> {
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
                scene.drive(world, hand, &self.world_from_hand);
                None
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
                if *lost >= physics.lost_steps || self.outcome.slip > 0.1 {
                    self.outcome.status = GraspStatus::Dropped;
                    return Some(self.outcome.clone());
                }
                self.prepare_shake_step(world, hand, physics)
            }
        }
    }

    /// The fingers have stopped: records width and p_g, then starts the shake with gravity on
    /// and the object free (or ends the episode if the fingers do not hold it).
    fn finish_closing(
        &mut self,
        world: &mut PhysicsWorld,
        hand: &PandaHand,
        physics: &PhysicsConfig,
    ) -> Option<GraspOutcome> {
        let scene = &self.scene;
        let q = scene.finger_openings(world, hand);
        let width = q[0] + q[1];
        self.outcome.width = width;
        if width < MIN_WIDTH || !(scene.pressing(world, 0) && scene.pressing(world, 1)) {
            return Some(self.outcome.clone());
        }
        // p_g: the midpoint of the two fingers' mean contact points (so that a finger with more
        // contact points does not pull it to its side).
        let mut centroids = [Vector::ZERO; 2];
        let mut points = Vec::new();
        for (k, c) in centroids.iter_mut().enumerate() {
            points.clear();
            scene.contact_points(world, k, &mut points);
            if points.is_empty() {
                return Some(self.outcome.clone());
            }
            *c = points.iter().fold(Vector::ZERO, |a, p| a + *p) / points.len() as f32;
        }
        let mean = 0.5 * (centroids[0] + centroids[1]);
        self.outcome.contact = scene.object_pose(world).inverse() * point_from_vec(mean);
        if scene.penetration_anomaly(world, hand, physics) {
            self.outcome.status = GraspStatus::Anomaly;
            return Some(self.outcome.clone());
        }
        if let Some(body) = world.bodies.get_mut(scene.object) {
            body.set_linear_damping(0.0);
            body.set_angular_damping(0.0);
            body.set_gravity_scale(1.0, true);
        }
        let g = Vector3::from(physics.gravity);
        let up = if g.norm() > 0.0 {
            -g.normalize()
        } else {
            Vector3::z()
        };
        let start = scene.palm_pose(world);
        self.phase = Phase::Shaking {
            start,
            up,
            hand_from_object0: start.inverse() * scene.object_pose(world),
            t: 0.0,
            lost: 0,
            hold: 0,
            hold_force: 0.0,
        };
        self.prepare_shake_step(world, hand, physics)
    }

    /// Moves the hand along the shake for the next step; after the shake, holds still for
    /// [`HOLD_STEPS`] steps averaging F, then judges the grasp.
    fn prepare_shake_step(
        &mut self,
        world: &mut PhysicsWorld,
        hand: &PandaHand,
        physics: &PhysicsConfig,
    ) -> Option<GraspOutcome> {
        let scene = &self.scene;
        let Phase::Shaking {
            start,
            up,
            t,
            hold,
            hold_force,
            ..
        } = &mut self.phase
        else {
            return None;
        };
        *t += physics.dt;
        let target = match shake_pose(physics, start, up, *t) {
            Some(p) => p,
            None => {
                if *hold > 0 {
                    *hold_force +=
                        0.5 * (scene.finger_force(world, 0) + scene.finger_force(world, 1));
                }
                *hold += 1;
                if *hold > HOLD_STEPS {
                    let hold_force = *hold_force;
                    return Some(self.judge(world, hand, physics, hold_force));
                }
                scene.palm_pose(world)
            }
        };
        world
            .bodies
            .get_mut(scene.palm)
            .expect("palm body exists")
            .set_next_kinematic_position(pose_from_isometry(&target));
        scene.drive(world, hand, &target);
        None
    }

    /// The outcome after the hold: held if both fingers still press the object.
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
            // F: the clamping force averaged over the hold at the end of the shake.
            outcome.force = hold_force / HOLD_STEPS as f32;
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
    };
    simulate_batch(model, hand, physics, &[spec], 1)
        .pop()
        .expect("one outcome per episode")
}

/// Simulates grasps `lanes` at a time in one world (at most [`MAX_LANES`]), each in its own
/// collision groups so that they never touch; an episode that ends makes room for the next.
///
/// Why: rapier packs contact constraints that share no body into SIMD lanes. One episode's
/// contacts all act on its object, so alone they fill one lane in four; side by side, the
/// episodes fill them. Each outcome is the same physics as [`simulate`]'s, but the solver's
/// order differs with the neighbours, so a grasp at the edge of holding can end differently
/// (as it can between two substep counts). For a given list and `lanes` the outcomes are
/// deterministic.
pub fn simulate_batch(
    model: &ObjectModel,
    hand: &PandaHand,
    physics: &PhysicsConfig,
    specs: &[EpisodeSpec],
    lanes: usize,
) -> Vec<GraspOutcome> {
    let lanes = lanes.clamp(1, MAX_LANES);
    let mut outcomes: Vec<Option<GraspOutcome>> = vec![None; specs.len()];
    let mut world = new_world(physics);
    let mut slots: Vec<Option<(usize, Episode)>> = (0..lanes).map(|_| None).collect();
    let mut next = 0;
    loop {
        for (slot, entry) in slots.iter_mut().enumerate() {
            while entry.is_none() && next < specs.len() {
                match Episode::start(&mut world, slot, model, hand, physics, &specs[next]) {
                    Ok(episode) => *entry = Some((next, episode)),
                    Err(outcome) => outcomes[next] = Some(outcome),
                }
                next += 1;
            }
        }
        if slots.iter().all(Option::is_none) {
            break;
        }
        world.step();
        for entry in &mut slots {
            let Some((i, episode)) = entry else { continue };
            if let Some(outcome) = episode.after_step(&mut world, hand, physics) {
                episode.scene.remove(&mut world);
                outcomes[*i] = Some(outcome);
                *entry = None;
            }
        }
    }
    outcomes
        .into_iter()
        .map(|o| o.expect("every episode ends with an outcome"))
        .collect()
}
