//! Franka Panda kinematics: the public modified Denavit-Hartenberg parameters (Craig convention,
//! as in Franka's documentation), joint limits, forward kinematics and the geometric Jacobian.
//!
//! Frame `i` (1..=7) is the frame of joint `i` (its z axis is the joint axis):
//! `frame_{i-1}_from_frame_i = RotX(alpha_i) * TransX(a_i) * RotZ(q_i) * TransZ(d_i)`.
//! The flange is `TransZ(0.107)` from frame 7; the Franka hand is mounted on the flange rotated by
//! -45 degrees about z, and its TCP (between the fingertips) is 0.1034 m along the hand's z axis.
//! The same numbers are in `assets/panda_arm/panda_arm.json` (a test checks that they agree).

use nalgebra::{Isometry3, Matrix6x1, SMatrix, Translation3, UnitQuaternion, Vector3};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

/// Number of arm joints.
pub const JOINT_COUNT: usize = 7;

/// Joint configuration of the arm (radians, joint 1 first).
pub type Joints = [f64; JOINT_COUNT];

/// The joint names of Franka's description (`panda_joint1` .. `panda_joint7`).
pub const JOINT_NAMES: [&str; JOINT_COUNT] = [
    "panda_joint1",
    "panda_joint2",
    "panda_joint3",
    "panda_joint4",
    "panda_joint5",
    "panda_joint6",
    "panda_joint7",
];

/// Modified DH `a_i` (m): offset along the previous frame's x axis.
pub const DH_A: [f64; JOINT_COUNT] = [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088];
/// Modified DH `d_i` (m): offset along the joint's z axis.
pub const DH_D: [f64; JOINT_COUNT] = [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0];
/// Modified DH `alpha_i` (rad): twist about the previous frame's x axis.
pub const DH_ALPHA: [f64; JOINT_COUNT] = [
    0.0, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2,
];
/// Flange offset along frame 7's z axis (m).
pub const FLANGE_D: f64 = 0.107;
/// Distance from the flange to the hand's TCP along the hand's z axis (m).
pub const FLANGE_TO_TCP: f64 = 0.1034;
/// Rotation of the hand about the flange's z axis (rad).
pub const HAND_YAW_ON_FLANGE: f64 = -FRAC_PI_4;

/// Lower joint position limits (rad).
pub const Q_MIN: Joints = [
    -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973,
];
/// Upper joint position limits (rad).
pub const Q_MAX: Joints = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973];
/// Joint velocity limits (rad/s).
pub const VELOCITY_MAX: Joints = [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61];
/// Joint acceleration limits (rad/s²), Franka's published values.
pub const ACCELERATION_MAX: Joints = [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0];

/// The usual "ready" pose of the Panda, used as the home configuration.
pub const Q_HOME: Joints = [
    0.0,
    -FRAC_PI_4,
    0.0,
    -3.0 * FRAC_PI_4,
    0.0,
    FRAC_PI_2,
    FRAC_PI_4,
];

/// Index of the hand frame in [`ArmFrames::all`] and [`link_poses`] (after link0..link7).
pub const HAND_FRAME: usize = 8;

/// All frames of the arm for one configuration, in the base frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ArmFrames {
    /// `base_from_link[i]`: link 0 (the base, identity) and the joint frames 1..=7.
    pub base_from_link: [Isometry3<f64>; 8],
    /// The flange.
    pub base_from_flange: Isometry3<f64>,
    /// The hand frame at the flange (rotated by [`HAND_YAW_ON_FLANGE`]): z approach, y closing.
    pub base_from_hand: Isometry3<f64>,
    /// The TCP: the hand frame moved [`FLANGE_TO_TCP`] along its z axis.
    pub base_from_tcp: Isometry3<f64>,
}

impl ArmFrames {
    /// The nine body frames in the order of [`link_poses`]: link0..link7, then the hand.
    pub fn all(&self) -> [Isometry3<f64>; 9] {
        let l = &self.base_from_link;
        [
            l[0],
            l[1],
            l[2],
            l[3],
            l[4],
            l[5],
            l[6],
            l[7],
            self.base_from_hand,
        ]
    }
}

/// `frame_{i-1}_from_frame_i` for joint `i` (0-based index `joint`) at angle `q`.
fn joint_transform(joint: usize, q: f64) -> Isometry3<f64> {
    let twist = Isometry3::from_parts(
        Translation3::new(DH_A[joint], 0.0, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), DH_ALPHA[joint]),
    );
    let turn = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, DH_D[joint]),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), q),
    );
    twist * turn
}

/// The flange-to-TCP transform of the Franka hand.
pub fn flange_from_tcp() -> Isometry3<f64> {
    flange_from_hand() * Translation3::new(0.0, 0.0, FLANGE_TO_TCP)
}

/// The flange-to-hand transform (the hand's mounting rotation).
pub fn flange_from_hand() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), HAND_YAW_ON_FLANGE),
    )
}

/// Forward kinematics: every frame of the arm for configuration `q`.
pub fn forward(q: &Joints) -> ArmFrames {
    let mut base_from_link = [Isometry3::identity(); 8];
    for joint in 0..JOINT_COUNT {
        base_from_link[joint + 1] = base_from_link[joint] * joint_transform(joint, q[joint]);
    }
    let base_from_flange = base_from_link[7] * Translation3::new(0.0, 0.0, FLANGE_D);
    let base_from_hand = base_from_flange * flange_from_hand();
    let base_from_tcp = base_from_hand * Translation3::new(0.0, 0.0, FLANGE_TO_TCP);
    ArmFrames {
        base_from_link,
        base_from_flange,
        base_from_hand,
        base_from_tcp,
    }
}

/// The TCP pose in the base frame.
pub fn base_from_tcp(q: &Joints) -> Isometry3<f64> {
    forward(q).base_from_tcp
}

/// The flange pose in the base frame.
pub fn base_from_flange(q: &Joints) -> Isometry3<f64> {
    forward(q).base_from_flange
}

/// The geometric Jacobian of the TCP in the base frame: rows 0..3 the linear velocity of the TCP,
/// rows 3..6 the angular velocity, one column per joint.
pub fn jacobian(q: &Joints) -> SMatrix<f64, 6, JOINT_COUNT> {
    jacobian_of(&forward(q))
}

/// The geometric TCP Jacobian from frames already computed.
pub fn jacobian_of(frames: &ArmFrames) -> SMatrix<f64, 6, JOINT_COUNT> {
    let tcp = frames.base_from_tcp.translation.vector;
    let mut j = SMatrix::<f64, 6, JOINT_COUNT>::zeros();
    for joint in 0..JOINT_COUNT {
        let frame = &frames.base_from_link[joint + 1];
        let axis = frame.rotation * Vector3::z();
        let linear = axis.cross(&(tcp - frame.translation.vector));
        j.set_column(
            joint,
            &Matrix6x1::new(linear.x, linear.y, linear.z, axis.x, axis.y, axis.z),
        );
    }
    j
}

/// Whether every joint is within its position limits (and finite).
pub fn within_limits(q: &Joints) -> bool {
    q.iter()
        .zip(Q_MIN.iter().zip(Q_MAX.iter()))
        .all(|(v, (lo, hi))| v.is_finite() && *v >= *lo && *v <= *hi)
}

/// `q` with every joint clamped into its limits.
pub fn clamp_to_limits(q: &Joints) -> Joints {
    std::array::from_fn(|i| q[i].clamp(Q_MIN[i], Q_MAX[i]))
}

/// Poses of the nine arm bodies in the base frame, in f32 for drawing: link0 (the base) to link7
/// (the joint frames of [`forward`]), then the hand frame (at the flange, z approach, y closing).
/// The collision shapes of [`super::collision::arm_body_shapes`] are given in these frames.
pub fn link_poses(q: &Joints) -> Vec<Isometry3<f32>> {
    forward(q).all().iter().map(|p| p.cast::<f32>()).collect()
}
