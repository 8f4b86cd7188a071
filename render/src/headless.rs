//! Offscreen rendering of a point cloud into RGBA, depth and point-id images.
