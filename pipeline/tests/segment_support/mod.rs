//! Test helpers for the segmentation tests: YCB meshes sampled into points, CPU point views.
#![allow(dead_code)]

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng as _, SeedableRng as _};
use std::path::PathBuf;
use tagrasp_pipeline::view::NO_POINT;
use tagrasp_pipeline::{Object, OrthoCamera, PcaFrame, TriMesh, ViewImage};

/// The repository root.
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The bundled objects: (name, mesh path).
pub fn bundled_objects() -> Vec<(String, PathBuf)> {
    let root = repo_root().join("assets");
    let text = std::fs::read_to_string(root.join("objects.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["objects"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| {
            (
                o["name"].as_str().unwrap().to_owned(),
                root.join(o["mesh"].as_str().unwrap()),
            )
        })
        .collect()
}

/// Reads an STL file into a mesh.
pub fn read_stl(path: &std::path::Path) -> TriMesh {
    let mut f = std::fs::File::open(path).unwrap();
    let stl = stl_io::read_stl(&mut f).unwrap();
    TriMesh {
        vertices: stl
            .vertices
            .iter()
            .map(|v| Point3::new(v[0], v[1], v[2]))
            .collect(),
        triangles: stl
            .faces
            .iter()
            .map(|f| f.vertices.map(|i| i as u32))
            .collect(),
    }
}

/// Area-weighted sampling of `n` points with the faces' normals, seeded.
pub fn sample(mesh: &TriMesh, n: usize, seed: u64) -> (Vec<Point3<f32>>, Vec<Vector3<f32>>) {
    let mut cdf = Vec::with_capacity(mesh.triangles.len());
    let mut acc = 0.0f64;
    for t in &mesh.triangles {
        acc += f64::from(mesh.triangle_area(t));
        cdf.push(acc);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut points = Vec::with_capacity(n);
    let mut normals = Vec::with_capacity(n);
    while points.len() < n {
        let r = rng.random_range(0.0..acc);
        let ti = cdf.partition_point(|&c| c < r).min(cdf.len() - 1);
        let [a, b, c] = mesh.triangles[ti].map(|i| mesh.vertices[i as usize]);
        let normal = (b - a).cross(&(c - a));
        if normal.norm() < 1e-12 {
            continue;
        }
        let (mut u, mut v) = (rng.random::<f32>(), rng.random::<f32>());
        if u + v > 1.0 {
            u = 1.0 - u;
            v = 1.0 - v;
        }
        points.push(a + (b - a) * u + (c - a) * v);
        normals.push(normal.normalize());
    }
    (points, normals)
}

/// A bundled object (by its catalogue name) sampled into `n` points.
pub fn load_object(name: &str, n: usize) -> Object {
    let (_, path) = bundled_objects()
        .into_iter()
        .find(|(o, _)| o == name)
        .unwrap_or_else(|| panic!("no bundled object {name}"));
    let mesh = read_stl(&path);
    let (points, normals) = sample(&mesh, n, 7);
    Object {
        name: name.to_owned(),
        source: Some(path),
        points,
        normals,
        mesh: Some(mesh),
        mass_kg: None,
    }
}

/// Views along ±z and ±y of the PCA frame drawn with a CPU z-buffer of points (each point
/// splats a 2x2 pixel square), shaded by the normals.
pub fn point_views(object: &Object, frame: &PcaFrame, size: u32) -> Vec<ViewImage> {
    let pca_from_object = frame.object_from_pca.inverse();
    let local: Vec<Point3<f32>> = object.points.iter().map(|p| pca_from_object * p).collect();
    let half = local
        .iter()
        .map(|p| p.coords.abs().max())
        .fold(0.0f32, f32::max)
        * 1.05;
    // (name, rotation from PCA to camera): camera looks along -z of its frame.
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
    rotations
        .iter()
        .map(|(name, camera_from_pca_rot)| {
            let camera_from_pca = Isometry3::from_parts(
                Translation3::new(0.0, 0.0, -2.0 * half),
                *camera_from_pca_rot,
            );
            let camera = OrthoCamera {
                camera_from_object: camera_from_pca * pca_from_object,
                half_extent_m: [half, half],
                near_m: 0.5 * half,
                far_m: 4.0 * half,
                width: size,
                height: size,
            };
            let n = (size * size) as usize;
            let mut depth = vec![f32::INFINITY; n];
            let mut point_id = vec![NO_POINT; n];
            let mut rgba = vec![0u8; n * 4];
            for (i, p) in object.points.iter().enumerate() {
                let (u, v, d) = camera.project(p);
                for (du, dv) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
                    let (x, y) = ((u + du - 0.5).floor(), (v + dv - 0.5).floor());
                    if x < 0.0 || y < 0.0 || x >= size as f32 || y >= size as f32 {
                        continue;
                    }
                    let px = y as usize * size as usize + x as usize;
                    if d < depth[px] {
                        depth[px] = d;
                        point_id[px] = i as u32;
                        let nc = camera.camera_from_object * object.normals[i];
                        let shade = (0.3 + 0.7 * nc.z.abs()).clamp(0.0, 1.0);
                        let g = (shade * 230.0) as u8;
                        rgba[px * 4..px * 4 + 4].copy_from_slice(&[g, g, g, 255]);
                    }
                }
            }
            ViewImage {
                name: (*name).to_owned(),
                camera,
                rgba,
                depth,
                point_id,
            }
        })
        .collect()
}
