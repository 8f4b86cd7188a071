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
    /// Collision shape of the simulation and the pre-checks: the mesh's surface patches as
    /// thin convex plates (see [`surface_patches`]), or the hull when there is no mesh.
    pub shape: SharedShape,
    /// Number of convex pieces in [`Self::shape`].
    pub pieces: usize,
    /// Mass properties in the object frame.
    pub mass_properties: MassProperties,
    /// Mass (kg).
    pub mass: f32,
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
            .field("mass", &self.mass)
            .field("mass_model", &self.mass_model)
            .field("solid", &self.solid)
            .field("points", &self.points.len())
            .finish()
    }
}

impl ObjectModel {
    /// Builds the model of `object` with the given density (kg/m³).
    pub fn new(object: &Object, density: f32) -> Result<Self, QdError> {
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
        let mass = mass_properties.mass();
        if !(mass.is_finite() && mass > 0.0) {
            return Err(QdError::BadObject(format!(
                "mass {mass} kg is not positive"
            )));
        }
        let (collision, pieces) = match &object.mesh {
            Some(mesh) if mass_model != MassModel::PointHull => {
                let (vertices, triangles) = weld(&mesh.vertices, &mesh.triangles);
                surface_patches(
                    &vertices,
                    &triangles,
                    PATCH_SIZE,
                    PATCH_THICKNESS,
                    Some(&shape),
                )?
            }
            _ => (shape.clone(), 1),
        };
        let mut tree: KdTree<f32, 3> = KdTree::with_capacity(object.points.len());
        for (i, p) in object.points.iter().enumerate() {
            tree.add(&[p.x, p.y, p.z], i as u64);
        }
        Ok(Self {
            exact_shape: shape,
            shape: collision,
            pieces,
            mass_properties,
            mass,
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

    /// Centre of mass in the object frame.
    pub fn center_of_mass(&self) -> Point3<f32> {
        Point3::from(vector_from_vec(self.mass_properties.local_com))
    }
}

/// Edge of the cells that cut the surface into patches (m).
pub const PATCH_SIZE: f32 = 0.012;
/// Least thickness of a patch plate, extruded inwards from the surface (m).
pub const PATCH_THICKNESS: f32 = 0.0005;
/// Greatest thickness of a patch plate (m).
pub const PATCH_MAX_DEPTH: f32 = 0.006;

/// The surface as a compound of convex plates: the triangles are grouped by the cell of
/// their centroid (edge `cell`) and by the dominant signed axis of their normal, and each group
/// becomes the convex hull of its vertices and of the same vertices moved inwards by the local
/// material depth (measured on `exact` with a ray; `thickness` at least).
///
/// This keeps thin walls thin (the two sides of a wall face opposite ways, so they never share
/// a plate; a plate bulges by at most the sagitta of its patch, 0.3 mm for a 12 mm patch on a
/// 60 mm radius), while a finger meets a few dozen convex pieces instead of hundreds of
/// triangles. Adjacent plates share the vertices of the triangles that straddle them, so
/// the surface has no gaps.
pub fn surface_patches(
    vertices: &[Point3<f32>],
    triangles: &[[u32; 3]],
    cell: f32,
    thickness: f32,
    exact: Option<&SharedShape>,
) -> Result<(SharedShape, usize), QdError> {
    let mut groups: std::collections::BTreeMap<([i32; 3], u8), Vec<usize>> = Default::default();
    let mut normals = Vec::with_capacity(triangles.len());
    for (i, t) in triangles.iter().enumerate() {
        let [a, b, c] = t.map(|k| vertices[k as usize]);
        let n = (b - a).cross(&(c - a));
        let len = n.norm();
        let n = if len > 0.0 { n / len } else { Vector3::z() };
        normals.push(n);
        let centroid = (a.coords + b.coords + c.coords) / 3.0;
        let key = centroid.map(|v| (v / cell).floor() as i32);
        let axis = n.iamax();
        let dir = (axis as u8) * 2 + u8::from(n[axis] < 0.0);
        groups
            .entry(([key.x, key.y, key.z], dir))
            .or_default()
            .push(i);
    }
    let mut parts = Vec::with_capacity(groups.len());
    for members in groups.values() {
        // How deep the material goes under this patch: a ray from the patch's centre along the
        // inward normal to the opposite surface. The plate fills 80 % of it (at most
        // PATCH_MAX_DEPTH), so it is as thick as the wall allows and never pokes out of the
        // other side; a thick plate keeps a fast finger from crossing it.
        let mut centre = Vector3::zeros();
        let mut mean_n = Vector3::zeros();
        for &i in members {
            let [a, b, c] = triangles[i].map(|k| vertices[k as usize].coords);
            centre += (a + b + c) / 3.0;
            mean_n += normals[i];
        }
        centre /= members.len() as f32;
        let inward = mean_n.try_normalize(1e-6);
        let depth = match (exact, inward) {
            (Some(shape), Some(n)) => {
                let origin = centre - n * 1e-4;
                let ray = rapier3d::parry::query::Ray::new(
                    Vector::new(origin.x, origin.y, origin.z),
                    Vector::new(-n.x, -n.y, -n.z),
                );
                shape
                    .cast_local_ray(&ray, PATCH_MAX_DEPTH / 0.8, false)
                    .map(|t| (0.8 * t).clamp(thickness, PATCH_MAX_DEPTH))
                    .unwrap_or(thickness)
            }
            _ => thickness,
        };
        let mut pts: Vec<Vector> = Vec::with_capacity(members.len() * 6);
        for &i in members {
            // Every vertex is pushed along the patch's mean normal, the direction the depth
            // was measured in.
            let n = inward.unwrap_or(normals[i]);
            for k in triangles[i] {
                let p = vertices[k as usize];
                pts.push(vec_from_point(&p));
                pts.push(vec_from_point(&(p - n * depth)));
            }
        }
        if let Some(hull) = SharedShape::convex_hull(&pts) {
            parts.push((rapier3d::math::Pose::IDENTITY, hull));
        }
    }
    if parts.is_empty() {
        return Err(QdError::BadObject(
            "no surface patch could be built".to_owned(),
        ));
    }
    let n = parts.len();
    Ok((SharedShape::compound(parts), n))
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
