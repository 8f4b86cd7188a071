//! Franka Panda arm: kinematics, inverse kinematics, collision checking, path planning.
