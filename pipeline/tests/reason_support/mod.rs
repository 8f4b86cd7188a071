//! Fixtures shared by the reason/score/run tests.

use nalgebra::{Isometry3, Point3, Vector3};
use tagrasp_pipeline::{Archive, Grasp, GripperSpec, Object, Vocabulary};

/// A hammer-like rod: x < 0.15 "handle", the rest "head"; grasps every 5 mm along it.
pub fn hammer() -> (Object, Vocabulary, Archive) {
    let points: Vec<Point3<f32>> = (0..2000)
        .map(|i| {
            let x = i as f32 * 0.0001;
            let a = i as f32 * 2.399;
            Point3::new(x, 0.01 * a.cos(), 0.01 * a.sin())
        })
        .collect();
    let point_label = points.iter().map(|p| u32::from(p.x >= 0.15)).collect();
    let grasps = (0..40)
        .map(|i| {
            let x = i as f32 * 0.005;
            Grasp {
                object_from_hand: Isometry3::translation(x, 0.0, 0.06),
                width_m: 0.02,
                contact: Point3::new(x, 0.0, 0.01),
                force_n: 20.0 + (i % 7) as f32,
                success: i % 5 != 4,
                robustness: 0.9,
                cell: [i, 0, 6],
            }
        })
        .collect();
    let object = Object {
        name: "hammer".into(),
        normals: vec![Vector3::x(); points.len()],
        points,
        ..Default::default()
    };
    let vocabulary = Vocabulary {
        labels: vec!["handle".into(), "head".into()],
        point_label,
    };
    let archive = Archive {
        object: "hammer".into(),
        seed: 3,
        evaluations: 40,
        elapsed_s: 0.1,
        gripper: GripperSpec {
            name: "franka_panda_hand".into(),
            max_width_m: 0.08,
            flange_to_tcp_m: 0.1034,
            max_force_n: 70.0,
        },
        grasps,
    };
    (object, vocabulary, archive)
}
