//! A convex hull with its nearly coplanar faces merged: the polyhedron bounded by one plane per
//! group of faces that are the same surface up to the mesh's noise.
//!
//! The Franka finger's collision mesh is coarse and irregular: its pad, its tip and its sides are
//! each two faces of the hull 1.5-3 degrees apart (parry merges only those within 1.5 degrees,
//! and keeps one triangle's normal for the face). A separating-axis contact takes one face of
//! the hull at a time, so an object pressed on the pad is touched by whichever half faces it
//! most that step, and the contact points jump between the halves as the finger tilts by a
//! fraction of a degree. Merged, the pad is one plane. Each merged plane supports every vertex
//! of the hull, so the result contains the hull; the Franka finger's lies within 0.4 mm of it.

use rapier3d::parry::math::{Real, Vector};
use rapier3d::parry::shape::ConvexPolyhedron;

/// One plane of the merged polyhedron: the faces of the hull it stands for.
struct FaceGroup {
    /// The plane's normal: of the members' normals and their area-weighted mean, the one along
    /// which the members' vertices spread least.
    normal: Vector,
    /// Area-weighted sum of the members' normals.
    weighted_normal: Vector,
    /// The members' normals.
    normals: Vec<Vector>,
    /// The members' vertices (indices into the hull's points).
    vertices: Vec<u32>,
}

/// `hull` bounded by its faces merged into planes. A face joins a group when some plane holds
/// them all: its normal (one of the members' normals, or their area-weighted mean) within
/// `max_angle_rad` of every member's, and every member's vertices within `max_spread_m` of it
/// along that normal; of such planes the group keeps the one its vertices spread least along.
/// Larger faces seed the groups. Each plane is moved out to the hull's support along its
/// normal, so the result contains `hull`. `None` if the planes bound no polyhedron (which a
/// convex `hull` does not give).
pub fn merge_coplanar_faces(
    hull: &ConvexPolyhedron,
    max_angle_rad: Real,
    max_spread_m: Real,
) -> Option<ConvexPolyhedron> {
    let points = hull.points();
    let corners = hull.vertices_adj_to_face();
    let mut faces: Vec<(Vector, Real, Vec<u32>)> = hull
        .faces()
        .iter()
        .map(|face| {
            let first = face.first_vertex_or_edge as usize;
            let ids = corners[first..first + face.num_vertices_or_edges as usize].to_vec();
            let p0 = points[ids[0] as usize];
            let area = ids
                .windows(2)
                .skip(1)
                .map(|w| {
                    let a = points[w[0] as usize] - p0;
                    let b = points[w[1] as usize] - p0;
                    0.5 * a.cross(b).length()
                })
                .sum::<Real>();
            (face.normal, area, ids)
        })
        .collect();
    faces.sort_by(|a, b| b.1.total_cmp(&a.1));
    let min_cos = max_angle_rad.cos();
    // The spread of `ids`' points along `normal`.
    let spread = |normal: Vector, ids: &[u32]| {
        let (lo, hi) = ids.iter().fold((Real::MAX, Real::MIN), |(lo, hi), &i| {
            let d = normal.dot(points[i as usize]);
            (lo.min(d), hi.max(d))
        });
        hi - lo
    };
    let mut groups: Vec<FaceGroup> = Vec::new();
    for (normal, area, ids) in faces {
        // The tightest plane of each group joined by this face, if one holds them all.
        let joined = groups.iter_mut().find_map(|group| {
            let weighted_normal = group.weighted_normal + normal * area;
            let normals: Vec<Vector> = group.normals.iter().copied().chain([normal]).collect();
            let vertices: Vec<u32> = group.vertices.iter().chain(&ids).copied().collect();
            let best = normals
                .iter()
                .copied()
                .chain([weighted_normal.normalize()])
                .filter(|candidate| normals.iter().all(|n| n.dot(*candidate) >= min_cos))
                .map(|candidate| (candidate, spread(candidate, &vertices)))
                .filter(|&(_, s)| s <= max_spread_m)
                .min_by(|a, b| a.1.total_cmp(&b.1))?;
            Some((group, best.0, weighted_normal, normals, vertices))
        });
        match joined {
            Some((group, plane_normal, weighted_normal, normals, vertices)) => {
                *group = FaceGroup {
                    normal: plane_normal,
                    weighted_normal,
                    normals,
                    vertices,
                };
            }
            None => groups.push(FaceGroup {
                normal,
                weighted_normal: normal * area.max(Real::EPSILON),
                normals: vec![normal],
                vertices: ids,
            }),
        }
    }
    let planes: Vec<(Vector, Real)> = groups
        .iter()
        .map(|group| {
            let offset = points
                .iter()
                .map(|p| group.normal.dot(*p))
                .fold(Real::MIN, Real::max);
            (group.normal, offset)
        })
        .collect();
    ConvexPolyhedron::from_convex_hull(&plane_intersection_vertices(&planes))
}

/// The vertices of the polyhedron `{x : n · x <= d}` over `planes` (n unit): the meets of three
/// planes that lie inside all of them.
fn plane_intersection_vertices(planes: &[(Vector, Real)]) -> Vec<Vector> {
    let scale = planes
        .iter()
        .map(|p| p.1.abs())
        .fold(0.0, Real::max)
        .max(1e-3);
    let inside_slack = 1e-5 * scale;
    let mut out: Vec<Vector> = Vec::new();
    for (i, &(n0, d0)) in planes.iter().enumerate() {
        for (j, &(n1, d1)) in planes.iter().enumerate().skip(i + 1) {
            for &(n2, d2) in &planes[j + 1..] {
                // Cramer's rule: x = (d0 (n1 x n2) + d1 (n2 x n0) + d2 (n0 x n1)) / det.
                let det = n0.dot(n1.cross(n2));
                if det.abs() < 1e-6 {
                    continue;
                }
                let x = (n1.cross(n2) * d0 + n2.cross(n0) * d1 + n0.cross(n1) * d2) / det;
                let inside = planes.iter().all(|&(n, d)| n.dot(x) <= d + inside_slack);
                if inside && !out.iter().any(|p| p.distance(x) < inside_slack) {
                    out.push(x);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rapier3d::parry::query::PointQuery as _;
    use rapier3d::parry::shape::SupportMap as _;
    use rapier3d::parry::shape::Triangle;
    use rapier3d::parry::transformation::convex_hull;

    /// How far (m) the farthest vertex of `merged` lies from the convex hull of `points`: where
    /// `merged` contains that hull, the largest distance from a point of `merged` to it.
    fn hausdorff_to_hull(merged: &ConvexPolyhedron, points: &[Vector]) -> Real {
        let (vertices, triangles) = convex_hull(points);
        let triangles: Vec<Triangle> = triangles
            .iter()
            .map(|t| {
                Triangle::new(
                    vertices[t[0] as usize],
                    vertices[t[1] as usize],
                    vertices[t[2] as usize],
                )
            })
            .collect();
        merged
            .points()
            .iter()
            .map(|&p| {
                let outside = triangles
                    .iter()
                    .any(|t| t.normal().is_some_and(|n| n.dot(p - t.a) > 0.0));
                if !outside {
                    return 0.0;
                }
                triangles
                    .iter()
                    .map(|t| t.distance_to_local_point(p, false))
                    .fold(Real::MAX, Real::min)
            })
            .fold(0.0, Real::max)
    }

    /// Whether `point` lies inside the convex hull of `vertices` up to `slack_m`.
    fn hull_contains(vertices: &[Vector], point: Vector, slack_m: Real) -> bool {
        let (vertices, triangles) = convex_hull(vertices);
        triangles.iter().all(|t| {
            let [a, b, c] = t.map(|i| vertices[i as usize]);
            (b - a).cross(c - a).normalize().dot(point - a) <= slack_m
        })
    }

    fn mesh_points(mesh: &crate::object::TriMesh) -> Vec<Vector> {
        mesh.vertices
            .iter()
            .map(|p| Vector::new(p.x, p.y, p.z))
            .collect()
    }

    #[test]
    fn the_franka_hulls_merged_lie_within_a_millimetre_of_them_with_fewer_faces() {
        let meshes = crate::hand::franka_meshes();
        for (what, mesh) in [("finger", &meshes.finger), ("hand", &meshes.palm)] {
            let points = mesh_points(mesh);
            let hull = ConvexPolyhedron::from_convex_hull(&points).unwrap();
            let merged = merge_coplanar_faces(&hull, 3f32.to_radians(), 5.0e-4).unwrap();
            let error = hausdorff_to_hull(&merged, &points);
            eprintln!(
                "{what}: {} faces merged into {}, within {:.2} mm",
                hull.faces().len(),
                merged.faces().len(),
                error * 1e3
            );
            assert!(error <= 1.0e-3, "{what}: {error}");
            // The finger's pad (its support towards the other finger, -y) stays where the
            // hull's is, so that the opening between the pads reads true.
            let pad = |p: &ConvexPolyhedron| p.local_support_point(-Vector::Y).y;
            assert!(
                (pad(&merged) - pad(&hull)).abs() < 1.0e-4,
                "{what}: pad at y = {} for the hull's {}",
                pad(&merged),
                pad(&hull)
            );
            assert!(merged.faces().len() < hull.faces().len(), "{what}");
            // It contains the hull: every vertex of the hull is inside.
            for p in &points {
                assert!(hull_contains(merged.points(), *p, 1e-6), "{what}: {p}");
            }
        }
    }

    #[test]
    fn a_box_whose_faces_are_split_and_bent_merges_back_into_the_box() {
        // A 40 x 20 x 10 mm box, each large face's middle pushed out by 0.5 mm (3 degrees over
        // the face's half-width): a hull whose large faces are four slivers each.
        let mut points = Vec::new();
        for x in [-0.02, 0.0, 0.02] {
            for y in [-0.01, 0.0, 0.01] {
                for z in [-0.005f32, 0.005] {
                    let bump = if x == 0.0 && y == 0.0 { 5.0e-4 } else { 0.0 };
                    points.push(Vector::new(x, y, z + bump * z.signum()));
                }
            }
        }
        let hull = ConvexPolyhedron::from_convex_hull(&points).unwrap();
        assert!(hull.faces().len() > 6, "{}", hull.faces().len());
        let merged = merge_coplanar_faces(&hull, 4f32.to_radians(), 6.0e-4).unwrap();
        assert_eq!(merged.faces().len(), 6);
        assert!(hausdorff_to_hull(&merged, &points) <= 5.0e-4 + 1e-6);
        // Faces tilted by more than the angle stay apart: nothing merges at 1 degree.
        let kept = merge_coplanar_faces(&hull, 1f32.to_radians(), 6.0e-4).unwrap();
        assert_eq!(kept.faces().len(), hull.faces().len());
    }
}
