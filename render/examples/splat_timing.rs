//! Timing harness for the headless renderer: 4 views of 100k points at 1024 x 1024 with readback,
//! for both methods and several splat radii (multiples of the mean spacing), to see where time
//! goes. `cargo run --release -p tagrasp-render --example splat_timing [-- --quick]` (`--quick`:
//! the default radius only).

use std::time::Instant;
use tagrasp_render::{
    AdapterPreference, HeadlessRenderer, SplatCloud, SplatMethod, create_headless_context,
    splat_radius_for,
};

#[path = "../benches/scene/mod.rs"]
mod scene;

use scene::{SIZE, cameras, cloud_points};

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let context = create_headless_context(AdapterPreference::Cpu).expect("an adapter");
    eprintln!("adapter: {}", context.info);
    let (positions, normals) = cloud_points();
    let spacing = splat_radius_for(&positions) / 3.0;
    let four = cameras(4);
    eprintln!(
        "spacing {spacing} m = {} px",
        spacing / four[0].metres_per_pixel
    );
    let multiples: &[f32] = if quick {
        &[3.0]
    } else {
        &[3.0, 2.0, 1.5, 1.0, 0.0]
    };
    for method in [SplatMethod::PointsThenFill, SplatMethod::RoundSplats] {
        let renderer = HeadlessRenderer::with_method(&context, method).expect("renderer");
        for cull in [false, true] {
            for &mult in multiples {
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
                    "{method:?} cull {cull} radius {mult} x spacing: 4 views {:.1} ms (median of 3)",
                    times[1]
                );
            }
        }
    }
}
