//! The Franka Panda hand: dimensions and collision shapes.
//!
//! Everything is in the hand frame: origin at the TCP between the fingertips, +z the approach
//! direction, +y the closing axis. The flange lies at `z = -flange_to_tcp`.
//!
//! Dimensions follow the public Franka hand data: stroke 0-80 mm (0-40 mm per finger), TCP
//! 0.1034 m from the flange, finger pads about 19 mm wide, 70 N continuous grasp force; the
//! numbers used are written in `assets/panda_hand/panda_hand.json`. The hand's collision
//! geometry is the Franka description's collision meshes (`hand.obj`, `finger.obj` in
//! `assets/panda_hand/`, bundled into the library): [`franka_meshes`] in their own frames,
//! [`PandaHand::collision_meshes`] in the hand frame at an opening, also what the GUI, the
//! pictures and the MCAP export draw. The boxes ([`PandaHand::boxes`]) are the nominal
//! dimensions: the fingers' closing region, and their contact boxes in a QD episode whose fingers
//! are not their hulls.

use crate::archive::GripperSpec;
use crate::input::{InputError, mesh_from_obj_bytes};
use crate::object::TriMesh;
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::OnceLock;

/// The housing's collision mesh of the Franka description (`franka_panda/meshes/collision/hand.obj`
/// of pybullet_data), in the URDF hand frame: origin on the flange, +z approach, +y closing.
const HAND_OBJ: &[u8] = include_bytes!("../../assets/panda_hand/hand.obj");

/// A finger's collision mesh of the Franka description (`finger.obj`), in the left finger's
/// link frame.
const FINGER_OBJ: &[u8] = include_bytes!("../../assets/panda_hand/finger.obj");

/// The Franka hand's collision meshes, each in its own frame, as the URDF places them.
#[derive(Clone, Debug)]
pub struct FrankaMeshes {
    /// The housing in the flange frame (the URDF's `panda_hand` frame): origin on the flange,
    /// +z the approach, +y the closing axis. It reaches z = 0.066 m in a strip about 34 mm wide
    /// along x, 7.6 mm beyond the finger joints.
    pub palm: TriMesh,
    /// The +y finger in its joint frame (the URDF's `panda_leftfinger`): origin on the finger's
    /// joint, at the pad's inner face (y = 0), +y away from the other finger, +z the approach.
    /// The -y finger is the same mesh turned half a turn about z.
    pub finger: TriMesh,
}

/// The bundled Franka collision meshes, read once.
///
/// # Panics
/// Never for the bundled files (a unit test reads them); the message names the file otherwise.
pub fn franka_meshes() -> &'static FrankaMeshes {
    static MESHES: OnceLock<FrankaMeshes> = OnceLock::new();
    MESHES.get_or_init(|| {
        let read = |bytes: &[u8], name: &str| -> Result<TriMesh, InputError> {
            mesh_from_obj_bytes(bytes, Path::new(name))
        };
        let palm = read(HAND_OBJ, "assets/panda_hand/hand.obj");
        let finger = read(FINGER_OBJ, "assets/panda_hand/finger.obj");
        match (palm, finger) {
            (Ok(palm), Ok(finger)) => FrankaMeshes { palm, finger },
            (Err(e), _) | (_, Err(e)) => panic!("bundled Franka hand mesh: {e}"),
        }
    })
}

/// `mesh` with every vertex mapped by `f` (a rigid motion: the triangles stay outward).
fn mapped(mesh: &TriMesh, f: impl Fn(&Point3<f32>) -> Point3<f32>) -> TriMesh {
    TriMesh {
        vertices: mesh.vertices.iter().map(f).collect(),
        triangles: mesh.triangles.clone(),
    }
}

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

    /// The housing as a box in the hand frame (nominal: the simulated housing is the hull of
    /// its mesh, [`Self::palm_mesh`]).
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

    /// Where finger `side` (+1: the finger on +y, -1: on -y) has its joint frame's origin at
    /// an opening `width_m` between the pads (hand frame): on the closing axis at
    /// `side * width_m / 2`, level with the finger base.
    pub fn finger_origin(&self, width_m: f32, side: f32) -> Point3<f32> {
        Point3::new(0.0, side * 0.5 * width_m, self.finger_base_z())
    }

    /// A point of [`FrankaMeshes::finger`] (the +y finger's joint frame) as a point of finger
    /// `side`'s joint frame, axis-aligned with the hand frame: unchanged for +1, turned half a
    /// turn about z for -1.
    pub fn finger_point(local: &Point3<f32>, side: f32) -> Point3<f32> {
        Point3::new(side * local.x, side * local.y, local.z)
    }

    /// The housing's collision mesh in the hand frame (the flange frame moved by
    /// [`Self::flange_to_tcp_m`]).
    pub fn palm_mesh(&self) -> TriMesh {
        let dz = self.flange_to_tcp_m;
        mapped(&franka_meshes().palm, |p| Point3::new(p.x, p.y, p.z - dz))
    }

    /// Finger `side`'s collision mesh in the hand frame at opening `width_m`.
    pub fn finger_mesh(&self, width_m: f32, side: f32) -> TriMesh {
        let o = self.finger_origin(width_m, side).coords;
        mapped(&franka_meshes().finger, |p| Self::finger_point(p, side) + o)
    }

    /// The hand's collision meshes in the hand frame at opening `width_m` (clamped to the
    /// stroke): housing, finger +y, finger -y. Outward triangles; the simulation and the
    /// pre-checks use the convex hull of each.
    pub fn collision_meshes(&self, width_m: f32) -> [TriMesh; 3] {
        let width_m = width_m.clamp(0.0, self.max_width_m);
        [
            self.palm_mesh(),
            self.finger_mesh(width_m, 1.0),
            self.finger_mesh(width_m, -1.0),
        ]
    }

    /// The hand's nominal boxes at opening `width`: palm, finger +y, finger -y.
    pub fn boxes(&self, width: f32) -> [HandBox; 3] {
        [
            self.palm_box(),
            self.finger_box(width, 1.0),
            self.finger_box(width, -1.0),
        ]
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
    fn franka_meshes_sit_where_the_urdf_puts_them() {
        let hand = PandaHand::default();
        let [palm, plus, minus] = hand.collision_meshes(0.05);
        let (lo, hi) = palm.bounds().unwrap();
        // The housing spans 26 mm behind the flange to 66 mm beyond it: 37.4 mm short of the TCP.
        assert!((lo.z + hand.flange_to_tcp_m + 0.026).abs() < 5e-4, "{lo:?}");
        assert!(
            (hi.z - (0.066 - hand.flange_to_tcp_m)).abs() < 5e-4,
            "{hi:?}"
        );
        assert!((hi.y - 0.1).abs() < 0.005 && (lo.y + 0.104).abs() < 0.005);
        // The pads face each other 50 mm apart and reach 9 mm beyond the TCP.
        let (plo, phi) = plus.bounds().unwrap();
        let (mlo, mhi) = minus.bounds().unwrap();
        assert!((plo.y - 0.025).abs() < 3e-4, "{plo:?}");
        assert!((mhi.y + 0.025).abs() < 3e-4, "{mhi:?}");
        assert!((phi.z - hand.tip_beyond_tcp_m).abs() < 5e-4, "{phi:?}");
        assert!((plo.z - hand.finger_base_z()).abs() < 1e-3, "{plo:?}");
        assert!((mlo.z - plo.z).abs() < 1e-6 && (mhi.z - phi.z).abs() < 1e-6);
        // Closed meshes (the finger's triangles repeat its vertices), outward.
        for mesh in [&palm, &plus, &minus] {
            let volume = signed_volume(mesh);
            assert!(volume > 1e-6, "{volume}");
        }
    }

    /// The signed volume of `mesh`: positive for a closed, outward-wound mesh.
    fn signed_volume(mesh: &TriMesh) -> f32 {
        mesh.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| mesh.vertices[i as usize].coords);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }
}
