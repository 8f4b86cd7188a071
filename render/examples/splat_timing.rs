//! Timing harness for the headless splat renderer: 4 views of 100k points at 1024 x 1024 with
//! readback, for several splat radii (multiples of the mean spacing), to see where time goes.

use std::time::Instant;
use tagrasp_render::{
    AdapterPreference, HeadlessRenderer, SplatCamera, SplatCloud, create_headless_context,
    splat_radius_for,
};

const POINTS: usize = 100_000;
const SIZE: u32 = 1024;

fn cloud_points() -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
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

fn cameras(count: usize) -> Vec<SplatCamera> {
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

fn main() {
    let context = create_headless_context(AdapterPreference::Cpu).expect("an adapter");
    eprintln!("adapter: {}", context.info);
    let renderer = HeadlessRenderer::new(&context).expect("renderer");
    let (positions, normals) = cloud_points();
    let spacing = splat_radius_for(&positions) / 3.0;
    let four = cameras(4);
    eprintln!(
        "spacing {spacing} m = {} px",
        spacing / four[0].metres_per_pixel
    );
    for cull in [false, true] {
        for mult in [3.0f32, 2.0, 1.5, 1.0, 0.0] {
            let cloud = SplatCloud {
                positions: &positions,
                normals: &normals,
                colors: None,
                splat_radius_m: mult * spacing,
                cull_back_facing: cull,
            };
            renderer
                .render_many(&cloud, &four, SIZE, SIZE)
                .expect("render");
            let mut times = Vec::new();
            for _ in 0..3 {
                let t = Instant::now();
                std::hint::black_box(
                    renderer
                        .render_many(&cloud, &four, SIZE, SIZE)
                        .expect("render"),
                );
                times.push(t.elapsed().as_secs_f64() * 1e3);
            }
            times.sort_by(f64::total_cmp);
            eprintln!(
                "cull {cull} radius {mult} x spacing: 4 views {:.1} ms (median of 3)",
                times[1]
            );
        }
    }
}
