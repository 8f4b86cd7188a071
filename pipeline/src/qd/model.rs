//! The object as the physics sees it: a collision shape, mass properties from a density, and a
//! k-d tree of its surface points for snapping genomes to the surface.

use super::QdError;
use super::convert::{vec_from_point, vector_from_vec};
use crate::object::Object;
use kiddo::{KdTree, SquaredEuclidean};
use nalgebra::{Matrix3, Point3, Vector3};
use rapier3d::geometry::{SharedShape, TriMeshFlags};
use rapier3d::math::{Matrix, Vector};
use rapier3d::prelude::MassProperties;
use std::collections::HashMap;

/// Thickness assumed for the wall of an open (non-watertight) mesh when its mass is computed as
/// a shell (m).
pub const SHELL_THICKNESS: f32 = 0.002;

/// How the object's mass was obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MassModel {
    /// A watertight mesh: solid of the given density.
    SolidMesh,
    /// An open mesh: a shell of [`SHELL_THICKNESS`] of the given density.
    ShellMesh,
    /// No mesh: the convex hull of the points, solid.
    PointHull,
}

/// The object's physics model, built once and shared (read-only) by every evaluation.
pub struct ObjectModel {
    /// Exact shape in the object frame: the triangle mesh itself, or the convex hull of the
    /// points when there is no mesh. Used for the "inside" test.
    pub exact_shape: SharedShape,
    /// Collision shape of the simulation and the pre-checks: the mesh decimated to within
    /// [`COLLISION_MESH_ERROR`] (see [`decimate`]), or the hull when there is no mesh.
    pub shape: SharedShape,
    /// Triangles of [`Self::shape`] (1 for a hull).
    pub pieces: usize,
    /// Convex hull of the object: what the palm collides with (the palm is wide and never
    /// reaches into the object's concavities, so the hull costs one convex pair instead of
    /// hundreds of triangles per step, and can only reject more grasps, never fewer).
    pub hull: SharedShape,
    /// Mass properties in the object frame.
    pub mass_properties: MassProperties,
    /// Mass (kg).
    pub mass_kg: f32,
    /// How the mass was computed.
    pub mass_model: MassModel,
    /// Whether the shape can answer "is this point inside" (a closed, oriented mesh or a hull).
    pub solid: bool,
    /// Surface points (object frame).
    pub points: Vec<Point3<f32>>,
    /// Unit outward normals, one per point.
    pub normals: Vec<Vector3<f32>>,
    /// Axis-aligned bounds of the points.
    pub bounds: (Point3<f32>, Point3<f32>),
    tree: KdTree<f32, 3>,
}

impl std::fmt::Debug for ObjectModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ObjectModel")
            .field("mass", &self.mass_kg)
            .field("mass_model", &self.mass_model)
            .field("solid", &self.solid)
            .field("points", &self.points.len())
            .finish()
    }
}

impl ObjectModel {
    /// Builds the model of `object` with the given density (kg/m³).
    pub fn new(object: &Object, density: f32) -> Result<Self, QdError> {
        Self::with_collision_error(object, density, COLLISION_MESH_ERROR)
    }

    /// As [`Self::new`], with the collision mesh decimated to within `max_error` (m) instead of
    /// [`COLLISION_MESH_ERROR`]: for comparing the mesh's accuracy against its cost.
    pub fn with_collision_error(
        object: &Object,
        density: f32,
        max_error: f32,
    ) -> Result<Self, QdError> {
        if !(max_error.is_finite() && max_error >= 0.0) {
            return Err(QdError::BadConfig(format!(
                "collision mesh error {max_error} m must be >= 0"
            )));
        }
        let bounds = object
            .bounds()
            .ok_or_else(|| QdError::BadObject("the object has no points".to_owned()))?;
        if object.points.len() != object.normals.len() {
            return Err(QdError::BadObject(format!(
                "{} points but {} normals",
                object.points.len(),
                object.normals.len()
            )));
        }
        if !(density.is_finite() && density > 0.0) {
            return Err(QdError::BadConfig(format!("density {density} must be > 0")));
        }
        let (shape, mass_properties, mass_model, solid) = match &object.mesh {
            Some(mesh) if !mesh.triangles.is_empty() => {
                let (vertices, triangles) = weld(&mesh.vertices, &mesh.triangles);
                if triangles.is_empty() {
                    return Err(QdError::BadObject(
                        "the mesh has no usable triangles".to_owned(),
                    ));
                }
                let closed = is_closed(&triangles);
                let verts: Vec<Vector> = vertices.iter().map(vec_from_point).collect();
                let oriented = TriMeshFlags::ORIENTED
                    | TriMeshFlags::FIX_INTERNAL_EDGES
                    | TriMeshFlags::DELETE_DEGENERATE_TRIANGLES;
                let (shape, oriented_ok) = if closed {
                    match SharedShape::trimesh_with_flags(
                        verts.clone(),
                        triangles.clone(),
                        oriented,
                    ) {
                        Ok(s) => (s, true),
                        Err(_) => (plain_trimesh(verts, triangles.clone())?, false),
                    }
                } else {
                    (plain_trimesh(verts, triangles.clone())?, false)
                };
                let solid_props = closed
                    .then(|| solid_mass(&vertices, &triangles, density))
                    .flatten();
                match solid_props {
                    Some(mp) => (shape, mp, MassModel::SolidMesh, oriented_ok),
                    None => (
                        shape,
                        shell_mass(&vertices, &triangles, density * SHELL_THICKNESS)?,
                        MassModel::ShellMesh,
                        false,
                    ),
                }
            }
            _ => {
                let pts: Vec<Vector> = object.points.iter().map(vec_from_point).collect();
                let hull = SharedShape::convex_hull(&pts).ok_or_else(|| {
                    QdError::BadObject("the convex hull of the points is degenerate".to_owned())
                })?;
                let mp = hull.mass_properties(density);
                (hull, mp, MassModel::PointHull, true)
            }
        };
        let mut mass_properties = mass_properties;
        if let Some(known) = object.mass_kg {
            if !(known.is_finite() && known > 0.0) {
                return Err(QdError::BadObject(format!(
                    "mass {known} kg is not positive"
                )));
            }
            // The known mass, with the density's centre of mass and inertia scaled alike.
            mass_properties.set_mass(known, true);
        }
        let mass = mass_properties.mass();
        if !(mass.is_finite() && mass > 0.0) {
            return Err(QdError::BadObject(format!(
                "mass {mass} kg is not positive"
            )));
        }
        let (collision, pieces) = match &object.mesh {
            Some(mesh) if mass_model != MassModel::PointHull => {
                let (vertices, triangles) = weld(&mesh.vertices, &mesh.triangles);
                let (vertices, triangles) =
                    decimate(&vertices, &triangles, COLLISION_MESH_TRIANGLES, max_error);
                let n = triangles.len();
                let verts: Vec<Vector> = vertices.iter().map(vec_from_point).collect();
                // Contacts on the edges between triangles keep the normals of the faces around
                // them (no sideways "ghost" normals that squeeze a thin part out of the grip),
                // from either side of an open shell.
                let fixed = TriMeshFlags::FIX_INTERNAL_EDGES_TWO_SIDED
                    | TriMeshFlags::DELETE_DEGENERATE_TRIANGLES;
                let shape = match SharedShape::trimesh_with_flags(
                    verts.clone(),
                    triangles.clone(),
                    fixed,
                ) {
                    Ok(shape) => shape,
                    Err(_) => plain_trimesh(verts, triangles)?,
                };
                (shape, n)
            }
            _ => (shape.clone(), 1),
        };
        let hull_points: Vec<Vector> = match &object.mesh {
            Some(mesh) if !mesh.vertices.is_empty() => {
                mesh.vertices.iter().map(vec_from_point).collect()
            }
            _ => object.points.iter().map(vec_from_point).collect(),
        };
        let hull = simplified_hull(&hull_points, HULL_ERROR, HULL_TRIANGLES).ok_or_else(|| {
            QdError::BadObject("the convex hull of the object is degenerate".to_owned())
        })?;
        let mut tree: KdTree<f32, 3> = KdTree::with_capacity(object.points.len());
        for (i, p) in object.points.iter().enumerate() {
            tree.add(&[p.x, p.y, p.z], i as u64);
        }
        Ok(Self {
            exact_shape: shape,
            shape: collision,
            pieces,
            hull,
            mass_properties,
            mass_kg: mass,
            mass_model,
            solid,
            points: object.points.clone(),
            normals: object.normals.clone(),
            bounds,
            tree,
        })
    }

    /// Index of the surface point nearest to `p`.
    pub fn nearest_point(&self, p: &Point3<f32>) -> usize {
        self.tree
            .nearest_one::<SquaredEuclidean>(&[p.x, p.y, p.z])
            .item as usize
    }

    /// Thickness of the material under the surface point `p` with outward normal `n`: the
    /// distance along `-n` to where a ray leaves the exact shape, at most `max` (m); 0 where
    /// the ray meets nothing (an open mesh seen from its edge).
    pub fn thickness_at(&self, p: &Point3<f32>, n: &Vector3<f32>, max: f32) -> f32 {
        let origin = p - n * 1e-4;
        let ray = rapier3d::parry::query::Ray::new(
            Vector::new(origin.x, origin.y, origin.z),
            Vector::new(-n.x, -n.y, -n.z),
        );
        self.exact_shape
            .cast_local_ray(&ray, max, false)
            .map_or(0.0, |t| t.min(max))
    }

    /// Centre of mass in the object frame.
    pub fn center_of_mass(&self) -> Point3<f32> {
        Point3::from(vector_from_vec(self.mass_properties.local_com))
    }
}

/// Largest distance between the collision mesh and the input mesh (m): the decimation stops
/// before any collapse would move the surface further. 1 mm is within the accuracy of a scanned
/// mesh such as YCB's, keeps walls thicker than 2 mm (a collapse across one moves the surface by
/// the thickness), and halves a finger's triangles against 0.5 mm: each triangle under a pad is
/// a contact manifold every step (BENCHMARKS.md compares the two).
pub const COLLISION_MESH_ERROR: f32 = 0.001;
/// Triangles the collision mesh is decimated towards (fewer only where the error allows).
pub const COLLISION_MESH_TRIANGLES: usize = 200;

/// The collision mesh: the input mesh decimated (meshoptimizer's quadric simplification,
/// fold lines kept) until `target_triangles` or until a collapse would move the surface by more
/// than `max_error` (m). The simulation meets a few triangles under each finger pad instead of
/// dozens, while thin walls, blades and rims keep their shape to within `max_error`.
pub fn decimate(
    vertices: &[Point3<f32>],
    triangles: &[[u32; 3]],
    target_triangles: usize,
    max_error: f32,
) -> (Vec<Point3<f32>>, Vec<[u32; 3]>) {
    if triangles.len() <= target_triangles {
        return (vertices.to_vec(), triangles.to_vec());
    }
    let positions: Vec<[f32; 3]> = vertices.iter().map(|p| [p.x, p.y, p.z]).collect();
    let indices: Vec<u32> = triangles.iter().flatten().copied().collect();
    let kept = meshopt::simplify_decoder(
        &indices,
        &positions,
        target_triangles * 3,
        max_error,
        meshopt::SimplifyOptions::ErrorAbsolute | meshopt::SimplifyOptions::PreserveFolds,
        None,
    );
    // Compact the vertices the kept triangles use.
    let mut remap = vec![u32::MAX; vertices.len()];
    let mut out_vertices = Vec::new();
    let mut out_triangles = Vec::with_capacity(kept.len() / 3);
    for t in kept.chunks_exact(3) {
        let tri = [t[0], t[1], t[2]].map(|i| {
            let slot = &mut remap[i as usize];
            if *slot == u32::MAX {
                *slot = out_vertices.len() as u32;
                out_vertices.push(vertices[i as usize]);
            }
            *slot
        });
        out_triangles.push(tri);
    }
    (out_vertices, out_triangles)
}

/// Largest distance between the palm's hull and the exact convex hull (m).
pub const HULL_ERROR: f32 = 0.0005;
/// Triangles the palm's hull is decimated towards (fewer only where the error allows).
pub const HULL_TRIANGLES: usize = 64;

/// The convex hull of `points`, decimated to within `max_error` (m) towards `target_triangles`:
/// the hull of a subset of its vertices, so it lies inside the exact hull. A support query walks
/// every vertex, and the exact hull of a scanned mug has hundreds: the palm met it in every
/// step of the shake, and its support queries were a third of the episode's time.
pub fn simplified_hull(
    points: &[Vector],
    max_error: f32,
    target_triangles: usize,
) -> Option<SharedShape> {
    let (vertices, triangles) = rapier3d::parry::transformation::try_convex_hull(points).ok()?;
    let vertices: Vec<Point3<f32>> = vertices
        .iter()
        .map(|v| Point3::new(v.x, v.y, v.z))
        .collect();
    let (kept, _) = decimate(&vertices, &triangles, target_triangles, max_error);
    let kept: Vec<Vector> = kept.iter().map(vec_from_point).collect();
    SharedShape::convex_hull(&kept).or_else(|| SharedShape::convex_hull(points))
}

fn plain_trimesh(verts: Vec<Vector>, triangles: Vec<[u32; 3]>) -> Result<SharedShape, QdError> {
    SharedShape::trimesh_with_flags(verts, triangles, TriMeshFlags::DELETE_DEGENERATE_TRIANGLES)
        .map_err(|e| QdError::BadObject(format!("the mesh cannot be used for collisions: {e}")))
}

/// Merges vertices with identical coordinates and drops triangles that become degenerate.
fn weld(vertices: &[Point3<f32>], triangles: &[[u32; 3]]) -> (Vec<Point3<f32>>, Vec<[u32; 3]>) {
    let mut index: HashMap<[u32; 3], u32> = HashMap::new();
    let mut out_vertices = Vec::new();
    let mut remap = Vec::with_capacity(vertices.len());
    for v in vertices {
        let key = [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
        let id = *index.entry(key).or_insert_with(|| {
            out_vertices.push(*v);
            (out_vertices.len() - 1) as u32
        });
        remap.push(id);
    }
    let out_triangles = triangles
        .iter()
        .filter(|t| t.iter().all(|&i| (i as usize) < vertices.len()))
        .map(|t| t.map(|i| remap[i as usize]))
        .filter(|[a, b, c]| a != b && b != c && a != c)
        .collect();
    (out_vertices, out_triangles)
}

/// Watertight: every undirected edge is shared by exactly two triangles.
fn is_closed(triangles: &[[u32; 3]]) -> bool {
    let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    !edges.is_empty() && edges.values().all(|&c| c == 2)
}

/// Mass properties of the solid bounded by a closed mesh (signed tetrahedra from the origin).
/// `None` when the enclosed volume is not positive (inverted or degenerate).
fn solid_mass(
    vertices: &[Point3<f32>],
    triangles: &[[u32; 3]],
    density: f32,
) -> Option<MassProperties> {
    // Accumulate in f64 about a reference point near the mesh to limit cancellation.
    let reference = vertices.first()?.coords.cast::<f64>();
    let mut volume = 0.0f64;
    let mut first = Vector3::<f64>::zeros();
    let mut second = Matrix3::<f64>::zeros(); // integral of r r^T over the volume
    for t in triangles {
        let [a, b, c] = t.map(|i| vertices[i as usize].coords.cast::<f64>() - reference);
        let v = a.dot(&b.cross(&c)) / 6.0;
        volume += v;
        first += (a + b + c) * (v / 4.0);
        // Integral of r r^T over a tetrahedron with a vertex at the origin:
        // V/20 * (sum_i x_i x_i^T + (sum_i x_i)(sum_i x_i)^T).
        let s = a + b + c;
        second += (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose())
            * (v / 20.0);
    }
    if volume.is_nan() || volume <= 1e-12 {
        return None;
    }
    let rho = f64::from(density);
    let mass = rho * volume;
    let com = first / volume;
    // Covariance about the centre of mass, then the inertia tensor I = tr(C) 1 - C.
    let cov = (second - com * com.transpose() * volume) * rho;
    let inertia = Matrix3::identity() * cov.trace() - cov;
    let com_world = com + reference;
    Some(mass_properties(com_world, mass, inertia))
}

/// Mass properties of a shell of areal density `areal_density` (kg/m²) on the triangles,
/// each triangle lumped at its centroid with its own in-plane spread ignored.
fn shell_mass(
    vertices: &[Point3<f32>],
    triangles: &[[u32; 3]],
    areal_density: f32,
) -> Result<MassProperties, QdError> {
    let mut mass = 0.0f64;
    let mut first = Vector3::<f64>::zeros();
    let mut lumps = Vec::with_capacity(triangles.len());
    for t in triangles {
        let [a, b, c] = t.map(|i| vertices[i as usize].coords.cast::<f64>());
        let m = (b - a).cross(&(c - a)).norm() * 0.5 * f64::from(areal_density);
        let centroid = (a + b + c) / 3.0;
        mass += m;
        first += centroid * m;
        lumps.push((m, centroid));
    }
    if mass.is_nan() || mass <= 0.0 {
        return Err(QdError::BadObject("the mesh has no area".to_owned()));
    }
    let com = first / mass;
    let mut cov = Matrix3::<f64>::zeros();
    for (m, c) in lumps {
        let r = c - com;
        cov += r * r.transpose() * m;
    }
    let inertia = Matrix3::identity() * cov.trace() - cov;
    Ok(mass_properties(com, mass, inertia))
}

fn mass_properties(com: Vector3<f64>, mass: f64, inertia: Matrix3<f64>) -> MassProperties {
    let i = inertia.cast::<f32>();
    // A tiny floor keeps a needle-like object's inertia positive definite.
    let floor = 1e-9f32;
    let m = Matrix::from_cols_array(&[
        i[(0, 0)].max(floor),
        i[(1, 0)],
        i[(2, 0)],
        i[(0, 1)],
        i[(1, 1)].max(floor),
        i[(2, 1)],
        i[(0, 2)],
        i[(1, 2)],
        i[(2, 2)].max(floor),
    ]);
    MassProperties::with_inertia_matrix(
        Vector::new(com.x as f32, com.y as f32, com.z as f32),
        mass as f32,
        m,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solid_box_mass_and_inertia() {
        let mesh = crate::qd::testutil::box_mesh(0.02, 0.03, 0.05);
        let mp = solid_mass(&mesh.vertices, &mesh.triangles, 1000.0).unwrap();
        let (a, b, c) = (0.04f32, 0.06f32, 0.1f32);
        let mass = 1000.0 * a * b * c;
        assert!((mp.mass() - mass).abs() < 1e-5, "{}", mp.mass());
        assert!(mp.local_com.length() < 1e-6);
        let inertia = mp.reconstruct_inertia_matrix();
        let ixx = mass * (b * b + c * c) / 12.0;
        assert!(
            (inertia.x_axis.x - ixx).abs() < 1e-7,
            "{} vs {ixx}",
            inertia.x_axis.x
        );
        assert!(is_closed(&mesh.triangles));
        assert!(!is_closed(&mesh.triangles[1..]));
    }
}
