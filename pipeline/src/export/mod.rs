//! Export of a run: segmentation.ply, vocabulary.json, task.json, grasps.json, view PNGs.
pub mod run;
