//! Quality-Diversity grasp search (ME-scs) with grasps evaluated in rapier3d.
//!
//! - [`model`]: the object's collision shape (its own triangle mesh, so thin walls stay thin),
//!   mass from a density, a k-d tree of its surface points;
//! - [`episode`]: one grasp: parry pre-checks, closing of the coupled fingers under the force
//!   limit, lift and shake with gravity; records width, p_g, F;
//! - [`search`]: the `contact_me_scs` genome of QD-Grasp-6DoF, ME-scs and a random baseline,
//!   in deterministic parallel batches, then K noisy replays of every elite for its robustness.

pub(crate) mod contact;
pub(crate) mod convert;
pub mod episode;
pub(crate) mod frame;
pub(crate) mod hull_triangle;
mod map_elites;
pub(crate) mod merged_hull;
pub mod model;
pub mod search;

pub use episode::{
    CLOSING_LANES_PER_LANE, EpisodeSpec, GraspOutcome, GraspStatus, MAX_LANES, PhysicsConfig,
    first_touch, simulate, simulate_batch, simulate_chunks, table_rejects,
};
pub use model::{COLLISION_MESH_ERROR, MassModel, ObjectModel};
pub use search::{
    Genome, NoiseConfig, QdConfig, QdGenome, QdMethod, QdProgress, QdRun, QdStats, decode_genome,
    generate_archive, random_genome, robustness, run_search,
};

use crate::hand::PandaHand;
use nalgebra::Isometry3;

/// Errors of the QD stage.
#[derive(Debug, thiserror::Error)]
pub enum QdError {
    /// The object cannot be simulated.
    #[error("object unusable for grasp simulation: {0}")]
    BadObject(String),
    /// A setting is out of range.
    #[error("invalid QD setting: {0}")]
    BadConfig(String),
}

/// Evaluates one grasp (`object_from_hand`) on the object at rest in its own frame with the
/// given friction: the nominal episode of the search.
pub fn evaluate_grasp(
    model: &ObjectModel,
    hand: &PandaHand,
    physics: &PhysicsConfig,
    object_from_hand: &Isometry3<f32>,
    friction: f32,
) -> GraspOutcome {
    simulate(
        model,
        hand,
        physics,
        object_from_hand,
        &Isometry3::identity(),
        friction,
    )
}

#[cfg(test)]
pub(crate) mod testutil {
    //! Objects for the unit tests.
    use crate::object::{Object, TriMesh};
    use nalgebra::{Point3, Vector3};
    use rand::{Rng as _, SeedableRng as _};

    /// The contact points (within `prediction`) of a set of manifolds as (point on shape 1,
    /// point on shape 2, distance), in a canonical order, for comparing two contact generators.
    pub fn manifold_points(
        manifolds: &[rapier3d::parry::query::ContactManifold<(), ()>],
        prediction: f32,
    ) -> Vec<[f32; 7]> {
        let mut out: Vec<[f32; 7]> = manifolds
            .iter()
            .flat_map(|m| m.points.iter())
            .filter(|p| p.dist <= prediction)
            .map(|p| {
                let (a, b) = (p.local_p1, p.local_p2);
                [a.x, a.y, a.z, b.x, b.y, b.z, p.dist]
            })
            .collect();
        out.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
        out
    }

    /// Hand above the object, approaching along -z (object frame), closing along the object's
    /// x axis if `closing_along_x`, else its y axis.
    pub fn top_down(z_tcp: f32, closing_along_x: bool) -> nalgebra::Isometry3<f32> {
        use nalgebra::{Isometry3, Translation3, UnitQuaternion};
        // Hand +z = object -z.
        let flip = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f32::consts::PI);
        let yaw = if closing_along_x {
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f32::consts::FRAC_PI_2)
        } else {
            UnitQuaternion::identity()
        };
        Isometry3::from_parts(Translation3::new(0.0, 0.0, z_tcp), flip * yaw)
    }

    /// A closed box mesh centred at the origin.
    pub fn box_mesh(hx: f32, hy: f32, hz: f32) -> TriMesh {
        let b = crate::hand::HandBox {
            center: Point3::origin(),
            half_extents: Vector3::new(hx, hy, hz),
        };
        let mut mesh = TriMesh::default();
        mesh.vertices.extend_from_slice(&b.corners());
        for [a, b, c, d] in [
            [0u32, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ] {
            mesh.triangles.push([a, b, c]);
            mesh.triangles.push([a, c, d]);
        }
        mesh
    }

    /// A closed UV sphere.
    pub fn sphere_mesh(radius: f32, rings: u32, segments: u32) -> TriMesh {
        let mut mesh = TriMesh::default();
        mesh.vertices.push(Point3::new(0.0, 0.0, radius));
        for r in 1..rings {
            let th = std::f32::consts::PI * r as f32 / rings as f32;
            for s in 0..segments {
                let ph = std::f32::consts::TAU * s as f32 / segments as f32;
                mesh.vertices.push(Point3::new(
                    radius * th.sin() * ph.cos(),
                    radius * th.sin() * ph.sin(),
                    radius * th.cos(),
                ));
            }
        }
        mesh.vertices.push(Point3::new(0.0, 0.0, -radius));
        let bottom = mesh.vertices.len() as u32 - 1;
        let ring = |r: u32, s: u32| 1 + (r - 1) * segments + (s % segments);
        for s in 0..segments {
            mesh.triangles.push([0, ring(1, s), ring(1, s + 1)]);
            mesh.triangles
                .push([bottom, ring(rings - 1, s + 1), ring(rings - 1, s)]);
        }
        for r in 1..rings - 1 {
            for s in 0..segments {
                let (a, b, c, d) = (
                    ring(r, s),
                    ring(r + 1, s),
                    ring(r + 1, s + 1),
                    ring(r, s + 1),
                );
                mesh.triangles.push([a, b, c]);
                mesh.triangles.push([a, c, d]);
            }
        }
        mesh
    }

    /// An object from a mesh, sampled area-weighted.
    pub fn object_from_mesh(name: &str, mesh: TriMesh, n: usize) -> Object {
        let areas: Vec<f32> = mesh
            .triangles
            .iter()
            .map(|t| mesh.triangle_area(t))
            .collect();
        let total: f32 = areas.iter().sum();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut points = Vec::with_capacity(n);
        let mut normals = Vec::with_capacity(n);
        let mut cdf = Vec::with_capacity(areas.len());
        let mut acc = 0.0;
        for a in &areas {
            acc += a / total;
            cdf.push(acc);
        }
        for _ in 0..n {
            let u: f32 = rng.random();
            let i = cdf.partition_point(|&c| c < u).min(areas.len() - 1);
            let [a, b, c] = mesh.triangles[i].map(|k| mesh.vertices[k as usize]);
            let (mut r1, mut r2): (f32, f32) = (rng.random(), rng.random());
            if r1 + r2 > 1.0 {
                r1 = 1.0 - r1;
                r2 = 1.0 - r2;
            }
            points.push(a + (b - a) * r1 + (c - a) * r2);
            normals.push((b - a).cross(&(c - a)).normalize());
        }
        Object {
            name: name.to_owned(),
            source: None,
            points,
            normals,
            mesh: Some(mesh),
            mass_kg: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::testutil::*;
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    fn model_of(object: &crate::object::Object) -> ObjectModel {
        ObjectModel::new(object, PhysicsConfig::default().density_kg_per_m3).unwrap()
    }

    #[test]
    fn episodes_side_by_side_do_not_touch_each_other() {
        // Sixteen copies of the same box grasp, closing side by side in one world (slot k
        // sharing the collision groups of slot k + 8) and shaking eight at a time, sticky and
        // slippery by turns, and slot k never like slot k + 8: each must end as it does alone
        // (a slot that met another slot's box or took its friction would not).
        let object = object_from_mesh("box", box_mesh(0.02, 0.05, 0.03), 3000);
        let model = model_of(&object);
        let hand = PandaHand::default();
        let physics = PhysicsConfig::default();
        let specs: Vec<EpisodeSpec> = (0..CLOSING_LANES_PER_LANE * MAX_LANES)
            .map(|i| EpisodeSpec {
                object_from_hand: top_down(0.015, true),
                world_from_object: Isometry3::identity(),
                friction: if (i + i / MAX_LANES).is_multiple_of(2) {
                    1.0
                } else {
                    0.01
                },
                slip_limit_m: f32::INFINITY,
            })
            .collect();
        let batched = simulate_batch(&model, &hand, &physics, &specs, MAX_LANES);
        for (spec, out) in specs.iter().zip(&batched) {
            let alone = evaluate_grasp(
                &model,
                &hand,
                &physics,
                &spec.object_from_hand,
                spec.friction,
            );
            assert_eq!(
                out.status, alone.status,
                "friction {}: {out:?}",
                spec.friction
            );
            assert!((out.width_m - 0.04).abs() < 0.002, "width {}", out.width_m);
            if spec.friction > 0.5 {
                assert_eq!(out.status, GraspStatus::Held, "{out:?}");
                assert!(
                    (out.force_n - hand.max_force_n).abs() < 0.1 * hand.max_force_n,
                    "{out:?}"
                );
            } else {
                assert_eq!(out.status, GraspStatus::Dropped, "{out:?}");
            }
        }
        // More episodes than lanes: the slots are refilled, and the order of the outcomes is
        // the order of the specs.
        let twice: Vec<EpisodeSpec> = specs.iter().chain(&specs).copied().collect();
        let refilled = simulate_batch(&model, &hand, &physics, &twice, 3);
        for (spec, out) in twice.iter().zip(&refilled) {
            let expected = if spec.friction > 0.5 {
                GraspStatus::Held
            } else {
                GraspStatus::Dropped
            };
            assert_eq!(out.status, expected, "{out:?}");
        }
        assert!(simulate_batch(&model, &hand, &physics, &[], MAX_LANES).is_empty());
    }

    #[test]
    fn robustness_counts_the_noisy_replays_that_hold() {
        let object = object_from_mesh("box", box_mesh(0.02, 0.05, 0.03), 3000);
        let model = model_of(&object);
        let pose = top_down(0.015, true);
        // 5 mm / 3 degrees of pose noise and friction 0.5-1.0 do not shake a centred grasp of a
        // 40 mm box loose.
        let cfg = QdConfig::default();
        assert_eq!(robustness(&model, &cfg, &pose, 1), 1.0);
        // At friction 0.01 no replay holds the 0.7 kg box.
        let slippery = QdConfig {
            noise: NoiseConfig {
                friction: [0.01, 0.01],
                ..NoiseConfig::default()
            },
            ..QdConfig::default()
        };
        assert_eq!(robustness(&model, &slippery, &pose, 1), 0.0);
        let none = QdConfig {
            replays: 0,
            ..QdConfig::default()
        };
        assert_eq!(robustness(&model, &none, &pose, 1), 0.0);
    }

    /// The 40 mm box is held, the fingers 40 mm apart, pressing within 10 % of the hand's limit.
    fn assert_holds_40mm_at_the_force_limit(out: &GraspOutcome, hand: &PandaHand) {
        assert_eq!(out.status, GraspStatus::Held, "{out:?}");
        assert!((out.width_m - 0.04).abs() < 0.002, "width {}", out.width_m);
        assert!(
            (out.force_n - hand.max_force_n).abs() < 0.1 * hand.max_force_n,
            "force {} vs limit {}",
            out.force_n,
            hand.max_force_n
        );
    }

    #[test]
    fn box_40mm_is_grasped_with_force_near_the_limit() {
        // 40 mm across x, 100 mm along y, 60 mm tall.
        let object = object_from_mesh("box", box_mesh(0.02, 0.05, 0.03), 3000);
        let model = model_of(&object);
        assert_eq!(model.mass_model, MassModel::SolidMesh);
        let hand = PandaHand::default();
        let physics = PhysicsConfig::default();
        // TCP 15 mm below the top face, closing across the 40 mm width (hand +y = object x).
        let pose = top_down(0.015, true);
        let out = evaluate_grasp(&model, &hand, &physics, &pose, 1.0);
        assert_holds_40mm_at_the_force_limit(&out, &hand);
        // p_g between the pads: on the box's mid-plane x = 0, near the TCP height.
        assert!(out.contact.x.abs() < 0.003, "{:?}", out.contact);
        assert!((out.contact.z - 0.015).abs() < 0.012, "{:?}", out.contact);
        // A lower force limit is read back as such.
        let weak = hand.clone().with_max_force(30.0);
        let out = evaluate_grasp(&model, &weak, &physics, &pose, 1.0);
        assert_eq!(out.status, GraspStatus::Held, "{out:?}");
        assert!(
            (out.force_n - 30.0).abs() < 0.1 * 30.0,
            "force {}",
            out.force_n
        );
    }

    #[test]
    fn the_finger_hulls_hold_the_40mm_box_on_their_pads() {
        // As above: with the fingers as the Franka hulls (the default), the pads (the last
        // 18 mm of each finger, where its inner face is the plane of the pad) press the box, and
        // the finger recedes from it towards the joint, so p_g lies on the pads, lower than
        // the boxes' (which reach from the joints to the tips).
        let object = object_from_mesh("box", box_mesh(0.02, 0.05, 0.03), 3000);
        let model = model_of(&object);
        let hand = PandaHand::default();
        let pose = top_down(0.015, true);
        let hulls = PhysicsConfig::default();
        assert!(hulls.finger_hulls);
        let out = evaluate_grasp(&model, &hand, &hulls, &pose, 1.0);
        assert_holds_40mm_at_the_force_limit(&out, &hand);
        // The TCP is 15 mm below the top; the pads reach 8.8 mm either side of it.
        assert!((out.contact.z - 0.015).abs() < 0.0088, "{:?}", out.contact);
        let boxes = PhysicsConfig {
            finger_hulls: false,
            ..PhysicsConfig::default()
        };
        let boxed = evaluate_grasp(&model, &hand, &boxes, &pose, 1.0);
        assert_holds_40mm_at_the_force_limit(&boxed, &hand);
        assert!(out.contact.z < boxed.contact.z - 0.003, "{out:?} {boxed:?}");
    }

    #[test]
    fn off_centre_box_is_held_and_the_closing_stalls_early() {
        // The TCP 10 mm off the 40 mm box's mid-plane: the first finger pushes the box until the
        // other touches; the pair then holds it steady at the force limit, and the closing ends
        // well before its 0.6 s (72 steps) limit. The lift and shake take 115 steps. The box is
        // 24 mm tall and the pads (the 18 mm at the fingertips that stand proud of the finger)
        // are centred on its mid-height, so the push goes through its centre of mass: pushed
        // above or below it, the floating box tips by a few degrees before the second pad meets
        // it, and is held tipped (wider than it is, with p_g off its centre).
        let object = object_from_mesh("box", box_mesh(0.02, 0.05, 0.012), 3000);
        let model = model_of(&object);
        let hand = PandaHand::default();
        let pose = Translation3::new(0.01, 0.0, 0.0) * top_down(0.0, true);
        let out = evaluate_grasp(&model, &hand, &PhysicsConfig::default(), &pose, 1.0);
        assert_eq!(out.status, GraspStatus::Held, "{out:?}");
        assert!((out.width_m - 0.04).abs() < 5e-4, "{out:?}");
        // p_g midway between the pads (the closing axis is the box's x), and on the pads'
        // face within 3 mm of the box's centre: the Franka pad's face is not symmetric (it
        // starts 14 mm nearer the tip on one side), so the mean of its contact points is
        // 2-3 mm off the pad's centre.
        assert!(out.contact.x.abs() < 5e-4, "p_g {:?}", out.contact);
        assert!(out.contact.coords.norm() < 0.003, "p_g {:?}", out.contact);
        assert!(
            (out.force_n - hand.max_force_n).abs() < 0.1 * hand.max_force_n,
            "force {}",
            out.force_n
        );
        assert!(out.slip_m < 0.002, "slip {}", out.slip_m);
        assert!(out.steps < 115 + 40, "{} steps", out.steps);
    }

    #[test]
    fn a_shake_stops_at_its_slip_limit_and_runs_unchanged_below_it() {
        // The off-centre box grasp: pushed before it is pinched, it slips a little in the shake.
        let object = object_from_mesh("box", box_mesh(0.02, 0.05, 0.012), 3000);
        let model = model_of(&object);
        let hand = PandaHand::default();
        let physics = PhysicsConfig::default();
        let spec = |slip_limit| EpisodeSpec {
            object_from_hand: Translation3::new(0.01, 0.0, 0.0) * top_down(-0.004, true),
            world_from_object: Isometry3::identity(),
            friction: 1.0,
            slip_limit_m: slip_limit,
        };
        let run = |slip_limit| simulate_batch(&model, &hand, &physics, &[spec(slip_limit)], 1);
        let full = run(f32::INFINITY).remove(0);
        assert_eq!(full.status, GraspStatus::Held, "{full:?}");
        assert!(full.slip_m > 1e-6, "{full:?}");
        // Above the slip it reaches, the limit changes nothing, bit for bit.
        assert_eq!(run(1.01 * full.slip_m), vec![full.clone()]);
        // Below it, the shake stops as soon as the slip reaches the limit: fewer steps, and
        // the slip then read is the first at or past the limit.
        let stopped = run(0.5 * full.slip_m).remove(0);
        assert_eq!(stopped.status, GraspStatus::Outclassed, "{stopped:?}");
        assert!(stopped.steps < full.steps, "{stopped:?} against {full:?}");
        assert!(
            (0.5 * full.slip_m..=full.slip_m).contains(&stopped.slip_m),
            "{stopped:?}"
        );
        assert!(!stopped.success() && stopped.touched());
        assert_eq!(
            (stopped.width_m, stopped.contact),
            (full.width_m, full.contact),
            "the closing is the same"
        );
    }

    #[test]
    fn thin_plate_is_held_across_its_faces() {
        // A 1.5 mm wall, 100 mm long and 60 mm tall (a mug wall, a blade), closed across x.
        let object = object_from_mesh("plate", box_mesh(0.00075, 0.05, 0.03), 3000);
        let model = model_of(&object);
        let hand = PandaHand::default();
        let out = evaluate_grasp(
            &model,
            &hand,
            &PhysicsConfig::default(),
            &top_down(0.015, true),
            1.0,
        );
        assert_eq!(out.status, GraspStatus::Held, "{out:?}");
        assert!(
            (out.width_m - 0.0015).abs() < 0.0005,
            "width {}",
            out.width_m
        );
    }

    #[test]
    fn table_rejects_grasps_from_below() {
        let object = object_from_mesh("box", box_mesh(0.02, 0.05, 0.03), 3000);
        let model = model_of(&object);
        let hand = PandaHand::default();
        let on_table = PhysicsConfig {
            table: true,
            ..PhysicsConfig::default()
        };
        // From above: unchanged by the table.
        let out = evaluate_grasp(&model, &hand, &on_table, &top_down(0.015, true), 1.0);
        assert_eq!(out.status, GraspStatus::Held, "{out:?}");
        // From below (approach +z): the hand would be under the table.
        let from_below = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, -0.015),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f32::consts::FRAC_PI_2),
        );
        let out = evaluate_grasp(&model, &hand, &on_table, &from_below, 1.0);
        assert_eq!(out.status, GraspStatus::Table);
        assert_eq!(out.steps, 0);
    }

    #[test]
    fn approach_through_the_object_is_blocked() {
        let object = object_from_mesh("box", box_mesh(0.02, 0.05, 0.03), 3000);
        let model = model_of(&object);
        let hand = PandaHand::default();
        let physics = PhysicsConfig::default();
        let world = Isometry3::identity();
        // The hand 0.2 m to the side of the box, pointing away from it (+x): clear of the box,
        // but its pre-grasp pose 0.1 m back puts the palm in the box. Pointing towards the box
        // (-x), the way in is free.
        let away = UnitQuaternion::rotation_between(&Vector3::z(), &Vector3::x()).unwrap();
        let towards = UnitQuaternion::rotation_between(&Vector3::z(), &-Vector3::x()).unwrap();
        let at = |rotation| Isometry3::from_parts(Translation3::new(0.2, 0.0, 0.0), rotation);
        assert_eq!(
            episode::precheck(&model, &hand, &world, &at(away)),
            Some(GraspStatus::Miss)
        );
        assert!(episode::approach_blocked(
            &model,
            &hand,
            &physics,
            &world,
            &at(away)
        ));
        assert!(!episode::approach_blocked(
            &model,
            &hand,
            &physics,
            &world,
            &at(towards)
        ));
    }

    #[test]
    fn box_too_wide_collides_before_simulation() {
        // Closing across the 100 mm side: the open fingers (80 mm) intersect the box.
        let object = object_from_mesh("box", box_mesh(0.02, 0.05, 0.03), 3000);
        let model = model_of(&object);
        let out = evaluate_grasp(
            &model,
            &PandaHand::default(),
            &PhysicsConfig::default(),
            &top_down(0.015, false),
            1.0,
        );
        assert_eq!(out.status, GraspStatus::Collision);
        assert_eq!(out.steps, 0);
    }

    #[test]
    fn the_housing_reaches_66_mm_from_the_flange_between_the_fingers() {
        // A 20 mm cube between the open fingers, closed across x: the Franka housing's hull
        // reaches 66 mm from the flange (hand z = -0.0374 m) in a 34 mm strip along the closing
        // axis, 7.6 mm beyond the finger joints where a 58.4 mm box stopped. The cube's face
        // towards the palm at hand z = -0.040 m is in it; at -0.036 m it clears it and is held.
        let object = object_from_mesh("cube", box_mesh(0.01, 0.01, 0.01), 3000);
        let model = model_of(&object);
        let hand = PandaHand::default();
        let physics = PhysicsConfig::default();
        // Hand +z is the object's -z: the cube's top (object z = 0.01) is at hand z
        // `z_tcp - 0.01`.
        let deep = evaluate_grasp(&model, &hand, &physics, &top_down(-0.03, true), 1.0);
        assert_eq!(deep.status, GraspStatus::Collision, "{deep:?}");
        let clear = evaluate_grasp(&model, &hand, &physics, &top_down(-0.026, true), 1.0);
        assert_eq!(clear.status, GraspStatus::Held, "{clear:?}");
    }

    #[test]
    fn sphere_120mm_is_never_graspable() {
        let object = object_from_mesh("ball", sphere_mesh(0.06, 24, 48), 4000);
        let model = model_of(&object);
        let hand = PandaHand::default();
        let physics = PhysicsConfig::default();
        let mut simulated = 0;
        for k in 0..40 {
            let a = k as f32 * 0.7;
            let dir = Vector3::new(
                a.cos() * (k as f32 * 0.3).sin(),
                a.sin(),
                (k as f32 * 0.5).cos(),
            )
            .normalize();
            for depth in [-0.01f32, 0.0, 0.01, 0.03] {
                // Approach along -dir towards the centre, TCP at radius 0.06 - depth.
                let rot = UnitQuaternion::rotation_between(&Vector3::z(), &(-dir))
                    .unwrap_or_else(UnitQuaternion::identity);
                let spin = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), k as f32);
                let pose =
                    Isometry3::from_parts(Translation3::from(dir * (0.06 - depth)), rot * spin);
                let out = evaluate_grasp(&model, &hand, &physics, &pose, 1.0);
                assert!(!out.success(), "held at {pose:?}: {out:?}");
                simulated += usize::from(out.steps > 0);
            }
        }
        // Not all of them were rejected up front: the fingertips reach the cap and slide off.
        assert!(simulated > 0);
    }

    #[test]
    fn pose_inside_the_object_is_rejected_before_simulation() {
        let object = object_from_mesh("big box", box_mesh(0.2, 0.2, 0.2), 3000);
        let model = model_of(&object);
        assert!(model.solid);
        let out = evaluate_grasp(
            &model,
            &PandaHand::default(),
            &PhysicsConfig::default(),
            &Isometry3::identity(),
            1.0,
        );
        assert_eq!(out.status, GraspStatus::Inside);
        assert_eq!(out.steps, 0);
    }

    #[test]
    fn friction_decides_a_grasp() {
        // A heavy-ish 40 mm box held across its width from the side: gravity pulls along the
        // pads, only friction holds it.
        let object = object_from_mesh("box", box_mesh(0.02, 0.03, 0.05), 3000);
        let physics = PhysicsConfig {
            density_kg_per_m3: 2500.0,
            ..PhysicsConfig::default()
        };
        let model = ObjectModel::new(&object, physics.density_kg_per_m3).unwrap();
        let hand = PandaHand::default();
        let pose = top_down(0.035, true);
        let held = evaluate_grasp(&model, &hand, &physics, &pose, 1.0);
        assert_eq!(held.status, GraspStatus::Held, "{held:?}");
        let slippery = evaluate_grasp(&model, &hand, &physics, &pose, 0.05);
        assert_eq!(slippery.status, GraspStatus::Dropped, "{slippery:?}");
    }

    #[test]
    fn the_pose_genome_puts_the_tcp_in_the_bounds_and_turns_the_hand_uniformly() {
        use rand::SeedableRng as _;
        let object = object_from_mesh("box", box_mesh(0.02, 0.05, 0.03), 3000);
        let model = model_of(&object);
        let cfg = QdConfig {
            genome: QdGenome::Pose,
            ..QdConfig::default()
        };
        let (lo, hi) = model.bounds;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let n = 4000;
        let (mut mean_z, mut mean_zz) = (Vector3::zeros(), 0.0);
        for _ in 0..n {
            let g = random_genome(&mut rng);
            let pose = decode_genome(&model, &cfg, &g);
            let tcp = pose.translation.vector;
            for k in 0..3 {
                assert!(
                    lo[k] <= tcp[k] && tcp[k] <= hi[k],
                    "{tcp:?} outside the bounds"
                );
            }
            let z = pose.rotation * Vector3::z();
            mean_z += z / n as f32;
            mean_zz += z.z * z.z / n as f32;
            // A small mutation of any orientation gene is a small turn (a hair away from the
            // genes' bounds, where the map's square roots stretch).
            let h = g.map(|v| v.clamp(-0.99, 0.98));
            for k in 3..6 {
                let mut stepped = h;
                stepped[k] += 0.01;
                let turn = decode_genome(&model, &cfg, &h)
                    .rotation
                    .angle_to(&decode_genome(&model, &cfg, &stepped).rotation);
                assert!(
                    turn < 0.1,
                    "a step of 0.01 in gene {k} turned the hand by {turn} rad"
                );
            }
        }
        // Uniform rotations: the approach axis has no mean direction, and its z component's
        // mean square is 1/3 (uniform Euler angles would give 1/4).
        assert!(mean_z.norm() < 0.05, "mean approach {mean_z:?}");
        assert!((mean_zz - 1.0 / 3.0).abs() < 0.02, "mean z^2 {mean_zz}");
        // The contact genome reads the same genes differently: its TCP lies in the material.
        let g = [0.3, -0.2, 0.5, 0.1, 0.0, 0.0, 0.0];
        let contact = decode_genome(&model, &QdConfig::default(), &g);
        assert_ne!(contact, decode_genome(&model, &cfg, &g));
        assert_eq!("pose".parse::<QdGenome>(), Ok(QdGenome::Pose));
        assert_eq!("contact".parse::<QdGenome>(), Ok(QdGenome::Contact));
        let err = "euler".parse::<QdGenome>().unwrap_err();
        assert!(err.contains("\"euler\""), "{err}");
    }
}
