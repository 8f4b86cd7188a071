//! The Franka Panda hand: dimensions, collision shapes and a visual mesh.
