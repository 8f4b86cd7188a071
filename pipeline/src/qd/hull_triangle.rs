//! Contact manifolds between a convex hull and a triangle by the separating-axis test, for the
//! fingers' hulls against the object's collision mesh.
//!
//! Parry's general convex path (`contact_manifold_pfm_pfm`) takes GJK's normal and then the
//! hull face most aligned with it, at most four of its vertices, whatever the normal: at a
//! hull's edge or corner the triangle is clipped against a tilted face's plane, and contacts
//! tens of millimetres deep appear. Here the normal is the axis of least penetration among the
//! hull's face normals, the triangle's normal and the hull-edge x triangle-edge axes that are
//! faces of the Minkowski difference (Gauss-map test, after Gregorius, GDC 2013). The hull's
//! face clipped against the whole triangle is that axis's own face, or else the face through
//! the hull's support vertex along the axis that faces the triangle most, whole (in pieces of
//! at most four vertices); the clipping is parry's own ([`PolygonalFeature::contacts`]), and no
//! point deeper than the least penetration is kept.

use rapier3d::parry::math::{Pose, Real, Vector};
use rapier3d::parry::query::ContactManifold;
use rapier3d::parry::query::details::{NormalConstraints, NormalConstraintsPair as _};
use rapier3d::parry::shape::{ConvexPolyhedron, PackedFeatureId, PolygonalFeature, Triangle};

/// How much deeper (m) an edge-edge axis must separate than the best face axis to be taken,
/// so that the normal does not flip between nearly equal axes from step to step.
const EDGE_BIAS_M: Real = 1.0e-5;

/// The cosine above which an edge-edge axis counts as a face normal (about 1 degree).
const PARALLEL_COS: Real = 0.9998;

/// How much deeper (m) than the least penetration a clipped point may lie and still be kept.
const DEPTH_SLACK_M: Real = 1.0e-4;

/// The axis of least penetration and what it belongs to.
#[derive(Clone, Copy, Debug)]
enum Axis {
    /// Hull face `id`'s normal.
    HullFace(u32),
    /// The triangle's normal (either side).
    Triangle,
    /// A hull edge x a triangle edge.
    Edges,
}

/// The least and greatest of `points` projected on `axis`.
#[inline]
fn project(points: &[Vector], axis: Vector) -> (Real, Real) {
    points.iter().fold((Real::MAX, Real::MIN), |(lo, hi), p| {
        let d = p.dot(axis);
        (lo.min(d), hi.max(d))
    })
}

/// Whether the great arcs `a`-`b` and `c`-`d` of the Gauss map cross (`b_x_a = b x a`,
/// `d_x_c = d x c`): only then is the cross product of their edges a face of the Minkowski
/// difference, and a candidate separating axis.
#[inline]
fn arcs_cross(a: Vector, b: Vector, b_x_a: Vector, c: Vector, d: Vector, d_x_c: Vector) -> bool {
    let cba = c.dot(b_x_a);
    let dba = d.dot(b_x_a);
    let adc = a.dot(d_x_c);
    let bdc = b.dot(d_x_c);
    cba * dba < 0.0 && adc * bdc < 0.0 && cba * bdc > 0.0
}

/// The separating axis of least penetration between `hull` and the triangle `tri` (hull
/// frame), pointing from the hull to the triangle, its separation (m, negative: penetration)
/// and kind; `None` where some axis separates them by more than `prediction`.
fn least_penetration(
    hull: &ConvexPolyhedron,
    tri: [Vector; 3],
    prediction: Real,
) -> Option<(Vector, Real, Axis)> {
    let points = hull.points();
    let corners = hull.vertices_adj_to_face();
    let mut best = (Vector::ZERO, Real::MIN, Axis::Triangle);
    for (id, face) in hull.faces().iter().enumerate() {
        let n = face.normal;
        let offset = n.dot(points[corners[face.first_vertex_or_edge as usize] as usize]);
        let sep = tri.iter().map(|v| n.dot(*v)).fold(Real::MAX, Real::min) - offset;
        if sep > prediction {
            return None;
        }
        if sep > best.1 {
            best = (n, sep, Axis::HullFace(id as u32));
        }
    }
    let [a, b, c] = tri;
    let normal = (b - a).cross(c - a);
    let length = normal.length();
    if length <= Real::EPSILON {
        // A degenerate triangle: only the hull's faces are tested.
        return Some(best);
    }
    let normal = normal / length;
    let (lo, hi) = project(points, normal);
    let plane = normal.dot(a);
    let (axis, sep) = if plane - hi >= lo - plane {
        (normal, plane - hi)
    } else {
        (-normal, lo - plane)
    };
    if sep > prediction {
        return None;
    }
    // Ties go to the hull's face, as in parry's box-triangle test.
    if sep > best.1 {
        best = (axis, sep, Axis::Triangle);
    }
    // The triangle's edges as those of a flat solid: edge k's Gauss arc runs from the normal
    // through its outward normal `o` to the opposite normal, negated for the difference as
    // the arcs (-n, -o) and (-o, n), whose cross products are both o x n.
    let edges = [b - a, c - b, a - c];
    let outwards = edges.map(|t| t.cross(normal).normalize_or_zero());
    let arc_normals = outwards.map(|o| o.cross(normal));
    let centroid = points.iter().copied().sum::<Vector>() / points.len() as Real;
    let faces = hull.faces();
    for edge in hull.edges() {
        let (fa, fb) = (edge.faces[0] as usize, edge.faces[1] as usize);
        if fa == fb {
            // An edge inside a face merged from coplanar triangles.
            continue;
        }
        let (na, nb) = (faces[fa].normal, faces[fb].normal);
        let nb_x_na = nb.cross(na);
        for k in 0..3 {
            let (o, w) = (outwards[k], arc_normals[k]);
            if !(arcs_cross(na, nb, nb_x_na, -normal, -o, w)
                || arcs_cross(na, nb, nb_x_na, -o, normal, w))
            {
                continue;
            }
            let Some(mut u) = edge.dir.cross(edges[k]).try_normalize() else {
                continue;
            };
            // On a face of the Minkowski difference, the hull's support along the axis is
            // its edge: one of its points gives the hull's reach.
            let on_hull = points[edge.vertices[0] as usize];
            if u.dot(on_hull - centroid) < 0.0 {
                u = -u;
            }
            // An axis along a face normal is that face's, already tested: at the ends of
            // the arcs the edges need not be the supports.
            if [normal, na, nb]
                .iter()
                .any(|f| f.dot(u).abs() > PARALLEL_COS)
            {
                continue;
            }
            let sep = tri.iter().map(|v| u.dot(*v)).fold(Real::MAX, Real::min) - u.dot(on_hull);
            if sep > prediction {
                return None;
            }
            if sep > best.1 + EDGE_BIAS_M {
                best = (u, sep, Axis::Edges);
            }
        }
    }
    Some(best)
}

/// The separation (m; negative: the penetration depth) of `hull` and the triangle `tri` given
/// in the hull's frame, along their separating axis of least penetration; at least
/// `prediction` where they are farther apart than that.
pub fn hull_triangle_separation(
    hull: &ConvexPolyhedron,
    tri: [Vector; 3],
    prediction: Real,
) -> Real {
    least_penetration(hull, tri, prediction).map_or(prediction, |(_, sep, _)| sep)
}

/// Hull face `id` as polygonal features of at most four vertices (a fan of quadrilaterals
/// from its first corner), each given to `emit`, for clipping.
fn face_pieces(hull: &ConvexPolyhedron, id: u32, mut emit: impl FnMut(&PolygonalFeature)) {
    let face = &hull.faces()[id as usize];
    let first = face.first_vertex_or_edge as usize;
    let count = face.num_vertices_or_edges as usize;
    let vids = &hull.vertices_adj_to_face()[first..first + count];
    let eids = &hull.edges_adj_to_face()[first..first + count];
    let mut piece = |corners: &[usize]| {
        let mut feature = PolygonalFeature {
            fid: PackedFeatureId::face(id),
            num_vertices: corners.len(),
            ..PolygonalFeature::default()
        };
        for (slot, &i) in corners.iter().enumerate() {
            feature.vertices[slot] = hull.points()[vids[i] as usize];
            feature.vids[slot] = PackedFeatureId::vertex(vids[i]);
            // The edge from this corner to the next one of the piece: the face's own where
            // the piece follows the face's boundary, else the fan's diagonal (unknown).
            let next = corners[(slot + 1) % corners.len()];
            feature.eids[slot] = if next == (i + 1) % count {
                PackedFeatureId::edge(eids[i])
            } else {
                PackedFeatureId::UNKNOWN
            };
        }
        emit(&feature);
    };
    if count <= 4 {
        piece(&[0, 1, 2, 3][..count]);
        return;
    }
    let mut start = 1;
    while start + 1 < count {
        let end = (start + 2).min(count - 1);
        let corners = [0, start, start + 1, end];
        piece(&corners[..2 + end - start]);
        start = end;
    }
}

/// The face through the hull's support vertex along `dir` whose normal is nearest `dir`: the
/// face that faces a plane of normal `-dir` touching the hull there.
fn most_aligned_face(hull: &ConvexPolyhedron, dir: Vector) -> u32 {
    let points = hull.points();
    let support = (0..points.len())
        .max_by(|&i, &j| points[i].dot(dir).total_cmp(&points[j].dot(dir)))
        .unwrap_or(0);
    let vertex = &hull.vertices()[support];
    let first = vertex.first_adj_face_or_edge as usize;
    let adjacent =
        &hull.faces_adj_to_vertex()[first..first + vertex.num_adj_faces_or_edge as usize];
    let faces = hull.faces();
    adjacent
        .iter()
        .copied()
        .max_by(|&a, &b| {
            faces[a as usize]
                .normal
                .dot(dir)
                .total_cmp(&faces[b as usize].normal.dot(dir))
        })
        .unwrap_or(0)
}

/// The contact manifold between `hull` and `triangle` (`pos12`: the triangle's frame in the
/// hull's), with the triangle's normal constraints; `flipped`: the manifold's first shape is
/// the triangle. The manifold's points of the last step keep their impulses where they match.
#[allow(clippy::too_many_arguments)]
pub fn hull_triangle_manifold<ManifoldData, ContactData>(
    pos12: &Pose,
    hull: &ConvexPolyhedron,
    triangle: &Triangle,
    triangle_constraints: Option<&dyn NormalConstraints>,
    prediction: Real,
    manifold: &mut ContactManifold<ManifoldData, ContactData>,
    flipped: bool,
) where
    ContactData: Default + Copy,
{
    let pos21 = pos12.inverse();
    if manifold.try_update_contacts(if flipped { &pos21 } else { pos12 }) {
        return;
    }
    let tri = [triangle.a, triangle.b, triangle.c].map(|v| pos12 * v);
    let Some((mut normal1, dist, axis)) = least_penetration(hull, tri, prediction) else {
        manifold.clear();
        return;
    };
    let mut normal2 = pos21.rotation * -normal1;
    let unconstrained = normal1;
    let hull_constraints: Option<&dyn NormalConstraints> = None;
    if !(hull_constraints, triangle_constraints).project_local_normals(
        pos12,
        &mut normal1,
        &mut normal2,
    ) {
        manifold.clear();
        return;
    }
    // As parry does for a box: the hull's face that faces the triangle most, clipped against
    // the whole triangle, gives the face-face, edge-face and edge-edge contacts alike.
    let face = match axis {
        Axis::HullFace(id) if normal1 == unconstrained => id,
        _ => most_aligned_face(hull, normal1),
    };
    let triangle_feature = PolygonalFeature::from(*triangle);
    let old_points = manifold.points.clone();
    manifold.clear();
    face_pieces(hull, face, |feature| {
        PolygonalFeature::contacts(
            pos12,
            &pos21,
            normal1,
            normal2,
            feature,
            &triangle_feature,
            manifold,
            flipped,
        );
    });
    // No point of the overlap lies deeper along the axis than the least penetration: a
    // deeper one comes from a face tilted to the axis, whose plane the clipping measured to.
    // With the normal turned by the constraints, as parry does, points far deeper than the
    // unconstrained separation are dropped.
    let floor = if normal1 == unconstrained {
        dist - DEPTH_SLACK_M
    } else {
        5.0 * dist.min(0.0) - DEPTH_SLACK_M
    };
    manifold.points.retain(|pt| pt.dist >= floor);
    if flipped {
        manifold.local_n1 = normal2;
        manifold.local_n2 = normal1;
    } else {
        manifold.local_n1 = normal1;
        manifold.local_n2 = normal2;
    }
    manifold.match_contacts(&old_points);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qd::testutil::manifold_points as points;
    use rapier3d::parry::math::Rotation;
    use rapier3d::parry::query::details::contact_manifold_cuboid_triangle;
    use rapier3d::parry::shape::{Cuboid, SupportMap as _};

    /// A box of half extents `h` as a convex hull.
    fn box_hull(h: Vector) -> ConvexPolyhedron {
        let corners: Vec<Vector> = (0..8)
            .map(|i| {
                let sign = |bit: u32| if i & bit == 0 { -1.0 } else { 1.0 };
                Vector::new(sign(1) * h.x, sign(2) * h.y, sign(4) * h.z)
            })
            .collect();
        ConvexPolyhedron::from_convex_hull(&corners).expect("a box")
    }

    #[test]
    fn arcs_cross_only_where_they_meet_on_the_sphere() {
        let (a, b) = (Vector::X, Vector::Y);
        let b_x_a = b.cross(a);
        let arc = |c: Vector, d: Vector| (c.normalize(), d.normalize());
        // Through the middle of the arc from x to y.
        let (c, d) = arc(Vector::new(1.0, 1.0, -1.0), Vector::new(1.0, 1.0, 1.0));
        assert!(arcs_cross(a, b, b_x_a, c, d, d.cross(c)));
        // The same great circles, on the far side of the sphere.
        let (c, d) = arc(Vector::new(-1.0, -1.0, -1.0), Vector::new(-1.0, -1.0, 1.0));
        assert!(!arcs_cross(a, b, b_x_a, c, d, d.cross(c)));
        // Beside the arc.
        let (c, d) = arc(Vector::new(1.0, -1.0, -1.0), Vector::new(1.0, -1.0, 1.0));
        assert!(!arcs_cross(a, b, b_x_a, c, d, d.cross(c)));
    }

    #[test]
    fn a_box_hull_meets_a_triangle_as_parrys_box_does() {
        let h = Vector::new(0.0095, 0.006, 0.027);
        let hull = box_hull(h);
        let cuboid = Cuboid::new(h);
        let triangle = Triangle::new(
            Vector::new(-0.03, -0.02, 0.0),
            Vector::new(0.03, -0.02, 0.0),
            Vector::new(0.0, 0.04, 0.0),
        );
        let prediction = 5.0e-4;
        let (mut compared, mut pressed, mut patches) = (0, 0, 0);
        for k in 0..40 {
            let k = k as Real;
            // Every other pose nearly face-on, the rest turned up to 110 degrees.
            let angle = if (k as usize).is_multiple_of(2) {
                1.0e-3 * k
            } else {
                0.05 * k
            };
            let tilt = Rotation::from_axis_angle(
                Vector::new((k * 0.7).sin(), (k * 1.3).cos(), 0.4).normalize(),
                angle,
            );
            // The box's face, edge or corner pressed onto the triangle from 0.3 mm apart to
            // 0.4 mm deep.
            let depth = (k as usize % 4) as Real * 2.5e-4 - 3.0e-4;
            // The tilted box's lowest point `depth` below the triangle's plane z = 0.
            let reach = h.dot((tilt.inverse() * -Vector::Z).abs());
            let triangle_from_hull = Pose::from_parts(Vector::new(0.0, 0.0, reach - depth), tilt);
            let hull_from_triangle = triangle_from_hull.inverse();
            let mut ours: ContactManifold<(), ()> = ContactManifold::new();
            let mut parry: ContactManifold<(), ()> = ContactManifold::new();
            hull_triangle_manifold(
                &hull_from_triangle,
                &hull,
                &triangle,
                None,
                prediction,
                &mut ours,
                false,
            );
            contact_manifold_cuboid_triangle(
                &hull_from_triangle,
                &hull_from_triangle.inverse(),
                &cuboid,
                &triangle,
                None,
                None,
                prediction,
                &mut parry,
                false,
            );
            let (expected, got) = (
                points(std::slice::from_ref(&parry), prediction),
                points(std::slice::from_ref(&ours), prediction),
            );
            let deepest = |p: &[[Real; 7]]| p.iter().map(|q| q[6]).fold(Real::MAX, Real::min);
            assert_eq!(expected.is_empty(), got.is_empty(), "pose {k}");
            if !expected.is_empty() {
                assert!(
                    (deepest(&expected) - deepest(&got)).abs() < 2e-5,
                    "pose {k}: {expected:?} vs {got:?}"
                );
                assert!(
                    ours.local_n1.dot(parry.local_n1) > 0.999,
                    "pose {k}: {:?} vs {:?}",
                    ours.local_n1,
                    parry.local_n1
                );
                compared += 1;
                pressed += usize::from(deepest(&got) < -1e-4);
                patches += usize::from(got.len() >= 3);
            }
        }
        // Most poses touch; a fair share press in, and the face-on ones touch in patches.
        assert!(compared >= 20, "{compared}");
        assert!(pressed >= 10, "{pressed}");
        assert!(patches >= 3, "{patches}");
    }

    /// The Franka finger's hull (its joint frame: the pad's inner face at y = 0).
    fn finger_hull() -> ConvexPolyhedron {
        let points: Vec<Vector> = crate::hand::franka_meshes()
            .finger
            .vertices
            .iter()
            .map(|p| Vector::new(p.x, p.y, p.z))
            .collect();
        ConvexPolyhedron::from_convex_hull(&points).expect("the finger's hull")
    }

    #[test]
    fn the_finger_hull_pressed_on_a_wall_touches_it_no_deeper_than_it_is_pressed() {
        let hull = finger_hull();
        // A wall facing the pad, as an object pinched between the fingers is: the plane
        // y = -depth (below the pad's face y = 0), turned about the approach axis and tilted,
        // so that the pad, its edges and the chamfered tip meet it.
        let wall = Triangle::new(
            Vector::new(-1.0, 0.0, -1.0),
            Vector::new(1.0, 0.0, -1.0),
            Vector::new(0.0, 0.0, 2.0),
        );
        let prediction = 5.0e-4;
        let mut touching = 0;
        for k in 0..60 {
            let k = k as Real;
            let depth = (k as usize % 5) as Real * 1.5e-4 - 2.0e-4;
            let turn = Rotation::from_axis_angle(
                Vector::new((k * 0.9).sin(), 0.3, (k * 0.4).cos()).normalize(),
                0.02 * k,
            );
            // The wall's normal (its +y side faces the finger) turned, and the wall moved so
            // that the hull's support along it reaches `depth` past it.
            let normal = turn * Vector::Y;
            let reach = hull.local_support_point(-normal).dot(-normal);
            let hull_from_wall = Pose::from_parts(-normal * (reach - depth), turn);
            let mut manifold: ContactManifold<(), ()> = ContactManifold::new();
            hull_triangle_manifold(
                &hull_from_wall,
                &hull,
                &wall,
                None,
                prediction,
                &mut manifold,
                false,
            );
            let wall_in_hull = [wall.a, wall.b, wall.c].map(|v| hull_from_wall * v);
            let separation = hull_triangle_separation(&hull, wall_in_hull, prediction);
            assert!(
                (separation + depth).abs() < 1e-5,
                "pose {k}: {separation} vs {depth}"
            );
            let deepest = manifold
                .points
                .iter()
                .map(|p| p.dist)
                .fold(Real::MAX, Real::min);
            if depth > -prediction {
                assert!(!manifold.points.is_empty(), "pose {k}");
                assert!(
                    (deepest + depth).abs() < 1e-4 + 1e-5,
                    "pose {k}: deepest {deepest} for {depth}"
                );
                assert!(manifold.local_n1.dot(-normal) > 0.999, "pose {k}");
                touching += 1;
            }
        }
        assert!(touching >= 40, "{touching}");
    }
}
