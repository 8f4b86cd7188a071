//! Finger-pad contacts: a box against a triangle mesh as one contact patch per normal.
//!
//! Parry's generic composite path keeps one manifold per triangle of the mesh in the box's
//! (loosened) bounding box: 30-170 per finger on a decimated YCB mesh, each re-examined every
//! step and each a constraint with its own twist friction in rapier's solver. A gripper pad
//! pressed on a surface makes one contact patch. [`PadContactDispatcher`] computes parry's exact
//! box-triangle contacts for the triangles that reach the box, then merges them into one
//! manifold per contact normal (normals within [`SAME_NORMAL_COS`]), reduced to the
//! [`MAX_PATCH_POINTS`] points that span the patch (the deepest, then the widest), as rapier
//! itself reduces every manifold it solves. Every other pair goes to parry's default dispatcher
//! (see [`pad_query_dispatcher`]).

use rapier3d::parry::bounding_volume::BoundingVolume;
use rapier3d::parry::math::{Pose, Real, Vector};
use rapier3d::parry::query::details::{NormalConstraints, contact_manifold_cuboid_triangle};
use rapier3d::parry::query::{
    ClosestPoints, Contact, ContactManifold, ContactManifoldsWorkspace, DefaultQueryDispatcher,
    NonlinearRigidMotion, PersistentQueryDispatcher, QueryDispatcher, QueryDispatcherChain,
    ShapeCastHit, ShapeCastOptions, ShapeDistance, ShapeIntersection, TrackedContact,
    TypedWorkspaceData, Unsupported, WorkspaceData,
};
use rapier3d::parry::shape::{Cuboid, PackedFeatureId, Shape, TriMesh};

/// Contact normals closer than this cosine (about 11°) belong to the same patch.
pub const SAME_NORMAL_COS: Real = 0.98;

/// Most points per manifold (rapier's own limit per solved manifold).
pub const MAX_PATCH_POINTS: usize = 4;

/// Manifolds a patch is solved as. Rapier's contacts are soft in proportion to the number of
/// points pressing (each point a spring of the same stiffness); two manifolds keep up to 8
/// points, about as many as the per-triangle contacts of a pad on a flat face had, which the
/// contact stiffness (`PhysicsConfig::contact_hz`) was set with.
pub const MANIFOLDS_PER_PATCH: usize = 2;

/// A new contact point takes the solver impulse of a previous one within this distance (m)
/// on both shapes: warm starting across steps.
const WARM_START_MATCH: Real = 1.0e-3;

/// Box-against-mesh contacts merged into patches; answers nothing else (chain it before
/// parry's default dispatcher, as [`pad_query_dispatcher`] does).
#[derive(Clone, Copy, Debug, Default)]
pub struct PadContactDispatcher;

/// The dispatcher of the QD episode's narrow phase: [`PadContactDispatcher`] for box-mesh
/// pairs, parry's default for all others.
pub fn pad_query_dispatcher() -> QueryDispatcherChain<PadContactDispatcher, DefaultQueryDispatcher>
{
    PadContactDispatcher.chain(DefaultQueryDispatcher)
}

impl QueryDispatcher for PadContactDispatcher {
    fn intersection_test(
        &self,
        _: &Pose,
        _: &dyn Shape,
        _: &dyn Shape,
    ) -> Result<ShapeIntersection, Unsupported> {
        Err(Unsupported)
    }

    fn distance(
        &self,
        _: &Pose,
        _: &dyn Shape,
        _: &dyn Shape,
    ) -> Result<ShapeDistance, Unsupported> {
        Err(Unsupported)
    }

    fn contact(
        &self,
        _: &Pose,
        _: &dyn Shape,
        _: &dyn Shape,
        _: Real,
    ) -> Result<Option<Contact>, Unsupported> {
        Err(Unsupported)
    }

    fn closest_points(
        &self,
        _: &Pose,
        _: &dyn Shape,
        _: &dyn Shape,
        _: Real,
    ) -> Result<ClosestPoints, Unsupported> {
        Err(Unsupported)
    }

    fn cast_shapes(
        &self,
        _: &Pose,
        _: Vector,
        _: &dyn Shape,
        _: &dyn Shape,
        _: ShapeCastOptions,
    ) -> Result<Option<ShapeCastHit>, Unsupported> {
        Err(Unsupported)
    }

    fn cast_shapes_nonlinear(
        &self,
        _: &NonlinearRigidMotion,
        _: &dyn Shape,
        _: &NonlinearRigidMotion,
        _: &dyn Shape,
        _: Real,
        _: Real,
        _: bool,
    ) -> Result<Option<ShapeCastHit>, Unsupported> {
        Err(Unsupported)
    }
}

impl<ManifoldData, ContactData> PersistentQueryDispatcher<ManifoldData, ContactData>
    for PadContactDispatcher
where
    ManifoldData: Default + Clone + Send + Sync,
    ContactData: Default + Copy + Send + Sync,
{
    fn contact_manifolds(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        prediction: Real,
        manifolds: &mut Vec<ContactManifold<ManifoldData, ContactData>>,
        workspace: &mut Option<ContactManifoldsWorkspace>,
    ) -> Result<(), Unsupported> {
        if let (Some(cuboid), Some(mesh)) = (g1.as_cuboid(), g2.as_trimesh()) {
            let pair = PadPair {
                box_from_mesh: *pos12,
                cuboid,
                mesh,
                flipped: false,
            };
            pad_manifolds(&pair, prediction, manifolds, workspace);
            Ok(())
        } else if let (Some(mesh), Some(cuboid)) = (g1.as_trimesh(), g2.as_cuboid()) {
            let box_from_mesh = pos12.inverse();
            let pair = PadPair {
                box_from_mesh,
                cuboid,
                mesh,
                flipped: true,
            };
            pad_manifolds(&pair, prediction, manifolds, workspace);
            Ok(())
        } else {
            Err(Unsupported)
        }
    }

    fn contact_manifold_convex_convex(
        &self,
        _: &Pose,
        _: &dyn Shape,
        _: &dyn Shape,
        _: Option<&dyn NormalConstraints>,
        _: Option<&dyn NormalConstraints>,
        _: Real,
        _: &mut ContactManifold<ManifoldData, ContactData>,
    ) -> Result<(), Unsupported> {
        Err(Unsupported)
    }
}

/// One box-triangle contact point, in the box's and the mesh's frames.
#[derive(Clone, Copy, Debug)]
struct PadPoint {
    on_box: Vector,
    on_mesh: Vector,
    normal_box: Vector,
    normal_mesh: Vector,
    dist: Real,
    fid_box: PackedFeatureId,
    fid_mesh: PackedFeatureId,
}

/// Scratch buffers kept with the contact pair, so that a step allocates nothing. Its presence
/// also tells rapier that the pair's manifolds may be rebuilt in any order (as for a composite
/// shape), so that its solver graph is rebuilt for them.
#[derive(Clone, Default)]
struct PadWorkspace {
    points: Vec<PadPoint>,
    patch_of: Vec<usize>,
    patch_normals: Vec<usize>,
    groups: Vec<[Option<usize>; MAX_PATCH_POINTS]>,
    scratch: ContactManifold<(), ()>,
}

/// A box-mesh pair as the narrow phase gives it; `flipped` when the first shape is the mesh.
struct PadPair<'a> {
    box_from_mesh: Pose,
    cuboid: &'a Cuboid,
    mesh: &'a TriMesh,
    flipped: bool,
}

impl WorkspaceData for PadWorkspace {
    fn as_typed_workspace_data(&self) -> TypedWorkspaceData<'_> {
        TypedWorkspaceData::Custom
    }

    fn clone_dyn(&self) -> Box<dyn WorkspaceData> {
        Box::new(self.clone())
    }
}

/// The patches of the pair's box against its mesh, into `manifolds`.
fn pad_manifolds<ManifoldData, ContactData>(
    pair: &PadPair<'_>,
    prediction: Real,
    manifolds: &mut Vec<ContactManifold<ManifoldData, ContactData>>,
    workspace: &mut Option<ContactManifoldsWorkspace>,
) where
    ManifoldData: Default + Clone,
    ContactData: Default + Copy,
{
    if workspace
        .as_ref()
        .and_then(|w| w.0.downcast_ref::<PadWorkspace>())
        .is_none()
    {
        *workspace = Some(ContactManifoldsWorkspace(Box::<PadWorkspace>::default()));
    }
    let Some(ws) = workspace
        .as_mut()
        .and_then(|w| w.0.downcast_mut::<PadWorkspace>())
    else {
        return;
    };
    let PadPair {
        box_from_mesh,
        cuboid,
        mesh,
        flipped,
        ..
    } = *pair;
    collect_points(&box_from_mesh, cuboid, mesh, prediction, ws);

    // Patches: deepest point first, each point joins the first patch of its normal.
    ws.points.sort_by(|a, b| a.dist.total_cmp(&b.dist));
    ws.patch_normals.clear();
    ws.patch_of.clear();
    for p in &ws.points {
        let patch = ws
            .patch_normals
            .iter()
            .position(|&i| ws.points[i].normal_box.dot(p.normal_box) >= SAME_NORMAL_COS);
        let patch = patch.unwrap_or_else(|| {
            ws.patch_normals.push(ws.patch_of.len());
            ws.patch_normals.len() - 1
        });
        ws.patch_of.push(patch);
    }

    // Each patch is solved as up to MANIFOLDS_PER_PATCH manifolds of MAX_PATCH_POINTS points:
    // the points spanning it, then those spanning what is left.
    ws.groups.clear();
    for patch in 0..ws.patch_normals.len() {
        let normal = ws.points[ws.patch_normals[patch]].normal_box;
        for part in 0..MANIFOLDS_PER_PATCH {
            let taken = &ws.groups[ws.groups.len() - part..];
            let members = (0..ws.points.len()).filter(|&i| {
                ws.patch_of[i] == patch && !taken.iter().any(|g| g.contains(&Some(i)))
            });
            let kept = span_points(&ws.points, members, normal);
            if kept[0].is_none() {
                break;
            }
            ws.groups.push(kept);
        }
    }
    // Warm start from any of the pair's previous points: a point may move between manifolds.
    let old: Vec<TrackedContact<ContactData>> = manifolds
        .iter_mut()
        .flat_map(|m| m.points.drain(..))
        .collect();
    manifolds.truncate(ws.groups.len());
    while manifolds.len() < ws.groups.len() {
        manifolds.push(ContactManifold::with_data(0, 0, ManifoldData::default()));
    }
    for (kept, manifold) in ws.groups.iter().zip(manifolds.iter_mut()) {
        let first = kept[0].expect("a group has its first point");
        let normals = &ws.points[ws.patch_normals[ws.patch_of[first]]];
        for &i in kept.iter().flatten() {
            let p = &ws.points[i];
            manifold.points.push(TrackedContact::flipped(
                p.on_box, p.on_mesh, p.fid_box, p.fid_mesh, p.dist, flipped,
            ));
        }
        (manifold.local_n1, manifold.local_n2) = if flipped {
            (normals.normal_mesh, normals.normal_box)
        } else {
            (normals.normal_box, normals.normal_mesh)
        };
        manifold.subshape1 = 0;
        manifold.subshape2 = 0;
        manifold.subshape_poses = None;
        manifold.match_contacts_using_positions(&old, WARM_START_MATCH);
    }
}

/// Parry's exact box-triangle contacts (with the mesh's internal-edge normal fix) of every
/// triangle that reaches the box inflated by `prediction`, into `ws.points`.
fn collect_points(
    box_from_mesh: &Pose,
    cuboid: &Cuboid,
    mesh: &TriMesh,
    prediction: Real,
    ws: &mut PadWorkspace,
) {
    ws.points.clear();
    let mesh_from_box = box_from_mesh.inverse();
    let aabb = cuboid.aabb(&mesh_from_box).loosened(prediction);
    let reach = cuboid.half_extents + Vector::splat(prediction);
    for id in mesh.bvh().intersect_aabb(&aabb) {
        if id as usize >= mesh.num_triangles() {
            continue;
        }
        let triangle = mesh.triangle(id);
        let [a, b, c] = [triangle.a, triangle.b, triangle.c].map(|v| box_from_mesh * v);
        // Separated along one of the box's axes, or along the triangle's normal: the cheap
        // part of the separating-axis test, before parry's full one.
        let (lo, hi) = (a.min(b).min(c), a.max(b).max(c));
        if lo.cmpgt(reach).any() || hi.cmplt(-reach).any() {
            continue;
        }
        let normal = (b - a).cross(c - a);
        let area2 = normal.length();
        if area2 <= Real::EPSILON {
            continue;
        }
        let normal = normal / area2;
        if normal.dot(a).abs() > cuboid.half_extents.dot(normal.abs()) + prediction {
            continue;
        }
        ws.scratch.clear();
        let constraints = mesh.triangle_normal_constraints(id);
        contact_manifold_cuboid_triangle(
            box_from_mesh,
            &mesh_from_box,
            cuboid,
            &triangle,
            None,
            constraints.as_ref().map(|c| c as &dyn NormalConstraints),
            prediction,
            &mut ws.scratch,
            false,
        );
        for p in &ws.scratch.points {
            if p.dist <= prediction {
                ws.points.push(PadPoint {
                    on_box: p.local_p1,
                    on_mesh: p.local_p2,
                    normal_box: ws.scratch.local_n1,
                    normal_mesh: ws.scratch.local_n2,
                    dist: p.dist,
                    fid_box: p.fid1,
                    fid_mesh: p.fid2,
                });
            }
        }
    }
}

/// Up to [`MAX_PATCH_POINTS`] of `members` (sorted deepest first) that span the patch on the
/// plane of `normal`: the deepest, the farthest from it, the one making the largest triangle
/// with them, then the one adding the most area outside that triangle.
fn span_points(
    points: &[PadPoint],
    members: impl Iterator<Item = usize> + Clone,
    normal: Vector,
) -> [Option<usize>; MAX_PATCH_POINTS] {
    let mut kept = [None; MAX_PATCH_POINTS];
    let mut members = members.peekable();
    let Some(&first) = members.peek() else {
        return kept;
    };
    kept[0] = Some(first);
    let at = |i: usize| points[i].on_box;
    let flat = |v: Vector| v - normal * normal.dot(v);
    let p0 = at(first);
    let best = |score: &dyn Fn(Vector) -> Real| {
        members
            .clone()
            .map(|i| (i, score(at(i))))
            .filter(|(_, s)| *s > 1.0e-12)
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    };
    let Some(i1) = best(&|p| flat(p - p0).length_squared()) else {
        return kept;
    };
    kept[1] = Some(i1);
    let p1 = at(i1);
    let signed_area = |a: Vector, b: Vector, p: Vector| (b - a).cross(p - a).dot(normal);
    let Some(i2) = best(&|p| signed_area(p0, p1, p).abs()) else {
        return kept;
    };
    kept[2] = Some(i2);
    let p2 = at(i2);
    // Orient the triangle counter-clockwise about the normal; a point outside an edge has a
    // negative signed area against it.
    let (p1, p2) = if signed_area(p0, p1, p2) >= 0.0 {
        (p1, p2)
    } else {
        (p2, p1)
    };
    let outside = |p: Vector| {
        [(p0, p1), (p1, p2), (p2, p0)]
            .iter()
            .map(|&(a, b)| (-signed_area(a, b, p)).max(0.0))
            .sum::<Real>()
    };
    kept[3] = best(&outside);
    kept
}

#[cfg(test)]
mod tests {
    use super::*;
    use rapier3d::parry::shape::TriMeshFlags;

    /// A square plate 40 mm wide in the z = 0 plane, 2x2 quads (8 triangles), normal +z.
    fn plate() -> TriMesh {
        let mut vertices = Vec::new();
        for j in 0..3 {
            for i in 0..3 {
                vertices.push(Vector::new(
                    -0.02 + 0.02 * i as Real,
                    -0.02 + 0.02 * j as Real,
                    0.0,
                ));
            }
        }
        let mut indices = Vec::new();
        for j in 0..2u32 {
            for i in 0..2u32 {
                let v = j * 3 + i;
                indices.push([v, v + 1, v + 4]);
                indices.push([v, v + 4, v + 3]);
            }
        }
        TriMesh::with_flags(vertices, indices, TriMeshFlags::FIX_INTERNAL_EDGES).unwrap()
    }

    fn manifolds_of(pos12: &Pose, g1: &dyn Shape, g2: &dyn Shape) -> Vec<ContactManifold<(), ()>> {
        let mut manifolds = Vec::new();
        let mut workspace = None;
        PadContactDispatcher
            .contact_manifolds(pos12, g1, g2, 1.0e-3, &mut manifolds, &mut workspace)
            .unwrap();
        manifolds
    }

    /// Every point of every manifold, in the first shape's frame, and the manifolds' normals.
    fn points_and_normals(manifolds: &[ContactManifold<(), ()>]) -> (Vec<Vector>, Vec<Vector>) {
        let points = manifolds
            .iter()
            .flat_map(|m| m.points.iter().map(|p| p.local_p1))
            .collect();
        (points, manifolds.iter().map(|m| m.local_n1).collect())
    }

    #[test]
    fn a_pad_on_a_plate_is_one_patch_that_keeps_its_corners() {
        // A 20 x 20 mm pad, 8 mm thick, pressed 0.2 mm into the plate: it covers all four
        // quads (eight triangles, each with its own box-triangle contacts), yet makes one patch that
        // keeps the pad's four corners.
        let pad = Cuboid::new(Vector::new(0.01, 0.01, 0.004));
        let mesh = plate();
        let mesh_from_box = Pose::translation(0.001, 0.002, 0.004 - 0.0002);
        let manifolds = manifolds_of(&mesh_from_box.inverse(), &pad, &mesh);
        assert!(!manifolds.is_empty() && manifolds.len() <= MANIFOLDS_PER_PATCH);
        let (points, normals) = points_and_normals(&manifolds);
        assert!(points.len() <= MANIFOLDS_PER_PATCH * MAX_PATCH_POINTS);
        for n in &normals {
            assert!((*n - Vector::new(0.0, 0.0, -1.0)).length() < 1e-4, "{n:?}");
        }
        for m in &manifolds {
            for p in &m.points {
                assert!((p.dist + 0.0002).abs() < 1e-5, "{}", p.dist);
                assert!((p.local_p1.z + 0.004).abs() < 1e-5, "{:?}", p.local_p1);
            }
        }
        for corner in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let c = Vector::new(0.01 * corner.0, 0.01 * corner.1, -0.004);
            assert!(
                points.iter().any(|p| (*p - c).length() < 1e-5),
                "corner {c:?} missing from {points:?}"
            );
        }
        // The same pair in the other order: the same patch, seen from the mesh.
        let flipped = manifolds_of(&mesh_from_box, &mesh, &pad);
        assert_eq!(flipped.len(), manifolds.len());
        for m in &flipped {
            assert!((m.local_n1 - Vector::new(0.0, 0.0, 1.0)).length() < 1e-4);
        }
        assert_eq!(points_and_normals(&flipped).0.len(), points.len());
    }

    #[test]
    fn a_pad_clear_of_the_plate_has_no_contact_and_other_pairs_are_not_answered() {
        let pad = Cuboid::new(Vector::new(0.01, 0.01, 0.004));
        let mesh = plate();
        let above = Pose::translation(0.0, 0.0, 0.004 + 0.002);
        assert!(manifolds_of(&above.inverse(), &pad, &mesh).is_empty());
        let mut manifolds: Vec<ContactManifold<(), ()>> = Vec::new();
        let result = PadContactDispatcher.contact_manifolds(
            &above,
            &pad,
            &Cuboid::new(Vector::splat(0.01)),
            1.0e-3,
            &mut manifolds,
            &mut None,
        );
        assert!(result.is_err());
    }

    #[test]
    fn a_box_in_a_groove_makes_one_patch_per_face() {
        // A V-groove along y, its faces 0.5 rad from the horizontal; a box resting in it
        // presses both faces with its bottom edges, 0.2 mm deep.
        let slope = 0.5f32;
        let h = 0.02 * slope.tan();
        let vertices = vec![
            Vector::new(-0.02, -0.02, h),
            Vector::new(0.0, -0.02, 0.0),
            Vector::new(0.02, -0.02, h),
            Vector::new(-0.02, 0.02, h),
            Vector::new(0.0, 0.02, 0.0),
            Vector::new(0.02, 0.02, h),
        ];
        let indices = vec![[0, 4, 1], [0, 3, 4], [1, 5, 2], [1, 4, 5]];
        let mesh = TriMesh::new(vertices, indices).unwrap();
        let pad = Cuboid::new(Vector::new(0.005, 0.005, 0.002));
        let face_z = h * 0.005 / 0.02;
        let mesh_from_box = Pose::translation(0.0, 0.0, face_z + 0.002 - 0.0002);
        let manifolds = manifolds_of(&mesh_from_box.inverse(), &pad, &mesh);
        let (points, normals) = points_and_normals(&manifolds);
        assert!(!points.is_empty());
        // The box's outward normals towards the two faces: down and out to each side.
        let expected =
            [-1.0f32, 1.0].map(|side| Vector::new(side * slope.sin(), 0.0, -slope.cos()));
        for n in &normals {
            assert!(
                expected.iter().any(|e| (*n - *e).length() < 1e-3),
                "normal {n:?} is neither face's"
            );
        }
        for e in &expected {
            assert!(
                normals.iter().any(|n| (*n - *e).length() < 1e-3),
                "no patch on {e:?}"
            );
        }
        // Each contact lies on a bottom edge of the box.
        for p in &points {
            assert!(
                (p.x.abs() - 0.005).abs() < 1e-4 && (p.z + 0.002).abs() < 1e-4,
                "{p:?}"
            );
        }
    }
}
