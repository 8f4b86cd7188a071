//! Object input: every format read back from a file the test writes, every bad input's error, the
//! bundled catalogue.

use nalgebra::{Point3, Vector3};
use std::path::{Path, PathBuf};
use tagrasp_pipeline::catalogue::{Catalogue, CatalogueError};
use tagrasp_pipeline::input::{InputError, LengthUnit, LoadOptions, load_object, signed_volume};
use tagrasp_pipeline::{Object, TriMesh};

const HALF: f32 = 0.05;

/// A 10 cm cube centred at (0.2, 0.1, 0.3): 8 corners, 6 quads counter-clockwise from outside.
fn cube() -> (Vec<Point3<f32>>, Vec<[u32; 4]>) {
    let c = Vector3::new(0.2f32, 0.1, 0.3);
    let corners = (0..8)
        .map(|i| {
            let s = |bit: u32| if i & (1 << bit) != 0 { HALF } else { -HALF };
            Point3::from(c + Vector3::new(s(0), s(1), s(2)))
        })
        .collect();
    let quads = vec![
        [0, 2, 3, 1], // -z
        [4, 5, 7, 6], // +z
        [0, 1, 5, 4], // -y
        [2, 6, 7, 3], // +y
        [0, 4, 6, 2], // -x
        [1, 3, 7, 5], // +x
    ];
    (corners, quads)
}

fn cube_triangles() -> Vec<[Point3<f32>; 3]> {
    let (v, quads) = cube();
    quads
        .iter()
        .flat_map(|q| {
            [
                [v[q[0] as usize], v[q[1] as usize], v[q[2] as usize]],
                [v[q[0] as usize], v[q[2] as usize], v[q[3] as usize]],
            ]
        })
        .collect()
}

/// Checks a loaded cube: welded to 8 vertices and 12 triangles, every point on a face, every normal
/// the outward unit normal of that face.
fn assert_is_cube(object: &Object, n: usize) {
    let mesh = object.mesh.as_ref().expect("a mesh");
    assert_eq!(mesh.vertices.len(), 8, "duplicate vertices are merged");
    assert_eq!(mesh.triangles.len(), 12);
    assert!(
        (mesh.area() - 6.0 * 0.01).abs() < 1e-6,
        "area {}",
        mesh.area()
    );
    assert_eq!(object.points.len(), n);
    assert_eq!(object.normals.len(), n);
    let c = Vector3::new(0.2f32, 0.1, 0.3);
    for (p, nrm) in object.points.iter().zip(&object.normals) {
        let d = p.coords - c;
        let (axis, dist) = (0..3)
            .map(|k| (k, d[k].abs()))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert!(
            (dist - HALF).abs() < 1e-6,
            "point {p:?} is off the cube's surface"
        );
        assert!(d.iter().all(|x| x.abs() <= HALF + 1e-6));
        let mut expected = Vector3::zeros();
        expected[axis] = d[axis].signum();
        assert!(
            (nrm - expected).norm() < 1e-5,
            "normal {nrm:?} at {p:?}, expected {expected:?}"
        );
    }
}

fn opts(n: usize) -> LoadOptions {
    LoadOptions {
        num_points: n,
        seed: 1,
        ..LoadOptions::default()
    }
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

fn binary_stl(triangles: &[[Point3<f32>; 3]], header: &[u8]) -> Vec<u8> {
    let mut bytes = vec![0u8; 80];
    bytes[..header.len()].copy_from_slice(header);
    bytes.extend_from_slice(&(triangles.len() as u32).to_le_bytes());
    for t in triangles {
        let n = (t[1] - t[0]).cross(&(t[2] - t[0])).normalize();
        for v in std::iter::once(n).chain(t.iter().map(|p| p.coords)) {
            for k in 0..3 {
                bytes.extend_from_slice(&v[k].to_le_bytes());
            }
        }
        bytes.extend_from_slice(&[0, 0]);
    }
    bytes
}

fn ascii_stl(triangles: &[[Point3<f32>; 3]]) -> String {
    let mut s = String::from("solid cube\n");
    for t in triangles {
        let n = (t[1] - t[0]).cross(&(t[2] - t[0])).normalize();
        s += &format!("  facet normal {} {} {}\n    outer loop\n", n.x, n.y, n.z);
        for p in t {
            s += &format!("      vertex {} {} {}\n", p.x, p.y, p.z);
        }
        s += "    endloop\n  endfacet\n";
    }
    s + "endsolid cube\n"
}

#[test]
fn stl_binary_with_solid_header_and_ascii() {
    let dir = tempfile::tempdir().unwrap();
    // Many exporters begin binary files with "solid" too: the size decides.
    let bin = write(
        dir.path(),
        "cube.STL",
        &binary_stl(&cube_triangles(), b"solid exported"),
    );
    assert_is_cube(&load_object(&bin, "cube", &opts(3000)).unwrap(), 3000);
    let ascii = write(
        dir.path(),
        "cube_ascii.stl",
        ascii_stl(&cube_triangles()).as_bytes(),
    );
    let object = load_object(&ascii, "cube", &opts(3000)).unwrap();
    assert_is_cube(&object, 3000);
    assert_eq!(object.name, "cube");
    assert_eq!(object.source.as_deref(), Some(ascii.as_path()));
}

#[test]
fn stl_winding_follows_the_facet_normal() {
    let dir = tempfile::tempdir().unwrap();
    // Same cube, vertex order reversed but the facet normals still outward.
    let mut bytes = binary_stl(&cube_triangles(), b"");
    for (i, t) in cube_triangles().iter().enumerate() {
        let base = 84 + 50 * i + 12;
        let (v1, v2) = (t[1], t[2]);
        for k in 0..3 {
            bytes[base + 12 + 4 * k..base + 16 + 4 * k].copy_from_slice(&v2[k].to_le_bytes());
            bytes[base + 24 + 4 * k..base + 28 + 4 * k].copy_from_slice(&v1[k].to_le_bytes());
        }
    }
    let path = write(dir.path(), "flipped.stl", &bytes);
    assert_is_cube(&load_object(&path, "cube", &opts(500)).unwrap(), 500);
}

#[test]
fn inside_out_mesh_is_flipped_outward() {
    let dir = tempfile::tempdir().unwrap();
    let reversed: Vec<[Point3<f32>; 3]> = cube_triangles()
        .iter()
        .map(|t| [t[0], t[2], t[1]])
        .collect();
    let path = write(dir.path(), "inside_out.stl", &binary_stl(&reversed, b""));
    let object = load_object(&path, "cube", &opts(500)).unwrap();
    assert_is_cube(&object, 500);
    assert!((signed_volume(object.mesh.as_ref().unwrap()) - 1e-3).abs() < 1e-9);
}

#[test]
fn obj_with_quads() {
    let dir = tempfile::tempdir().unwrap();
    let (v, quads) = cube();
    let mut s = String::from("# cube\nmtllib missing.mtl\no cube\n");
    for p in &v {
        s += &format!("v {} {} {}\n", p.x, p.y, p.z);
    }
    s += "vn 0 0 1\n";
    for q in &quads {
        s += &format!(
            "f {}//1 {}//1 {}//1 {}//1\n",
            q[0] + 1,
            q[1] + 1,
            q[2] + 1,
            q[3] + 1
        );
    }
    let path = write(dir.path(), "cube.Obj", s.as_bytes());
    assert_is_cube(&load_object(&path, "cube", &opts(2000)).unwrap(), 2000);
}

#[derive(Clone, Copy)]
enum PlyEncoding {
    Ascii,
    Little,
    Big,
}

fn ply_header(encoding: PlyEncoding, vertices: usize, normals: bool, faces: usize) -> String {
    let format = match encoding {
        PlyEncoding::Ascii => "ascii",
        PlyEncoding::Little => "binary_little_endian",
        PlyEncoding::Big => "binary_big_endian",
    };
    let mut s = format!("ply\nformat {format} 1.0\ncomment test\nelement vertex {vertices}\n");
    s += "property float x\nproperty float y\nproperty double z\n";
    if normals {
        s += "property float nx\nproperty float ny\nproperty float nz\n";
    }
    if faces > 0 {
        s += &format!("element face {faces}\nproperty list uchar int vertex_indices\n");
    }
    s + "end_header\n"
}

fn ply_bytes(
    encoding: PlyEncoding,
    points: &[Point3<f32>],
    normals: Option<&[Vector3<f32>]>,
    faces: &[Vec<i32>],
) -> Vec<u8> {
    let mut bytes = ply_header(encoding, points.len(), normals.is_some(), faces.len()).into_bytes();
    let f32b = |x: f32| match encoding {
        PlyEncoding::Big => x.to_be_bytes(),
        _ => x.to_le_bytes(),
    };
    let f64b = |x: f64| match encoding {
        PlyEncoding::Big => x.to_be_bytes(),
        _ => x.to_le_bytes(),
    };
    let i32b = |x: i32| match encoding {
        PlyEncoding::Big => x.to_be_bytes(),
        _ => x.to_le_bytes(),
    };
    for (i, p) in points.iter().enumerate() {
        let n = normals.map(|n| n[i]);
        match encoding {
            PlyEncoding::Ascii => {
                let mut line = format!("{} {} {}", p.x, p.y, f64::from(p.z));
                if let Some(n) = n {
                    line += &format!(" {} {} {}", n.x, n.y, n.z);
                }
                bytes.extend_from_slice(line.as_bytes());
                bytes.push(b'\n');
            }
            _ => {
                bytes.extend_from_slice(&f32b(p.x));
                bytes.extend_from_slice(&f32b(p.y));
                bytes.extend_from_slice(&f64b(f64::from(p.z)));
                if let Some(n) = n {
                    for k in 0..3 {
                        bytes.extend_from_slice(&f32b(n[k]));
                    }
                }
            }
        }
    }
    for f in faces {
        match encoding {
            PlyEncoding::Ascii => {
                let line: Vec<String> = std::iter::once(f.len().to_string())
                    .chain(f.iter().map(|i| i.to_string()))
                    .collect();
                bytes.extend_from_slice(line.join(" ").as_bytes());
                bytes.push(b'\n');
            }
            _ => {
                bytes.push(f.len() as u8);
                for &i in f {
                    bytes.extend_from_slice(&i32b(i));
                }
            }
        }
    }
    bytes
}

const ALL_PLY: [(PlyEncoding, &str); 3] = [
    (PlyEncoding::Ascii, "ascii"),
    (PlyEncoding::Little, "le"),
    (PlyEncoding::Big, "be"),
];

#[test]
fn ply_mesh_in_every_encoding() {
    let dir = tempfile::tempdir().unwrap();
    let (v, quads) = cube();
    let faces: Vec<Vec<i32>> = quads
        .iter()
        .map(|q| q.iter().map(|&i| i as i32).collect())
        .collect();
    for (encoding, tag) in ALL_PLY {
        let path = write(
            dir.path(),
            &format!("cube_{tag}.PLY"),
            &ply_bytes(encoding, &v, None, &faces),
        );
        let object =
            load_object(&path, "cube", &opts(1000)).unwrap_or_else(|e| panic!("{tag}: {e}"));
        assert_is_cube(&object, 1000);
    }
}

/// `n` points of a Fibonacci sphere of radius 5 cm around `centre`, with their radial normals.
fn sphere(n: usize, centre: Vector3<f32>) -> (Vec<Point3<f32>>, Vec<Vector3<f32>>) {
    let golden = std::f32::consts::PI * (3.0 - 5.0f32.sqrt());
    (0..n)
        .map(|i| {
            let y = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
            let r = (1.0 - y * y).sqrt();
            let theta = golden * i as f32;
            let normal = Vector3::new(r * theta.cos(), y, r * theta.sin());
            (Point3::from(centre + normal * 0.05), normal)
        })
        .unzip()
}

fn assert_same_points(object: &Object, points: &[Point3<f32>], tolerance: f32) {
    assert_eq!(object.points.len(), points.len());
    for (a, b) in object.points.iter().zip(points) {
        assert!((a - b).norm() <= tolerance, "{a:?} vs {b:?}");
    }
    assert!(object.mesh.is_none());
}

fn assert_radial_normals(object: &Object, centre: Vector3<f32>, min_dot: f32) {
    for (p, n) in object.points.iter().zip(&object.normals) {
        assert!((n.norm() - 1.0).abs() < 1e-5);
        let radial = (p.coords - centre).normalize();
        assert!(n.dot(&radial) > min_dot, "normal {n:?} at {p:?}");
    }
}

#[test]
fn ply_cloud_with_and_without_normals_in_every_encoding() {
    let dir = tempfile::tempdir().unwrap();
    let centre = Vector3::new(0.0, 0.0, 0.5);
    let (points, normals) = sphere(800, centre);
    for (encoding, tag) in ALL_PLY {
        let with = write(
            dir.path(),
            &format!("n_{tag}.ply"),
            &ply_bytes(encoding, &points, Some(&normals), &[]),
        );
        let object =
            load_object(&with, "ball", &opts(1000)).unwrap_or_else(|e| panic!("{tag}: {e}"));
        assert_same_points(&object, &points, 1e-6);
        for (a, b) in object.normals.iter().zip(&normals) {
            assert!(
                (a - b).norm() < 1e-5,
                "{tag}: file normal {b:?} read as {a:?}"
            );
        }
        let without = write(
            dir.path(),
            &format!("p_{tag}.ply"),
            &ply_bytes(encoding, &points, None, &[]),
        );
        let object = load_object(&without, "ball", &opts(1000)).unwrap();
        assert_same_points(&object, &points, 1e-6);
        // Estimated from neighbours, oriented away from the centroid.
        assert_radial_normals(&object, centre, 0.95);
    }
}

/// PCD text header for fields x y z [normal_x normal_y normal_z] plus an rgb and a 2-count field.
fn pcd_header(points: usize, normals: bool, data: &str) -> String {
    let (fields, size, kind, count) = if normals {
        (
            "x y z rgb normal_x normal_y normal_z pad",
            "4 4 8 4 4 4 4 2",
            "F F F U F F F I",
            "1 1 1 1 1 1 1 2",
        )
    } else {
        ("x y z rgb pad", "4 4 8 4 2", "F F F U I", "1 1 1 1 2")
    };
    format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {fields}\nSIZE {size}\nTYPE {kind}\nCOUNT {count}\nWIDTH {points}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {points}\nDATA {data}\n"
    )
}

/// The binary record of one point in the layout of [`pcd_header`].
fn pcd_record(p: &Point3<f32>, n: Option<&Vector3<f32>>) -> Vec<u8> {
    let mut r = Vec::new();
    r.extend_from_slice(&p.x.to_le_bytes());
    r.extend_from_slice(&p.y.to_le_bytes());
    r.extend_from_slice(&f64::from(p.z).to_le_bytes());
    r.extend_from_slice(&0x00ff_8000u32.to_le_bytes());
    if let Some(n) = n {
        for k in 0..3 {
            r.extend_from_slice(&n[k].to_le_bytes());
        }
    }
    r.extend_from_slice(&(-7i16).to_le_bytes());
    r.extend_from_slice(&(3i16).to_le_bytes());
    r
}

/// LZF with literal runs only (valid LZF that any decoder must read).
fn lzf_literals(data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    for chunk in data.chunks(32) {
        out.push((chunk.len() - 1) as u8);
        out.extend_from_slice(chunk);
    }
    out
}

fn pcd_file(points: &[Point3<f32>], normals: Option<&[Vector3<f32>]>, data: &str) -> Vec<u8> {
    let mut bytes = pcd_header(points.len(), normals.is_some(), data).into_bytes();
    match data {
        "ascii" => {
            for (i, p) in points.iter().enumerate() {
                let mut line = format!("{} {} {} 16744448", p.x, p.y, f64::from(p.z));
                if let Some(n) = normals {
                    line += &format!(" {} {} {}", n[i].x, n[i].y, n[i].z);
                }
                line += " -7 3\n";
                bytes.extend_from_slice(line.as_bytes());
            }
        }
        "binary" => {
            for (i, p) in points.iter().enumerate() {
                bytes.extend(pcd_record(p, normals.map(|n| &n[i])));
            }
        }
        _ => {
            // binary_compressed: field-major, then LZF.
            let records: Vec<Vec<u8>> = points
                .iter()
                .enumerate()
                .map(|(i, p)| pcd_record(p, normals.map(|n| &n[i])))
                .collect();
            let widths: Vec<usize> = if normals.is_some() {
                vec![4, 4, 8, 4, 4, 4, 4, 4]
            } else {
                vec![4, 4, 8, 4, 4]
            };
            let mut columns = Vec::new();
            let mut offset = 0;
            for w in widths {
                for r in &records {
                    columns.extend_from_slice(&r[offset..offset + w]);
                }
                offset += w;
            }
            let packed = lzf_literals(&columns);
            bytes.extend_from_slice(&(packed.len() as u32).to_le_bytes());
            bytes.extend_from_slice(&(columns.len() as u32).to_le_bytes());
            bytes.extend(packed);
        }
    }
    bytes
}

#[test]
fn pcd_ascii_binary_and_compressed() {
    let dir = tempfile::tempdir().unwrap();
    let centre = Vector3::new(0.3, -0.2, 0.1);
    let (points, normals) = sphere(600, centre);
    for data in ["ascii", "binary", "binary_compressed"] {
        let with = write(
            dir.path(),
            &format!("n_{data}.pcd"),
            &pcd_file(&points, Some(&normals), data),
        );
        let object =
            load_object(&with, "ball", &opts(1000)).unwrap_or_else(|e| panic!("{data}: {e}"));
        assert_same_points(&object, &points, 1e-6);
        for (a, b) in object.normals.iter().zip(&normals) {
            assert!((a - b).norm() < 1e-5, "{data}: normal {b:?} read as {a:?}");
        }
        let without = write(
            dir.path(),
            &format!("p_{data}.PCD"),
            &pcd_file(&points, None, data),
        );
        let object =
            load_object(&without, "ball", &opts(1000)).unwrap_or_else(|e| panic!("{data}: {e}"));
        assert_same_points(&object, &points, 1e-6);
        assert_radial_normals(&object, centre, 0.95);
    }
}

#[test]
fn pcd_nan_points_are_dropped_as_no_measurement() {
    let dir = tempfile::tempdir().unwrap();
    let (points, _) = sphere(300, Vector3::zeros());
    let mut with_holes = points.clone();
    with_holes.insert(10, Point3::new(f32::NAN, f32::NAN, f32::NAN));
    with_holes.insert(20, Point3::new(f32::NAN, f32::NAN, f32::NAN));
    let path = write(
        dir.path(),
        "holes.pcd",
        &pcd_file(&with_holes, None, "binary"),
    );
    let object = load_object(&path, "ball", &opts(1000)).unwrap();
    assert_same_points(&object, &points, 0.0);
}

#[test]
fn xyz_with_normals_with_colours_and_plain() {
    let dir = tempfile::tempdir().unwrap();
    let centre = Vector3::new(0.0, 0.1, 0.0);
    let (points, normals) = sphere(500, centre);
    let mut with = String::from("# x y z nx ny nz\n\n");
    let mut colours = String::new();
    let mut plain = String::new();
    for (p, n) in points.iter().zip(&normals) {
        with += &format!("{} {} {} {} {} {}\n", p.x, p.y, p.z, n.x, n.y, n.z);
        colours += &format!("{},{},{},255,128,0\n", p.x, p.y, p.z);
        plain += &format!("{}\t{}  {}\r\n", p.x, p.y, p.z);
    }
    let object = load_object(
        &write(dir.path(), "n.xyz", with.as_bytes()),
        "ball",
        &opts(1000),
    )
    .unwrap();
    assert_same_points(&object, &points, 0.0);
    for (a, b) in object.normals.iter().zip(&normals) {
        assert!((a - b).norm() < 1e-5);
    }
    for (name, text) in [("rgb.XYZ", &colours), ("plain.xyz", &plain)] {
        let object = load_object(
            &write(dir.path(), name, text.as_bytes()),
            "ball",
            &opts(1000),
        )
        .unwrap();
        assert_same_points(&object, &points, 0.0);
        assert_radial_normals(&object, centre, 0.95);
    }
}

#[test]
fn format_is_sniffed_when_the_extension_is_unknown() {
    let dir = tempfile::tempdir().unwrap();
    let (points, _) = sphere(200, Vector3::zeros());
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("stl.bin", binary_stl(&cube_triangles(), b"")),
        (
            "ply.dat",
            ply_bytes(PlyEncoding::Little, &points, None, &[]),
        ),
        ("pcd.dat", pcd_file(&points, None, "binary")),
        (
            "xyz.txt",
            points
                .iter()
                .map(|p| format!("{} {} {}\n", p.x, p.y, p.z))
                .collect::<String>()
                .into_bytes(),
        ),
        ("noext", ascii_stl(&cube_triangles()).into_bytes()),
    ];
    for (name, bytes) in cases {
        let path = write(dir.path(), name, &bytes);
        load_object(&path, "x", &opts(500)).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn large_cloud_is_subsampled_deterministically() {
    let dir = tempfile::tempdir().unwrap();
    let (points, normals) = sphere(5000, Vector3::zeros());
    let path = write(
        dir.path(),
        "big.ply",
        &ply_bytes(PlyEncoding::Little, &points, Some(&normals), &[]),
    );
    let load = |seed| {
        load_object(
            &path,
            "ball",
            &LoadOptions {
                num_points: 1000,
                seed,
                ..LoadOptions::default()
            },
        )
        .unwrap()
    };
    let (a, b, c) = (load(5), load(5), load(6));
    assert_eq!(a.points.len(), 1000);
    assert_eq!(a.points, b.points);
    assert_eq!(a.normals, b.normals);
    assert_ne!(a.points, c.points);
    // A subset of the file's points, each with its own normal.
    for (p, n) in a.points.iter().zip(&a.normals) {
        let i = points
            .iter()
            .position(|q| q == p)
            .expect("a point of the file");
        assert!((normals[i] - n).norm() < 1e-6);
    }
}

/// Loads and expects an error whose message names the file and contains `needle`.
fn expect_error(path: &Path, opts: &LoadOptions, needle: &str) -> InputError {
    let err = load_object(path, "x", opts).expect_err("should fail");
    let message = err.to_string();
    let file = path.file_name().unwrap().to_string_lossy();
    assert!(
        message.contains(&*file),
        "message does not name {file}: {message}"
    );
    assert!(
        message.contains(needle),
        "message lacks {needle:?}: {message}"
    );
    assert!(!message.contains('\n'), "one line: {message}");
    assert_eq!(err.path(), path);
    err
}

#[test]
fn missing_empty_unknown_and_oversized_files() {
    let dir = tempfile::tempdir().unwrap();
    let o = opts(500);
    let err = expect_error(&dir.path().join("missing.stl"), &o, "no such file");
    assert!(matches!(err, InputError::NotFound { .. }));
    for name in ["empty.stl", "empty.ply", "empty.xyz", "blank.obj"] {
        let bytes: &[u8] = if name == "blank.obj" { b"  \n\n " } else { b"" };
        let err = expect_error(&write(dir.path(), name, bytes), &o, "empty");
        assert!(matches!(err, InputError::Empty { .. }));
    }
    let err = expect_error(
        &write(
            dir.path(),
            "garbage.foo",
            &[0xde, 0xad, 0xbe, 0xef, 0, 1, 2],
        ),
        &o,
        "unknown format",
    );
    assert!(matches!(err, InputError::UnknownFormat { .. }));
    let big = write(dir.path(), "big.stl", &binary_stl(&cube_triangles(), b""));
    let small_limit = LoadOptions {
        max_file_bytes: 100,
        ..o
    };
    let err = expect_error(&big, &small_limit, "over the limit");
    assert!(matches!(
        err,
        InputError::TooLarge {
            size_bytes: 684,
            limit_bytes: 100,
            ..
        }
    ));
    let err = expect_error(
        &big,
        &LoadOptions {
            num_points: 10,
            ..o
        },
        "at least 100",
    );
    assert!(matches!(err, InputError::InvalidOptions { .. }));
    let err = expect_error(dir.path(), &o, "directory");
    assert!(matches!(err, InputError::Io { .. }));
}

#[test]
fn truncated_files() {
    let dir = tempfile::tempdir().unwrap();
    let o = opts(500);
    let stl = binary_stl(&cube_triangles(), b"");
    let cut = write(dir.path(), "cut.stl", &stl[..stl.len() - 20]);
    assert!(matches!(
        expect_error(&cut, &o, "truncated"),
        InputError::Truncated { .. }
    ));
    let header_only = write(dir.path(), "short.stl", &stl[..40]);
    assert!(matches!(
        expect_error(&header_only, &o, "truncated"),
        InputError::Truncated { .. }
    ));
    let (points, _) = sphere(300, Vector3::zeros());
    for (encoding, tag) in ALL_PLY {
        let ply = ply_bytes(encoding, &points, None, &[]);
        let cut = write(
            dir.path(),
            &format!("cut_{tag}.ply"),
            &ply[..ply.len() * 2 / 3],
        );
        assert!(
            matches!(
                expect_error(&cut, &o, "truncated"),
                InputError::Truncated { .. }
            ),
            "{tag}"
        );
    }
    let xyz: String = points
        .iter()
        .map(|p| format!("{} {} {}\n", p.x, p.y, p.z))
        .collect();
    let cut = write(dir.path(), "cut.xyz", &xyz.as_bytes()[..xyz.len() - 12]);
    assert!(matches!(
        expect_error(&cut, &o, "truncated"),
        InputError::Truncated { .. }
    ));
    for data in ["ascii", "binary", "binary_compressed"] {
        let pcd = pcd_file(&points, None, data);
        let cut = write(
            dir.path(),
            &format!("cut_{data}.pcd"),
            &pcd[..pcd.len() * 2 / 3],
        );
        assert!(
            matches!(
                expect_error(&cut, &o, "truncated"),
                InputError::Truncated { .. }
            ),
            "{data}"
        );
    }
}

#[test]
fn parse_errors_give_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let o = opts(500);
    let xyz = write(dir.path(), "bad.xyz", b"0 0 0\n# note\n0.1 0.2 abc\n");
    let err = expect_error(&xyz, &o, "line 3");
    assert!(matches!(err, InputError::Parse { line: Some(3), .. }));
    let obj = write(
        dir.path(),
        "bad.obj",
        b"v 0 0 0\nv 0.1 0 0\nv 0 zero 0\nf 1 2 3\n",
    );
    assert!(matches!(
        expect_error(&obj, &o, "line 3"),
        InputError::Parse { line: Some(3), .. }
    ));
    let obj_face = write(
        dir.path(),
        "face.obj",
        b"v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 99\n",
    );
    expect_error(&obj_face, &o, "99");
    let ply = write(dir.path(), "bad.ply", b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 x 0\n");
    expect_error(&ply, &o, "line 9");
    let not_ply = write(dir.path(), "not.ply", b"solid nope\n");
    expect_error(&not_ply, &o, "PLY");
    let pcd = write(dir.path(), "bad.pcd", b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2\n");
    expect_error(&pcd, &o, "line 10");
    let pcd_no_z = write(
        dir.path(),
        "noz.pcd",
        b"FIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nPOINTS 1\nDATA ascii\n1 2\n",
    );
    expect_error(&pcd_no_z, &o, "no \"z\" field");
    let stl = write(
        dir.path(),
        "bad.stl",
        b"solid x\n  facet normal 0 0 1\n    outer loop\n      vertex 0 0 zero\n",
    );
    assert!(matches!(
        expect_error(&stl, &o, "STL"),
        InputError::Parse { .. } | InputError::Truncated { .. }
    ));
}

#[test]
fn bad_face_indices_are_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let o = opts(500);
    let (v, _) = cube();
    for (encoding, tag) in ALL_PLY {
        let beyond = write(
            dir.path(),
            &format!("beyond_{tag}.ply"),
            &ply_bytes(encoding, &v, None, &[vec![0, 1, 8]]),
        );
        expect_error(&beyond, &o, "vertex 8");
        let negative = write(
            dir.path(),
            &format!("neg_{tag}.ply"),
            &ply_bytes(encoding, &v, None, &[vec![0, -1, 2]]),
        );
        expect_error(&negative, &o, "non-negative");
    }
}

#[test]
fn non_finite_coordinates() {
    let dir = tempfile::tempdir().unwrap();
    let o = opts(500);
    let mut triangles = cube_triangles();
    triangles[3][1].y = f32::NAN;
    let stl = write(dir.path(), "nan.stl", &binary_stl(&triangles, b""));
    assert!(matches!(
        expect_error(&stl, &o, "non-finite"),
        InputError::NonFinite { what: "vertex", .. }
    ));
    let (mut points, _) = sphere(300, Vector3::zeros());
    points[42].z = f32::INFINITY;
    let xyz: String = points
        .iter()
        .map(|p| format!("{} {} {}\n", p.x, p.y, p.z))
        .collect();
    let xyz = write(dir.path(), "inf.xyz", xyz.as_bytes());
    assert!(matches!(
        expect_error(&xyz, &o, "point 42"),
        InputError::NonFinite { index: 42, .. }
    ));
    let ply = write(
        dir.path(),
        "inf.ply",
        &ply_bytes(PlyEncoding::Big, &points, None, &[]),
    );
    expect_error(&ply, &o, "point 42");
    let pcd = write(dir.path(), "inf.pcd", &pcd_file(&points, None, "binary"));
    expect_error(&pcd, &o, "point 42");
    let obj = write(
        dir.path(),
        "nan.obj",
        b"v 0 0 0\nv 0.1 0 0\nv nan 0.1 0\nf 1 2 3\n",
    );
    expect_error(&obj, &o, "non-finite");
}

#[test]
fn degenerate_meshes_and_too_few_points() {
    let dir = tempfile::tempdir().unwrap();
    let o = opts(500);
    let p = |x: f32| Point3::new(x, 0.0, 0.0);
    let flat = vec![[p(0.0), p(0.1), p(0.2)], [p(0.0), p(0.0), p(0.1)]];
    let stl = write(dir.path(), "flat.stl", &binary_stl(&flat, b""));
    assert!(matches!(
        expect_error(&stl, &o, "zero surface area"),
        InputError::DegenerateMesh { triangles: 2, .. }
    ));
    let no_faces = write(dir.path(), "nofaces.stl", b"solid empty\nendsolid empty\n");
    expect_error(&no_faces, &o, "zero surface area");
    let (points, _) = sphere(99, Vector3::zeros());
    let xyz: String = points
        .iter()
        .map(|p| format!("{} {} {}\n", p.x, p.y, p.z))
        .collect();
    let few = write(dir.path(), "few.xyz", xyz.as_bytes());
    assert!(matches!(
        expect_error(&few, &o, "only 99 points"),
        InputError::TooFewPoints {
            found: 99,
            min: 100,
            ..
        }
    ));
}

#[test]
fn units_out_of_range_are_reported_with_the_size() {
    let dir = tempfile::tempdir().unwrap();
    let o = opts(500);
    let scaled = |s: f32| -> Vec<[Point3<f32>; 3]> {
        cube_triangles().iter().map(|t| t.map(|p| p * s)).collect()
    };
    // The cube in millimetres: 100 units across.
    let mm = write(dir.path(), "mm.stl", &binary_stl(&scaled(1000.0), b""));
    let err = expect_error(&mm, &o, "millimetres");
    let InputError::Units { diagonal_m, .. } = err else {
        panic!("{err}")
    };
    assert!((diagonal_m - 173.2).abs() < 0.1, "{diagonal_m}");
    assert!(err.to_string().contains("173.2 m across"), "{err}");
    let km = write(dir.path(), "km.stl", &binary_stl(&scaled(1e-3), b""));
    let err = expect_error(&km, &o, "kilometres");
    assert!(err.to_string().contains("1.732e-4 m across"), "{err}");
    assert!(err.to_string().contains("read as metres"), "{err}");
    // A file already in metres read with --units mm: the message names the unit applied.
    let metres = write(dir.path(), "m.stl", &binary_stl(&scaled(1.0), b""));
    let in_mm = LoadOptions {
        unit: LengthUnit::Millimetre,
        ..opts(500)
    };
    let err = expect_error(&metres, &in_mm, "read as millimetres");
    assert!(err.to_string().contains("in metres already"), "{err}");
    assert!(err.to_string().contains("drop --units mm"), "{err}");
    assert!(!err.to_string().contains("kilometres"), "{err}");
}

#[test]
fn a_collinear_cloud_is_refused_like_its_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let xyz: String = (0..500)
        .map(|i| format!("{} {} {}\n", 0.001 * i as f32, 0.0005 * i as f32, 0.0))
        .collect();
    let path = write(dir.path(), "line.xyz", xyz.as_bytes());
    let err = expect_error(&path, &opts(500), "lie on a line");
    assert!(
        matches!(err, InputError::Collinear { count: 500, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("line.xyz"), "{err}");
    // A flat cloud (a sheet) is a surface and is accepted.
    let sheet: String = (0..500)
        .map(|i| {
            format!(
                "{} {} 0\n",
                0.002 * (i % 25) as f32,
                0.002 * (i / 25) as f32
            )
        })
        .collect();
    let path = write(dir.path(), "sheet.xyz", sheet.as_bytes());
    load_object(&path, "sheet", &opts(500)).unwrap();
}

#[test]
fn files_in_other_units_are_converted_to_metres() {
    let dir = tempfile::tempdir().unwrap();
    // The test cube written in millimetres is the metre cube once the unit is given.
    let mm: Vec<[Point3<f32>; 3]> = cube_triangles()
        .iter()
        .map(|t| t.map(|p| p * 1000.0))
        .collect();
    let path = write(dir.path(), "cube_mm.stl", &binary_stl(&mm, b""));
    let o = LoadOptions {
        unit: LengthUnit::Millimetre,
        ..opts(500)
    };
    let object = load_object(&path, "cube", &o).unwrap();
    assert_is_cube(&object, 500);
    // A cloud in inches: the same sphere as in metres, within float rounding.
    let (points, _) = sphere(400, Vector3::new(0.1, 0.0, 0.0));
    let xyz: String = points
        .iter()
        .map(|p| format!("{} {} {}\n", p.x / 0.0254, p.y / 0.0254, p.z / 0.0254))
        .collect();
    let path = write(dir.path(), "sphere_in.xyz", xyz.as_bytes());
    let o = LoadOptions {
        unit: LengthUnit::Inch,
        ..opts(400)
    };
    assert_same_points(&load_object(&path, "ball", &o).unwrap(), &points, 1e-6);
    // Without the unit the millimetre file is refused as too large, naming the option; the
    // metre file with a wrong unit, as too small.
    expect_error(&dir.path().join("cube_mm.stl"), &opts(500), "--units mm");
    let mm_cube = write(
        dir.path(),
        "cube_m.stl",
        &binary_stl(&cube_triangles(), b""),
    );
    let o = LoadOptions {
        unit: LengthUnit::Millimetre,
        ..opts(500)
    };
    expect_error(&mm_cube, &o, "smaller than 1 mm");
    // The CLI's spellings.
    for (text, unit) in [
        ("m", LengthUnit::Metre),
        ("CM", LengthUnit::Centimetre),
        (" mm", LengthUnit::Millimetre),
        ("in", LengthUnit::Inch),
    ] {
        assert_eq!(text.parse::<LengthUnit>(), Ok(unit));
        assert_eq!(unit.to_string().parse::<LengthUnit>(), Ok(unit));
    }
    let err = "ft".parse::<LengthUnit>().unwrap_err();
    assert!(
        err.contains("\"ft\"") && err.contains("m, cm, mm, in"),
        "{err}"
    );
}

#[test]
fn mesh_of_the_loaded_object_is_valid_for_physics() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "cube.stl", &binary_stl(&cube_triangles(), b""));
    let object = load_object(&path, "cube", &opts(500)).unwrap();
    let mesh: &TriMesh = object.mesh.as_ref().unwrap();
    // Closed and connected: every edge is shared by exactly two triangles, in opposite directions.
    let mut edges = std::collections::BTreeMap::new();
    for t in &mesh.triangles {
        for k in 0..3 {
            *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
        }
    }
    for (&(a, b), &count) in &edges {
        assert_eq!(count, 1, "edge {a}-{b} used twice in one direction");
        assert_eq!(edges.get(&(b, a)), Some(&1), "edge {a}-{b} has no twin");
    }
}

#[test]
fn all_bundled_objects_load_with_a_plausible_size() {
    let catalogue = Catalogue::bundled().unwrap();
    assert_eq!(catalogue.entries.len(), 12);
    for entry in &catalogue.entries {
        let object = catalogue.load_object(&entry.name, &opts(2000)).unwrap();
        let mesh = object.mesh.as_ref().unwrap();
        let d = object.diagonal();
        assert!((0.05..0.6).contains(&d), "{}: {d} m across", entry.name);
        assert!(
            mesh.triangles.len() > 10_000,
            "{}: {} triangles",
            entry.name,
            mesh.triangles.len()
        );
        assert!(
            mesh.vertices.len() < mesh.triangles.len(),
            "{}: vertices are welded",
            entry.name
        );
        let volume = signed_volume(mesh);
        assert!(
            volume > 0.0,
            "{}: volume {volume} m³, triangles face outward",
            entry.name
        );
        assert_eq!(object.points.len(), 2000);
        assert!(!entry.tasks.is_empty());
        assert_eq!(object.name, entry.name);
    }
}

#[test]
fn catalogue_finds_names_and_aliases_and_lists_names_otherwise() {
    let catalogue = Catalogue::bundled().unwrap();
    assert_eq!(catalogue.find("Power_Drill").unwrap().name, "powerdrill");
    assert_eq!(catalogue.find("  MUG ").unwrap().name, "mug");
    assert_eq!(catalogue.find("cup").unwrap().name, "mug");
    let knife = catalogue.find("knife").unwrap();
    assert!(knife.mesh.ends_with("ycb/032_knife.stl") && knife.mesh.is_file());
    assert!(knife.tasks.iter().any(|t| t == "cut"));
    let err = catalogue.find("teapot").unwrap_err();
    assert!(matches!(err, CatalogueError::UnknownObject { .. }));
    let message = err.to_string();
    for name in ["bowl", "hammer", "knife", "mug", "screwdriver"] {
        assert!(message.contains(name), "{message}");
    }
}

#[test]
fn catalogue_file_errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let dup = write(
        dir.path(),
        "dup.json",
        br#"{"format": "tagrasp-objects/1", "objects": [
            {"name": "a", "aliases": ["thing"], "mesh": "a.stl", "tasks": []},
            {"name": "b", "aliases": ["Thing"], "mesh": "b.stl", "tasks": []}]}"#,
    );
    let err = Catalogue::load(&dup).unwrap_err();
    assert!(
        err.to_string().contains("dup.json") && err.to_string().contains("already used"),
        "{err}"
    );
    let wrong = write(
        dir.path(),
        "wrong.json",
        br#"{"format": "other/2", "objects": []}"#,
    );
    assert!(
        Catalogue::load(&wrong)
            .unwrap_err()
            .to_string()
            .contains("wrong.json")
    );
    let broken = write(dir.path(), "broken.json", b"{");
    assert!(
        Catalogue::load(&broken)
            .unwrap_err()
            .to_string()
            .contains("broken.json")
    );
    // Mesh paths resolve against the catalogue's folder; a missing mesh names its file.
    let ok = write(
        dir.path(),
        "ok.json",
        br#"{"format": "tagrasp-objects/1", "objects": [{"name": "ghost", "mesh": "sub/ghost.stl"}]}"#,
    );
    let catalogue = Catalogue::load(&ok).unwrap();
    assert_eq!(
        catalogue.find("GHOST").unwrap().mesh,
        dir.path().join("sub/ghost.stl")
    );
    let err = catalogue.load_object("ghost", &opts(500)).unwrap_err();
    assert!(
        err.to_string().contains("ghost.stl") && err.to_string().contains("no such file"),
        "{err}"
    );
}

#[test]
fn corrupted_files_give_errors_never_panics() {
    use rand::{Rng as _, SeedableRng as _};
    let dir = tempfile::tempdir().unwrap();
    let (points, normals) = sphere(150, Vector3::zeros());
    let (v, quads) = cube();
    let faces: Vec<Vec<i32>> = quads
        .iter()
        .map(|q| q.iter().map(|&i| i as i32).collect())
        .collect();
    let mut obj = String::new();
    for p in &v {
        obj += &format!("v {} {} {}\n", p.x, p.y, p.z);
    }
    for q in &quads {
        obj += &format!("f {} {} {} {}\n", q[0] + 1, q[1] + 1, q[2] + 1, q[3] + 1);
    }
    let xyz: String = points
        .iter()
        .map(|p| format!("{} {} {}\n", p.x, p.y, p.z))
        .collect();
    let originals: Vec<(&str, Vec<u8>)> = vec![
        ("stl", binary_stl(&cube_triangles(), b"solid x")),
        ("stl", ascii_stl(&cube_triangles()).into_bytes()),
        ("obj", obj.into_bytes()),
        ("ply", ply_bytes(PlyEncoding::Ascii, &v, None, &faces)),
        ("ply", ply_bytes(PlyEncoding::Little, &v, None, &faces)),
        (
            "ply",
            ply_bytes(PlyEncoding::Big, &points, Some(&normals), &[]),
        ),
        ("pcd", pcd_file(&points, Some(&normals), "ascii")),
        ("pcd", pcd_file(&points, None, "binary")),
        (
            "pcd",
            pcd_file(&points, Some(&normals), "binary_compressed"),
        ),
        ("xyz", xyz.into_bytes()),
    ];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(99);
    let o = opts(200);
    let mut failures = 0;
    for (case, (ext, original)) in originals.iter().enumerate() {
        for trial in 0..60 {
            let mut bytes = original.clone();
            match trial % 3 {
                0 => bytes.truncate(rng.random_range(0..bytes.len())),
                1 => {
                    for _ in 0..rng.random_range(1..8) {
                        let i = rng.random_range(0..bytes.len());
                        bytes[i] = rng.random();
                    }
                }
                _ => {
                    // Digits into other digits or signs: keeps the structure, breaks the values.
                    for _ in 0..rng.random_range(1..4) {
                        let i = rng.random_range(0..bytes.len());
                        if bytes[i].is_ascii_digit() {
                            bytes[i] = b"-9e+x0"[rng.random_range(0..6)];
                        }
                    }
                }
            }
            let path = write(dir.path(), &format!("fuzz_{case}_{trial}.{ext}"), &bytes);
            if let Err(e) = load_object(&path, "x", &o) {
                failures += 1;
                let message = e.to_string();
                assert!(
                    message.contains(&format!("fuzz_{case}_{trial}.{ext}")),
                    "{message}"
                );
                assert!(!message.contains('\n'), "{message}");
            }
        }
    }
    // Most corruptions must be caught (truncations always are).
    assert!(
        failures > 200,
        "only {failures} of 600 corrupted files were refused"
    );
}

/// The bundled assets are found from the current folder (tests run in the package's folder,
/// `assets/` one above it), not at a path fixed when the library was built.
#[test]
fn the_assets_are_found_from_the_current_folder() {
    let found = std::fs::canonicalize(Catalogue::assets_dir().unwrap()).unwrap();
    let expected =
        std::fs::canonicalize(std::env::current_dir().unwrap().join("../assets")).unwrap();
    assert_eq!(found, expected);
    assert!(found.join("objects.json").is_file());
}
