//! CPU point-splat views: an orthographic z-buffer of the object's points along the PCA axes.
//!
//! The pipeline's views come from the wgpu renderer ([`crate::views`]); these are for tests and
//! for runs without a renderer. Each point covers a small square of pixels; the nearest point wins
//! each pixel, so the point-id buffer back-projects exactly like the renderer's.

use crate::view::NO_POINT;
use crate::{Object, OrthoCamera, PcaFrame, ViewImage};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// The views: `front` (the paper's, looking along the least-variance axis), `back`, `top` and
/// `bottom` (along the second axis), `size` x `size` pixels, shaded by the normals.
pub fn splat_views(object: &Object, frame: &PcaFrame, size: u32) -> Vec<ViewImage> {
    let size = size.max(8);
    let pca_from_object = frame.object_from_pca.inverse();
    let half = object
        .points
        .iter()
        .map(|p| (pca_from_object * p).coords.abs().max())
        .fold(1e-6f32, f32::max)
        * 1.05;
    let rotations = [
        ("front", UnitQuaternion::identity()),
        (
            "back",
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f32::consts::PI),
        ),
        (
            "top",
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f32::consts::FRAC_PI_2),
        ),
        (
            "bottom",
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f32::consts::FRAC_PI_2),
        ),
    ];
    // Splat radius in pixels: about the spacing of the points on the image.
    let radius_px =
        ((size as f32) / (object.points.len().max(1) as f32).sqrt() * 1.2).clamp(1.0, 4.0) as i32;
    rotations
        .iter()
        .map(|(name, camera_from_pca_rotation)| {
            let camera_from_pca = Isometry3::from_parts(
                Translation3::new(0.0, 0.0, -2.0 * half),
                *camera_from_pca_rotation,
            );
            let camera = OrthoCamera {
                camera_from_object: camera_from_pca * pca_from_object,
                half_extent_m: [half, half],
                near_m: 0.5 * half,
                far_m: 4.0 * half,
                width: size,
                height: size,
            };
            splat(object, camera, name, radius_px)
        })
        .collect()
}

/// One view through `camera`.
fn splat(object: &Object, camera: OrthoCamera, name: &str, radius_px: i32) -> ViewImage {
    let (w, h) = (camera.width as i32, camera.height as i32);
    let n = (w * h) as usize;
    let mut depth = vec![f32::INFINITY; n];
    let mut point_id = vec![NO_POINT; n];
    let mut rgba = vec![0u8; n * 4];
    for (i, p) in object.points.iter().enumerate() {
        let (u, v, d) = camera.project(p);
        let (cx, cy) = (u.floor() as i32, v.floor() as i32);
        for dy in 0..radius_px {
            for dx in 0..radius_px {
                let (x, y) = (cx + dx - radius_px / 2, cy + dy - radius_px / 2);
                if x < 0 || y < 0 || x >= w || y >= h {
                    continue;
                }
                let px = (y * w + x) as usize;
                if d < depth[px] {
                    depth[px] = d;
                    point_id[px] = i as u32;
                    let normal = object.normals.get(i).copied().unwrap_or_else(Vector3::z);
                    let nc = camera.camera_from_object * normal;
                    let shade = (0.25 + 0.75 * nc.z.abs()).clamp(0.0, 1.0);
                    let g = (shade * 235.0) as u8;
                    rgba[px * 4..px * 4 + 4].copy_from_slice(&[g, g, g, 255]);
                }
            }
        }
    }
    ViewImage {
        name: name.to_owned(),
        camera,
        rgba,
        depth,
        point_id,
    }
}
