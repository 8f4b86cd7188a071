//! The headless renderer on a software rasteriser (`AdapterPreference::Cpu`): point ids are exact
//! against a CPU reference for both methods (square splats for the default
//! `SplatMethod::PointsThenFill`, round ones for `SplatMethod::RoundSplats`), depth matches the
//! ids, colours and errors behave.

use std::sync::OnceLock;
use tagrasp_render::{
    AdapterPreference, AdapterRequest, GpuContext, HeadlessRenderer, NO_POINT, RenderError,
    RenderedImage, SplatCamera, SplatCloud, SplatMethod, create_context, create_headless_context,
    headless::BACKGROUND_RGBA,
};

fn renderer() -> &'static (GpuContext, HeadlessRenderer) {
    static R: OnceLock<(GpuContext, HeadlessRenderer)> = OnceLock::new();
    R.get_or_init(|| {
        let context = create_headless_context(AdapterPreference::Cpu).expect("an adapter");
        let renderer = HeadlessRenderer::new(&context).expect("renderer");
        (context, renderer)
    })
}

fn round_renderer() -> &'static HeadlessRenderer {
    static R: OnceLock<HeadlessRenderer> = OnceLock::new();
    R.get_or_init(|| {
        HeadlessRenderer::with_method(&renderer().0, SplatMethod::RoundSplats).expect("renderer")
    })
}

type M4 = [[f32; 4]; 4];

fn mul(a: &M4, b: &M4) -> M4 {
    let mut out = [[0.0; 4]; 4];
    for c in 0..4 {
        for r in 0..4 {
            out[c][r] = (0..4).map(|k| a[k][r] * b[c][k]).sum();
        }
    }
    out
}

fn transform(m: &M4, p: [f32; 3]) -> [f32; 3] {
    std::array::from_fn(|r| m[0][r] * p[0] + m[1][r] * p[1] + m[2][r] * p[2] + m[3][r])
}

/// Orthographic camera: rotation about the object's y axis by `yaw`, then the object origin
/// placed `distance` in front of the camera.
struct TestCamera {
    camera_from_object: M4,
    half_extent_m: f32,
    near_m: f32,
    far_m: f32,
    size: u32,
}

impl TestCamera {
    fn new(yaw: f32, distance: f32, half_extent_m: f32, size: u32) -> Self {
        let (s, c) = yaw.sin_cos();
        let camera_from_object = [
            [c, 0.0, -s, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [s, 0.0, c, 0.0],
            [0.0, 0.0, -distance, 1.0],
        ];
        Self {
            camera_from_object,
            half_extent_m,
            near_m: distance - 0.2,
            far_m: distance + 0.2,
            size,
        }
    }

    fn splat_camera(&self) -> SplatCamera {
        let (h, n, f) = (self.half_extent_m, self.near_m, self.far_m);
        let clip_from_camera = [
            [1.0 / h, 0.0, 0.0, 0.0],
            [0.0, 1.0 / h, 0.0, 0.0],
            [0.0, 0.0, -1.0 / (f - n), 0.0],
            [0.0, 0.0, -n / (f - n), 1.0],
        ];
        SplatCamera {
            clip_from_object: mul(&clip_from_camera, &self.camera_from_object),
            camera_from_object: self.camera_from_object,
            metres_per_pixel: 2.0 * h / self.size as f32,
            near_m: n,
            far_m: f,
        }
    }

    /// Continuous pixel coordinates and depth of a point.
    fn project(&self, p: [f32; 3]) -> (f32, f32, f32) {
        let q = transform(&self.camera_from_object, p);
        let s = self.size as f32;
        let u = (q[0] / self.half_extent_m * 0.5 + 0.5) * s;
        let v = (0.5 - q[1] / self.half_extent_m * 0.5) * s;
        (u, v, -q[2])
    }
}

/// Two Fibonacci spheres: a large one and a small one in front of it, so that there is occlusion.
fn two_spheres(n: usize) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    for (centre, radius, count) in [
        ([0.0, 0.0, 0.0], 0.05, n),
        ([0.02, 0.01, 0.06], 0.02, n / 4),
    ] {
        for i in 0..count {
            let y = 1.0 - 2.0 * (i as f32 + 0.5) / count as f32;
            let r = (1.0 - y * y).sqrt();
            let a = golden * i as f32;
            let d = [r * a.cos(), y, r * a.sin()];
            positions.push(std::array::from_fn(|k| centre[k] + radius * d[k]));
            normals.push(d);
        }
    }
    (positions, normals)
}

/// Checks every pixel against a CPU reference of the same round splats: the id at a pixel is a
/// point whose splat covers the pixel centre and which is the nearest of those; empty only where
/// no splat covers it; depth equals the point's depth.
fn assert_ids_exact_discs(image: &RenderedImage, cloud: &SplatCloud<'_>, camera: &TestCamera) {
    let size = camera.size as usize;
    let mpp = 2.0 * camera.half_extent_m / camera.size as f32;
    let r_px = cloud.splat_radius_m.max(0.75 * mpp) / mpp;
    // Pixel centres closer than this to a splat's rim are ambiguous (float rounding).
    let tol = 0.02;
    let mut min_definite = vec![f32::INFINITY; size * size];
    let mut min_any = vec![f32::INFINITY; size * size];
    let projected: Vec<(f32, f32, f32)> =
        cloud.positions.iter().map(|p| camera.project(*p)).collect();
    for &(u, v, d) in &projected {
        let x0 = (u - r_px - 1.0).floor().max(0.0) as usize;
        let x1 = ((u + r_px + 1.0).ceil() as usize).min(size - 1);
        let y0 = (v - r_px - 1.0).floor().max(0.0) as usize;
        let y1 = ((v + r_px + 1.0).ceil() as usize).min(size - 1);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let dist = ((x as f32 + 0.5 - u).powi(2) + (y as f32 + 0.5 - v).powi(2)).sqrt();
                let i = y * size + x;
                if dist < r_px - tol {
                    min_definite[i] = min_definite[i].min(d);
                }
                if dist <= r_px + tol {
                    min_any[i] = min_any[i].min(d);
                }
            }
        }
    }
    let mut covered = 0;
    for y in 0..size {
        for x in 0..size {
            let i = y * size + x;
            let id = image.point_id[i];
            if id == NO_POINT {
                assert!(
                    min_definite[i].is_infinite(),
                    "pixel ({x}, {y}) is covered but empty"
                );
                assert!(image.depth_m[i].is_infinite());
                assert_eq!(image.rgba[i * 4..i * 4 + 4], BACKGROUND_RGBA);
                continue;
            }
            covered += 1;
            let (u, v, d) = projected[id as usize];
            let dist = ((x as f32 + 0.5 - u).powi(2) + (y as f32 + 0.5 - v).powi(2)).sqrt();
            assert!(
                dist <= r_px + tol,
                "pixel ({x}, {y}): point {id} is {dist} px away"
            );
            assert!(
                d <= min_definite[i] + 1e-5 && d >= min_any[i] - 1e-5,
                "pixel ({x}, {y}): point {id} at depth {d}, nearest covering {}",
                min_definite[i]
            );
            assert!(
                (image.depth_m[i] - d).abs() < 1e-4,
                "depth {} vs {d}",
                image.depth_m[i]
            );
        }
    }
    assert!(
        covered > size * size / 10,
        "the spheres cover the image: {covered}"
    );
}

/// Checks every pixel against a CPU reference of square splats of half-side `r` pixels centred on
/// the pixel that each point falls in: the id at a pixel is a point whose square covers it and
/// which is the nearest of those; empty only where no square covers it; depth equals the point's
/// depth and the colour is the background where empty.
fn assert_ids_exact_squares(
    image: &RenderedImage,
    positions: &[[f32; 3]],
    camera: &TestCamera,
    r: i64,
) {
    let size = camera.size as i64;
    // A point this close to a pixel edge may fall in either pixel (float rounding).
    let tol = 0.01;
    let n = (size * size) as usize;
    let mut min_definite = vec![f32::INFINITY; n];
    let mut min_any = vec![f32::INFINITY; n];
    let projected: Vec<(f32, f32, f32)> = positions.iter().map(|p| camera.project(*p)).collect();
    // The pixel range a point may fall in, per axis.
    let cells = |u: f32| ((u - tol).floor() as i64, (u + tol).floor() as i64);
    for &(u, v, d) in &projected {
        let ((x_lo, x_hi), (y_lo, y_hi)) = (cells(u), cells(v));
        for y in (y_lo - r).max(0)..=(y_hi + r).min(size - 1) {
            for x in (x_lo - r).max(0)..=(x_hi + r).min(size - 1) {
                let i = (y * size + x) as usize;
                min_any[i] = min_any[i].min(d);
                if x >= x_hi - r && x <= x_lo + r && y >= y_hi - r && y <= y_lo + r {
                    min_definite[i] = min_definite[i].min(d);
                }
            }
        }
    }
    let mut covered = 0;
    for y in 0..size {
        for x in 0..size {
            let i = (y * size + x) as usize;
            let id = image.point_id[i];
            if id == NO_POINT {
                assert!(
                    min_definite[i].is_infinite(),
                    "pixel ({x}, {y}) is covered but empty"
                );
                assert!(image.depth_m[i].is_infinite());
                assert_eq!(image.rgba[i * 4..i * 4 + 4], BACKGROUND_RGBA);
                continue;
            }
            covered += 1;
            let (u, v, d) = projected[id as usize];
            let ((x_lo, x_hi), (y_lo, y_hi)) = (cells(u), cells(v));
            assert!(
                x >= x_lo - r && x <= x_hi + r && y >= y_lo - r && y <= y_hi + r,
                "pixel ({x}, {y}): point {id} at ({u}, {v}) is outside its square"
            );
            assert!(
                d <= min_definite[i] + 1e-5 && d >= min_any[i] - 1e-5,
                "pixel ({x}, {y}): point {id} at depth {d}, nearest covering {}",
                min_definite[i]
            );
            assert!(
                (image.depth_m[i] - d).abs() < 1e-6,
                "depth {} vs {d}",
                image.depth_m[i]
            );
        }
    }
    assert!(
        covered > (size * size / 10) as usize,
        "the spheres cover the image: {covered}"
    );
}

/// Culling back-facing splats (outward normals) keeps the picture: the same ids almost
/// everywhere, and never a point that faces away.
fn assert_culling_keeps_the_picture(
    renderer: &HeadlessRenderer,
    cloud: &SplatCloud<'_>,
    camera: &TestCamera,
    image: &RenderedImage,
) {
    let culled = SplatCloud {
        cull_back_facing: true,
        ..*cloud
    };
    let size = camera.size;
    let culled_image = renderer
        .render(&culled, &camera.splat_camera(), size, size)
        .expect("render");
    let same = image
        .point_id
        .iter()
        .zip(&culled_image.point_id)
        .filter(|(a, b)| a == b)
        .count();
    assert!(same as f32 > 0.99 * image.point_id.len() as f32, "{same}");
    for &id in culled_image.point_id.iter().filter(|&&id| id != NO_POINT) {
        let n = cloud.normals[id as usize];
        let m = &camera.camera_from_object;
        let n_cam_z = m[0][2] * n[0] + m[1][2] * n[1] + m[2][2] * n[2];
        assert!(
            n_cam_z >= -0.26,
            "point {id} faces away ({n_cam_z}) but was drawn"
        );
    }
}

#[test]
fn point_ids_are_exact_against_a_cpu_reference_of_square_splats() {
    let (_, renderer) = renderer();
    assert_eq!(renderer.method(), SplatMethod::PointsThenFill);
    let (positions, normals) = two_spheres(6000);
    let spacing_radius = tagrasp_render::splat_radius_for(&positions);
    for (yaw, size, radius_m) in [
        (0.0, 128, spacing_radius),
        (0.7, 100, spacing_radius),
        (2.5, 97, spacing_radius),
        (1.2, 111, 0.0),
        (0.3, 90, 0.5 * spacing_radius),
    ] {
        let cloud = SplatCloud {
            positions: &positions,
            normals: &normals,
            colors: None,
            splat_radius_m: radius_m,
            cull_back_facing: false,
        };
        let camera = TestCamera::new(yaw, 1.0, 0.07, size);
        let image = renderer
            .render(&cloud, &camera.splat_camera(), size, size)
            .expect("render");
        assert_eq!(image.rgba.len(), (size * size * 4) as usize);
        let mpp = 2.0 * camera.half_extent_m / size as f32;
        let r = (radius_m / mpp * std::f32::consts::PI.sqrt() * 0.5).round() as i64;
        assert_ids_exact_squares(&image, &positions, &camera, r);
        if radius_m == spacing_radius {
            assert_culling_keeps_the_picture(renderer, &cloud, &camera, &image);
        }
    }
}

#[test]
fn round_splat_ids_are_exact_against_a_cpu_reference() {
    let renderer = round_renderer();
    let (positions, normals) = two_spheres(6000);
    let cloud = SplatCloud {
        positions: &positions,
        normals: &normals,
        colors: None,
        splat_radius_m: tagrasp_render::splat_radius_for(&positions),
        cull_back_facing: false,
    };
    for (yaw, size) in [(0.0, 128), (0.7, 100), (2.5, 97)] {
        let camera = TestCamera::new(yaw, 1.0, 0.07, size);
        let image = renderer
            .render(&cloud, &camera.splat_camera(), size, size)
            .expect("render");
        assert_eq!(image.rgba.len(), (size * size * 4) as usize);
        assert_ids_exact_discs(&image, &cloud, &camera);
        assert_culling_keeps_the_picture(renderer, &cloud, &camera, &image);
    }
}

#[test]
fn render_many_equals_single_renders() {
    for renderer in [&renderer().1, round_renderer()] {
        render_many_equals_single_renders_with(renderer);
    }
}

fn render_many_equals_single_renders_with(renderer: &HeadlessRenderer) {
    let (positions, normals) = two_spheres(3000);
    let cloud = SplatCloud {
        positions: &positions,
        normals: &normals,
        colors: None,
        splat_radius_m: 0.004,
        cull_back_facing: false,
    };
    let cameras: Vec<SplatCamera> = [0.0, 1.5, 3.0]
        .iter()
        .map(|&yaw| TestCamera::new(yaw, 1.0, 0.07, 64).splat_camera())
        .collect();
    let many = renderer
        .render_many(&cloud, &cameras, 64, 64)
        .expect("render");
    assert_eq!(many.len(), 3);
    for (camera, image) in cameras.iter().zip(&many) {
        let single = renderer.render(&cloud, camera, 64, 64).expect("render");
        assert_eq!(&single, image);
    }
    assert_ne!(
        many[0].point_id, many[1].point_id,
        "different cameras see different points"
    );
}

#[test]
fn shading_follows_normals_and_colours() {
    let (_, renderer) = renderer();
    let (positions, normals) = two_spheres(4000);
    let red = vec![[230u8, 20, 20, 255]; positions.len()];
    let cloud = SplatCloud {
        positions: &positions,
        normals: &normals,
        colors: Some(&red),
        splat_radius_m: tagrasp_render::splat_radius_for(&positions),
        cull_back_facing: false,
    };
    let camera = TestCamera::new(0.0, 1.0, 0.07, 128);
    let image = renderer
        .render(&cloud, &camera.splat_camera(), 128, 128)
        .expect("render");
    let px = |x: usize, y: usize| &image.rgba[(y * 128 + x) * 4..(y * 128 + x) * 4 + 4];
    // A pixel of the big sphere facing the camera (left of the small sphere) is red and brighter
    // than one near the big sphere's rim, where the normal is at a grazing angle.
    let facing = px(44, 64);
    let rim = px(64 - 44, 64);
    assert!(
        facing[0] > 150 && facing[1] < 40 && facing[2] < 40,
        "{facing:?}"
    );
    assert!(facing[0] > rim[0] + 30, "facing {facing:?} vs rim {rim:?}");
}

#[test]
fn a_missing_adapter_is_a_clear_error() {
    let request = AdapterRequest {
        backends: wgpu::Backends::all(),
        name_contains: Some("no-such-adapter-xyz".to_owned()),
        prefer: AdapterPreference::Cpu,
    };
    let err = create_context(&request).expect_err("no adapter has that name");
    let msg = err.to_string();
    assert!(matches!(err, RenderError::NoAdapter { .. }));
    assert!(msg.contains("no GPU adapter found"), "{msg}");
    assert!(msg.contains("no-such-adapter-xyz"), "{msg}");
    assert!(msg.contains("mesa-vulkan-drivers"), "{msg}");
    let none = AdapterRequest {
        backends: wgpu::Backends::empty(),
        name_contains: None,
        prefer: AdapterPreference::Gpu,
    };
    let msg = create_context(&none).expect_err("no backend").to_string();
    assert!(msg.contains("backends none"), "{msg}");
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let (_, renderer) = renderer();
    let (positions, normals) = two_spheres(100);
    let camera = TestCamera::new(0.0, 1.0, 0.07, 32).splat_camera();
    let cloud = SplatCloud {
        positions: &positions,
        normals: &normals[..10],
        colors: None,
        splat_radius_m: 0.01,
        cull_back_facing: false,
    };
    let err = renderer
        .render(&cloud, &camera, 32, 32)
        .expect_err("lengths differ");
    assert!(err.to_string().contains("normals"), "{err}");
    let cloud = SplatCloud {
        normals: &normals,
        splat_radius_m: f32::NAN,
        ..cloud
    };
    assert!(renderer.render(&cloud, &camera, 32, 32).is_err());
    let cloud = SplatCloud {
        splat_radius_m: 0.01,
        ..cloud
    };
    assert!(renderer.render(&cloud, &camera, 0, 32).is_err());
    assert!(
        renderer
            .render(&cloud, &camera, renderer.max_size() + 1, 8)
            .is_err()
    );
    let mut bad_camera = camera;
    bad_camera.far_m = bad_camera.near_m;
    assert!(renderer.render(&cloud, &bad_camera, 32, 32).is_err());
    // An empty cloud renders an empty image.
    let empty = SplatCloud {
        positions: &[],
        normals: &[],
        colors: None,
        splat_radius_m: 0.01,
        cull_back_facing: false,
    };
    let image = renderer
        .render(&empty, &camera, 32, 32)
        .expect("empty render");
    assert!(image.point_id.iter().all(|&id| id == NO_POINT));
    assert!(image.depth_m.iter().all(|d| d.is_infinite()));
}

#[test]
fn both_methods_shade_a_point_alike() {
    // The fill's CPU shading is the splat shader's: where both methods show the same point, the
    // colours agree to within rounding.
    let (positions, normals) = two_spheres(4000);
    let colours: Vec<[u8; 4]> = (0..positions.len())
        .map(|i| [(i * 7 % 256) as u8, (i * 13 % 256) as u8, 200, 255])
        .collect();
    for colors in [None, Some(colours.as_slice())] {
        let cloud = SplatCloud {
            positions: &positions,
            normals: &normals,
            colors,
            splat_radius_m: tagrasp_render::splat_radius_for(&positions),
            cull_back_facing: false,
        };
        let camera = TestCamera::new(0.4, 1.0, 0.07, 96).splat_camera();
        let fill = renderer()
            .1
            .render(&cloud, &camera, 96, 96)
            .expect("render");
        let round = round_renderer()
            .render(&cloud, &camera, 96, 96)
            .expect("render");
        let mut same = 0;
        for (i, (a, b)) in fill.point_id.iter().zip(&round.point_id).enumerate() {
            if a == b && *a != NO_POINT {
                same += 1;
                let (p, q) = (&fill.rgba[i * 4..i * 4 + 4], &round.rgba[i * 4..i * 4 + 4]);
                assert!(
                    p.iter().zip(q).all(|(x, y)| x.abs_diff(*y) <= 1),
                    "pixel {i}: point {a}: {p:?} vs {q:?}"
                );
                assert!((fill.depth_m[i] - round.depth_m[i]).abs() < 1e-6);
            }
        }
        assert!(same > 300, "{same} pixels show the same point");
    }
}
