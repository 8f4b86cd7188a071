//! One grasp episode in rapier3d: pre-checks with parry, close the coupled fingers under the
//! force limit on the free object, then lift and shake with gravity on.
//!
//! The episode is simulated in the hand's frame ([`super::frame`]): the palm is fixed, the
//! driven finger slides on its one free axis under the gripper's motor, and the lift and shake
//! reach the object as the moving frame's inertial forces. The fingers close in a world
//! stepped finely; the closed grasp is then carried, bodies and velocities, into a world with
//! longer steps for the lift and shake.
//!
//! - `settings`: [`PhysicsConfig`];
//! - `outcome`: [`GraspStatus`] and [`GraspOutcome`];
//! - `hulls`: the hand's collision shapes, the convex hulls of the Franka collision meshes;
//! - `precheck`: the parry checks before any simulation ([`first_touch`]);
//! - `scene`: the bodies of one episode in a world, the world's settings and collision groups;
//! - `state`: the episode's state machine over a world's steps;
//! - `batch`: [`simulate`] and [`simulate_batch`], episodes side by side.

mod batch;
mod hulls;
mod outcome;
mod precheck;
mod scene;
mod settings;
mod state;

use crate::hand::{PandaHand, franka_meshes};
use crate::qd::contact::finger_query_dispatcher;
use crate::qd::convert::{
    isometry_from_pose, point_from_vec, pose_from_isometry, rotation_from_quat, vec_from_point,
    vec_from_vector, vector_from_vec,
};
use crate::qd::frame::{FrameStep, HandMotion};
use crate::qd::model::ObjectModel;
use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3};
use rapier3d::geometry::NEW_CONTACT_BIT;
use rapier3d::parry::query;
use rapier3d::parry::shape::Cuboid;
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

pub use batch::{simulate, simulate_batch, simulate_chunks};
pub use outcome::{GraspOutcome, GraspStatus};
pub use precheck::{
    approach_blocked, below_table, finger_sweep, first_touch, precheck, table_rejects,
};
pub use scene::{CLOSING_LANES_PER_LANE, MAX_LANES};
pub use settings::PhysicsConfig;
pub use state::EpisodeSpec;

use self::{hulls::*, scene::*, state::*};
