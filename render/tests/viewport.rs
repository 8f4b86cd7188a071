//! The viewport's three point methods draw the same picture on the software GPU (lavapipe on
//! Vulkan and llvmpipe on GL): the nearest point's disc at every pixel, shaded triangles and
//! lines hidden exactly where a point or a triangle is nearer, the point budget honoured; and
//! the picture changes with the scene.

use tagrasp_render::viewport::{
    LineSegment, PointMethod, ShadedTriangle, ViewportFrame, ViewportImage, ViewportRenderer,
    ViewportTarget,
};
use tagrasp_render::{AdapterPreference, AdapterRequest, GpuContext, create_context};

const WIDTH: u32 = 160;
const HEIGHT: u32 = 120;
const BACKGROUND: [f32; 4] = [0.1, 0.1, 0.1, 1.0];

fn context(backends: wgpu::Backends) -> GpuContext {
    create_context(&AdapterRequest {
        backends,
        name_contains: None,
        prefer: AdapterPreference::Cpu,
    })
    .unwrap_or_else(|e| panic!("a software adapter on {backends:?}: {e}"))
}

/// A perspective camera at (0, 0, 3) looking down -z (near 0.5, far 10), column-major.
fn clip_from_world() -> [[f32; 4]; 4] {
    let (near, far) = (0.5f32, 10.0f32);
    let f = 1.0 / (30f32.to_radians()).tan();
    let aspect = WIDTH as f32 / HEIGHT as f32;
    let a = far / (near - far);
    let b = near * far / (near - far);
    // clip = P * V with V a translation by -3 along z.
    [
        [f / aspect, 0.0, 0.0, 0.0],
        [0.0, f, 0.0, 0.0],
        [0.0, 0.0, a, -1.0],
        [0.0, 0.0, a * -3.0 + b, 3.0],
    ]
}

/// A unit sphere of points, red above the equator and blue below.
fn sphere(n: usize) -> (Vec<[f32; 3]>, Vec<[u8; 4]>) {
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    let positions: Vec<[f32; 3]> = (0..n)
        .map(|i| {
            let y = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
            let r = (1.0 - y * y).sqrt();
            let a = golden * i as f32;
            [r * a.cos(), y, r * a.sin()]
        })
        .collect();
    let colours = positions
        .iter()
        .map(|p| {
            if p[1] > 0.0 {
                [220, 40, 40, 255]
            } else {
                [40, 40, 220, 255]
            }
        })
        .collect();
    (positions, colours)
}

/// A green line in front of the sphere (z = 1.5, y = -0.3) and a yellow one behind it
/// (z = -1.5, y = 0.3), both horizontal and wider than the sphere on screen.
fn lines() -> Vec<LineSegment> {
    let line = |y: f32, z: f32, colour| LineSegment {
        a: [-3.0, y, z],
        b: [3.0, y, z],
        colour,
        width_px: 3.0,
    };
    vec![
        line(-0.3, 1.5, [0, 255, 0, 255]),
        line(0.3, -1.5, [255, 255, 0, 255]),
    ]
}

/// The centre of the box in front of the sphere ([`triangles`]).
const BOX_CENTRE: [f32; 3] = [0.55, -0.45, 1.3];

/// A magenta box in front of the sphere's lower right, turned so that its faces take different
/// shades, and a cyan quad behind the sphere (z = -1.5, y from 0.55 to 0.85), wider than it on
/// screen.
fn triangles() -> Vec<ShadedTriangle> {
    let (cy, sy) = (0.5f32.cos(), 0.5f32.sin());
    let (cx, sx) = (0.4f32.cos(), 0.4f32.sin());
    let corner = |i: usize| {
        let h = |bit: usize| if i & bit != 0 { 0.15 } else { -0.15 };
        let (x, y, z) = (h(1), h(2), h(4));
        // About y, then about x.
        let (x, z) = (cy * x + sy * z, -sy * x + cy * z);
        let (y, z) = (cx * y - sx * z, sx * y + cx * z);
        [BOX_CENTRE[0] + x, BOX_CENTRE[1] + y, BOX_CENTRE[2] + z]
    };
    let magenta = [220, 0, 220, 255];
    let faces = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let mut out: Vec<ShadedTriangle> = faces
        .iter()
        .flat_map(|f| {
            [[f[0], f[1], f[2]], [f[0], f[2], f[3]]].map(|t| ShadedTriangle {
                vertices: t.map(corner),
                colour: magenta,
            })
        })
        .collect();
    let quad = [
        [-3.0, 0.55, -1.5],
        [3.0, 0.55, -1.5],
        [3.0, 0.85, -1.5],
        [-3.0, 0.85, -1.5],
    ];
    for t in [[0, 1, 2], [0, 2, 3]] {
        out.push(ShadedTriangle {
            vertices: t.map(|k| quad[k]),
            colour: [0, 220, 220, 255],
        });
    }
    out
}

/// The pixel that holds the projection of `p`.
fn pixel_of(p: [f32; 3]) -> (u32, u32) {
    let m = clip_from_world();
    let row = |r: usize| m[0][r] * p[0] + m[1][r] * p[1] + m[2][r] * p[2] + m[3][r];
    let (x, y) = (row(0) / row(3), row(1) / row(3));
    (
        ((x * 0.5 + 0.5) * WIDTH as f32) as u32,
        ((0.5 - y * 0.5) * HEIGHT as f32) as u32,
    )
}

fn draw(
    context: &GpuContext,
    method: PointMethod,
    points: &(Vec<[f32; 3]>, Vec<[u8; 4]>),
    point_size_pt: f32,
    point_budget: Option<u32>,
) -> (ViewportImage, u32) {
    let (device, queue) = (&context.device, &context.queue);
    let mut renderer = ViewportRenderer::with_method(
        device,
        ViewportTarget {
            colour_format: wgpu::TextureFormat::Rgba8Unorm,
            depth_format: None,
            sample_count: 1,
        },
        method,
    );
    assert_eq!(renderer.method(), method);
    renderer.set_points(device, &points.0, &points.1).unwrap();
    renderer.set_lines(device, queue, &lines());
    renderer.set_triangles(device, queue, &triangles());
    assert_eq!(renderer.triangle_count(), 14);
    let frame = ViewportFrame {
        clip_from_world: clip_from_world(),
        size_px: [WIDTH, HEIGHT],
        point_size_pt,
        pixels_per_point: 1.0,
        background: BACKGROUND,
        point_budget,
    };
    let mut encoder = device.create_command_encoder(&Default::default());
    renderer.prepare(device, queue, &mut encoder, &frame);
    queue.submit(Some(encoder.finish()));
    let image = renderer.read_rgba(device, queue).unwrap();
    (image, renderer.points_drawn())
}

fn pixel(image: &ViewportImage, x: u32, y: u32) -> [u8; 4] {
    let i = ((y * image.width + x) * 4) as usize;
    image.rgba[i..i + 4].try_into().unwrap()
}

/// Share of pixels whose channels differ by more than 2.
fn share_differing(a: &ViewportImage, b: &ViewportImage) -> f64 {
    let differing = a
        .rgba
        .chunks_exact(4)
        .zip(b.rgba.chunks_exact(4))
        .filter(|(p, q)| p.iter().zip(q.iter()).any(|(x, y)| x.abs_diff(*y) > 2))
        .count();
    differing as f64 / (a.width * a.height) as f64
}

/// Draws with the CPU splats on `backends` and checks the picture; compares `others` with it.
fn methods_agree_on(backends: wgpu::Backends, others: &[PointMethod]) {
    let context = context(backends);
    let splat_methods: &[PointMethod] = if others.contains(&PointMethod::ComputeSplats) {
        &[PointMethod::CpuSplats, PointMethod::ComputeSplats]
    } else {
        &[PointMethod::CpuSplats]
    };
    let points = sphere(20_000);
    let (cpu, drawn) = draw(&context, PointMethod::CpuSplats, &points, 3.0, None);
    assert_eq!(drawn, 20_000);
    let background = BACKGROUND.map(|c| (c * 255.0).round() as u8);
    // The sphere's centre shows its points; the corner the background; the line in front
    // crosses the sphere, the one behind shows only beside it.
    let centre_y = HEIGHT / 2;
    let [r, g, b, _] = pixel(&cpu, WIDTH / 2, centre_y - 20);
    assert!(
        r > 120 && g < 60 && b < 60,
        "red upper half: {:?}",
        [r, g, b]
    );
    assert_eq!(pixel(&cpu, 2, 2), background);
    let (x, y) = pixel_of([0.0, -0.3, 1.5]);
    assert_eq!(pixel(&cpu, x, y), [0, 255, 0, 255], "the line in front");
    let (_, behind_y) = pixel_of([0.0, 0.3, -1.5]);
    let yellow =
        |x: u32| (behind_y - 2..=behind_y + 2).any(|y| pixel(&cpu, x, y) == [255, 255, 0, 255]);
    assert!(
        !(WIDTH / 2 - 20..WIDTH / 2 + 20).any(yellow),
        "the line behind the sphere shows through it"
    );
    let (beside_x, _) = pixel_of([-2.5, 0.3, -1.5]);
    assert!(yellow(beside_x), "the line behind shows beside the sphere");
    // The box in front hides the sphere behind it, shaded: its faces take more than one shade
    // of magenta. The quad behind shows only beside the sphere.
    let magenta = |p: [u8; 4]| p[0] > 70 && p[1] < 20 && p[2] > 70 && p[0].abs_diff(p[2]) < 3;
    let (x, y) = pixel_of(BOX_CENTRE);
    assert!(magenta(pixel(&cpu, x, y)), "{:?}", pixel(&cpu, x, y));
    let mut shades: Vec<u8> = cpu
        .rgba
        .chunks_exact(4)
        .map(|p| [p[0], p[1], p[2], p[3]])
        .filter(|&p| magenta(p))
        .map(|p| p[0])
        .collect();
    shades.sort_unstable();
    shades.dedup();
    assert!(shades.len() >= 2, "one shade on every face: {shades:?}");
    let cyan = |p: [u8; 4]| p[0] < 20 && p[1] > 70 && p[2] > 70;
    let (_, quad_y) = pixel_of([0.0, 0.7, -1.5]);
    assert!(
        !(WIDTH / 2 - 10..WIDTH / 2 + 10).any(|x| cyan(pixel(&cpu, x, quad_y))),
        "the quad behind the sphere shows through it"
    );
    let (beside_x, _) = pixel_of([-2.5, 0.7, -1.5]);
    assert!(
        cyan(pixel(&cpu, beside_x, quad_y)),
        "the quad behind shows beside the sphere: {:?}",
        pixel(&cpu, beside_x, quad_y)
    );
    for &method in others {
        let (other, _) = draw(&context, method, &points, 3.0, None);
        let share = share_differing(&cpu, &other);
        assert!(
            share < 0.01,
            "{method:?} differs from the CPU splats on {share:.4}"
        );
    }
    // The comparison can fail: bigger discs are another picture.
    let (bigger, _) = draw(&context, PointMethod::CpuSplats, &points, 7.0, None);
    assert!(share_differing(&cpu, &bigger) > 0.05);
    // The budget draws a prefix of the shuffled points, spread over the whole sphere.
    for &method in splat_methods {
        let (sparse, drawn) = draw(&context, method, &points, 3.0, Some(200));
        assert_eq!(drawn, 200);
        let count = |image: &ViewportImage, keep: fn(&[u8]) -> bool| {
            image.rgba.chunks_exact(4).filter(|p| keep(p)).count()
        };
        let red: fn(&[u8]) -> bool = |p| p[0] > 120 && p[1] < 60;
        let blue: fn(&[u8]) -> bool = |p| p[2] > 120 && p[1] < 60;
        assert!(
            count(&sparse, red) < count(&cpu, red) / 2,
            "{method:?}: 200 points cover as much as 20,000"
        );
        assert!(
            count(&sparse, red) > 100 && count(&sparse, blue) > 100,
            "{method:?}"
        );
    }
}

#[test]
fn the_point_methods_agree_on_lavapipe() {
    assert!(PointMethod::compute_splats_supported(
        &context(wgpu::Backends::VULKAN).device
    ));
    methods_agree_on(
        wgpu::Backends::VULKAN,
        &[PointMethod::ComputeSplats, PointMethod::PointsThenFill],
    );
}

/// On wgpu's GL backend the CPU splats (the default on a software GPU) draw the picture; the
/// compute splats are not offered there (their storage images stay empty), and the
/// `PointsThenFill` baseline's offscreen image reads back empty too, so neither is compared.
#[test]
fn the_point_methods_agree_on_llvmpipe_gl() {
    assert!(!PointMethod::compute_splats_supported(
        &context(wgpu::Backends::GL).device
    ));
    methods_agree_on(wgpu::Backends::GL, &[]);
}
