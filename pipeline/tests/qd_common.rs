//! Helpers shared by the QD integration tests: bundled objects, and the ground-truth part
//! predicates of `assets/gt/parts.json` (copied here as data for mug and knife).

#![allow(dead_code)]

use nalgebra::{Point3, Vector3};
use tagrasp_pipeline::catalogue::resolve_object;
use tagrasp_pipeline::input::LoadOptions;
use tagrasp_pipeline::object::Object;

/// A bundled object, loaded and sampled as the CLI does.
pub fn bundled(name: &str) -> Object {
    resolve_object(name, None, &LoadOptions::default())
        .unwrap_or_else(|e| panic!("bundled object {name}: {e}"))
}

/// The mug's handle (gt/parts.json): distance from the vertical line through
/// (-0.0209, 0.0173) at least 0.0422 m, below the rim slab z >= 0.0708.
pub fn mug_handle(p: &Point3<f32>) -> bool {
    let d = Vector3::new(p.x + 0.0209, p.y - 0.0173, 0.0);
    p.z < 0.0708 && d.norm() >= 0.0422
}

/// The knife's blade (gt/parts.json): x <= -0.0135.
pub fn knife_blade(p: &Point3<f32>) -> bool {
    p.x <= -0.0135
}
