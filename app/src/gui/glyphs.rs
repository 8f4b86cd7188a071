//! Panda-hand glyphs: the palm and two fingers of a grasp as line segments, in the object frame.
//!
//! Hand frame (as the Franka hand): origin at the TCP between the fingertips, +z approach, +y the
//! closing axis. The fingers stand at +-width/2 along y; the palm spans the hand's width behind
//! them, `flange_to_tcp` back from the TCP along -z.

use nalgebra::{Isometry3, Point3};
use tagrasp_render::viewport::LineSegment;

/// Length of a Panda finger from the palm to the fingertip (m).
pub const FINGER_LENGTH: f32 = 0.0584;
/// Half the width of the Panda hand's palm along the closing axis (m).
pub const PALM_HALF_WIDTH: f32 = 0.103;
/// Half the depth of the palm and fingers across the closing axis (m).
pub const HALF_DEPTH: f32 = 0.01;
/// Thickness of a finger along the closing axis (m).
pub const FINGER_THICKNESS: f32 = 0.018;

/// The 12 edges of the box [lo, hi] in the hand frame, transformed into the object frame.
fn box_edges(
    object_from_hand: &Isometry3<f32>,
    lo: [f32; 3],
    hi: [f32; 3],
    colour: [u8; 4],
    width_px: f32,
    out: &mut Vec<LineSegment>,
) {
    let corner = |i: usize| {
        let p = Point3::new(
            if i & 1 == 0 { lo[0] } else { hi[0] },
            if i & 2 == 0 { lo[1] } else { hi[1] },
            if i & 4 == 0 { lo[2] } else { hi[2] },
        );
        (object_from_hand * p).coords.into()
    };
    for i in 0..8usize {
        for bit in [1usize, 2, 4] {
            if i & bit == 0 {
                out.push(LineSegment {
                    a: corner(i),
                    b: corner(i | bit),
                    colour,
                    width_px,
                });
            }
        }
    }
}

/// Appends the glyph of a hand at `object_from_hand`, opened to `width` (m).
pub fn hand_glyph(
    object_from_hand: &Isometry3<f32>,
    width: f32,
    flange_to_tcp: f32,
    colour: [u8; 4],
    width_px: f32,
    out: &mut Vec<LineSegment>,
) {
    let half = width.max(0.0) * 0.5;
    let palm_front = -FINGER_LENGTH;
    let palm_back = -flange_to_tcp.max(FINGER_LENGTH + 0.01);
    box_edges(
        object_from_hand,
        [-HALF_DEPTH * 2.5, -PALM_HALF_WIDTH, palm_back],
        [HALF_DEPTH * 2.5, PALM_HALF_WIDTH, palm_front],
        colour,
        width_px,
        out,
    );
    for sign in [-1.0f32, 1.0] {
        let (a, b) = (sign * half, sign * (half + FINGER_THICKNESS));
        box_edges(
            object_from_hand,
            [-HALF_DEPTH, a.min(b), palm_front],
            [HALF_DEPTH, a.max(b), 0.0],
            colour,
            width_px,
            out,
        );
    }
    // The wrist: a stub behind the flange, so that the approach direction reads at a glance.
    let wrist_a = object_from_hand * Point3::new(0.0, 0.0, palm_back);
    let wrist_b = object_from_hand * Point3::new(0.0, 0.0, palm_back - 0.04);
    out.push(LineSegment {
        a: wrist_a.coords.into(),
        b: wrist_b.coords.into(),
        colour,
        width_px,
    });
}

/// Segments per hand glyph.
pub const SEGMENTS_PER_GLYPH: usize = 37;

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn fingertips_sit_at_half_the_width_along_the_closing_axis() {
        let pose = Isometry3::translation(0.1, 0.0, 0.0);
        let mut out = Vec::new();
        hand_glyph(&pose, 0.04, 0.1034, [1, 2, 3, 255], 1.0, &mut out);
        assert_eq!(out.len(), SEGMENTS_PER_GLYPH);
        // Some vertex lies at the inner fingertip face (y = +-0.02, z = 0).
        let has = |y: f32| {
            out.iter().any(|s| {
                [s.a, s.b].iter().any(|p| {
                    (Vector3::from(*p) - Vector3::new(0.1, y, 0.0)).abs().max() < HALF_DEPTH + 1e-6
                })
            })
        };
        assert!(has(0.02) && has(-0.02));
        // Nothing is in front of the TCP along +z.
        assert!(out.iter().all(|s| s.a[2] <= 1e-6 && s.b[2] <= 1e-6));
    }
}
