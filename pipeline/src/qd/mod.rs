//! Quality-Diversity grasp search (ME-scs) with grasps evaluated in rapier3d.
