//! The bodies of one episode in a (possibly shared) rapier world, in the hand's frame, and the
//! world's solver settings and collision groups.

use super::*;
use crate::qd::hull_triangle::hull_triangle_separation;

/// Narrowest opening that still holds something between the pads (m).
pub(super) const MIN_WIDTH: f32 = 2e-4;

/// Steps both fingers must press with the opening within [`STALL_RANGE`] for the closing to
/// end (50 ms at the default step).
pub(super) const STALL_STEPS: usize = 6;

/// Largest change of the opening (m) over [`STALL_STEPS`] pressed steps that counts as stalled.
pub(super) const STALL_RANGE: f32 = 3.0e-4;

/// Clearance kept when the fingers are started at their first contact (m).
pub(super) const SWEEP_MARGIN: f32 = 0.001;

/// The object's collision shape for one episode, and its pose in the object's frame
/// (`object_from_collider`).
///
/// With [`PhysicsConfig::tight_finger_triangles`], the model's own shape, shared: the finger
/// dispatcher prunes the mesh's BVH by the finger's oriented box, wherever the mesh is turned.
/// Otherwise rapier finds the triangles a finger may touch from the finger's bounding box in
/// the mesh's frame, where a tilted finger's box is loose and holds hundreds of triangles (each
/// one a cuboid-triangle manifold per step): the mesh is copied with its vertices in the hand's
/// frame at the grasp pose, where the box is tight. A convex shape (no mesh) is used as it is.
pub(super) fn episode_shape(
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
pub(super) const GROUPS_PER_SLOT: u32 = 4;

/// Slots with collision groups of their own.
pub(super) const GROUP_SLOTS: usize = (32 / GROUPS_PER_SLOT) as usize;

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
pub(super) fn new_world(physics: &PhysicsConfig, dt: f32, substeps: usize) -> PhysicsWorld {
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
    p.normalized_prediction_distance = physics.prediction_distance_m;
    p.contact_recycling = physics.contact_recycle_distance_m > 0.0;
    p.normalized_contact_recycle_distance = physics.contact_recycle_distance_m;
    p.normalized_allowed_linear_error = 0.001;
    p.contact_clustering = physics.contact_clustering;
    p.num_internal_stabilization_iterations = physics.stabilization_iterations;
    p.num_internal_pgs_iterations = physics.pgs_iterations.max(1);
    p.friction_in_bias_pass = physics.friction_in_bias_pass;
    world
}

/// An episode's bodies as they move, in the hand's frame: what is needed to build them in a
/// world (at the start, or to carry a closed grasp into the world that shakes it).
#[derive(Clone)]
pub(super) struct SceneState {
    pub(super) hand_from_object: Isometry3<f32>,
    /// The object's collision shape for the episode and its pose in the object's frame
    /// ([`episode_shape`], made on first insertion, then shared).
    pub(super) collision_shape: Option<(Isometry3<f32>, SharedShape)>,
    /// Velocity of the object's centre of mass (m/s) and its angular velocity (rad/s).
    pub(super) object_linvel: Vector3<f32>,
    pub(super) object_angvel: Vector3<f32>,
    /// Opening of each finger (m), as [`Scene::finger_openings`].
    pub(super) openings: [f32; 2],
    /// Closing speed of the driven finger (m/s).
    pub(super) finger_closing_speed: f32,
    pub(super) friction: f32,
    /// Whether the fingers are closing (the object damped by its support) or it is held.
    pub(super) closing: bool,
}

/// The bodies of one episode in a (possibly shared) world, simulated in the hand's frame: the
/// palm is fixed at the slot's origin, the object moves relative to it.
pub(super) struct Scene {
    pub(super) object: RigidBodyHandle,
    pub(super) object_collider: ColliderHandle,
    pub(super) palm: RigidBodyHandle,
    pub(super) fingers: [RigidBodyHandle; 2],
    pub(super) finger_colliders: [ColliderHandle; 2],
    /// The hand's pose in the world: the slot's origin, axis-aligned.
    pub(super) world_from_hand: Isometry3<f32>,
    /// The object's collision shape as [`SceneState::collision_shape`].
    pub(super) collision_shape: (Isometry3<f32>, SharedShape),
}

pub(super) const SIDES: [f32; 2] = [1.0, -1.0];

/// Whether the convex `shape` overlaps `object`'s surface. Against a mesh, triangle by
/// triangle: a hull by the separating-axis test of [`crate::qd::hull_triangle`] (the finger's
/// hull in a pinch: parry's GJK test reports overlaps there that its contact query denies),
/// any other shape by parry's convex-triangle test; against any other object, parry's test.
pub(super) fn overlaps(
    pose: &Pose,
    shape: &dyn Shape,
    object_pose: &Pose,
    object: &dyn Shape,
) -> bool {
    let Some(mesh) = object.as_trimesh() else {
        return query::intersection_test(pose, shape, object_pose, object)
            .map(|r| r.intersecting)
            .unwrap_or(false);
    };
    let mesh_from_shape = object_pose.inverse() * pose;
    let shape_from_mesh = mesh_from_shape.inverse();
    let hull = shape.as_convex_polyhedron();
    let bounds = shape.compute_aabb(&mesh_from_shape);
    let query_node = rapier3d::parry::partitioning::BvhNode::leaf(bounds, 0);
    mesh.bvh()
        .leaves(|node| node.intersects(&query_node))
        .filter(|&id| (id as usize) < mesh.num_triangles())
        .any(|id| {
            let triangle = mesh.triangle(id);
            match hull {
                Some(hull) => {
                    let tri = [triangle.a, triangle.b, triangle.c].map(|v| shape_from_mesh * v);
                    hull_triangle_separation(hull, tri, 0.0) < 0.0
                }
                None => {
                    query::intersection_test(&mesh_from_shape, shape, &Pose::IDENTITY, &triangle)
                        .map(|r| r.intersecting)
                        .unwrap_or(false)
                }
            }
        })
}

/// Distance between the hands of two slots along the world's x axis (m): farther than any
/// object the hand holds, so that the broad phase never pairs two slots' bodies (those of
/// slots that share collision groups are 16 m apart).
pub(super) const SLOT_SPACING: f32 = 2.0;

impl Scene {
    /// Inserts the hand at the origin of `slot` with its fingers at `state`'s openings and the
    /// object at `state`'s pose relative to it, in the collision groups of `slot`.
    pub(super) fn insert(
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
        if mass_properties.mass() < physics.min_mass_kg {
            mass_properties.set_mass(physics.min_mass_kg, true);
        }
        let damping = if state.closing {
            physics.closing_damping_per_s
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

        let hulls = hand_hulls();
        let palm_body = RigidBodyBuilder::fixed()
            .pose(pose_from_isometry(&world_from_hand))
            .build();
        let palm_col = ColliderBuilder::new(hulls.palm.clone())
            .position(pose_from_isometry(&palm_from_flange(hand)))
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
            let frame = finger_frame(hand, 2.0 * state.openings[k], k);
            let pose = pose_from_isometry(&(world_from_hand * frame));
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
            let (finger_from_shape, shape) = finger_shape(physics, hand, k);
            let col = ColliderBuilder::new(shape)
                .position(pose_from_isometry(&finger_from_shape))
                .mass(hand.finger_mass_kg)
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
                let closed = hand.finger_origin(0.0, side);
                let motor = GenericJointBuilder::new(JointAxesMask::empty())
                    .local_anchor1(vec_from_point(&closed))
                    .local_anchor2(Vector::ZERO)
                    .limits(JointAxis::LinY, [0.0, hand.finger_travel()])
                    .motor_model(JointAxis::LinY, MotorModel::ForceBased)
                    .motor_velocity(JointAxis::LinY, -hand.finger_speed_m_per_s, 1.0e4)
                    .motor_max_force(JointAxis::LinY, hand.max_force_n)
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
    pub(super) fn state(&self, world: &PhysicsWorld, friction: f32) -> SceneState {
        let object = &world.bodies[self.object];
        SceneState {
            hand_from_object: self.world_from_hand.inverse() * self.object_pose(world),
            collision_shape: Some(self.collision_shape.clone()),
            object_linvel: vector_from_vec(object.linvel()),
            object_angvel: vector_from_vec(object.angvel()),
            openings: self.finger_openings(world),
            finger_closing_speed: -SIDES[0] * world.bodies[self.fingers[0]].linvel().y,
            friction,
            closing: false,
        }
    }

    /// Takes the episode's bodies and colliders out of `world`.
    pub(super) fn remove(&self, world: &mut PhysicsWorld) {
        for body in [self.object, self.palm, self.fingers[0], self.fingers[1]] {
            world.remove_body(body);
        }
    }

    pub(super) fn palm_pose(&self, world: &PhysicsWorld) -> Isometry3<f32> {
        isometry_from_pose(world.bodies[self.palm].position())
    }

    pub(super) fn object_pose(&self, world: &PhysicsWorld) -> Isometry3<f32> {
        isometry_from_pose(world.bodies[self.object].position())
    }

    /// Opening of each finger (m): its pad's distance from the TCP plane (the finger's joint
    /// frame has its origin on the pad's inner face).
    pub(super) fn finger_openings(&self, world: &PhysicsWorld) -> [f32; 2] {
        let palm = world.bodies[self.palm].position();
        let mut out = [0.0; 2];
        for (k, side) in SIDES.into_iter().enumerate() {
            let p = palm.inverse_transform_point(world.bodies[self.fingers[k]].translation());
            out[k] = side * p.y;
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
    pub(super) fn drive(&self, world: &mut PhysicsWorld, hand: &PandaHand, driven_presses: bool) {
        let [driven, mirrored] = self.finger_openings(world);
        let free_step = if driven_presses {
            0.0
        } else {
            hand.finger_speed_m_per_s * world.integration_parameters.dt
        };
        let q = (0.5 * (driven + mirrored) - free_step).max(0.0);
        let target = self.world_from_hand * finger_frame(hand, 2.0 * q, 1);
        if let Some(body) = world.bodies.get_mut(self.fingers[1]) {
            body.set_next_kinematic_position(pose_from_isometry(&target));
        }
    }

    /// Sets the hand's inertial loads of the next step (`frame`; none while the fingers close
    /// with the hand at rest and gravity off) on the object and the driven finger.
    pub(super) fn load(&self, world: &mut PhysicsWorld, frame: Option<&FrameStep>) {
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

    pub(super) fn pair<'w>(&self, world: &'w PhysicsWorld, k: usize) -> Option<&'w ContactPair> {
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
    pub(super) fn finger_force(&self, world: &PhysicsWorld, k: usize) -> f32 {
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

    pub(super) fn pressing(&self, world: &PhysicsWorld, k: usize) -> bool {
        self.finger_force(world, k) > 1e-3
    }

    /// World contact points of finger `k` on the object (finger side).
    pub(super) fn contact_points(&self, world: &PhysicsWorld, k: usize, out: &mut Vec<Vector>) {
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

    pub(super) fn deepest(&self, world: &PhysicsWorld, k: usize) -> f32 {
        self.pair(world, k)
            .and_then(|p| p.find_deepest_contact().map(|(_, c)| c.dist))
            .unwrap_or(0.0)
    }

    /// Rapier's penetration against parry's own distance: both a too-deep contact and a deep
    /// contact that parry says is apart are untrusted.
    pub(super) fn penetration_anomaly(
        &self,
        world: &PhysicsWorld,
        hand: &PandaHand,
        physics: &PhysicsConfig,
    ) -> bool {
        for k in 0..2 {
            if self.deepest(world, k) < -physics.max_penetration_m {
                return true;
            }
            // Parry: the finger's shape moved in by the tolerance must not overlap the object.
            let (finger_from_shape, shrunk) =
                finger_shape_inset(physics, hand, k, physics.max_penetration_m);
            let shape_pose =
                world.bodies[self.fingers[k]].position() * pose_from_isometry(&finger_from_shape);
            // Checked against the collision mesh the solver used: this guards against the
            // solver and parry's geometry disagreeing, not against the decimation error.
            let object = &world.colliders[self.object_collider];
            let overlap = overlaps(
                &shape_pose,
                shrunk.as_ref(),
                object.position(),
                object.shape(),
            );
            if overlap {
                return true;
            }
        }
        false
    }
}
