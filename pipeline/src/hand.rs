//! The Franka Panda hand: dimensions, collision shapes and a visual mesh.
//!
//! Everything is in the hand frame: origin at the TCP between the fingertips, +z the approach
//! direction, +y the closing axis. The flange lies at `z = -flange_to_tcp`.
//!
//! Dimensions follow the public Franka hand data: stroke 0-80 mm (0-40 mm per finger), TCP
//! 0.1034 m from the flange, finger pads about 19 mm wide, 70 N continuous grasp force. The
//! housing and finger boxes are simplified to cuboids (the real housing is rounded); the numbers
//! used are written in `assets/panda_hand/panda_hand.json`.

use crate::archive::GripperSpec;
use crate::object::TriMesh;
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

/// An axis-aligned box in the hand frame (for the current finger opening).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HandBox {
    /// Centre of the box (hand frame, m).
    pub center: Point3<f32>,
    /// Half extents along x, y, z (m).
    pub half_extents: Vector3<f32>,
}

impl HandBox {
    /// The eight corners.
    pub fn corners(&self) -> [Point3<f32>; 8] {
        let h = self.half_extents;
        let mut out = [self.center; 8];
        for (i, c) in out.iter_mut().enumerate() {
            let sx = if i & 1 == 0 { -1.0 } else { 1.0 };
            let sy = if i & 2 == 0 { -1.0 } else { 1.0 };
            let sz = if i & 4 == 0 { -1.0 } else { 1.0 };
            *c = self.center + Vector3::new(sx * h.x, sy * h.y, sz * h.z);
        }
        out
    }
}

/// Dimensions of a parallel-jaw hand (defaults: the Franka Panda hand).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PandaHand {
    /// Name written into archives.
    pub name: String,
    /// Largest opening between the finger pads (m); each finger travels half of it.
    #[serde(rename = "max_width")]
    pub max_width_m: f32,
    /// Distance from the flange to the TCP along +z (m).
    #[serde(rename = "flange_to_tcp")]
    pub flange_to_tcp_m: f32,
    /// Continuous grasp force limit (N): the force each jaw presses with when the fingers are
    /// blocked (the clamping force).
    #[serde(rename = "max_force")]
    pub max_force_n: f32,
    /// Closing speed of each finger (m/s).
    #[serde(rename = "finger_speed")]
    pub finger_speed_m_per_s: f32,
    /// Mass of one finger (kg).
    #[serde(rename = "finger_mass")]
    pub finger_mass_kg: f32,
    /// Width of a finger pad along x (m).
    #[serde(rename = "pad_width")]
    pub pad_width_m: f32,
    /// Thickness of a finger along y (m).
    #[serde(rename = "finger_thickness")]
    pub finger_thickness_m: f32,
    /// Length of a finger along z, from the housing to the fingertip (m).
    #[serde(rename = "finger_length")]
    pub finger_length_m: f32,
    /// How far the fingertips reach beyond the TCP along +z (m).
    #[serde(rename = "tip_beyond_tcp")]
    pub tip_beyond_tcp_m: f32,
    /// Housing (palm) size along x (m).
    #[serde(rename = "palm_depth")]
    pub palm_depth_m: f32,
    /// Housing (palm) size along y (m).
    #[serde(rename = "palm_width")]
    pub palm_width_m: f32,
    /// Housing (palm) size along z, from the flange to the finger base (m).
    #[serde(rename = "palm_height")]
    pub palm_height_m: f32,
}

impl Default for PandaHand {
    fn default() -> Self {
        Self {
            name: "franka_panda_hand".to_owned(),
            max_width_m: 0.08,
            flange_to_tcp_m: 0.1034,
            max_force_n: 70.0,
            finger_speed_m_per_s: 0.1,
            finger_mass_kg: 0.05,
            pad_width_m: 0.019,
            finger_thickness_m: 0.012,
            finger_length_m: 0.054,
            tip_beyond_tcp_m: 0.009,
            palm_depth_m: 0.063,
            palm_width_m: 0.204,
            palm_height_m: 0.0584,
        }
    }
}

impl PandaHand {
    /// The spec written into archives.
    pub fn spec(&self) -> GripperSpec {
        GripperSpec {
            name: self.name.clone(),
            max_width_m: self.max_width_m,
            flange_to_tcp_m: self.flange_to_tcp_m,
            max_force_n: self.max_force_n,
        }
    }

    /// The hand with a different force limit (N).
    pub fn with_max_force(mut self, max_force_n: f32) -> Self {
        self.max_force_n = max_force_n;
        self
    }

    /// Travel of one finger (m): half the stroke.
    pub fn finger_travel(&self) -> f32 {
        self.max_width_m * 0.5
    }

    /// z of the finger base (the housing's lower face) in the hand frame.
    pub fn finger_base_z(&self) -> f32 {
        -self.flange_to_tcp_m + self.palm_height_m
    }

    /// The housing as a box in the hand frame.
    pub fn palm_box(&self) -> HandBox {
        let z0 = -self.flange_to_tcp_m;
        let z1 = self.finger_base_z();
        HandBox {
            center: Point3::new(0.0, 0.0, 0.5 * (z0 + z1)),
            half_extents: Vector3::new(
                0.5 * self.palm_depth_m,
                0.5 * self.palm_width_m,
                0.5 * (z1 - z0),
            ),
        }
    }

    /// A finger's box for an opening `width` between the pads; `side` is +1 for the finger on
    /// +y, -1 for the one on -y.
    pub fn finger_box(&self, width: f32, side: f32) -> HandBox {
        let z0 = self.finger_base_z();
        let z1 = self.tip_beyond_tcp_m;
        let y = side * (0.5 * width + 0.5 * self.finger_thickness_m);
        HandBox {
            center: Point3::new(0.0, y, 0.5 * (z0 + z1)),
            half_extents: Vector3::new(
                0.5 * self.pad_width_m,
                0.5 * self.finger_thickness_m,
                0.5 * (z1 - z0),
            ),
        }
    }

    /// The region the finger pads sweep while closing from `width` to zero.
    pub fn closing_region(&self, width: f32) -> HandBox {
        let f = self.finger_box(width, 1.0);
        HandBox {
            center: Point3::new(0.0, 0.0, f.center.z),
            half_extents: Vector3::new(f.half_extents.x, 0.5 * width, f.half_extents.z),
        }
    }

    /// The hand's collision boxes at opening `width`: palm, finger +y, finger -y.
    pub fn boxes(&self, width: f32) -> [HandBox; 3] {
        [
            self.palm_box(),
            self.finger_box(width, 1.0),
            self.finger_box(width, -1.0),
        ]
    }

    /// A triangle mesh of the hand at opening `width` in the hand frame, for drawing (the
    /// collision boxes plus a flange disc's square stand-in). Outward-facing triangles.
    pub fn visual_mesh(&self, width: f32) -> TriMesh {
        let mut mesh = TriMesh::default();
        let width = width.clamp(0.0, self.max_width_m);
        let flange = HandBox {
            center: Point3::new(0.0, 0.0, -self.flange_to_tcp_m - 0.005),
            half_extents: Vector3::new(0.035, 0.035, 0.005),
        };
        for b in self.boxes(width).iter().chain(std::iter::once(&flange)) {
            push_box(&mut mesh, b);
        }
        mesh
    }
}

/// The Panda hand's visual mesh at opening `width` (hand frame), with the default dimensions.
pub fn visual_mesh(width: f32) -> TriMesh {
    PandaHand::default().visual_mesh(width)
}

fn push_box(mesh: &mut TriMesh, b: &HandBox) {
    let base = mesh.vertices.len() as u32;
    mesh.vertices.extend_from_slice(&b.corners());
    // Corner index bits: 1 = +x, 2 = +y, 4 = +z. Faces counter-clockwise seen from outside.
    const FACES: [[u32; 4]; 6] = [
        [0, 2, 3, 1], // -z
        [4, 5, 7, 6], // +z
        [0, 1, 5, 4], // -y
        [2, 6, 7, 3], // +y
        [0, 4, 6, 2], // -x
        [1, 3, 7, 5], // +x
    ];
    for [a, b2, c, d] in FACES {
        mesh.triangles.push([base + a, base + b2, base + c]);
        mesh.triangles.push([base + a, base + c, base + d]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dimensions_match_the_fact_sheet() {
        let hand = PandaHand::default();
        assert_eq!(hand.max_width_m, 0.08);
        assert!((hand.finger_travel() - 0.04).abs() < 1e-7);
        // Finger base to TCP: 0.1034 - 0.0584 = 0.045 m.
        assert!((hand.finger_base_z() + 0.045).abs() < 1e-6);
        let f = hand.finger_box(0.05, 1.0);
        assert!((f.center.y - f.half_extents.y - 0.025).abs() < 1e-6);
        assert!((0.018..=0.020).contains(&hand.pad_width_m));
    }

    #[test]
    fn asset_file_matches_the_defaults() {
        let text = include_str!("../../assets/panda_hand/panda_hand.json");
        let from_file: PandaHand = serde_json::from_str(text).unwrap();
        assert_eq!(from_file, PandaHand::default());
    }

    #[test]
    fn visual_mesh_is_closed_and_outward() {
        let mesh = visual_mesh(0.04);
        assert_eq!(mesh.triangles.len(), 4 * 12);
        // Signed volume of a closed outward mesh is positive and equals the boxes' volume.
        let vol: f32 = mesh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| mesh.vertices[i as usize].coords);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum();
        let hand = PandaHand::default();
        let expected: f32 = hand
            .boxes(0.04)
            .iter()
            .map(|b| 8.0 * b.half_extents.x * b.half_extents.y * b.half_extents.z)
            .sum::<f32>()
            + 0.07 * 0.07 * 0.01;
        assert!((vol - expected).abs() < 1e-7, "{vol} vs {expected}");
    }
}
