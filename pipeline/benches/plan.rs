#![allow(missing_docs)] // criterion_group! generates an undocumented function.
//! Arm planning figures: forward kinematics (the baseline), IK time per pose, planning time per
//! grasp, and the share of 20 sampled grasps per Table I object that can be planned on the
//! default table pose.
//!
//! Run: `cargo bench -p tagrasp-pipeline --bench plan`.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::PathBuf;
use tagrasp_pipeline::Object;
use tagrasp_pipeline::catalogue::Catalogue;
use tagrasp_pipeline::input::LoadOptions;
use tagrasp_pipeline::plan::kinematics as kin;
use tagrasp_pipeline::plan::{self, GraspCandidate, IkConfig, PlanConfig, PlanError, ik};
use tagrasp_pipeline::views::ViewOptions;
use tagrasp_pipeline::{AdapterPreference, GpuRenderer, Pipeline, PipelineConfig};

fn assets() -> PathBuf {
    Catalogue::assets_dir().expect("the bundled assets")
}

/// Parallel-jaw grasps sampled on the surface, a fixed workload for timing the planner: a random
/// surface point, the fingers closing along its normal across the
/// object's local thickness (points within 4 mm of the normal line), the approach a random
/// direction perpendicular to the closing axis, turned to come from above.
fn sample_grasps(object: &Object, count: usize, seed: u64) -> Vec<GraspCandidate> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut grasps = Vec::new();
    for _ in 0..20_000 {
        if grasps.len() == count {
            break;
        }
        let i = rng.random_range(0..object.points.len());
        let (p, n) = (object.points[i], object.normals[i]);
        let (mut t_min, mut t_max) = (0.0f32, 0.0f32);
        for q in &object.points {
            let d = q - p;
            let t = d.dot(&n);
            if (d - n * t).norm() < 0.004 {
                t_min = t_min.min(t);
                t_max = t_max.max(t);
            }
        }
        let width = t_max - t_min;
        if !(0.005..=0.075).contains(&width) {
            continue;
        }
        let centre = p + n * (0.5 * (t_min + t_max));
        let random = Vector3::new(
            rng.random_range(-1.0f32..1.0),
            rng.random_range(-1.0f32..1.0),
            rng.random_range(-1.0f32..1.0),
        );
        let mut z = (random - n * random.dot(&n)).normalize();
        if !z.iter().all(|v| v.is_finite()) {
            continue;
        }
        if z.z > 0.0 {
            z = -z;
        }
        let y = n;
        let x = y.cross(&z);
        let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
        grasps.push(GraspCandidate {
            index: grasps.len(),
            object_from_hand: Isometry3::from_parts(
                Translation3::from(centre.coords),
                UnitQuaternion::from_rotation_matrix(&rotation),
            ),
            width_m: width,
        });
    }
    grasps
}

fn reason(e: &PlanError) -> String {
    match e {
        PlanError::Ik { stage, .. } => format!("ik {stage}"),
        PlanError::Collision { stage, other, .. } => format!("collision {stage} vs {other}"),
        PlanError::CartesianPath { stage, .. } => format!("cartesian {stage}"),
        PlanError::PlannerTimeout { .. } => "planner timeout".into(),
        other => format!("{other}"),
    }
}

/// The share of the top 20 grasps (C(g,T) order, on L_grasp) of each Table I object's bundled
/// archive (`assets/archives/`) that can be planned on the default table pose, for every task
/// of the object, through the offline pipeline (views, geometric segmenter, offline labeler and
/// reasoner, score). Printed once.
fn reachability_table() {
    let catalogue = Catalogue::bundled().expect("catalogue");
    let renderer = GpuRenderer::new(AdapterPreference::Cpu).expect("wgpu renderer");
    let pipeline = Pipeline::offline(PipelineConfig {
        views: ViewOptions::with_size(256),
        control_group: 0,
        ..PipelineConfig::default()
    });
    let cfg = PlanConfig::default();
    println!("\nreachable share of the top 20 grasps per object and task (default table pose):");
    println!("| object | task | L_grasp | on L_grasp | top 20 reachable | ms/grasp | failures |");
    println!("|---|---|---|---|---|---|---|");
    let mut total = (0, 0);
    for entry in &catalogue.entries {
        let name = entry.name.as_str();
        let object = catalogue
            .load_object(name, &LoadOptions::default())
            .expect("bundled object");
        let archive = tagrasp_pipeline::archive::json::read(
            &assets().join("archives").join(format!("{name}.json")),
        )
        .expect("bundled archive");
        let rendered = pipeline.render(&renderer.renderer, &object).expect("views");
        let segmented = pipeline.segment(&object, &rendered).expect("segmentation");
        let scene = plan::build_scene(&object, &cfg).expect("scene");
        for task in &entry.tasks {
            let parts = pipeline
                .reason(&object, &segmented.vocabulary, task)
                .expect("reason");
            let ranking = pipeline
                .score(&object, &segmented.vocabulary, &archive, &parts)
                .expect("score")
                .ranking;
            let top: Vec<usize> = ranking
                .entries
                .iter()
                .filter(|e| e.score > 0.0)
                .take(20)
                .map(|e| e.archive_index)
                .collect();
            let mut reachable = 0;
            let mut reasons: BTreeMap<String, usize> = BTreeMap::new();
            let start = std::time::Instant::now();
            for &i in &top {
                let g = &archive.grasps[i];
                match plan::plan_in_scene(&scene, &g.object_from_hand, g.width_m, &cfg) {
                    Ok(_) => reachable += 1,
                    Err(e) => *reasons.entry(reason(&e)).or_default() += 1,
                }
            }
            let per_grasp_ms = start.elapsed().as_secs_f64() * 1e3 / top.len().max(1) as f64;
            total.0 += reachable;
            total.1 += top.len();
            println!(
                "| {name} | {task} | {} | {} | {reachable}/{} | {per_grasp_ms:.1} | {reasons:?} |",
                parts.grasp_label,
                ranking.num_on_grasp_part(),
                top.len()
            );
        }
    }
    println!("| all | | | | {}/{} | | |", total.0, total.1);
}

fn box_object() -> Object {
    let mut points = Vec::new();
    let mut normals = Vec::new();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..2000 {
        let axis = rng.random_range(0..3);
        let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let mut p = [
            rng.random_range(-0.02f32..0.02),
            rng.random_range(-0.02f32..0.02),
            rng.random_range(0.0f32..0.1),
        ];
        let mut n = [0.0f32; 3];
        p[axis] = if axis == 2 {
            0.05 + side * 0.05
        } else {
            side * 0.02
        };
        n[axis] = side;
        points.push(Point3::from(p));
        normals.push(Vector3::from(n));
    }
    Object {
        name: "box".into(),
        source: None,
        points,
        normals,
        mesh: None,
        mass_kg: None,
    }
}

fn benches(c: &mut Criterion) {
    reachability_table();

    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let configurations: Vec<_> = (0..64)
        .map(|_| ik::random_configuration(&mut rng))
        .collect();
    let targets: Vec<_> = configurations.iter().map(kin::base_from_tcp).collect();
    let mut k = 0;
    c.bench_function("fk/forward (baseline)", |b| {
        b.iter(|| {
            k = (k + 1) % configurations.len();
            black_box(kin::forward(black_box(&configurations[k])))
        })
    });
    let cfg = IkConfig::default();
    c.bench_function("ik/solve_all random reachable pose (25 seeds)", |b| {
        b.iter(|| {
            k = (k + 1) % targets.len();
            black_box(ik::solve_all(black_box(&targets[k]), &kin::Q_HOME, &cfg).ok())
        })
    });
    c.bench_function("ik/descend one seed from home", |b| {
        b.iter(|| {
            k = (k + 1) % targets.len();
            black_box(ik::descend(
                black_box(&targets[k]),
                &kin::Q_HOME,
                &kin::Q_HOME,
                0,
                &cfg,
            ))
        })
    });

    let object = box_object();
    let top_down = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 0.08),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
            Matrix3::from_columns(&[Vector3::y(), Vector3::x(), -Vector3::z()]),
        )),
    );
    let plan_cfg = PlanConfig::default();
    let mut group = c.benchmark_group("plan");
    group.sample_size(20);
    group.bench_function("plan_grasp top-down box (straight transit)", |b| {
        b.iter(|| black_box(plan::plan_grasp(&object, &top_down, 0.04, &plan_cfg).ok()))
    });
    let mug = Catalogue::bundled()
        .expect("catalogue")
        .load_object("mug", &LoadOptions::default())
        .expect("mug");
    let mug_grasps = sample_grasps(&mug, 20, 0);
    group.bench_function("plan_first_reachable mug, 20 sampled grasps", |b| {
        b.iter(|| {
            black_box(
                plan::plan_first_reachable(&mug, &mug_grasps, &plan_cfg)
                    .0
                    .is_some(),
            )
        })
    });
    group.finish();
}

criterion_group!(plan_benches, benches);
criterion_main!(plan_benches);
