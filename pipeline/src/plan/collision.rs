//! Collision checking with parry3d: the Panda's links and hand as convex shapes, the table, and the
//! object; self-collision between links that are not neighbours in the chain.
//!
//! Link shapes (capsules, in the joint frames of [`super::kinematics::forward`], which are the
//! link frames of Franka's URDF) follow the coarse capsule model of Franka's description: a
//! 6 cm radius along the shoulder, elbow and forearm, 5 cm at the wrist, 4 cm at link 7. The hand
//! is a palm cuboid (0.06 x 0.205 x 0.0584 m, from the flange to the finger base) and two finger
//! cuboids (0.02 x 0.018 x 0.054 m) whose inner faces are `width / 2` from the TCP along the
//! closing axis. The same numbers are in `assets/panda_arm/panda_arm.json`.

use super::convert::{pose_from_isometry, vector_from_array, vector_from_point};
use super::kinematics::{HAND_FRAME, Joints, forward};
use crate::object::Object;
use nalgebra::{Isometry3, Translation3};
use parry3d::query::intersection_test;
use parry3d::shape::SharedShape;
use serde::Serialize;
use std::fmt;

/// A rigid body of the scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub enum Body {
    /// Arm link 0 (the base) to 7.
    Link(u8),
    /// The hand's palm.
    Hand,
    /// The finger on the hand's +y side.
    LeftFinger,
    /// The finger on the hand's -y side.
    RightFinger,
    /// The table the robot and the object stand on.
    Table,
    /// The object to grasp.
    Object,
}

impl fmt::Display for Body {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Body::Link(i) => write!(f, "panda_link{i}"),
            Body::Hand => f.write_str("panda_hand"),
            Body::LeftFinger => f.write_str("panda_leftfinger"),
            Body::RightFinger => f.write_str("panda_rightfinger"),
            Body::Table => f.write_str("table"),
            Body::Object => f.write_str("object"),
        }
    }
}

impl Body {
    /// Position in the kinematic chain (link0 = 0 .. hand = 8, fingers = 9), `None` for the
    /// environment.
    fn chain_index(self) -> Option<u8> {
        match self {
            Body::Link(i) => Some(i),
            Body::Hand => Some(8),
            Body::LeftFinger | Body::RightFinger => Some(9),
            Body::Table | Body::Object => None,
        }
    }

    /// Whether this is one of the two fingers.
    pub fn is_finger(self) -> bool {
        matches!(self, Body::LeftFinger | Body::RightFinger)
    }
}

/// A convex shape as plain data, in the frame of its body.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ShapeSpec {
    /// The points within `radius` of the segment `a`-`b`.
    Capsule {
        /// First end of the axis.
        a: [f32; 3],
        /// Second end of the axis.
        b: [f32; 3],
        /// Radius (m).
        radius: f32,
    },
    /// An axis-aligned box.
    Cuboid {
        /// Centre.
        center: [f32; 3],
        /// Half the side lengths.
        half_extents: [f32; 3],
    },
}

/// One collision shape of the arm.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BodyShape {
    /// The body it belongs to.
    pub body: Body,
    /// Index of its frame in [`super::kinematics::link_poses`] (0..=7 links, 8 the hand).
    pub frame: usize,
    /// The shape in that frame.
    pub shape: ShapeSpec,
}

/// Distance from the hand frame (at the flange) to the finger base (m).
pub const FINGER_BASE_Z: f32 = 0.0584;
/// Finger length along the approach axis (m).
pub const FINGER_LENGTH: f32 = 0.054;
/// Finger thickness along the closing axis (m).
pub const FINGER_THICKNESS: f32 = 0.018;
/// Finger width across the closing axis (m).
pub const FINGER_WIDTH: f32 = 0.02;
/// Largest opening of the Franka hand (m).
pub const MAX_OPENING: f32 = 0.08;

fn capsule(frame: usize, a: [f32; 3], b: [f32; 3], radius: f32) -> BodyShape {
    BodyShape {
        body: if frame == HAND_FRAME {
            Body::Hand
        } else {
            Body::Link(frame as u8)
        },
        frame,
        shape: ShapeSpec::Capsule { a, b, radius },
    }
}

/// The arm's collision shapes (links 0..7 and the palm), without the fingers.
pub fn arm_link_shapes() -> Vec<BodyShape> {
    vec![
        capsule(0, [-0.06, 0.0, 0.07], [0.0, 0.0, 0.07], 0.08),
        capsule(1, [0.0, 0.0, -0.283], [0.0, 0.0, -0.05], 0.06),
        capsule(2, [0.0, 0.0, -0.06], [0.0, 0.0, 0.06], 0.06),
        capsule(3, [0.0, 0.0, -0.22], [0.0, 0.0, -0.07], 0.06),
        capsule(4, [0.0, 0.0, -0.06], [0.0, 0.0, 0.06], 0.06),
        capsule(5, [0.0, 0.0, -0.31], [0.0, 0.0, -0.21], 0.06),
        capsule(5, [0.0, 0.06, -0.2], [0.0, 0.1, -0.06], 0.025),
        capsule(6, [0.0, 0.0, -0.07], [0.0, 0.0, 0.01], 0.05),
        capsule(7, [0.0, 0.0, -0.06], [0.0, 0.0, 0.08], 0.04),
        BodyShape {
            body: Body::Hand,
            frame: HAND_FRAME,
            shape: ShapeSpec::Cuboid {
                center: [0.0, 0.0, FINGER_BASE_Z * 0.5],
                half_extents: [0.03, 0.1025, FINGER_BASE_Z * 0.5],
            },
        },
    ]
}

/// The two finger shapes (in the hand frame) for an opening `width` (m) between the fingers.
pub fn finger_shapes(width: f32) -> [BodyShape; 2] {
    let y = width * 0.5 + FINGER_THICKNESS * 0.5;
    let z = FINGER_BASE_Z + FINGER_LENGTH * 0.5;
    let half_extents = [
        FINGER_WIDTH * 0.5,
        FINGER_THICKNESS * 0.5,
        FINGER_LENGTH * 0.5,
    ];
    [
        BodyShape {
            body: Body::LeftFinger,
            frame: HAND_FRAME,
            shape: ShapeSpec::Cuboid {
                center: [0.0, y, z],
                half_extents,
            },
        },
        BodyShape {
            body: Body::RightFinger,
            frame: HAND_FRAME,
            shape: ShapeSpec::Cuboid {
                center: [0.0, -y, z],
                half_extents,
            },
        },
    ]
}

/// All arm shapes for an opening `width`: [`arm_link_shapes`] then [`finger_shapes`].
pub fn arm_body_shapes(width: f32) -> Vec<BodyShape> {
    let mut shapes = arm_link_shapes();
    shapes.extend(finger_shapes(width));
    shapes
}

/// Pairs of links that are not neighbours but that the capsule model makes overlap or that the
/// Panda's structure keeps apart (as in the disabled pairs of Franka's MoveIt configuration):
/// the shoulder links (0..=3) among themselves, and the elbow with the shoulder.
fn never_collide(a: Body, b: Body) -> bool {
    let (Some(i), Some(j)) = (a.chain_index(), b.chain_index()) else {
        return false;
    };
    let (i, j) = (i.min(j), i.max(j));
    j - i < 2 || j <= 4
}

/// One shape of the arm ready for queries.
struct ArmCollider {
    body: Body,
    frame: usize,
    frame_from_shape: Isometry3<f64>,
    shape: SharedShape,
}

fn collider(spec: &BodyShape) -> ArmCollider {
    let (frame_from_shape, shape) = match spec.shape {
        ShapeSpec::Capsule { a, b, radius } => (
            Isometry3::identity(),
            SharedShape::capsule(vector_from_array(a), vector_from_array(b), radius),
        ),
        ShapeSpec::Cuboid {
            center,
            half_extents: [hx, hy, hz],
        } => (
            Isometry3::from(Translation3::new(
                f64::from(center[0]),
                f64::from(center[1]),
                f64::from(center[2]),
            )),
            SharedShape::cuboid(hx, hy, hz),
        ),
    };
    ArmCollider {
        body: spec.body,
        frame: spec.frame,
        frame_from_shape,
        shape,
    }
}

/// Which contacts a query tolerates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactRules {
    /// The fingers may touch the object (the end of the approach, the grasp itself).
    pub allow_finger_object: bool,
    /// The object is held: it moves with the hand (`hand_from_object`), may touch the hand and
    /// fingers, and leaves the table.
    pub attached: Option<Isometry3<f64>>,
}

/// Why the scene could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SceneError {
    /// The object has no usable geometry.
    #[error("the object has no usable collision geometry: {0}")]
    ObjectGeometry(String),
}

/// The table, the object on it and the arm's shapes, ready for collision queries.
pub struct CollisionScene {
    arm: Vec<ArmCollider>,
    fingers: [SharedShape; 2],
    table: SharedShape,
    base_from_table: Isometry3<f64>,
    object: SharedShape,
    base_from_object: Isometry3<f64>,
}

/// The collision shape of an object: its mesh as a triangle mesh when it has one, else the
/// convex hull of its points.
pub fn object_shape(object: &Object) -> Result<SharedShape, SceneError> {
    if let Some(mesh) = object.mesh.as_ref().filter(|m| !m.triangles.is_empty()) {
        let vertices = mesh.vertices.iter().map(vector_from_point).collect();
        return parry3d::shape::TriMesh::new(vertices, mesh.triangles.clone())
            .map(SharedShape::new)
            .map_err(|e| SceneError::ObjectGeometry(format!("mesh: {e}")));
    }
    let points: Vec<_> = object.points.iter().map(vector_from_point).collect();
    if points.len() < 4 {
        return Err(SceneError::ObjectGeometry(format!(
            "{} points, a convex hull needs at least 4",
            points.len()
        )));
    }
    SharedShape::convex_hull(&points)
        .ok_or_else(|| SceneError::ObjectGeometry("the points are degenerate (flat)".into()))
}

impl CollisionScene {
    /// A scene with a table whose top is at `table_top_z` (the table spans `table_half_extents`
    /// in x and y around `table_center_xy`, 5 cm thick) and `object` at `base_from_object`.
    pub fn new(
        object: &Object,
        base_from_object: &Isometry3<f64>,
        table_top_z: f64,
        table_center_xy: [f64; 2],
        table_half_extents_xy: [f64; 2],
    ) -> Result<Self, SceneError> {
        let table_half_thickness = 0.025;
        let [fingers_left, fingers_right] = finger_shapes(0.0);
        let finger_shape = |s: BodyShape| match s.shape {
            ShapeSpec::Cuboid {
                half_extents: [hx, hy, hz],
                ..
            } => SharedShape::cuboid(hx, hy, hz),
            ShapeSpec::Capsule { a, b, radius } => {
                SharedShape::capsule(vector_from_array(a), vector_from_array(b), radius)
            }
        };
        Ok(Self {
            arm: arm_link_shapes().iter().map(collider).collect(),
            fingers: [finger_shape(fingers_left), finger_shape(fingers_right)],
            table: SharedShape::cuboid(
                table_half_extents_xy[0] as f32,
                table_half_extents_xy[1] as f32,
                table_half_thickness as f32,
            ),
            base_from_table: Isometry3::translation(
                table_center_xy[0],
                table_center_xy[1],
                table_top_z - table_half_thickness,
            ),
            object: object_shape(object)?,
            base_from_object: *base_from_object,
        })
    }

    /// The object's pose in the base frame.
    pub fn base_from_object(&self) -> Isometry3<f64> {
        self.base_from_object
    }

    /// The first collision of the arm at `q` with an opening `width` (m) between the fingers,
    /// under `rules`: the two bodies, arm body first; `None` when collision-free.
    pub fn first_collision(
        &self,
        q: &Joints,
        width: f64,
        rules: &ContactRules,
    ) -> Option<(Body, Body)> {
        let frames = forward(q).all();
        let y = width * 0.5 + f64::from(FINGER_THICKNESS) * 0.5;
        let z = f64::from(FINGER_BASE_Z + FINGER_LENGTH * 0.5);
        let hand = frames[HAND_FRAME];
        let mut placed: Vec<(Body, parry3d::math::Pose, &SharedShape)> = self
            .arm
            .iter()
            .map(|c| {
                (
                    c.body,
                    pose_from_isometry(&(frames[c.frame] * c.frame_from_shape)),
                    &c.shape,
                )
            })
            .collect();
        placed.push((
            Body::LeftFinger,
            pose_from_isometry(&(hand * Translation3::new(0.0, y, z))),
            &self.fingers[0],
        ));
        placed.push((
            Body::RightFinger,
            pose_from_isometry(&(hand * Translation3::new(0.0, -y, z))),
            &self.fingers[1],
        ));
        let hits = |p1: &parry3d::math::Pose,
                    s1: &SharedShape,
                    p2: &parry3d::math::Pose,
                    s2: &SharedShape| {
            intersection_test(p1, s1.as_ref(), p2, s2.as_ref())
                .map(|r| r.intersecting)
                .unwrap_or(true)
        };
        let table_pose = pose_from_isometry(&self.base_from_table);
        let object_pose = match rules.attached {
            Some(hand_from_object) => pose_from_isometry(&(hand * hand_from_object)),
            None => pose_from_isometry(&self.base_from_object),
        };
        for (body, pose, shape) in &placed {
            // The base stands on the table, and link 1 turns just above it.
            let on_table = matches!(body, Body::Link(0) | Body::Link(1));
            if !on_table && hits(pose, shape, &table_pose, &self.table) {
                return Some((*body, Body::Table));
            }
            let touches_allowed = match rules.attached {
                Some(_) => matches!(body, Body::Hand | Body::LeftFinger | Body::RightFinger),
                None => rules.allow_finger_object && body.is_finger(),
            };
            if !touches_allowed && hits(pose, shape, &object_pose, &self.object) {
                return Some((*body, Body::Object));
            }
        }
        for (i, (a, pa, sa)) in placed.iter().enumerate() {
            for (b, pb, sb) in &placed[i + 1..] {
                if !never_collide(*a, *b) && hits(pa, sa, pb, sb) {
                    return Some((*a, *b));
                }
            }
        }
        None
    }
}

/// The arm's public parameters and the collision model as JSON data: the content of
/// `assets/panda_arm/panda_arm.json` (a test keeps the two equal).
pub fn panda_arm_description() -> serde_json::Value {
    use super::kinematics as k;
    serde_json::json!({
        "format": "tagrasp-panda-arm/1",
        "about": "Franka Emika Panda: modified DH parameters (Craig convention, Franka documentation), joint limits, the Franka hand's mounting, and the capsule/cuboid collision model tagrasp plans with. Frames: link0 = base, link1..7 = joint frames (= URDF link frames), hand = flange rotated by hand_yaw_on_flange about z (z approach, y closing). Units: m, rad, s.",
        "joint_names": k::JOINT_NAMES,
        "dh_convention": "modified: frame_{i-1}_from_frame_i = RotX(alpha_i) TransX(a_i) RotZ(q_i) TransZ(d_i)",
        "a": k::DH_A,
        "d": k::DH_D,
        "alpha": k::DH_ALPHA,
        "flange_d": k::FLANGE_D,
        "hand_yaw_on_flange": k::HAND_YAW_ON_FLANGE,
        "flange_to_tcp": k::FLANGE_TO_TCP,
        "q_min": k::Q_MIN,
        "q_max": k::Q_MAX,
        "velocity_max": k::VELOCITY_MAX,
        "acceleration_max": k::ACCELERATION_MAX,
        "home": k::Q_HOME,
        "link_shapes": arm_link_shapes(),
        "finger": {
            "base_z": FINGER_BASE_Z,
            "length": FINGER_LENGTH,
            "thickness": FINGER_THICKNESS,
            "width": FINGER_WIDTH,
            "max_opening": MAX_OPENING,
            "placement": "cuboids centred at (0, +-(opening/2 + thickness/2), base_z + length/2) in the hand frame"
        },
        "self_collision": "checked between bodies two or more apart in the chain link0..link7, hand, fingers, except pairs among link0..link4",
    })
}
