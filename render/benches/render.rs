//! Headless renderer benchmarks on whatever adapter `create_headless_context(Cpu)` picks (lavapipe
//! by default here; `WGPU_BACKEND=gl` for llvmpipe): device creation, one view and four views of
//! 100k points at 1024 x 1024 with readback, and four single-view calls as the baseline that
//! `render_many` is compared with, and the same with back-face culling (the path for meshes).
//! Each with the default method (`points_then_fill`) and the round splats (`round_splats`) side by
//! side in one run. `TAGRASP_BENCH_CPU_TIME=1` measures the four views' process CPU time
//! instead of wall-clock time (`clock.rs`).

#![allow(missing_docs)] // `criterion_group!` generates an undocumented function.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;
use tagrasp_render::{
    AdapterPreference, HeadlessRenderer, SplatCloud, SplatMethod, create_headless_context,
    splat_radius_for,
};

#[path = "scene/mod.rs"]
mod scene;

#[path = "support/clock.rs"]
mod clock;

use clock::Clock;
use scene::{SIZE, cameras, cloud_points};

fn bench(c: &mut Criterion) {
    let context = create_headless_context(AdapterPreference::Cpu).expect("an adapter");
    eprintln!("adapter: {}", context.info);
    let (positions, normals) = cloud_points();
    let cloud = SplatCloud {
        positions: &positions,
        normals: &normals,
        colors: None,
        splat_radius_m: splat_radius_for(&positions),
        cull_back_facing: false,
    };
    let culled = SplatCloud {
        cull_back_facing: true,
        ..cloud
    };
    let four = cameras(4);
    let mut group = c.benchmark_group("headless");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(20));
    for (method_name, method) in [
        ("points_then_fill", SplatMethod::PointsThenFill),
        ("round_splats", SplatMethod::RoundSplats),
    ] {
        let renderer = HeadlessRenderer::with_method(&context, method).expect("renderer");
        // Warm the caches (targets, readback buffers, point buffers) once.
        renderer
            .render_many(&cloud, &four, SIZE, SIZE)
            .expect("render");
        group.bench_function(
            format!("{method_name}: render_many 4 views 100k points 1024px + readback"),
            |b| {
                b.iter_custom(|iterations| {
                    let clock = Clock::start();
                    for _ in 0..iterations {
                        black_box(
                            renderer
                                .render_many(&cloud, &four, SIZE, SIZE)
                                .expect("render"),
                        );
                    }
                    clock.elapsed()
                })
            },
        );
        group.bench_function(
            format!("{method_name}: render_many 4 views, back faces culled"),
            |b| {
                b.iter(|| {
                    black_box(
                        renderer
                            .render_many(&culled, &four, SIZE, SIZE)
                            .expect("render"),
                    )
                })
            },
        );
        group.bench_function(
            format!("{method_name}: render 1 view, back faces culled"),
            |b| {
                b.iter(|| {
                    black_box(
                        renderer
                            .render(&culled, &four[0], SIZE, SIZE)
                            .expect("render"),
                    )
                })
            },
        );
        group.bench_function(
            format!("{method_name}: 4 x render 1 view (baseline)"),
            |b| {
                b.iter(|| {
                    for camera in &four {
                        black_box(renderer.render(&cloud, camera, SIZE, SIZE).expect("render"));
                    }
                })
            },
        );
        group.bench_function(
            format!("{method_name}: render 1 view 100k points 1024px + readback"),
            |b| {
                b.iter(|| {
                    black_box(
                        renderer
                            .render(&cloud, &four[0], SIZE, SIZE)
                            .expect("render"),
                    )
                })
            },
        );
    }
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
