//! Size and write time of a run's MCAP file (`export::mcap::write_mcap`): the bundled mug
//! sampled to 20,000 points with its mesh, three parts, 200 ranked grasps and a 6 s plan of 121
//! waypoints; the median of 15 writes.
//!
//! `cargo bench -p tagrasp-pipeline --bench mcap`

use nalgebra::{Isometry3, Vector3};
use rand::{Rng as _, SeedableRng as _};
use std::time::Instant;
use tagrasp_pipeline::catalogue::resolve_object;
use tagrasp_pipeline::export::mcap::{McapGrasp, McapScene, McapTask, encode, write_mcap};
use tagrasp_pipeline::input::LoadOptions;
use tagrasp_pipeline::plan::kinematics::Q_HOME;
use tagrasp_pipeline::plan::{Phase, Plan, TransitPlanner, Waypoint};

const RUNS: usize = 15;

fn main() {
    let object = resolve_object(
        "mug",
        None,
        &LoadOptions {
            num_points: 20_000,
            ..LoadOptions::default()
        },
    )
    .expect("the bundled mug loads");
    let (lo, hi) = object.bounds().expect("points");
    let span = hi.z - lo.z;
    let point_label = object
        .points
        .iter()
        .map(|p| ((p.z - lo.z) / span * 3.0).clamp(0.0, 2.0) as u32)
        .collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let grasps = (0..200)
        .map(|i| {
            let c = object.points[rng.random_range(0..object.points.len())];
            McapGrasp {
                archive_index: i,
                object_from_hand: Isometry3::new(
                    c.coords + Vector3::new(0.0, 0.0, 0.05),
                    Vector3::new(
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                    ),
                ),
                width_m: rng.random_range(0.01..0.08),
                score: 1.0 - i as f32 * 0.001,
            }
        })
        .collect();
    let waypoints = (0..=120)
        .map(|k| {
            let mut q = Q_HOME;
            q[0] += 0.005 * k as f64;
            q[3] += 0.004 * k as f64;
            Waypoint {
                t_s: 0.05 * k as f64,
                q,
                phase: Phase::Transit,
                gripper_width_m: 0.06,
            }
        })
        .collect();
    let scene = McapScene {
        object: "mug".into(),
        points: object.points.clone(),
        point_label,
        labels: vec!["body".into(), "rim".into(), "handle".into()],
        mesh: object.mesh.clone(),
        task: Some(McapTask {
            task: "pour".into(),
            grasp_label: "handle".into(),
            task_label: "rim".into(),
        }),
        grasps,
        best: Some(0),
        plan: Some(Plan {
            object_in_base: Isometry3::translation(0.5, 0.0, 0.0),
            object_from_hand: Isometry3::identity(),
            grasp_in_base: Isometry3::translation(0.5, 0.0, 0.1),
            pre_grasp_in_base: Isometry3::translation(0.5, 0.0, 0.2),
            lift_in_base: Isometry3::translation(0.5, 0.0, 0.3),
            opening_width_m: 0.06,
            grasp_width_m: 0.04,
            table_top_z: 0.0,
            transit_planner: TransitPlanner::Straight,
            waypoints,
        }),
    };
    let dir = tempfile::tempdir().expect("a temporary folder");
    let path = dir.path().join("bench.mcap");
    let mut encode_ms = Vec::new();
    let mut write_ms = Vec::new();
    let mut bytes = 0;
    for _ in 0..RUNS {
        let t = Instant::now();
        let (data, _) = encode(&scene).expect("encodes");
        encode_ms.push(t.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(data);
        let t = Instant::now();
        bytes = write_mcap(&path, &scene).expect("writes").bytes;
        write_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let mesh = scene.mesh.as_ref().map_or(0, |m| m.triangles.len());
    println!(
        "mcap: {} points, {mesh} mesh triangles, 200 grasps, 121 waypoints: {bytes} bytes \
         ({:.2} MB); encode median {:.1} ms, write_mcap (encode + atomic write) median {:.1} ms \
         ({RUNS} runs)",
        scene.points.len(),
        bytes as f64 / 1e6,
        median(&mut encode_ms),
        median(&mut write_ms)
    );
}
