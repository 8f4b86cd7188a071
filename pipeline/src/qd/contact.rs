//! Finger-mesh contacts: parry's per-triangle box-triangle manifolds, for only the triangles
//! that can touch the box this step.
//!
//! Parry's composite path re-examines every triangle in the box's bounding box grown by a
//! tenth of its size on each side (a margin that saves re-querying the mesh's BVH): about 65
//! triangles per finger per step on the knife, of which about 11 touch. [`FingerMeshDispatcher`]
//! queries the BVH every step with the box's bounds grown by the prediction distance only,
//! pruned by the box's own axes (so that the mesh need not be turned to the hand for a tilted
//! finger's bounds to be tight), skips the triangles that a box axis or the triangle's plane
//! separates from the box by more than that, and gives every other triangle parry's own
//! box-triangle manifold, keeping each triangle's manifold from step to step (warm start). The
//! contacts are those parry computes; only the triangles that cannot have any are left out.
//! Every other pair goes to parry's default dispatcher (see [`finger_query_dispatcher`]).

use crate::qd::hull_triangle::hull_triangle_manifold;
use rapier3d::parry::bounding_volume::BoundingVolume;
use rapier3d::parry::math::{Matrix, Pose, Real, Vector};
use rapier3d::parry::partitioning::BvhNode;
use rapier3d::parry::query::details::NormalConstraints;
use rapier3d::parry::query::{
    ClosestPoints, Contact, ContactManifold, ContactManifoldsWorkspace, DefaultQueryDispatcher,
    NonlinearRigidMotion, PersistentQueryDispatcher, QueryDispatcher, QueryDispatcherChain,
    ShapeCastHit, ShapeCastOptions, ShapeDistance, ShapeIntersection, TypedWorkspaceData,
    Unsupported, WorkspaceData,
};
use rapier3d::parry::shape::{ConvexPolyhedron, Cuboid, Shape, TriMesh};

/// Box-against-mesh manifolds for the triangles that can touch; answers nothing else (chain it
/// before parry's default dispatcher, as [`finger_query_dispatcher`] does).
#[derive(Clone, Copy, Debug, Default)]
pub struct FingerMeshDispatcher;

/// The dispatcher of the QD episode's narrow phase: [`FingerMeshDispatcher`] for box-mesh
/// pairs, parry's default for all others.
pub fn finger_query_dispatcher()
-> QueryDispatcherChain<FingerMeshDispatcher, DefaultQueryDispatcher> {
    FingerMeshDispatcher.chain(DefaultQueryDispatcher)
}

impl QueryDispatcher for FingerMeshDispatcher {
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
    for FingerMeshDispatcher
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
        fn finger(g: &dyn Shape) -> Option<Finger<'_>> {
            if let Some(cuboid) = g.as_cuboid() {
                Some(Finger::Box(*cuboid))
            } else {
                g.as_convex_polyhedron().map(Finger::Hull)
            }
        }
        if let (Some(mesh), Some(f)) = (g1.as_trimesh(), finger(g2)) {
            finger_manifolds(pos12, mesh, f, false, prediction, manifolds, workspace);
            Ok(())
        } else if let (Some(f), Some(mesh)) = (finger(g1), g2.as_trimesh()) {
            let mesh_from_finger = pos12.inverse();
            finger_manifolds(
                &mesh_from_finger,
                mesh,
                f,
                true,
                prediction,
                manifolds,
                workspace,
            );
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

/// Scratch kept with the contact pair, so that a step allocates nothing. Its presence also
/// tells rapier that the pair's manifolds may change in number and order from step to step (as
/// for any composite shape), so that its solver graph is rebuilt for them.
#[derive(Clone, Default)]
struct FingerMeshWorkspace {
    triangles: Vec<u32>,
}

impl WorkspaceData for FingerMeshWorkspace {
    fn as_typed_workspace_data(&self) -> TypedWorkspaceData<'_> {
        TypedWorkspaceData::Custom
    }

    fn clone_dyn(&self) -> Box<dyn WorkspaceData> {
        Box::new(self.clone())
    }
}

/// A finger's shape: a box, or a convex hull (see [`crate::qd::hull_triangle`]).
#[derive(Clone, Copy)]
enum Finger<'a> {
    Box(Cuboid),
    Hull(&'a ConvexPolyhedron),
}

impl Finger<'_> {
    /// The box that culls the mesh's triangles for the finger, and its pose in the finger's
    /// frame: the box itself, or the hull's bounding box.
    fn bounds(&self) -> (Pose, Cuboid) {
        match self {
            Finger::Box(cuboid) => (Pose::IDENTITY, *cuboid),
            Finger::Hull(hull) => {
                let aabb = hull.local_aabb();
                (
                    Pose::from_translation(aabb.center()),
                    Cuboid::new(aabb.half_extents()),
                )
            }
        }
    }
}

/// Whether the triangle `[a, b, c]` (in the box's frame) is farther than `prediction` from the
/// box along one of the box's axes or along its own normal: the cheap axes of the
/// separating-axis test, enough to skip the triangles under a finger's edges.
fn separated(cuboid: &Cuboid, [a, b, c]: [Vector; 3], prediction: Real) -> bool {
    let reach = cuboid.half_extents + Vector::splat(prediction);
    let (lo, hi) = (a.min(b).min(c), a.max(b).max(c));
    if lo.cmpgt(reach).any() || hi.cmplt(-reach).any() {
        return true;
    }
    let normal = (b - a).cross(c - a);
    let length = normal.length();
    // A degenerate triangle goes to parry, which knows what to do with it.
    if length <= Real::EPSILON {
        return false;
    }
    let normal = normal / length;
    normal.dot(a).abs() > cuboid.half_extents.dot(normal.abs()) + prediction
}

/// A box seen from a mesh's BVH: whether a node can be near it along one of the box's own
/// axes. With the test on the mesh's axes (the box's bounding box), these are the face axes of
/// the separating-axis test, so that a tilted finger visits only the nodes near it.
struct BoxCulling {
    /// `box_from_mesh` as a rotation matrix and a translation, and the matrix's absolute value.
    rotation: Matrix,
    rotation_abs: Matrix,
    translation: Vector,
    /// The box's half extents grown by the prediction distance.
    reach: Vector,
}

impl BoxCulling {
    fn new(box_from_mesh: &Pose, cuboid: &Cuboid, prediction: Real) -> Self {
        let rotation = Matrix::from_quat(box_from_mesh.rotation);
        Self {
            rotation,
            rotation_abs: rotation.abs(),
            translation: box_from_mesh.translation,
            reach: cuboid.half_extents + Vector::splat(prediction),
        }
    }

    /// Whether the box misses `node` along one of its axes.
    #[inline]
    fn misses(&self, node: &BvhNode) -> bool {
        let (mins, maxs) = (node.mins(), node.maxs());
        let center = self.rotation * (0.5 * (mins + maxs)) + self.translation;
        let half = self.rotation_abs * (0.5 * (maxs - mins));
        center.abs().cmpgt(self.reach + half).any()
    }
}

/// One manifold per triangle of `mesh` that can touch `finger` (placed at `mesh_from_finger`),
/// into `manifolds` in triangle order, each triangle keeping its manifold of the last step.
/// `finger_first`: the pair's first shape is the finger (parry's manifold frames follow the pair).
fn finger_manifolds<ManifoldData, ContactData>(
    mesh_from_finger: &Pose,
    mesh: &TriMesh,
    finger: Finger<'_>,
    finger_first: bool,
    prediction: Real,
    manifolds: &mut Vec<ContactManifold<ManifoldData, ContactData>>,
    workspace: &mut Option<ContactManifoldsWorkspace>,
) where
    ManifoldData: Default + Clone + Send + Sync,
    ContactData: Default + Copy + Send + Sync,
{
    if workspace
        .as_ref()
        .and_then(|w| w.0.downcast_ref::<FingerMeshWorkspace>())
        .is_none()
    {
        *workspace = Some(ContactManifoldsWorkspace(
            Box::<FingerMeshWorkspace>::default(),
        ));
    }
    let Some(ws) = workspace
        .as_mut()
        .and_then(|w| w.0.downcast_mut::<FingerMeshWorkspace>())
    else {
        return;
    };
    let (finger_from_box, cuboid) = finger.bounds();
    let cuboid = &cuboid;
    let mesh_from_box = mesh_from_finger * finger_from_box;
    let box_from_mesh = mesh_from_box.inverse();
    let finger_from_mesh = mesh_from_finger.inverse();
    let query = BvhNode::leaf(cuboid.aabb(&mesh_from_box).loosened(prediction), 0);
    let culling = BoxCulling::new(&box_from_mesh, cuboid, prediction);
    ws.triangles.clear();
    ws.triangles.extend(
        mesh.bvh()
            .leaves(|node| node.intersects(&query) && !culling.misses(node))
            .filter(|&id| (id as usize) < mesh.num_triangles())
            .filter(|&id| {
                let t = mesh.triangle(id);
                !separated(
                    cuboid,
                    [t.a, t.b, t.c].map(|v| box_from_mesh * v),
                    prediction,
                )
            }),
    );
    ws.triangles.sort_unstable();

    // The manifolds of the last step are in triangle order too: walk both lists together.
    let triangle_of = |m: &ContactManifold<ManifoldData, ContactData>| {
        if finger_first {
            m.subshape2
        } else {
            m.subshape1
        }
    };
    let mut old = std::mem::take(manifolds).into_iter().peekable();
    for &id in &ws.triangles {
        while old.next_if(|m| triangle_of(m) < id).is_some() {}
        let mut manifold = old.next_if(|m| triangle_of(m) == id).unwrap_or_else(|| {
            let (id1, id2) = if finger_first { (0, id) } else { (id, 0) };
            ContactManifold::with_data(id1, id2, ManifoldData::default())
        });
        let triangle = mesh.triangle(id);
        let constraints = mesh.triangle_normal_constraints(id);
        let constraints = constraints.as_ref().map(|c| c as &dyn NormalConstraints);
        match finger {
            Finger::Hull(hull) => hull_triangle_manifold(
                &finger_from_mesh,
                hull,
                &triangle,
                constraints,
                prediction,
                &mut manifold,
                !finger_first,
            ),
            // Box-triangle pairs are always supported by parry's default dispatcher.
            Finger::Box(ref cuboid) => {
                let _ = if finger_first {
                    DefaultQueryDispatcher.contact_manifold_convex_convex(
                        &finger_from_mesh,
                        cuboid,
                        &triangle,
                        None,
                        constraints,
                        prediction,
                        &mut manifold,
                    )
                } else {
                    DefaultQueryDispatcher.contact_manifold_convex_convex(
                        mesh_from_finger,
                        &triangle,
                        cuboid,
                        constraints,
                        None,
                        prediction,
                        &mut manifold,
                    )
                };
            }
        }
        manifolds.push(manifold);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qd::model::ObjectModel;
    use crate::qd::testutil::{manifold_points as points, object_from_mesh, sphere_mesh};
    use rapier3d::parry::bounding_volume::Aabb;
    use rapier3d::parry::math::Rotation;

    #[test]
    fn finger_meets_the_same_contacts_as_parry_with_fewer_triangles() {
        // A 120 mm sphere's collision mesh (curved: a pad touches a few triangles, and its
        // grown bounding box holds many more) against a finger-sized box pressed on it.
        let object = object_from_mesh("ball", sphere_mesh(0.06, 24, 48), 2000);
        let model = ObjectModel::new(&object, 700.0).unwrap();
        let mesh = model.shape.as_trimesh().expect("a mesh model");
        let finger = Cuboid::new(Vector::new(0.0095, 0.006, 0.027));
        let prediction = 5.0e-4;
        let mut touching = 0;
        let mut skipped = 0;
        for k in 0..24 {
            let a = k as Real * 0.9;
            let dir = Vector::new(
                a.cos() * (k as Real * 0.4).sin(),
                a.sin(),
                (k as Real * 0.7).cos(),
            )
            .normalize();
            // The box's -y face on the sphere, from 0.3 mm apart to 0.4 mm deep.
            let depth = (k % 4) as Real * 2.5e-4 - 3.0e-4;
            let rotation = Rotation::from_rotation_arc(-Vector::Y, -dir);
            let spin = Rotation::from_axis_angle(dir, k as Real);
            let mesh_from_box = Pose::from_parts(
                dir * (0.06 + finger.half_extents.y - depth),
                spin * rotation,
            );
            for finger_first in [false, true] {
                let pos12 = if finger_first {
                    mesh_from_box.inverse()
                } else {
                    mesh_from_box
                };
                let (g1, g2): (&dyn Shape, &dyn Shape) = if finger_first {
                    (&finger, mesh)
                } else {
                    (mesh, &finger)
                };
                let mut parry: Vec<ContactManifold<(), ()>> = Vec::new();
                let mut ours: Vec<ContactManifold<(), ()>> = Vec::new();
                let (mut ws_parry, mut ws_ours) = (None, None);
                // Two steps, so that the second one reuses the first one's manifolds.
                for _ in 0..2 {
                    DefaultQueryDispatcher
                        .contact_manifolds(&pos12, g1, g2, prediction, &mut parry, &mut ws_parry)
                        .unwrap();
                    FingerMeshDispatcher
                        .contact_manifolds(&pos12, g1, g2, prediction, &mut ours, &mut ws_ours)
                        .unwrap();
                }
                let expected = points(&parry, prediction);
                let got = points(&ours, prediction);
                assert_eq!(
                    expected.len(),
                    got.len(),
                    "pose {k}, finger first {finger_first}"
                );
                for (e, g) in expected.iter().zip(&got) {
                    assert!(
                        e.iter().zip(g).all(|(x, y)| (x - y).abs() < 1e-6),
                        "pose {k}: {e:?} vs {g:?}"
                    );
                }
                touching += usize::from(!got.is_empty());
                skipped += parry.len() - ours.len();
            }
        }
        // Most poses press, and the tight query leaves out triangles parry examined.
        assert!(touching >= 30, "{touching}");
        assert!(skipped > 0, "{skipped}");
    }

    #[test]
    fn a_tilted_box_culls_the_nodes_in_the_corners_of_its_bounding_box() {
        // A 20 x 2 x 2 mm box turned 45 degrees about z: its bounding box is 15.6 mm square,
        // and most of that square is far from it.
        let cuboid = Cuboid::new(Vector::new(0.01, 0.001, 0.001));
        let mesh_from_box =
            Pose::from_rotation(Rotation::from_rotation_z(std::f32::consts::FRAC_PI_4));
        let culling = BoxCulling::new(&mesh_from_box.inverse(), &cuboid, 5.0e-4);
        let node = |center: Vector, half: Real| {
            BvhNode::leaf(
                Aabb::new(center - Vector::splat(half), center + Vector::splat(half)),
                0,
            )
        };
        let query = BvhNode::leaf(cuboid.aabb(&mesh_from_box).loosened(5.0e-4), 0);
        // In a corner the box does not reach: inside its bounding box, but culled.
        let corner = node(Vector::new(0.006, -0.006, 0.0), 0.001);
        assert!(corner.intersects(&query));
        assert!(culling.misses(&corner));
        // On the box's axis, at its end, and just within the prediction distance of its side.
        assert!(!culling.misses(&node(Vector::new(0.007, 0.007, 0.0), 0.001)));
        let side = Vector::new(-1.0, 1.0, 0.0).normalize();
        assert!(!culling.misses(&node(side * (0.001 + 4.0e-4 + 0.001), 0.001 / 2f32.sqrt())));
        assert!(culling.misses(&node(side * (0.001 + 7.0e-4 + 0.001), 0.001 / 2f32.sqrt())));
    }

    #[test]
    fn other_pairs_go_to_the_default_dispatcher() {
        let a = Cuboid::new(Vector::splat(0.01));
        let mut manifolds: Vec<ContactManifold<(), ()>> = Vec::new();
        let result = FingerMeshDispatcher.contact_manifolds(
            &Pose::IDENTITY,
            &a,
            &a,
            0.0,
            &mut manifolds,
            &mut None,
        );
        assert!(result.is_err());
        let chained = finger_query_dispatcher().contact_manifolds(
            &Pose::from_translation(Vector::new(0.0, 0.019, 0.0)),
            &a,
            &a,
            0.0,
            &mut manifolds,
            &mut None,
        );
        assert!(chained.is_ok());
        assert!(manifolds.iter().any(|m| !m.points.is_empty()));
    }
}
