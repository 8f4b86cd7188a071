//! Helpers shared by the QD integration tests: bundled YCB meshes as objects, and the ground
//! truth part predicates of `/work/shared/gt/parts.json` (copied here as data for mug and knife).

#![allow(dead_code)]

use nalgebra::{Point3, Vector3};
use rand::{Rng as _, SeedableRng as _};
use tagrasp_pipeline::object::{Object, TriMesh};

/// Reads a bundled STL from `assets/ycb/`.
pub fn ycb(name: &str, file: &str) -> Object {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/ycb")
        .join(file);
    let mut f = std::fs::File::open(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let stl = stl_io::read_stl(&mut f).unwrap();
    let mesh = TriMesh {
        vertices: stl
            .vertices
            .iter()
            .map(|v| Point3::new(v[0], v[1], v[2]))
            .collect(),
        triangles: stl
            .faces
            .iter()
            .map(|t| t.vertices.map(|i| i as u32))
            .collect(),
    };
    sample(name, mesh, 20_000)
}

/// Area-weighted samples of a mesh with the triangles' normals.
pub fn sample(name: &str, mesh: TriMesh, n: usize) -> Object {
    let areas: Vec<f32> = mesh
        .triangles
        .iter()
        .map(|t| mesh.triangle_area(t))
        .collect();
    let total: f32 = areas.iter().sum();
    let mut cdf = Vec::with_capacity(areas.len());
    let mut acc = 0.0;
    for a in &areas {
        acc += a / total;
        cdf.push(acc);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut points = Vec::with_capacity(n);
    let mut normals = Vec::with_capacity(n);
    while points.len() < n {
        let u: f32 = rng.random();
        let i = cdf.partition_point(|&c| c < u).min(areas.len() - 1);
        let [a, b, c] = mesh.triangles[i].map(|k| mesh.vertices[k as usize]);
        let normal = (b - a).cross(&(c - a));
        if normal.norm() < 1e-12 {
            continue;
        }
        let (mut r1, mut r2): (f32, f32) = (rng.random(), rng.random());
        if r1 + r2 > 1.0 {
            r1 = 1.0 - r1;
            r2 = 1.0 - r2;
        }
        points.push(a + (b - a) * r1 + (c - a) * r2);
        normals.push(normal.normalize());
    }
    Object {
        name: name.to_owned(),
        source: None,
        points,
        normals,
        mesh: Some(mesh),
    }
}

/// The mug's handle (gt/parts.json): distance from the vertical line through
/// (-0.0209, 0.0173) at least 0.0422 m, below the rim slab z >= 0.0708.
pub fn mug_handle(p: &Point3<f32>) -> bool {
    let d = Vector3::new(p.x + 0.0209, p.y - 0.0173, 0.0);
    p.z < 0.0708 && d.norm() >= 0.0422
}

/// The knife's blade (gt/parts.json): x <= -0.0135.
pub fn knife_blade(p: &Point3<f32>) -> bool {
    p.x <= -0.0135
}
