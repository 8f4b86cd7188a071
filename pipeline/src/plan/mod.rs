//! Franka Panda arm: kinematics, inverse kinematics, collision checking, path planning.

pub mod ik;
pub mod kinematics;

pub use ik::{IkConfig, IkError};
pub use kinematics::{JOINT_NAMES, Joints, link_poses};
