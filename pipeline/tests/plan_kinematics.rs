//! Panda forward kinematics against documented poses and an independent (URDF-style) chain, the
//! Jacobian against finite differences, and IK round trips.

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng as _;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
use tagrasp_pipeline::plan::ik::{self, IkConfig, IkError};
use tagrasp_pipeline::plan::kinematics::{self as kin, Joints};

/// The Panda chain as Franka's URDF writes it (joint origins xyz/rpy, rotation about z), an
/// independent formulation of the same arm.
fn urdf_flange(q: &Joints) -> Isometry3<f64> {
    let origins: [([f64; 3], f64); 7] = [
        ([0.0, 0.0, 0.333], 0.0),
        ([0.0, 0.0, 0.0], -FRAC_PI_2),
        ([0.0, -0.316, 0.0], FRAC_PI_2),
        ([0.0825, 0.0, 0.0], FRAC_PI_2),
        ([-0.0825, 0.384, 0.0], -FRAC_PI_2),
        ([0.0, 0.0, 0.0], FRAC_PI_2),
        ([0.088, 0.0, 0.0], FRAC_PI_2),
    ];
    let mut pose = Isometry3::identity();
    for (([x, y, z], roll), qi) in origins.iter().zip(q) {
        pose =
            pose * Isometry3::from_parts(
                Translation3::new(*x, *y, *z),
                UnitQuaternion::from_euler_angles(*roll, 0.0, 0.0),
            ) * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), *qi);
    }
    pose * Translation3::new(0.0, 0.0, 0.107)
}

fn rotation_error(a: &UnitQuaternion<f64>, b: &Matrix3<f64>) -> f64 {
    (a.to_rotation_matrix().matrix() - b).abs().max()
}

#[test]
fn zero_configuration_flange_pose() {
    // At q = 0 the arm stands upright: x = a4 + a5 + a7 = 0.088, z = 0.333 + 0.316 + 0.384 - 0.107
    // (the flange points down), flange rotation diag(1, -1, -1).
    let flange = kin::base_from_flange(&[0.0; 7]);
    let p = flange.translation.vector;
    assert!((p - Vector3::new(0.088, 0.0, 0.926)).norm() < 1e-3, "{p}");
    let expected = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    assert!(rotation_error(&flange.rotation, &expected) < 1e-6);
}

#[test]
fn ready_pose_flange_and_tcp() {
    // Franka's documented ready pose: flange at about [0.307, 0, 0.590] pointing down; the hand
    // TCP (0.1034 m further) at [0.307, 0, 0.487] with rotation diag(1, -1, -1).
    let frames = kin::forward(&kin::Q_HOME);
    let flange = frames.base_from_flange.translation.vector;
    assert!(
        (flange - Vector3::new(0.3069, 0.0, 0.5903)).norm() < 1e-3,
        "{flange}"
    );
    let down = frames.base_from_flange.rotation * Vector3::z();
    assert!((down - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-6);
    let tcp = frames.base_from_tcp;
    assert!((tcp.translation.vector - Vector3::new(0.3069, 0.0, 0.4869)).norm() < 1e-3);
    let expected = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    assert!(rotation_error(&tcp.rotation, &expected) < 1e-6);
}

#[test]
fn dh_chain_matches_urdf_chain() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..100 {
        let q = ik::random_configuration(&mut rng);
        let a = kin::base_from_flange(&q);
        let b = urdf_flange(&q);
        assert!((a.translation.vector - b.translation.vector).norm() < 1e-9);
        assert!(a.rotation.angle_to(&b.rotation) < 1e-9);
    }
}

#[test]
fn jacobian_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let h = 1e-6;
    for _ in 0..20 {
        let q = ik::random_configuration(&mut rng);
        let j = kin::jacobian(&q);
        let p0 = kin::base_from_tcp(&q);
        for joint in 0..7 {
            let mut qh = q;
            qh[joint] += h;
            let p1 = kin::base_from_tcp(&qh);
            let v = (p1.translation.vector - p0.translation.vector) / h;
            let w = (p1.rotation * p0.rotation.inverse()).scaled_axis() / h;
            for k in 0..3 {
                assert!((j[(k, joint)] - v[k]).abs() < 1e-4, "linear {k} {joint}");
                assert!(
                    (j[(k + 3, joint)] - w[k]).abs() < 1e-4,
                    "angular {k} {joint}"
                );
            }
        }
    }
}

#[test]
fn ik_round_trips_on_random_reachable_poses() {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let cfg = IkConfig::default();
    for trial in 0..50 {
        let q_true = ik::random_configuration(&mut rng);
        let target = kin::base_from_tcp(&q_true);
        // Start from the home pose, as a planner would.
        let q =
            ik::solve(&target, &kin::Q_HOME, &cfg).unwrap_or_else(|e| panic!("trial {trial}: {e}"));
        assert!(kin::within_limits(&q), "trial {trial}: {q:?}");
        let e = ik::tcp_error(&target, &q);
        assert!(
            e.position_m < 1e-3 && e.orientation_rad < 0.01,
            "trial {trial}: {e:?}"
        );
    }
}

#[test]
fn ik_prefers_the_current_configuration() {
    let q_now: Joints = [0.3, -0.2, 0.1, -2.0, 0.2, 1.9, 0.5];
    let target = kin::base_from_tcp(&q_now);
    let q = ik::solve(&target, &q_now, &IkConfig::default()).unwrap();
    assert!(ik::joint_distance2(&q, &q_now) < 1e-4, "{q:?}");
}

#[test]
fn unreachable_pose_is_reported() {
    let target = Isometry3::from_parts(
        Translation3::new(2.0, 0.0, 0.3),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
    );
    match ik::solve(&target, &kin::Q_HOME, &IkConfig::default()) {
        Err(IkError::Unreachable {
            best_position_error_m,
            ..
        }) => assert!(best_position_error_m > 0.5, "{best_position_error_m}"),
        other => panic!("expected Unreachable, got {other:?}"),
    }
    let nan = Isometry3::translation(f64::NAN, 0.0, 0.0);
    assert_eq!(
        ik::solve(&nan, &kin::Q_HOME, &IkConfig::default()),
        Err(IkError::NonFinite)
    );
}

#[test]
fn limits_and_home() {
    assert!(kin::within_limits(&kin::Q_HOME));
    assert!(
        !kin::within_limits(&[0.0; 7]),
        "q4 = 0 is above its upper limit"
    );
    let clamped = kin::clamp_to_limits(&[10.0; 7]);
    assert_eq!(clamped, kin::Q_MAX);
    assert_eq!(kin::link_poses(&kin::Q_HOME).len(), 9);
    assert!((kin::Q_HOME[6] - FRAC_PI_4).abs() < 1e-12);
}
