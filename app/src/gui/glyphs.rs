//! Panda-hand glyphs: a grasp drawn as the Franka hand's shaded meshes, to scale, in the object
//! frame, with its approach axis as a line out of the back of the housing.
//!
//! Hand frame (as the Franka hand, [`PandaHand`]): origin at the TCP between the fingertips, +z
//! approach, +y the closing axis. The housing and the two fingers are the Franka description's
//! collision meshes (`assets/panda_hand/`), the fingers at the grasp's opening.

use nalgebra::{Isometry3, Point3};
use tagrasp_pipeline::hand::PandaHand;
use tagrasp_render::viewport::{LineSegment, ShadedTriangle};

/// Length of the approach-axis stub drawn behind the housing (m).
pub const APPROACH_STUB_M: f32 = 0.04;

/// Appends the glyph of `hand` at `object_from_hand`, opened to `width_m`: its meshes as
/// triangles in `colour`, and a stub of the approach axis out of the back of the housing as a
/// line of `width_px`, so that the direction reads at a glance.
pub fn hand_glyph(
    object_from_hand: &Isometry3<f32>,
    hand: &PandaHand,
    width_m: f32,
    colour: [u8; 4],
    width_px: f32,
    triangles: &mut Vec<ShadedTriangle>,
    lines: &mut Vec<LineSegment>,
) {
    let meshes = hand.collision_meshes(width_m);
    let back = meshes[0]
        .vertices
        .iter()
        .map(|p| p.z)
        .fold(0.0f32, f32::min);
    for mesh in meshes {
        let world: Vec<[f32; 3]> = mesh
            .vertices
            .iter()
            .map(|p| (object_from_hand * p).coords.into())
            .collect();
        triangles.extend(mesh.triangles.iter().map(|t| ShadedTriangle {
            vertices: t.map(|k| world[k as usize]),
            colour,
        }));
    }
    let wrist_a = object_from_hand * Point3::new(0.0, 0.0, back);
    let wrist_b = object_from_hand * Point3::new(0.0, 0.0, back - APPROACH_STUB_M);
    lines.push(LineSegment {
        a: wrist_a.coords.into(),
        b: wrist_b.coords.into(),
        colour,
        width_px,
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    #[test]
    fn the_glyph_is_the_franka_hand_to_scale_at_its_pose() {
        let hand = PandaHand::default();
        let pose = Isometry3::from_parts(
            Translation3::new(0.1, 0.0, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f32::consts::FRAC_PI_2),
        );
        let (mut triangles, mut lines) = (Vec::new(), Vec::new());
        hand_glyph(
            &pose,
            &hand,
            0.04,
            [1, 2, 3, 255],
            1.0,
            &mut triangles,
            &mut lines,
        );
        let expected: usize = hand
            .collision_meshes(0.04)
            .iter()
            .map(|m| m.triangles.len())
            .sum();
        assert_eq!(triangles.len(), expected);
        assert_eq!(lines.len(), 1);
        // Back in the hand frame: nothing beyond the fingertips, the housing reaches 26 mm behind
        // the flange, and the hand spans the Franka housing's width (about 0.2 m) along the
        // closing axis.
        let hand_from_object = pose.inverse();
        let local: Vec<Point3<f32>> = triangles
            .iter()
            .flat_map(|t| t.vertices)
            .map(|p| hand_from_object * Point3::from(p))
            .collect();
        let max = |f: fn(&Point3<f32>) -> f32| local.iter().map(f).fold(f32::MIN, f32::max);
        let min = |f: fn(&Point3<f32>) -> f32| local.iter().map(f).fold(f32::MAX, f32::min);
        assert!(
            max(|p| p.z) < hand.tip_beyond_tcp_m + 1e-4,
            "{}",
            max(|p| p.z)
        );
        let back = min(|p| p.z);
        assert!(
            (back + hand.flange_to_tcp_m + 0.026).abs() < 0.001,
            "{back}"
        );
        let span = max(|p| p.y) - min(|p| p.y);
        assert!((0.19..0.22).contains(&span), "{span}");
        // The approach stub points back from the housing, against +z of the hand.
        let stub = &lines[0];
        assert!((hand_from_object * Point3::from(stub.a)).z - back < 1e-5);
        let along =
            hand_from_object * Point3::from(stub.b) - hand_from_object * Point3::from(stub.a);
        assert!((along - Vector3::new(0.0, 0.0, -APPROACH_STUB_M)).norm() < 1e-5);
    }
}
