//! Viewport frame time on the software GPU (lavapipe or llvmpipe: `WGPU_BACKEND=vulkan|gl`) at
//! 1280 x 800 (20k, 100k and 1M points with 50 grasp glyphs, each the Franka hand's shaded
//! meshes, and 100k with the GUI's default 3; 1M while the camera moves, drawing the GUI's subsample), by the three point methods
//! in one run (`cpu_splats`, the software default, `compute_splats`, the hardware default, and
//! the baseline `points_then_fill`), and the time from opening an object to its first frame
//! coloured by segment.
//!
//! `cargo bench -p tagrasp --bench viewport`

// criterion_group! generates an undocumented public function.
#![allow(missing_docs)]

#[path = "../../render/benches/support/clock.rs"]
mod clock;

use clock::Clock;
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Vector3};
use rand::{Rng as _, SeedableRng as _};
use std::time::{Duration, Instant};
use tagrasp::gui::glyphs::hand_glyph;
use tagrasp_pipeline::hand::PandaHand;
use tagrasp_render::viewport::{
    LineSegment, PointMethod, ShadedTriangle, ViewportFrame, ViewportRenderer, ViewportTarget,
};

const WIDTH: u32 = 1280;
const HEIGHT: u32 = 800;

fn device() -> (wgpu::Device, wgpu::Queue, String) {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
    let adapter = adapters
        .iter()
        .find(|a| a.get_info().device_type == wgpu::DeviceType::Cpu)
        .or(adapters.first())
        .expect("a wgpu adapter")
        .clone();
    let info = adapter.get_info();
    let (device, queue) =
        pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor::default()))
            .expect("a device");
    (device, queue, format!("{} ({:?})", info.name, info.backend))
}

/// What the renderer draws: points, their colours, triangles and lines.
type Scene = (
    Vec<[f32; 3]>,
    Vec<[u8; 4]>,
    Vec<ShadedTriangle>,
    Vec<LineSegment>,
);

/// A scene: `n` points on a mug-sized cylinder and `glyphs` hand glyphs around it.
fn scene(n: usize, glyphs: usize) -> Scene {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let points: Vec<[f32; 3]> = (0..n)
        .map(|_| {
            let a = rng.random_range(0.0..std::f32::consts::TAU);
            [0.04 * a.cos(), 0.04 * a.sin(), rng.random_range(0.0..0.1)]
        })
        .collect();
    let colours = points
        .iter()
        .map(|p| {
            if p[2] > 0.05 {
                [242, 142, 43, 255]
            } else {
                [78, 121, 167, 255]
            }
        })
        .collect();
    let (mut triangles, mut lines) = (Vec::new(), Vec::new());
    let hand = PandaHand::default();
    for i in 0..glyphs {
        let a = i as f32 / glyphs as f32 * std::f32::consts::TAU;
        let pose = Isometry3::new(
            Vector3::new(0.06 * a.cos(), 0.06 * a.sin(), 0.05),
            Vector3::new(0.0, std::f32::consts::FRAC_PI_2, a),
        );
        hand_glyph(
            &pose,
            &hand,
            0.04,
            [255, 215, 0, 255],
            1.5,
            &mut triangles,
            &mut lines,
        );
    }
    (points, colours, triangles, lines)
}

fn clip_from_world() -> [[f32; 4]; 4] {
    let mut camera = tagrasp::gui::camera::OrbitCamera::default();
    camera.fit(nalgebra::Point3::new(0.0, 0.0, 0.05), 0.08);
    tagrasp::gui::camera::column_major(&camera.clip_from_world(WIDTH as f32 / HEIGHT as f32))
}

fn frame_time(c: &mut Criterion) {
    let (device, queue, adapter) = device();
    eprintln!("adapter: {adapter}");
    let target = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("bench target"),
        size: wgpu::Extent3d {
            width: WIDTH,
            height: HEIGHT,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8Unorm,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
        view_formats: &[],
    });
    let view = target.create_view(&wgpu::TextureViewDescriptor::default());
    let frame = ViewportFrame {
        clip_from_world: clip_from_world(),
        size_px: [WIDTH, HEIGHT],
        point_size_pt: 3.0,
        pixels_per_point: 1.0,
        background: [0.1, 0.1, 0.1, 1.0],
        point_budget: None,
    };
    let mut group = c.benchmark_group("viewport_frame_1280x800");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(8));
    for method in [
        PointMethod::CpuSplats,
        PointMethod::ComputeSplats,
        PointMethod::PointsThenFill,
    ] {
        let method_name = match method {
            PointMethod::CpuSplats => "cpu_splats",
            PointMethod::ComputeSplats => "compute_splats",
            PointMethod::PointsThenFill => "points_then_fill",
        };
        for (name, n, glyphs, point_budget) in [
            ("empty", 0, 0, None),
            ("glyphs_50", 0, 50, None),
            ("points_100k", 100_000, 0, None),
            ("points_20k_glyphs_50", 20_000, 50, None),
            ("points_100k_glyphs_3", 100_000, 3, None),
            ("points_100k_glyphs_50", 100_000, 50, None),
            ("points_1m_glyphs_50", 1_000_000, 50, None),
            (
                "points_1m_glyphs_50_moving",
                1_000_000,
                50,
                Some(tagrasp::gui::viewport::MOVING_POINT_BUDGET),
            ),
        ] {
            let frame = ViewportFrame {
                point_budget,
                ..frame
            };
            let (points, colours, triangles, lines) = scene(n, glyphs);
            let mut renderer = ViewportRenderer::with_method(
                &device,
                ViewportTarget {
                    colour_format: wgpu::TextureFormat::Rgba8Unorm,
                    depth_format: None,
                    sample_count: 1,
                },
                method,
            );
            renderer.set_points(&device, &points, &colours).unwrap();
            renderer.set_lines(&device, &queue, &lines);
            renderer.set_triangles(&device, &queue, &triangles);
            group.bench_function(format!("{method_name}/{name}"), |b| {
                b.iter_custom(|iterations| {
                    let clock = Clock::start();
                    for _ in 0..iterations {
                        let mut encoder = device.create_command_encoder(&Default::default());
                        renderer.prepare(&device, &queue, &mut encoder, &frame);
                        {
                            let mut pass = encoder
                                .begin_render_pass(&wgpu::RenderPassDescriptor {
                                    label: Some("bench pass"),
                                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                                        view: &view,
                                        resolve_target: None,
                                        depth_slice: None,
                                        ops: wgpu::Operations {
                                            load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                                            store: wgpu::StoreOp::Store,
                                        },
                                    })],
                                    ..Default::default()
                                })
                                .forget_lifetime();
                            renderer.paint(&mut pass);
                        }
                        let submission = queue.submit(Some(encoder.finish()));
                        device
                            .poll(wgpu::PollType::Wait {
                                submission_index: Some(submission),
                                timeout: Some(Duration::from_secs(30)),
                            })
                            .unwrap();
                    }
                    clock.elapsed()
                });
            });
        }
    }
    group.finish();
}

fn open_to_first_coloured_frame(c: &mut Criterion) {
    let mut group = c.benchmark_group("gui");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(20));
    group.bench_function("open_mug_to_first_coloured_frame", |b| {
        b.iter_custom(|iterations| {
            let mut total = Duration::ZERO;
            for _ in 0..iterations {
                let mut h = egui_kittest::Harness::builder()
                    .with_size(egui::vec2(1280.0, 800.0))
                    .wgpu()
                    .build_eframe(|cc| {
                        tagrasp::gui::GuiApp::new(cc, tagrasp::gui::GuiOptions::default())
                    });
                h.render().unwrap();
                let start = Instant::now();
                h.state_mut()
                    .open_object(tagrasp::gui::document::ObjectSource::Bundled("mug".into()));
                while h.state().document.vocabulary.is_none() {
                    assert!(h.state_mut().wait_for_jobs(Duration::from_secs(120)));
                    h.step();
                }
                h.render().unwrap();
                total += start.elapsed();
            }
            total
        });
    });
    group.finish();
}

criterion_group!(benches, frame_time, open_to_first_coloured_frame);
criterion_main!(benches);
