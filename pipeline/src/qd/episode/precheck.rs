//! The parry checks before any simulation: the table, the open hand inside or against the
//! object, the approach, and the fingers' exact sweep, with the hand's shapes of
//! [`super::hulls`].

use super::*;

/// A hand part's pose in the world: `world_from_hand` then the part's pose in the hand frame.
pub(super) fn part_pose(world_from_hand: &Isometry3<f32>, hand_from_part: &Isometry3<f32>) -> Pose {
    pose_from_isometry(&(world_from_hand * hand_from_part))
}

/// The parry checks before any simulation: `None` when the episode must be simulated.
pub fn precheck(
    model: &ObjectModel,
    hand: &PandaHand,
    world_from_object: &Isometry3<f32>,
    world_from_hand: &Isometry3<f32>,
) -> Option<GraspStatus> {
    let object_pose = pose_from_isometry(world_from_object);
    let object_from_hand = world_from_object.inverse() * world_from_hand;
    if model.solid {
        // The TCP lies inside the object in a grasp; the hand's own parts must not.
        let probes = [
            hand.palm_box().center,
            hand.finger_box(hand.max_width_m, 1.0).center,
            hand.finger_box(hand.max_width_m, -1.0).center,
        ];
        if probes.iter().any(|p| {
            model
                .exact_shape
                .contains_local_point(vec_from_point(&(object_from_hand * p)))
        }) {
            return Some(GraspStatus::Inside);
        }
    }
    let shape = model.shape.as_ref();
    // The housing against the object's hull, as in the episode; the fingers against its mesh.
    for (k, (hand_from_part, part)) in open_hand(hand).iter().enumerate() {
        let against = if k == 0 { model.hull.as_ref() } else { shape };
        let hit = query::intersection_test(
            &part_pose(world_from_hand, hand_from_part),
            part.as_ref(),
            &object_pose,
            against,
        )
        .map(|r| r.intersecting)
        .unwrap_or(true);
        if hit {
            return Some(GraspStatus::Collision);
        }
    }
    let region = hand.closing_region(hand.max_width_m);
    let touches = query::intersection_test(
        &pose_from_isometry(&(world_from_hand * Translation3::from(region.center.coords))),
        &Cuboid::new(vec_from_vector(&region.half_extents)),
        &object_pose,
        shape,
    )
    .map(|r| r.intersecting)
    .unwrap_or(true);
    if !touches {
        // The object could still lie wholly inside the closing region.
        let hand_from_object = object_from_hand.inverse();
        let p = hand_from_object * model.points[0];
        let d = p - region.center;
        let h = region.half_extents;
        if !(d.x.abs() <= h.x && d.y.abs() <= h.y && d.z.abs() <= h.z) {
            return Some(GraspStatus::Miss);
        }
    }
    None
}

/// Whether any vertex of the open hand's hulls (`object_from_hand`, nominal object frame) lies
/// below the table: the plane through the object's lowest bounding-box corner along gravity.
pub fn below_table(
    model: &ObjectModel,
    hand: &PandaHand,
    physics: &PhysicsConfig,
    object_from_hand: &Isometry3<f32>,
) -> bool {
    let g = Vector3::from(physics.gravity_m_per_s2);
    let Some(down) = g.try_normalize(1e-9) else {
        return false;
    };
    let (lo, hi) = model.bounds;
    let floor = (0..8)
        .map(|i| {
            let c = Vector3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            );
            c.dot(&down)
        })
        .fold(f32::MIN, f32::max);
    open_hand_vertices(hand)
        .iter()
        .any(|c| (object_from_hand * c).coords.dot(&down) > floor)
}

/// Whether [`PhysicsConfig::table`] rejects the grasp `object_from_hand` (nominal object frame):
/// the open hand at the grasp or at the pre-grasp reaches below the table. A few corner checks,
/// cheap enough for the search to draw another genome instead.
pub fn table_rejects(
    model: &ObjectModel,
    hand: &PandaHand,
    physics: &PhysicsConfig,
    object_from_hand: &Isometry3<f32>,
) -> bool {
    if !physics.table {
        return false;
    }
    below_table(model, hand, physics, object_from_hand)
        || below_table(model, hand, physics, &pre_grasp(physics, object_from_hand))
}

/// The pre-grasp pose: `approach_distance` back along the approach (hand -z) from `grasp`.
pub(super) fn pre_grasp(physics: &PhysicsConfig, grasp: &Isometry3<f32>) -> Isometry3<f32> {
    grasp * Translation3::new(0.0, 0.0, -physics.approach_distance_m)
}

/// Whether the open hand, moved straight along its approach (hand +z) from
/// `approach_distance` back to the grasp pose, touches the object's collision mesh on the way.
pub fn approach_blocked(
    model: &ObjectModel,
    hand: &PandaHand,
    physics: &PhysicsConfig,
    world_from_object: &Isometry3<f32>,
    world_from_hand: &Isometry3<f32>,
) -> bool {
    let object_pose = pose_from_isometry(world_from_object);
    let start = pre_grasp(physics, world_from_hand);
    let direction = world_from_hand.rotation * Vector3::z();
    // Stop short of the grasp pose by the contact margin: the pads start right at the object.
    let travel = (physics.approach_distance_m - SWEEP_MARGIN).max(0.0);
    open_hand(hand).iter().any(|(hand_from_part, part)| {
        let options = query::ShapeCastOptions {
            max_time_of_impact: travel,
            stop_at_penetration: true,
            ..Default::default()
        };
        query::cast_shapes(
            &part_pose(&start, hand_from_part),
            Vector::new(direction.x, direction.y, direction.z),
            part.as_ref(),
            &object_pose,
            Vector::ZERO,
            model.shape.as_ref(),
            options,
        )
        .map(|hit| hit.is_some())
        .unwrap_or(true)
    })
}

/// The exact sweep of the closing fingers: how far (m) each finger (+y, -y) travels from the
/// open hand towards the other side before its episode shape ([`finger_shape`]: its hull by
/// default) first touches the object, `None` where
/// it meets nothing over its whole travel (half the stroke). A finger only moves along the
/// closing axis until it touches the object, so these distances are where the simulated
/// closing would first make contact.
pub fn finger_sweep(
    model: &ObjectModel,
    hand: &PandaHand,
    physics: &PhysicsConfig,
    world_from_object: &Isometry3<f32>,
    world_from_hand: &Isometry3<f32>,
) -> [Option<f32>; 2] {
    let object_pose = pose_from_isometry(world_from_object);
    [0, 1].map(|k| {
        let side = SIDES[k];
        let (finger_from_shape, shape) = finger_shape(physics, hand, k);
        let direction = world_from_hand.rotation * Vector3::y() * (-side);
        let options = query::ShapeCastOptions {
            max_time_of_impact: hand.finger_travel(),
            stop_at_penetration: true,
            ..Default::default()
        };
        query::cast_shapes(
            &part_pose(
                world_from_hand,
                &(finger_frame(hand, hand.max_width_m, k) * finger_from_shape),
            ),
            Vector::new(direction.x, direction.y, direction.z),
            shape.as_ref(),
            &object_pose,
            Vector::ZERO,
            model.shape.as_ref(),
            options,
        )
        .ok()
        .flatten()
        .map(|hit| hit.time_of_impact)
    })
}

/// The pre-checks of an episode, without simulating it: the status it is rejected with (table,
/// inside, open-hand collision, blocked approach, fingers that sweep past the object), or how
/// far the first finger travels before it touches the object (m, exact sweep).
///
/// [`simulate_batch`] runs them itself; a caller that runs them first can fill the worlds'
/// lanes with the episodes that pass.
pub fn first_touch(
    model: &ObjectModel,
    hand: &PandaHand,
    physics: &PhysicsConfig,
    spec: &EpisodeSpec,
) -> Result<f32, GraspStatus> {
    let lab_from_hand = spec.object_from_hand;
    let lab_from_object = &spec.world_from_object;
    if table_rejects(model, hand, physics, &lab_from_hand) {
        return Err(GraspStatus::Table);
    }
    if let Some(status) = precheck(model, hand, lab_from_object, &lab_from_hand) {
        return Err(status);
    }
    if physics.table && approach_blocked(model, hand, physics, lab_from_object, &lab_from_hand) {
        return Err(GraspStatus::Approach);
    }
    // Exact sweep: a grasp whose fingers meet nothing over their travel closes on air. Else
    // the fingers start (moving) where the first of them touches, less a margin: until then
    // nothing touches the free object in zero gravity, so the skipped free travel changes
    // nothing but the time it takes.
    let sweep = finger_sweep(model, hand, physics, lab_from_object, &lab_from_hand);
    sweep
        .iter()
        .flatten()
        .copied()
        .reduce(f32::min)
        .ok_or(GraspStatus::Miss)
}
