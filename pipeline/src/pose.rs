//! Poses as written in files: position and quaternion `[x, y, z, w]`.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

/// A pose in a file: `{ "position": [x, y, z], "orientation": [x, y, z, w] }`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Translation in metres.
    pub position: [f32; 3],
    /// Unit quaternion, `[x, y, z, w]`.
    pub orientation: [f32; 4],
}

impl From<&Isometry3<f32>> for Pose {
    fn from(iso: &Isometry3<f32>) -> Self {
        let t = iso.translation.vector;
        let q = iso.rotation.quaternion().coords; // nalgebra stores [i, j, k, w]
        Self {
            position: [t.x, t.y, t.z],
            orientation: [q.x, q.y, q.z, q.w],
        }
    }
}

impl Pose {
    /// The isometry; the quaternion is normalised. `None` if it is zero or not finite.
    pub fn to_isometry(&self) -> Option<Isometry3<f32>> {
        let [x, y, z, w] = self.orientation;
        let q = Quaternion::new(w, x, y, z);
        let norm = q.norm();
        if !(norm.is_finite() && norm > 1e-6 && self.position.iter().all(|v| v.is_finite())) {
            return None;
        }
        let [px, py, pz] = self.position;
        Some(Isometry3::from_parts(
            Translation3::new(px, py, pz),
            UnitQuaternion::from_quaternion(q),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn round_trip_and_order() {
        let iso = Isometry3::new(Vector3::new(0.1, 0.2, 0.3), Vector3::new(0.0, 0.0, 1.0));
        let pose = Pose::from(&iso);
        // Rotation of 1 rad about z: quaternion (0, 0, sin 0.5, cos 0.5) in [x, y, z, w].
        assert!((pose.orientation[2] - 0.5f32.sin()).abs() < 1e-6);
        assert!((pose.orientation[3] - 0.5f32.cos()).abs() < 1e-6);
        let back = pose.to_isometry().unwrap();
        assert!((back.translation.vector - iso.translation.vector).norm() < 1e-6);
        assert!(back.rotation.angle_to(&iso.rotation) < 1e-6);
        assert!(Pose { position: [0.0; 3], orientation: [0.0; 4] }.to_isometry().is_none());
    }
}
