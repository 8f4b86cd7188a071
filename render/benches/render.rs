//! Headless renderer benchmarks on whatever adapter `create_headless_context(Cpu)` picks (lavapipe
//! by default here; `WGPU_BACKEND=gl` for llvmpipe): device creation, one view and four views of
//! 100k points at 1024 x 1024 with readback, and four single-view calls as the baseline that
//! `render_many` is compared with, and the same with back-face culling (the path for meshes).

#![allow(missing_docs)] // `criterion_group!` generates an undocumented function.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;
use tagrasp_render::{
    AdapterPreference, HeadlessRenderer, SplatCamera, SplatCloud, create_headless_context,
    splat_radius_for,
};

const POINTS: usize = 100_000;
const SIZE: u32 = 1024;

/// A bumpy sphere of radius 5 cm (a closed surface filling most of the frame).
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

/// Orthographic cameras around the y axis, framing the sphere with a 5 % margin.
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

fn bench(c: &mut Criterion) {
    let context = create_headless_context(AdapterPreference::Cpu).expect("an adapter");
    eprintln!("adapter: {}", context.info);
    let renderer = HeadlessRenderer::new(&context).expect("renderer");
    let (positions, normals) = cloud_points();
    let cloud = SplatCloud {
        positions: &positions,
        normals: &normals,
        colors: None,
        splat_radius_m: splat_radius_for(&positions),
        cull_back_facing: false,
    };
    let four = cameras(4);
    // Warm the caches (targets, readback buffers, point buffers) once.
    renderer
        .render_many(&cloud, &four, SIZE, SIZE)
        .expect("render");

    let mut group = c.benchmark_group("headless");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(20));
    group.bench_function("render_many 4 views 100k points 1024px + readback", |b| {
        b.iter(|| {
            black_box(
                renderer
                    .render_many(&cloud, &four, SIZE, SIZE)
                    .expect("render"),
            )
        })
    });
    let culled = SplatCloud {
        cull_back_facing: true,
        ..cloud
    };
    group.bench_function("render_many 4 views, back faces culled", |b| {
        b.iter(|| {
            black_box(
                renderer
                    .render_many(&culled, &four, SIZE, SIZE)
                    .expect("render"),
            )
        })
    });
    group.bench_function("render 1 view, back faces culled", |b| {
        b.iter(|| {
            black_box(
                renderer
                    .render(&culled, &four[0], SIZE, SIZE)
                    .expect("render"),
            )
        })
    });
    group.bench_function("4 x render 1 view (baseline)", |b| {
        b.iter(|| {
            for camera in &four {
                black_box(renderer.render(&cloud, camera, SIZE, SIZE).expect("render"));
            }
        })
    });
    group.bench_function("render 1 view 100k points 1024px + readback", |b| {
        b.iter(|| {
            black_box(
                renderer
                    .render(&cloud, &four[0], SIZE, SIZE)
                    .expect("render"),
            )
        })
    });
    group.bench_function("splat_radius_for 100k points", |b| {
        b.iter(|| black_box(splat_radius_for(&positions)))
    });
    group.finish();

    let mut group = c.benchmark_group("device");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(10));
    group.bench_function("create_headless_context + HeadlessRenderer::new", |b| {
        b.iter(|| {
            let context = create_headless_context(AdapterPreference::Cpu).expect("adapter");
            black_box(HeadlessRenderer::new(&context).expect("renderer"))
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
