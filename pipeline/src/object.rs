//! The object to grasp: its name, sampled surface points with normals, and its mesh if it has one.

use nalgebra::{Point3, Vector3};
use std::path::PathBuf;

/// A triangle mesh in the object's input frame (metres).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    /// Vertex positions.
    pub vertices: Vec<Point3<f32>>,
    /// Triangles as indices into `vertices`, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Total surface area in m².
    pub fn area(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| f64::from(self.triangle_area(t)))
            .sum()
    }

    /// Area of one triangle in m².
    pub fn triangle_area(&self, t: &[u32; 3]) -> f32 {
        let [a, b, c] = t.map(|i| self.vertices[i as usize]);
        (b - a).cross(&(c - a)).norm() * 0.5
    }

    /// Axis-aligned bounds (min, max); `None` for an empty mesh.
    pub fn bounds(&self) -> Option<(Point3<f32>, Point3<f32>)> {
        bounds_of(&self.vertices)
    }
}

/// An object as the pipeline sees it. Points and normals are in the input's own frame and units
/// (metres); `points[i]` has normal `normals[i]` (unit length).
#[derive(Clone, Debug, Default)]
pub struct Object {
    /// The object's category name as the user gave it, e.g. `"mug"`.
    pub name: String,
    /// The file it was read from, if any.
    pub source: Option<PathBuf>,
    /// Surface points (metres).
    pub points: Vec<Point3<f32>>,
    /// Unit outward normals, one per point.
    pub normals: Vec<Vector3<f32>>,
    /// The mesh, when the input was a mesh (physics uses it for faithful collision geometry).
    pub mesh: Option<TriMesh>,
    /// The object's real mass when known (kg), e.g. from the catalogue (YCB publishes one per
    /// object); the grasp physics then uses it instead of a density, which gets hollow objects
    /// scanned as closed surfaces wrong.
    pub mass_kg: Option<f32>,
}

impl Object {
    /// Axis-aligned bounds of the points (min, max); `None` when there are no points.
    pub fn bounds(&self) -> Option<(Point3<f32>, Point3<f32>)> {
        bounds_of(&self.points)
    }

    /// Length of the bounding-box diagonal in metres (0 for an empty object).
    pub fn diagonal(&self) -> f32 {
        self.bounds()
            .map(|(lo, hi)| (hi - lo).norm())
            .unwrap_or(0.0)
    }
}

/// Axis-aligned bounds of a point set.
pub fn bounds_of(points: &[Point3<f32>]) -> Option<(Point3<f32>, Point3<f32>)> {
    let first = *points.first()?;
    Some(
        points
            .iter()
            .fold((first, first), |(lo, hi), p| (lo.inf(p), hi.sup(p))),
    )
}
