//! The hand's collision shapes in parry: the convex hulls of the Franka collision meshes
//! ([`crate::hand::franka_meshes`], as pybullet simulates them; the fingers' nearly coplanar
//! faces merged), made once, and the fingers' contact boxes.
//!
//! The housing is its hull in the pre-checks and in the episode. The fingers meet the object in
//! the episode as their hulls, nearly coplanar faces merged ([`merge_coplanar_faces`]), through
//! the separating-axis manifolds of [`crate::qd::hull_triangle`]; or, with
//! [`PhysicsConfig::finger_hulls`] off, as boxes ([`PandaHand::finger_box`]: the pad's inner
//! face, width and reach, 2.5 mm proud of the hull at the finger's base). The pre-checks reject
//! an open hand whose finger hulls or boxes meet the object.

use super::*;
use crate::qd::merged_hull::merge_coplanar_faces;
use std::sync::OnceLock;

/// Largest angle between a finger hull's faces merged into one ([`merge_coplanar_faces`]).
const FINGER_MERGE_ANGLE_RAD: f32 = 3.0 * std::f32::consts::PI / 180.0;

/// Largest spread (m) of a merged finger face's vertices along its normal: the merged hull lies
/// within 0.4 mm of the finger's, and the pad stays apart from the face 4 degrees off it that
/// slopes back to the finger's base.
const FINGER_MERGE_SPREAD_M: f32 = 5.0e-4;

/// Convex hulls of the housing (flange frame) and of each finger (its joint frame, the -y
/// finger turned half a turn about z; faces merged, containing the finger's hull).
pub(super) struct HandHulls {
    pub(super) palm: SharedShape,
    pub(super) fingers: [SharedShape; 2],
}

/// The hulls, made on first use.
pub(super) fn hand_hulls() -> &'static HandHulls {
    static HULLS: OnceLock<HandHulls> = OnceLock::new();
    HULLS.get_or_init(|| {
        let meshes = franka_meshes();
        let hull = |points: Vec<Vector>, what: &str| {
            SharedShape::convex_hull(&points)
                .unwrap_or_else(|| panic!("the Franka {what} mesh has no convex hull"))
        };
        let palm = hull(
            meshes.palm.vertices.iter().map(vec_from_point).collect(),
            "hand",
        );
        let fingers = SIDES.map(|side| {
            let points = meshes
                .finger
                .vertices
                .iter()
                .map(|p| vec_from_point(&PandaHand::finger_point(p, side)))
                .collect();
            let hull = hull(points, "finger");
            let polyhedron = hull.as_convex_polyhedron().expect("a convex hull");
            merge_coplanar_faces(polyhedron, FINGER_MERGE_ANGLE_RAD, FINGER_MERGE_SPREAD_M)
                .map_or(hull, SharedShape::new)
        });
        HandHulls { palm, fingers }
    })
}

/// The housing's pose in the hand frame: the flange at `z = -flange_to_tcp`.
pub(super) fn palm_from_flange(hand: &PandaHand) -> Isometry3<f32> {
    Isometry3::translation(0.0, 0.0, -hand.flange_to_tcp_m)
}

/// Finger `k`'s (side [`SIDES`]`[k]`) joint frame in the hand frame at opening `width_m`.
pub(super) fn finger_frame(hand: &PandaHand, width_m: f32, k: usize) -> Isometry3<f32> {
    Isometry3::from_parts(
        Translation3::from(hand.finger_origin(width_m, SIDES[k]).coords),
        UnitQuaternion::identity(),
    )
}

/// Finger `k`'s contact box and its pose in the finger's joint frame.
pub(super) fn finger_box(hand: &PandaHand, k: usize) -> (Isometry3<f32>, Cuboid) {
    let b = hand.finger_box(0.0, SIDES[k]);
    let center = b.center - hand.finger_origin(0.0, SIDES[k]);
    (
        Isometry3::translation(center.x, center.y, center.z),
        Cuboid::new(vec_from_vector(&b.half_extents)),
    )
}

/// Finger `k`'s shape in the episode and its pose in the finger's joint frame: its merged hull
/// with [`PhysicsConfig::finger_hulls`], else its contact box.
pub(super) fn finger_shape(
    physics: &PhysicsConfig,
    hand: &PandaHand,
    k: usize,
) -> (Isometry3<f32>, SharedShape) {
    if physics.finger_hulls {
        (Isometry3::identity(), hand_hulls().fingers[k].clone())
    } else {
        let (finger_from_box, cuboid) = finger_box(hand, k);
        (finger_from_box, SharedShape::new(cuboid))
    }
}

/// Finger `k`'s episode shape ([`finger_shape`]) moved inwards by at least `inset_m` on
/// every side: the box shrunk, or the hull scaled about its centroid.
pub(super) fn finger_shape_inset(
    physics: &PhysicsConfig,
    hand: &PandaHand,
    k: usize,
    inset_m: f32,
) -> (Isometry3<f32>, SharedShape) {
    let (pose, shape) = finger_shape(physics, hand, k);
    if let Some(cuboid) = shape.as_cuboid() {
        let half = (cuboid.half_extents - Vector::splat(inset_m)).max(Vector::splat(1e-4));
        return (pose, SharedShape::cuboid(half.x, half.y, half.z));
    }
    let Some(hull) = shape.as_convex_polyhedron() else {
        return (pose, shape);
    };
    let points = hull.points();
    let centroid = points.iter().copied().sum::<Vector>() / points.len() as f32;
    // Every face moves in by at least the inset when the nearest one does.
    let nearest = hull
        .faces()
        .iter()
        .map(|f| {
            let corner =
                points[hull.vertices_adj_to_face()[f.first_vertex_or_edge as usize] as usize];
            f.normal.dot(corner - centroid)
        })
        .fold(f32::MAX, f32::min);
    let scale = (1.0 - inset_m / nearest.max(1e-6)).clamp(0.05, 1.0);
    // Scaled about the centroid: scaled about the origin (the same faces, no new hull), then
    // moved back towards the centroid.
    match hull.clone().scaled(Vector::splat(scale)) {
        Some(shrunk) => (
            pose * Translation3::from(vector_from_vec(centroid * (1.0 - scale))),
            SharedShape::new(shrunk),
        ),
        None => (pose, shape),
    }
}

/// The open hand's parts as (pose in the hand frame, shape): the housing's hull, then each
/// finger's hull and box.
pub(super) fn open_hand(hand: &PandaHand) -> [(Isometry3<f32>, SharedShape); 5] {
    let hulls = hand_hulls();
    let open = |k| finger_frame(hand, hand.max_width_m, k);
    let boxed = |k| {
        let (finger_from_box, cuboid) = finger_box(hand, k);
        (open(k) * finger_from_box, SharedShape::new(cuboid))
    };
    [
        (palm_from_flange(hand), hulls.palm.clone()),
        (open(0), hulls.fingers[0].clone()),
        (open(1), hulls.fingers[1].clone()),
        boxed(0),
        boxed(1),
    ]
}

/// The vertices of the open hand's parts (hand frame).
pub(super) fn open_hand_vertices(hand: &PandaHand) -> Vec<Point3<f32>> {
    let mut out = Vec::new();
    for (pose, shape) in open_hand(hand) {
        if let Some(hull) = shape.as_convex_polyhedron() {
            out.extend(hull.points().iter().map(|p| pose * point_from_vec(*p)));
        } else if let Some(cuboid) = shape.as_cuboid() {
            let h = cuboid.half_extents;
            out.extend((0..8).map(|i| {
                let sign = |bit: u32| if i & bit == 0 { -1.0 } else { 1.0 };
                pose * Point3::new(sign(1) * h.x, sign(2) * h.y, sign(4) * h.z)
            }));
        }
    }
    out
}
