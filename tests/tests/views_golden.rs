//! Golden images of the default views of two bundled objects (knife and mug, 256 x 256) rendered
//! on a software rasteriser, compared with a tolerance that both Mesa backends pass (Vulkan
//! lavapipe and GL llvmpipe: `WGPU_BACKEND=vulkan` / `WGPU_BACKEND=gl`).
//!
//! Tolerance, per image: mean absolute difference per channel <= 2.0 (of 255), and at most 1.5 %
//! of the pixels differ by more than 32 in some channel. On failure the actual image is written
//! next to the golden one as `<name>.actual.png`. `UPDATE_GOLDEN=1` rewrites the golden images.

use nalgebra::{Point3, Vector3};
use rand::{Rng as _, SeedableRng as _};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use tagrasp_pipeline::views::{ViewOptions, render_views};
use tagrasp_pipeline::{Object, TriMesh};
use tagrasp_render::{AdapterPreference, GpuContext, HeadlessRenderer, create_headless_context};
use tagrasp_tests::repo_root;

const SIZE: u32 = 256;
const MAX_MEAN_ABS_DIFF: f64 = 2.0;
const MAX_SHARE_OVER_32: f64 = 0.015;

fn renderer() -> &'static (GpuContext, HeadlessRenderer) {
    static R: OnceLock<(GpuContext, HeadlessRenderer)> = OnceLock::new();
    R.get_or_init(|| {
        let context = create_headless_context(AdapterPreference::Cpu).expect("an adapter");
        let renderer = HeadlessRenderer::new(&context).expect("renderer");
        (context, renderer)
    })
}

/// A bundled YCB mesh sampled area-weighted into 20,000 points with face normals (seeded).
fn bundled_object(name: &str, file: &str) -> Object {
    let path = repo_root().join("assets/ycb").join(file);
    let mut f = std::fs::File::open(&path).expect("bundled mesh");
    let mesh = stl_io::read_stl(&mut f).expect("valid STL");
    let tris: Vec<[Point3<f32>; 3]> = mesh
        .faces
        .iter()
        .map(|t| {
            t.vertices
                .map(|i| Point3::from(Vector3::from(mesh.vertices[i].0)))
        })
        .collect();
    let mut cumulative = Vec::with_capacity(tris.len());
    let mut acc = 0.0f64;
    for [a, b, c] in &tris {
        acc += f64::from((b - a).cross(&(c - a)).norm());
        cumulative.push(acc);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let (mut points, mut normals) = (Vec::new(), Vec::new());
    while points.len() < 20_000 {
        let r = rng.random::<f64>() * acc;
        let t = cumulative.partition_point(|&c| c < r).min(tris.len() - 1);
        let [a, b, c] = tris[t];
        let normal = (b - a).cross(&(c - a));
        if normal.norm() <= 0.0 {
            continue;
        }
        let (mut s, mut u): (f32, f32) = (rng.random(), rng.random());
        if s + u > 1.0 {
            (s, u) = (1.0 - s, 1.0 - u);
        }
        points.push(a + (b - a) * s + (c - a) * u);
        normals.push(normal.normalize());
    }
    Object {
        name: name.to_owned(),
        source: Some(path),
        points,
        normals,
        mesh: Some(TriMesh {
            vertices: mesh.vertices.iter().map(|v| Point3::from(v.0)).collect(),
            triangles: mesh
                .faces
                .iter()
                .map(|t| t.vertices.map(|i| i as u32))
                .collect(),
        }),
    }
}

fn golden_dir() -> PathBuf {
    repo_root().join("tests/golden")
}

/// Mean absolute difference per channel and the share of pixels with a channel differing by
/// more than 32.
fn difference(a: &[u8], b: &[u8]) -> (f64, f64) {
    let total: u64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| u64::from(x.abs_diff(*y)))
        .sum();
    let over = a
        .chunks_exact(4)
        .zip(b.chunks_exact(4))
        .filter(|(p, q)| p.iter().zip(q.iter()).any(|(x, y)| x.abs_diff(*y) > 32))
        .count();
    (
        total as f64 / a.len() as f64,
        over as f64 / (a.len() / 4) as f64,
    )
}

fn save_png(path: &Path, rgba: &[u8]) {
    image::save_buffer(path, rgba, SIZE, SIZE, image::ExtendedColorType::Rgba8)
        .unwrap_or_else(|e| panic!("writing {}: {e}", path.display()));
}

/// Renders the default views of the object and compares each with its golden image.
fn check_golden(name: &str, file: &str) {
    let object = bundled_object(name, file);
    let (_, views) =
        render_views(&object, &ViewOptions::with_size(SIZE), &renderer().1).expect("views");
    assert_eq!(views.len(), 4);
    let update = std::env::var_os("UPDATE_GOLDEN").is_some_and(|v| v == "1");
    let mut failures = Vec::new();
    for view in &views {
        let golden_path = golden_dir().join(format!("{name}_{}.png", view.name));
        let actual_path = golden_dir().join(format!("{name}_{}.actual.png", view.name));
        if update {
            save_png(&golden_path, &view.rgba);
            continue;
        }
        let golden = image::open(&golden_path)
            .unwrap_or_else(|e| {
                panic!(
                    "golden image {} is missing or unreadable ({e}); run with UPDATE_GOLDEN=1",
                    golden_path.display()
                )
            })
            .into_rgba8();
        assert_eq!(
            golden.dimensions(),
            (SIZE, SIZE),
            "{}",
            golden_path.display()
        );
        let (mean, share) = difference(golden.as_raw(), &view.rgba);
        if mean > MAX_MEAN_ABS_DIFF || share > MAX_SHARE_OVER_32 {
            save_png(&actual_path, &view.rgba);
            failures.push(format!(
                "{}: mean abs diff {mean:.3} (max {MAX_MEAN_ABS_DIFF}), {:.2} % of pixels differ \
                 by > 32 (max {:.2} %); actual written to {}",
                golden_path.display(),
                share * 100.0,
                MAX_SHARE_OVER_32 * 100.0,
                actual_path.display()
            ));
        } else if actual_path.exists() {
            let _ = std::fs::remove_file(&actual_path);
        }
    }
    assert!(
        failures.is_empty(),
        "adapter {}:\n{}",
        renderer().0.info,
        failures.join("\n")
    );
}

#[test]
fn knife_views_match_the_golden_images() {
    check_golden("knife", "032_knife.stl");
}

#[test]
fn mug_views_match_the_golden_images() {
    check_golden("mug", "025_mug.stl");
}

#[test]
fn the_comparison_detects_a_different_image() {
    // The tolerance must not accept another view: the knife's front against its top view, and an
    // image against itself shifted by 3 pixels.
    let object = bundled_object("knife", "032_knife.stl");
    let (_, views) =
        render_views(&object, &ViewOptions::with_size(SIZE), &renderer().1).expect("views");
    let (mean, share) = difference(&views[0].rgba, &views[2].rgba);
    assert!(
        mean > MAX_MEAN_ABS_DIFF || share > MAX_SHARE_OVER_32,
        "{mean} {share}"
    );
    let row = (SIZE * 4) as usize;
    let shifted: Vec<u8> = views[0].rgba[3 * row..]
        .iter()
        .chain(&views[0].rgba[..3 * row])
        .copied()
        .collect();
    let (mean, share) = difference(&views[0].rgba, &shifted);
    assert!(
        mean > MAX_MEAN_ABS_DIFF || share > MAX_SHARE_OVER_32,
        "{mean} {share}"
    );
}
