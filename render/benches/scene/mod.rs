//! The benchmark scene shared by the render bench and the `splat_timing` example: a bumpy
//! sphere of 100k points and orthographic cameras around it at 1024 x 1024.

use tagrasp_render::SplatCamera;

pub const POINTS: usize = 100_000;
pub const SIZE: u32 = 1024;

/// A bumpy sphere of radius 5 cm (a closed surface filling most of the frame).
pub fn cloud_points() -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    (0..POINTS)
        .map(|i| {
            let y = 1.0 - 2.0 * (i as f32 + 0.5) / POINTS as f32;
            let r = (1.0 - y * y).sqrt();
            let a = golden * i as f32;
            let d = [r * a.cos(), y, r * a.sin()];
            let bump = 0.05 * (1.0 + 0.1 * (5.0 * a).sin() * (7.0 * y).cos());
            (d.map(|c| c * bump), d)
        })
        .unzip()
}

/// Orthographic cameras around the y axis, framing the sphere with a 5 % margin.
pub fn cameras(count: usize) -> Vec<SplatCamera> {
    let (h, n, f, dist) = (0.0525f32, 0.02f32, 0.18f32, 0.1f32);
    (0..count)
        .map(|k| {
            let yaw = k as f32 * std::f32::consts::FRAC_PI_2;
            let (s, c) = yaw.sin_cos();
            let camera_from_object = [
                [c, 0.0, -s, 0.0],
                [0.0, 1.0, 0.0, 0.0],
                [s, 0.0, c, 0.0],
                [0.0, 0.0, -dist, 1.0],
            ];
            let mut clip_from_object = [[0.0f32; 4]; 4];
            for col in 0..4 {
                let m = camera_from_object[col];
                clip_from_object[col] = [m[0] / h, m[1] / h, -(m[2] + n * m[3]) / (f - n), m[3]];
            }
            SplatCamera {
                clip_from_object,
                camera_from_object,
                metres_per_pixel: 2.0 * h / SIZE as f32,
                near_m: n,
                far_m: f,
            }
        })
        .collect()
}
