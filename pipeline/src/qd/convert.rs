//! The one place where nalgebra (the project's math) meets glam (rapier's and parry's math).

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d::math::{Pose, Rotation, Vector};

/// A nalgebra point as a glam vector.
pub fn vec_from_point(p: &Point3<f32>) -> Vector {
    Vector::new(p.x, p.y, p.z)
}

/// A nalgebra vector as a glam vector.
pub fn vec_from_vector(v: &Vector3<f32>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

/// A glam vector as a nalgebra point.
pub fn point_from_vec(v: Vector) -> Point3<f32> {
    Point3::new(v.x, v.y, v.z)
}

/// A glam vector as a nalgebra vector.
pub fn vector_from_vec(v: Vector) -> Vector3<f32> {
    Vector3::new(v.x, v.y, v.z)
}

/// A nalgebra isometry as a glam pose.
pub fn pose_from_isometry(iso: &Isometry3<f32>) -> Pose {
    let q = iso.rotation.quaternion().coords; // [i, j, k, w]
    Pose::from_parts(
        vec_from_vector(&iso.translation.vector),
        Rotation::from_xyzw(q.x, q.y, q.z, q.w).normalize(),
    )
}

/// A glam pose as a nalgebra isometry.
pub fn isometry_from_pose(pose: &Pose) -> Isometry3<f32> {
    Isometry3::from_parts(
        Translation3::new(pose.translation.x, pose.translation.y, pose.translation.z),
        rotation_from_quat(&pose.rotation),
    )
}

/// A glam rotation as a nalgebra unit quaternion.
pub fn rotation_from_quat(q: &Rotation) -> UnitQuaternion<f32> {
    UnitQuaternion::from_quaternion(Quaternion::new(q.w, q.x, q.y, q.z))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn isometry_round_trip_maps_points_alike() {
        let iso = Isometry3::new(Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.3, -1.1, 0.7));
        let pose = pose_from_isometry(&iso);
        let p = Point3::new(0.05, 0.02, -0.07);
        let a = iso * p;
        let b = point_from_vec(pose.transform_point(vec_from_point(&p)));
        assert!((a - b).norm() < 1e-6);
        let back = isometry_from_pose(&pose);
        assert!((back.translation.vector - iso.translation.vector).norm() < 1e-6);
        assert!(back.rotation.angle_to(&iso.rotation) < 1e-5);
        assert!((vector_from_vec(vec_from_vector(&Vector3::x())) - Vector3::x()).norm() < 1e-7);
    }
}
