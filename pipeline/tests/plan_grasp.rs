//! Planning grasps for the Panda: box objects, the YCB mug and knife, collisions with the table and
//! the object, limits of every waypoint, and the `plan.json` round trip.

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng as _;
use rand_chacha::ChaCha8Rng;
use tagrasp_pipeline::Object;
use tagrasp_pipeline::catalogue::Catalogue;
use tagrasp_pipeline::object::TriMesh;
use tagrasp_pipeline::plan::collision::ContactRules;
use tagrasp_pipeline::plan::kinematics::{self as kin, Joints};
use tagrasp_pipeline::plan::{
    self, Body, GraspCandidate, Phase, Plan, PlanConfig, PlanError, Stage, TransitPlanner, ik, rrt,
};

/// A closed box mesh (sides `size`, bottom face at z = 0) with points at the triangle centroids.
fn box_object(size: [f32; 3]) -> Object {
    let [sx, sy, sz] = size.map(|s| s * 0.5);
    let mut vertices = Vec::new();
    for z in [0.0, 2.0 * sz] {
        for (x, y) in [(-sx, -sy), (sx, -sy), (sx, sy), (-sx, sy)] {
            vertices.push(Point3::new(x, y, z));
        }
    }
    let triangles = vec![
        [0, 2, 1],
        [0, 3, 2],
        [4, 5, 6],
        [4, 6, 7],
        [0, 1, 5],
        [0, 5, 4],
        [1, 2, 6],
        [1, 6, 5],
        [2, 3, 7],
        [2, 7, 6],
        [3, 0, 4],
        [3, 4, 7],
    ];
    object_from_mesh(
        "box",
        TriMesh {
            vertices,
            triangles,
        },
    )
}

fn object_from_mesh(name: &str, mesh: TriMesh) -> Object {
    let mut points = Vec::new();
    let mut normals = Vec::new();
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
        points.push(Point3::from((a.coords + b.coords + c.coords) / 3.0));
        normals.push((b - a).cross(&(c - a)).normalize());
    }
    Object {
        name: name.into(),
        source: None,
        points,
        normals,
        mesh: Some(mesh),
        mass_kg: None,
    }
}

fn ycb(file: &str) -> Object {
    let path = Catalogue::assets_dir()
        .expect("the bundled assets")
        .join("ycb")
        .join(file);
    let mesh = tagrasp_pipeline::input::load_object(&path, file, &Default::default())
        .unwrap()
        .mesh
        .expect("an STL is a mesh");
    object_from_mesh(file, mesh)
}

/// The hand's frame with approach `z` and closing axis `y` (both unit) at `tcp`.
fn hand_pose(tcp: [f32; 3], y: Vector3<f32>, z: Vector3<f32>) -> Isometry3<f32> {
    let x = y.cross(&z);
    let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Isometry3::from_parts(
        Translation3::new(tcp[0], tcp[1], tcp[2]),
        UnitQuaternion::from_rotation_matrix(&rotation),
    )
}

fn top_down(tcp: [f32; 3]) -> Isometry3<f32> {
    hand_pose(tcp, Vector3::x(), -Vector3::z())
}

/// Checks every property a plan must have: it starts at home, phases in order, every waypoint
/// within the position limits, every step within the velocity limits, the TCP at the grasp and
/// lift poses, and the whole path collision-free when re-checked at a fine resolution with the
/// rules of each phase.
fn check_plan(object: &Object, plan: &Plan, cfg: &PlanConfig) {
    let first = &plan.waypoints[0];
    // Waypoints are stored to 1e-9 rad (the precision of plan.json).
    assert!(
        first
            .q
            .iter()
            .zip(&cfg.home)
            .all(|(a, b)| (a - b).abs() <= 1e-9)
    );
    assert_eq!(first.t_s, 0.0);
    let order = |p: Phase| match p {
        Phase::Transit => 0,
        Phase::Approach => 1,
        Phase::Grasp => 2,
        Phase::Lift => 3,
    };
    for w in plan.waypoints.windows(2) {
        assert!(w[1].t_s >= w[0].t_s, "times decrease");
        assert!(
            order(w[1].phase) >= order(w[0].phase),
            "phases out of order"
        );
    }
    for w in &plan.waypoints {
        assert!(
            kin::within_limits(&w.q),
            "waypoint outside limits: {:?}",
            w.q
        );
    }
    let ratio = plan.peak_velocity_ratio();
    assert!(
        ratio <= 1.0 + 1e-9 && ratio > 0.05,
        "peak velocity ratio {ratio}"
    );

    let grasp_q = plan.last_of(Phase::Approach).unwrap().q;
    let at_grasp = kin::base_from_tcp(&grasp_q).cast::<f32>();
    let grasp = plan.grasp_in_base;
    assert!((at_grasp.translation.vector - grasp.translation.vector).norm() < 1e-3);
    assert!(at_grasp.rotation.angle_to(&grasp.rotation) < 0.01);
    let lift_q = plan.waypoints.last().unwrap().q;
    let at_lift = kin::base_from_tcp(&lift_q).cast::<f32>();
    assert!((at_lift.translation.vector - plan.lift_in_base.translation.vector).norm() < 1e-3);
    assert!(
        (plan.lift_in_base.translation.z - grasp.translation.z - cfg.lift_height_m).abs() < 1e-5
    );
    let pre = plan.last_of(Phase::Transit).unwrap().q;
    let at_pre = kin::base_from_tcp(&pre).cast::<f32>();
    let back = grasp.inverse() * at_pre;
    assert!((back.translation.vector - Vector3::new(0.0, 0.0, -0.1)).norm() < 1e-3);

    // Re-check at 0.005 rad, twice as fine as the planner.
    let scene = plan::build_scene(object, cfg).unwrap();
    let hand_from_object =
        kin::forward(&grasp_q).base_from_hand.inverse() * plan.object_in_base.cast::<f64>();
    let approach_start = plan.grasp_in_base.translation.vector;
    for w in plan.waypoints.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let rules = match b.phase {
            Phase::Transit => ContactRules::default(),
            Phase::Approach => {
                let tcp = kin::base_from_tcp(&b.q).translation.vector.cast::<f32>();
                let to_go = (tcp - approach_start).norm();
                ContactRules {
                    allow_finger_object: to_go <= cfg.finger_contact_zone_m + 0.006,
                    attached: None,
                }
            }
            Phase::Grasp => ContactRules {
                allow_finger_object: true,
                attached: None,
            },
            Phase::Lift => ContactRules {
                allow_finger_object: true,
                attached: Some(hand_from_object),
            },
        };
        let width = f64::from(a.gripper_width_m.max(b.gripper_width_m));
        let mut hit = None;
        let free = rrt::segment_free(&a.q, &b.q, 0.005, &mut |q: &Joints| {
            hit = scene.first_collision(q, width, &rules);
            hit.is_none()
        });
        assert!(
            free,
            "{:?} segment at t={} collides: {hit:?}",
            b.phase, b.t_s
        );
    }
}

#[test]
fn top_down_grasp_on_a_box() {
    let object = box_object([0.04, 0.04, 0.10]);
    let cfg = PlanConfig::default();
    let grasp = top_down([0.0, 0.0, 0.08]);
    let plan = plan::plan_grasp(&object, &grasp, 0.04, &cfg).unwrap();
    check_plan(&object, &plan, &cfg);
    assert!((plan.opening_width_m - 0.06).abs() < 1e-6);
    // The object stands on the table, centred at the default placement.
    let bottom = plan.object_in_base * Point3::new(0.0, 0.0, 0.0);
    assert!((bottom.coords - Vector3::new(0.5, 0.0, 0.0)).norm() < 1e-6);
    // Same inputs, same plan, byte for byte.
    let again = plan::plan_grasp(&object, &grasp, 0.04, &cfg).unwrap();
    assert_eq!(plan.to_json(), again.to_json());
}

#[test]
fn side_grasp_on_a_box() {
    // A bottle-sized box grasped from its side, horizontally, at 15 cm. (Pointing the hand straight
    // forward, along +x, low and 0.4 m in front of the base is out of the Panda's reach: joint 6
    // would have to pass its upper limit; the IK reports it unreachable.)
    let object = box_object([0.05, 0.05, 0.30]);
    let cfg = PlanConfig::default();
    // Approach along -y of the base (from the robot's left), fingers closing along x.
    let grasp = hand_pose([0.0, 0.0, 0.15], Vector3::x(), -Vector3::y());
    let plan = plan::plan_grasp(&object, &grasp, 0.05, &cfg).unwrap();
    check_plan(&object, &plan, &cfg);
}

#[test]
fn fingers_through_the_object_are_detected() {
    // A 4 cm box with the hand opened to 2 cm: the fingers would cut into the box top long before
    // the grasp, outside the contact zone of the approach.
    let object = box_object([0.04, 0.04, 0.10]);
    let err = plan::plan_grasp(
        &object,
        &top_down([0.0, 0.0, 0.06]),
        0.0,
        &PlanConfig::default(),
    )
    .unwrap_err();
    match err {
        PlanError::Collision {
            stage: Stage::Approach,
            body,
            other: Body::Object,
        } => {
            assert!(body.is_finger(), "{body}")
        }
        other => panic!("expected a finger-object collision in the approach, got {other}"),
    }
}

#[test]
fn unreachable_object_is_reported() {
    let object = box_object([0.04, 0.04, 0.10]);
    let mut cfg = PlanConfig::default();
    cfg.placement.position_xy = [2.0, 0.0];
    cfg.table_half_extents_xy = [2.5, 2.5];
    let err = plan::plan_grasp(&object, &top_down([0.0, 0.0, 0.08]), 0.04, &cfg).unwrap_err();
    assert!(
        matches!(
            err,
            PlanError::Ik {
                stage: Stage::PreGrasp,
                source: plan::IkError::Unreachable { .. }
            }
        ),
        "{err}"
    );
}

#[test]
fn grasp_from_under_the_table_is_rejected_and_the_next_one_planned() {
    let object = box_object([0.04, 0.04, 0.10]);
    let cfg = PlanConfig::default();
    // Approaching upwards: the pre-grasp is 10 cm below the object's bottom, inside the table.
    let from_below = hand_pose([0.0, 0.0, 0.02], Vector3::x(), Vector3::z());
    let candidates = [
        GraspCandidate {
            index: 7,
            object_from_hand: from_below,
            width_m: 0.04,
        },
        GraspCandidate {
            index: 3,
            object_from_hand: top_down([0.0, 0.0, 0.08]),
            width_m: 0.04,
        },
    ];
    let (found, failures) = plan::plan_first_reachable(&object, &candidates, &cfg);
    let (index, plan) = found.unwrap();
    assert_eq!(index, 3);
    check_plan(&object, &plan, &cfg);
    assert_eq!(failures.len(), 1);
    assert_eq!(failures[0].0, 7);
    match &failures[0].1 {
        PlanError::Collision {
            other: Body::Table, ..
        }
        | PlanError::Ik { .. } => {}
        other => panic!("expected a table collision or IK failure, got {other}"),
    }
}

#[test]
fn a_transit_through_the_table_is_detected_and_avoided() {
    // Find (seeded) a home configuration, free of collisions, whose straight joint-space line to
    // the pre-grasp sweeps the arm through the table; the planner must then go around it.
    let object = box_object([0.04, 0.04, 0.10]);
    let grasp = top_down([0.0, 0.0, 0.08]);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let base = PlanConfig::default();
    let scene = plan::build_scene(&object, &base).unwrap();
    let open = ContactRules::default();
    let pre = scene.base_from_object() * grasp.cast::<f64>() * Translation3::new(0.0, 0.0, -0.1);
    let straight_hits_table = |home: &Joints, q_pre: &Joints| {
        let mut hit = None;
        let free = rrt::segment_free(home, q_pre, 0.01, &mut |q: &Joints| {
            hit = scene.first_collision(q, 0.06, &open);
            hit.is_none()
        });
        !free && matches!(hit, Some((_, Body::Table)))
    };
    let mut tried = 0;
    for _ in 0..5000 {
        let home: Joints = ik::random_configuration(&mut rng);
        let tcp = kin::base_from_tcp(&home).translation.vector;
        if tcp.z > 0.3 || scene.first_collision(&home, 0.06, &open).is_some() {
            continue;
        }
        let Ok(q_pre) = ik::solve(&pre, &home, &base.ik) else {
            continue;
        };
        if !straight_hits_table(&home, &q_pre) {
            continue;
        }
        tried += 1;
        let cfg = PlanConfig {
            home,
            ..PlanConfig::default()
        };
        let Ok(plan) = plan::plan_grasp(&object, &grasp, 0.04, &cfg) else {
            continue;
        };
        let q_end = plan.last_of(Phase::Transit).unwrap().q;
        if straight_hits_table(&plan.waypoints[0].q, &q_end) {
            assert_eq!(plan.transit_planner, TransitPlanner::RrtConnect);
            assert!(
                plan.waypoints
                    .iter()
                    .filter(|w| w.phase == Phase::Transit)
                    .count()
                    > 2
            );
            check_plan(&object, &plan, &cfg);
            return;
        }
    }
    panic!("no plan around the table found ({tried} homes with a straight transit through it)");
}

#[test]
fn mug_handle_side_grasp_and_top_down_rim_grasp() {
    let mug = ycb("025_mug.stl");
    let mesh = mug.mesh.as_ref().unwrap();
    let (lo, hi) = mesh.bounds().unwrap();
    // The handle is the part beyond the body's circle at the +x end: take the slab of vertices near
    // the outer handle bar and grasp it across its thickness (y), approaching along -x.
    let x_bar = hi.x - 0.004;
    let bar: Vec<_> = mesh
        .vertices
        .iter()
        .filter(|v| (v.x - x_bar).abs() < 0.003)
        .collect();
    let y_lo = bar.iter().map(|v| v.y).fold(f32::INFINITY, f32::min);
    let y_hi = bar.iter().map(|v| v.y).fold(f32::NEG_INFINITY, f32::max);
    let z_mid = bar.iter().map(|v| v.z).sum::<f32>() / bar.len() as f32;
    let width = y_hi - y_lo;
    assert!(width > 0.005 && width < 0.04, "handle thickness {width}");
    // Approach the bar from outside and above, at 45 degrees.
    let approach = Vector3::new(-1.0, 0.0, -1.0).normalize();
    let grasp = hand_pose([x_bar, (y_lo + y_hi) * 0.5, z_mid], Vector3::y(), approach);
    let mut cfg = PlanConfig::default();
    // Turn the mug so that the handle faces the robot.
    cfg.placement.yaw_rad = std::f32::consts::PI;
    let plan = plan::plan_grasp(&mug, &grasp, width, &cfg).unwrap();
    check_plan(&mug, &plan, &cfg);

    // Top-down on the rim wall at the -x side: close across the wall (x), TCP 1.5 cm below the rim.
    let rim: Vec<_> = mesh
        .vertices
        .iter()
        .filter(|v| {
            v.z > hi.z - 0.01 && (v.y - (lo.y + hi.y) * 0.5).abs() < 0.004 && v.x < lo.x + 0.02
        })
        .collect();
    let x_out = rim.iter().map(|v| v.x).fold(f32::INFINITY, f32::min);
    let x_in = rim.iter().map(|v| v.x).fold(f32::NEG_INFINITY, f32::max);
    let rim_grasp = hand_pose(
        [(x_out + x_in) * 0.5, (lo.y + hi.y) * 0.5, hi.z - 0.015],
        Vector3::x(),
        -Vector3::z(),
    );
    let plan = plan::plan_grasp(
        &mug,
        &rim_grasp,
        (x_in - x_out).max(0.005),
        &PlanConfig::default(),
    );
    let plan = plan.unwrap();
    check_plan(&mug, &plan, &PlanConfig::default());
}

#[test]
fn knife_handle_top_down_grasp() {
    let knife = ycb("032_knife.stl");
    let mesh = knife.mesh.as_ref().unwrap();
    let (lo, hi) = mesh.bounds().unwrap();
    // The handle is the thicker end (+x in this mesh's frame, by its height profile): grasp it from
    // above at 3/4 of its length from the blade, closing across its width.
    let height_at = |x: f32| {
        let slab: Vec<_> = mesh
            .vertices
            .iter()
            .filter(|v| (v.x - x).abs() < 0.003)
            .collect();
        slab.iter().map(|v| v.z).fold(f32::NEG_INFINITY, f32::max)
            - slab.iter().map(|v| v.z).fold(f32::INFINITY, f32::min)
    };
    let x_handle = if height_at(hi.x - 0.03) > height_at(lo.x + 0.03) {
        hi.x - 0.035
    } else {
        lo.x + 0.035
    };
    let slab: Vec<_> = mesh
        .vertices
        .iter()
        .filter(|v| (v.x - x_handle).abs() < 0.003)
        .collect();
    let y_lo = slab.iter().map(|v| v.y).fold(f32::INFINITY, f32::min);
    let y_hi = slab.iter().map(|v| v.y).fold(f32::NEG_INFINITY, f32::max);
    let z_lo = slab.iter().map(|v| v.z).fold(f32::INFINITY, f32::min);
    let z_hi = slab.iter().map(|v| v.z).fold(f32::NEG_INFINITY, f32::max);
    // Fingertips 1 cm below the TCP would hit the table; keep the TCP in the upper part.
    let tcp = [x_handle, (y_lo + y_hi) * 0.5, z_lo + 0.7 * (z_hi - z_lo)];
    let grasp = hand_pose(tcp, Vector3::y(), -Vector3::z());
    let cfg = PlanConfig::default();
    let plan = plan::plan_grasp(&knife, &grasp, y_hi - y_lo, &cfg).unwrap();
    check_plan(&knife, &plan, &cfg);
}

#[test]
fn plan_file_round_trip_and_errors() {
    let object = box_object([0.04, 0.04, 0.10]);
    let plan = plan::plan_grasp(
        &object,
        &top_down([0.0, 0.0, 0.08]),
        0.04,
        &PlanConfig::default(),
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("plan.json");
    plan::write_plan(&path, &plan).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(json["format"], "tagrasp-plan/1");
    assert_eq!(json["joint_names"][0], "panda_joint1");
    assert_eq!(json["joint_names"][6], "panda_joint7");
    assert_eq!(json["waypoints"][0]["phase"], "transit");
    assert_eq!(json["waypoints"][0]["q"].as_array().unwrap().len(), 7);
    assert!(
        json["grasp_in_base"]["orientation"]
            .as_array()
            .unwrap()
            .len()
            == 4
    );
    assert!(json["hand_opening"].as_f64().unwrap() > 0.05);
    let back = plan::read_plan(&path).unwrap();
    assert_eq!(back.waypoints.len(), plan.waypoints.len());
    for (a, b) in back.waypoints.iter().zip(&plan.waypoints) {
        assert_eq!(a.q, b.q);
        assert_eq!(a.t_s, b.t_s);
        assert_eq!(a.phase, b.phase);
    }
    assert_eq!(back.to_json(), text, "a read plan writes the same bytes");
    let leftovers: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(leftovers.len(), 1, "no temporary file left behind");

    // Errors name the file and the problem.
    let missing = dir.path().join("missing.json");
    let e = plan::read_plan(&missing).unwrap_err().to_string();
    assert!(e.contains("missing.json"), "{e}");
    let cases = [
        (text.replace("tagrasp-plan/1", "tagrasp-plan/9"), "format"),
        (text.replace("panda_joint3", "joint_three"), "joint_names"),
        (text.replacen("\"t\": 0.0", "\"t\": 1e9", 1), "time"),
        ("{\"format\": ".to_owned(), "not a plan"),
    ];
    for (i, (bad, needle)) in cases.iter().enumerate() {
        let p = dir.path().join(format!("bad{i}.json"));
        std::fs::write(&p, bad).unwrap();
        let e = plan::read_plan(&p).unwrap_err().to_string();
        assert!(
            e.contains(&format!("bad{i}.json")) && e.contains(needle),
            "{e}"
        );
    }
    let mut out_of_limits = plan.clone();
    out_of_limits.waypoints[1].q[3] = 0.5;
    let e = Plan::from_json(&out_of_limits.to_json()).unwrap_err();
    assert!(e.contains("panda_joint4"), "{e}");
}

#[test]
fn invalid_inputs_are_errors() {
    let object = box_object([0.04, 0.04, 0.10]);
    let cfg = PlanConfig::default();
    let g = top_down([0.0, 0.0, 0.08]);
    assert!(matches!(
        plan::plan_grasp(&object, &g, 0.2, &cfg),
        Err(PlanError::InvalidInput(_))
    ));
    let nan = Isometry3::translation(f32::NAN, 0.0, 0.0);
    assert!(matches!(
        plan::plan_grasp(&object, &nan, 0.04, &cfg),
        Err(PlanError::InvalidInput(_))
    ));
    let empty = Object::default();
    assert!(plan::plan_grasp(&empty, &g, 0.04, &cfg).is_err());
    // The home configuration inside the object: reported as a collision at home.
    let mut inside = cfg.clone();
    inside.placement.position_xy = [0.307, 0.0];
    inside.placement.base_from_object = Some(Isometry3::translation(0.307, 0.0, 0.46));
    let e = plan::plan_grasp(&object, &g, 0.04, &inside).unwrap_err();
    assert!(
        matches!(
            e,
            PlanError::Collision {
                stage: Stage::Home,
                other: Body::Object,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn home_and_ready_poses_are_free_of_self_collision() {
    let object = box_object([0.04, 0.04, 0.10]);
    let scene = plan::build_scene(&object, &PlanConfig::default()).unwrap();
    assert_eq!(
        scene.first_collision(&kin::Q_HOME, 0.08, &ContactRules::default()),
        None
    );
    // The arm folded onto itself (elbow at its limit, wrist bent back) hits itself.
    let folded: Joints = [0.0, 0.0, 0.0, -3.0, 0.0, 0.0, 0.0];
    let hit = scene.first_collision(&folded, 0.08, &ContactRules::default());
    assert!(
        matches!(hit, Some((Body::Link(_) | Body::Hand, _))),
        "{hit:?}"
    );
}
