//! Area-weighted sampling of a mesh into points with normals.
//!
//! A triangle is chosen with probability proportional to its area (cumulative areas and a binary
//! search), then a point uniformly inside it (uniform barycentric coordinates, folded back into the
//! triangle). Each point carries the unit normal of its triangle (right-hand rule on the vertex
//! order, so outward for a counter-clockwise mesh). The random stream is a `ChaCha8Rng` seeded with
//! the given seed, so the same mesh, count and seed always give the same points.

use crate::object::TriMesh;
use nalgebra::{Point3, Vector3};
use rand::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;

/// Why a mesh could not be sampled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SamplingError {
    /// The mesh has no triangles.
    #[error("the mesh has no triangles")]
    NoTriangles,
    /// A triangle refers to a vertex that does not exist.
    #[error(
        "triangle {triangle} refers to vertex {vertex}, but the mesh has only {vertex_count} vertices"
    )]
    VertexOutOfRange {
        /// Index of the offending triangle.
        triangle: usize,
        /// The vertex index it uses.
        vertex: u32,
        /// Number of vertices in the mesh.
        vertex_count: usize,
    },
    /// A vertex has a NaN or infinite coordinate.
    #[error("vertex {vertex} has a non-finite coordinate")]
    NonFiniteVertex {
        /// Index of the offending vertex.
        vertex: usize,
    },
    /// Every triangle has zero area, so there is no surface to sample.
    #[error("the mesh has zero surface area (all {triangles} triangles are degenerate)")]
    ZeroArea {
        /// Number of triangles in the mesh.
        triangles: usize,
    },
    /// Zero points were asked for.
    #[error("asked for 0 sample points")]
    NoPointsRequested,
}

/// Sampled surface points and their unit normals, `points[i]` with `normals[i]`.
pub type SampledSurface = (Vec<Point3<f32>>, Vec<Vector3<f32>>);

/// Unit normal and area of the triangle `a b c` (right-hand rule); `None` when degenerate.
fn triangle_normal_area(
    a: &Point3<f32>,
    b: &Point3<f32>,
    c: &Point3<f32>,
) -> Option<(Vector3<f32>, f64)> {
    // In f64 so that thin or small triangles keep a well-defined normal.
    let ab = (b - a).cast::<f64>();
    let ac = (c - a).cast::<f64>();
    let cross = ab.cross(&ac);
    let twice_area = cross.norm();
    if !(twice_area.is_finite() && twice_area > 0.0) {
        return None;
    }
    let normal = (cross / twice_area).cast::<f32>();
    // The f32 rounding of a unit f64 vector is unit within f32 precision; renormalise anyway.
    let normal = normal.try_normalize(0.0)?;
    Some((normal, 0.5 * twice_area))
}

/// Checks that every index is in range and every vertex finite.
pub fn validate_mesh(mesh: &TriMesh) -> Result<(), SamplingError> {
    if let Some(vertex) = mesh
        .vertices
        .iter()
        .position(|v| !v.coords.iter().all(|c| c.is_finite()))
    {
        return Err(SamplingError::NonFiniteVertex { vertex });
    }
    let vertex_count = mesh.vertices.len();
    for (triangle, t) in mesh.triangles.iter().enumerate() {
        if let Some(&vertex) = t.iter().find(|&&i| i as usize >= vertex_count) {
            return Err(SamplingError::VertexOutOfRange {
                triangle,
                vertex,
                vertex_count,
            });
        }
    }
    Ok(())
}

/// Samples `n` points on the surface of `mesh`, area-weighted, each with the unit normal of its
/// triangle. Deterministic for a given `seed`.
///
/// Errors (never panics): no triangles, an out-of-range vertex index, a non-finite vertex, zero
/// total area, or `n == 0`.
pub fn sample_surface(
    mesh: &TriMesh,
    n: usize,
    seed: u64,
) -> Result<SampledSurface, SamplingError> {
    if n == 0 {
        return Err(SamplingError::NoPointsRequested);
    }
    if mesh.triangles.is_empty() {
        return Err(SamplingError::NoTriangles);
    }
    validate_mesh(mesh)?;

    // Cumulative areas (f64: 16k triangles of very different sizes must not lose the small ones).
    let mut cumulative = Vec::with_capacity(mesh.triangles.len());
    let mut normals = Vec::with_capacity(mesh.triangles.len());
    let mut total = 0.0f64;
    let mut last_positive = None;
    for (i, t) in mesh.triangles.iter().enumerate() {
        let [a, b, c] = t.map(|k| mesh.vertices[k as usize]);
        match triangle_normal_area(&a, &b, &c) {
            Some((normal, area)) => {
                total += area;
                normals.push(normal);
                last_positive = Some(i);
            }
            None => normals.push(Vector3::zeros()),
        }
        cumulative.push(total);
    }
    let Some(last_positive) = last_positive.filter(|_| total > 0.0 && total.is_finite()) else {
        return Err(SamplingError::ZeroArea {
            triangles: mesh.triangles.len(),
        });
    };

    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut points = Vec::with_capacity(n);
    let mut point_normals = Vec::with_capacity(n);
    for _ in 0..n {
        let r = rng.random::<f64>() * total;
        // First triangle whose cumulative area exceeds r: zero-area triangles are never chosen
        // (their cumulative equals their predecessor's). r can round up to `total`: clamp.
        let chosen = cumulative.partition_point(|&c| c <= r).min(last_positive);
        let [a, b, c] = mesh.triangles[chosen].map(|k| mesh.vertices[k as usize]);
        let mut u = rng.random::<f32>();
        let mut v = rng.random::<f32>();
        if u + v > 1.0 {
            u = 1.0 - u;
            v = 1.0 - v;
        }
        points.push(a + (b - a) * u + (c - a) * v);
        point_normals.push(normals[chosen]);
    }
    Ok((points, point_normals))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance from `p` to the triangle `a b c` (Ericson, Real-Time Collision Detection 5.1.5).
    fn point_triangle_distance(
        p: &Point3<f64>,
        a: &Point3<f64>,
        b: &Point3<f64>,
        c: &Point3<f64>,
    ) -> f64 {
        let ab = b - a;
        let ac = c - a;
        let ap = p - a;
        let d1 = ab.dot(&ap);
        let d2 = ac.dot(&ap);
        if d1 <= 0.0 && d2 <= 0.0 {
            return (p - a).norm();
        }
        let bp = p - b;
        let d3 = ab.dot(&bp);
        let d4 = ac.dot(&bp);
        if d3 >= 0.0 && d4 <= d3 {
            return (p - b).norm();
        }
        let vc = d1 * d4 - d3 * d2;
        if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            let t = d1 / (d1 - d3);
            return (p - (a + ab * t)).norm();
        }
        let cp = p - c;
        let d5 = ab.dot(&cp);
        let d6 = ac.dot(&cp);
        if d6 >= 0.0 && d5 <= d6 {
            return (p - c).norm();
        }
        let vb = d5 * d2 - d1 * d6;
        if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            let t = d2 / (d2 - d6);
            return (p - (a + ac * t)).norm();
        }
        let va = d3 * d6 - d5 * d4;
        if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
            let t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
            return (p - (b + (c - b) * t)).norm();
        }
        let denom = 1.0 / (va + vb + vc);
        let v = vb * denom;
        let w = vc * denom;
        (p - (a + ab * v + ac * w)).norm()
    }

    fn distance_to_mesh(mesh: &TriMesh, p: &Point3<f32>) -> f64 {
        let p = p.cast::<f64>();
        mesh.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| mesh.vertices[i as usize].cast::<f64>());
                point_triangle_distance(&p, &a, &b, &c)
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// A closed tetrahedron of about 10 cm, counter-clockwise from outside.
    fn tetrahedron() -> TriMesh {
        TriMesh {
            vertices: vec![
                Point3::new(0.0, 0.0, 0.0),
                Point3::new(0.1, 0.0, 0.0),
                Point3::new(0.0, 0.1, 0.0),
                Point3::new(0.0, 0.0, 0.1),
            ],
            triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        }
    }

    #[test]
    fn points_lie_on_the_surface_with_unit_outward_normals() {
        let mesh = tetrahedron();
        let (points, normals) = sample_surface(&mesh, 2000, 7).unwrap();
        assert_eq!(points.len(), 2000);
        assert_eq!(normals.len(), 2000);
        let centroid = Point3::new(0.025, 0.025, 0.025);
        for (p, n) in points.iter().zip(&normals) {
            let d = distance_to_mesh(&mesh, p);
            assert!(d < 1e-6, "point {p:?} is {d} m off the surface");
            assert!((n.norm() - 1.0).abs() < 1e-5, "normal {n:?} not unit");
            assert!(
                (p - centroid).dot(n) > 0.0,
                "normal {n:?} at {p:?} points inwards"
            );
        }
    }

    #[test]
    fn same_seed_same_points_different_seed_differs() {
        let mesh = tetrahedron();
        let a = sample_surface(&mesh, 500, 3).unwrap();
        let b = sample_surface(&mesh, 500, 3).unwrap();
        let c = sample_surface(&mesh, 500, 4).unwrap();
        assert_eq!(a, b);
        assert_ne!(a.0, c.0);
    }

    #[test]
    fn triangles_get_points_in_proportion_to_area() {
        // Two disjoint right triangles in z = 0, legs 1 and 1 (area 0.5) and legs sqrt(3) (1.5).
        let s = 3.0f32.sqrt();
        let mesh = TriMesh {
            vertices: vec![
                Point3::new(0.0, 0.0, 0.0),
                Point3::new(1.0, 0.0, 0.0),
                Point3::new(0.0, 1.0, 0.0),
                Point3::new(10.0, 0.0, 0.0),
                Point3::new(10.0 + s, 0.0, 0.0),
                Point3::new(10.0, s, 0.0),
            ],
            triangles: vec![[0, 1, 2], [3, 4, 5]],
        };
        let n = 20_000;
        let (points, _) = sample_surface(&mesh, n, 11).unwrap();
        let in_small = points.iter().filter(|p| p.x < 5.0).count() as f64;
        let expected = n as f64 * 0.25;
        let sigma = (n as f64 * 0.25 * 0.75).sqrt();
        assert!(
            (in_small - expected).abs() < 3.0 * sigma,
            "small triangle got {in_small} points, expected {expected} +- {}",
            3.0 * sigma
        );
    }

    #[test]
    fn degenerate_and_malformed_meshes_are_errors() {
        let flat = TriMesh {
            vertices: vec![
                Point3::origin(),
                Point3::new(1.0, 0.0, 0.0),
                Point3::new(2.0, 0.0, 0.0),
            ],
            triangles: vec![[0, 1, 2], [0, 0, 1]],
        };
        assert_eq!(
            sample_surface(&flat, 10, 0),
            Err(SamplingError::ZeroArea { triangles: 2 })
        );
        let mut bad_index = tetrahedron();
        bad_index.triangles.push([0, 1, 9]);
        assert!(matches!(
            sample_surface(&bad_index, 10, 0),
            Err(SamplingError::VertexOutOfRange {
                triangle: 4,
                vertex: 9,
                vertex_count: 4
            })
        ));
        let mut nan = tetrahedron();
        nan.vertices[2].y = f32::NAN;
        assert_eq!(
            sample_surface(&nan, 10, 0),
            Err(SamplingError::NonFiniteVertex { vertex: 2 })
        );
        assert_eq!(
            sample_surface(&TriMesh::default(), 10, 0),
            Err(SamplingError::NoTriangles)
        );
        assert_eq!(
            sample_surface(&tetrahedron(), 0, 0),
            Err(SamplingError::NoPointsRequested)
        );
    }

    #[test]
    fn zero_area_triangles_are_never_sampled() {
        let mut mesh = tetrahedron();
        // A sliver with repeated vertices between real triangles.
        mesh.triangles.insert(1, [1, 1, 2]);
        let (_, normals) = sample_surface(&mesh, 3000, 5).unwrap();
        assert!(normals.iter().all(|n| (n.norm() - 1.0).abs() < 1e-5));
    }
}
