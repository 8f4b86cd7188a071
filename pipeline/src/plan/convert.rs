//! The one place where nalgebra math (the project's) meets parry3d's glam-based types.

use nalgebra::{Isometry3, Point3, Vector3};
use parry3d::math::{Pose, Rotation, Vector};

/// A nalgebra isometry (any precision) as a parry pose (f32).
pub fn pose_from_isometry(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion().coords; // [i, j, k, w]
    Pose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32).normalize(),
    )
}

/// A nalgebra point as a parry vector.
pub fn vector_from_point(p: &Point3<f32>) -> Vector {
    Vector::new(p.x, p.y, p.z)
}

/// An `[x, y, z]` array as a parry vector.
pub fn vector_from_array(v: [f32; 3]) -> Vector {
    Vector::new(v[0], v[1], v[2])
}

/// A nalgebra vector as a parry vector.
pub fn vector_from_nalgebra(v: &Vector3<f32>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}
