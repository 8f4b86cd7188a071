//! Scoring 10,000 grasps against 20,000 points (aim: under 5 ms), against a brute-force baseline
//! (nearest points by a linear scan) measured in the same run.

// criterion_group! generates an undocumented public function.
#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Point3, Vector3};
use rand::{Rng as _, SeedableRng as _};
use std::hint::black_box;
use tagrasp_pipeline::score::{ScoreConfig, score_archive};
use tagrasp_pipeline::{Archive, Grasp, GripperSpec, Object, Vocabulary};

fn scene(points: usize, grasps: usize) -> (Object, Vocabulary, Archive) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    // A capsule-like cloud 0.2 m long: the first 40 % "handle", then "body", then "head".
    let pts: Vec<Point3<f32>> = (0..points)
        .map(|_| {
            let x = rng.random_range(0.0..0.2f32);
            let a = rng.random_range(0.0..std::f32::consts::TAU);
            Point3::new(x, 0.02 * a.cos(), 0.02 * a.sin())
        })
        .collect();
    let point_label = pts
        .iter()
        .map(|p| {
            if p.x < 0.08 {
                0
            } else if p.x < 0.15 {
                1
            } else {
                2
            }
        })
        .collect();
    let grasps = (0..grasps)
        .map(|_| {
            let c = pts[rng.random_range(0..pts.len())];
            Grasp {
                object_from_hand: Isometry3::translation(c.x, c.y, c.z + 0.05),
                width_m: 0.04,
                contact: c + Vector3::new(0.0, 0.0, rng.random_range(-0.002..0.002)),
                force_n: rng.random_range(10.0..70.0),
                success: true,
                robustness: 1.0,
                cell: [0, 0, 0],
            }
        })
        .collect();
    let object = Object {
        name: "bench".into(),
        normals: vec![Vector3::z(); pts.len()],
        points: pts,
        ..Default::default()
    };
    let vocabulary = Vocabulary {
        labels: vec!["handle".into(), "body".into(), "head".into()],
        point_label,
    };
    let archive = Archive {
        object: "bench".into(),
        seed: 0,
        evaluations: 0,
        elapsed_s: 0.0,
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

/// The same score with linear scans instead of kd-trees.
fn brute_force(object: &Object, vocabulary: &Vocabulary, archive: &Archive) -> Vec<f32> {
    let task: Vec<Point3<f32>> = object
        .points
        .iter()
        .zip(&vocabulary.point_label)
        .filter(|&(_, &l)| l == 2)
        .map(|(p, _)| *p)
        .collect();
    let mut scores: Vec<f32> = archive
        .grasps
        .iter()
        .map(|g| {
            let nearest = (0..object.points.len())
                .min_by(|&a, &b| {
                    (object.points[a] - g.contact)
                        .norm_squared()
                        .total_cmp(&(object.points[b] - g.contact).norm_squared())
                })
                .unwrap_or(0);
            let d = task
                .iter()
                .map(|p| (p - g.contact).norm_squared())
                .fold(f32::INFINITY, f32::min)
                .sqrt();
            if vocabulary.point_label[nearest] == 0 {
                10.0 * g.force_n + d
            } else {
                0.0
            }
        })
        .collect();
    scores.sort_by(|a, b| b.total_cmp(a));
    scores
}

fn bench(c: &mut Criterion) {
    let (object, vocabulary, archive) = scene(20_000, 10_000);
    let config = ScoreConfig::default();
    let mut group = c.benchmark_group("score_10k_grasps_20k_points");
    group.bench_function("kd_tree", |b| {
        b.iter(|| {
            score_archive(
                black_box(&object),
                &vocabulary,
                &archive,
                "handle",
                "head",
                &config,
            )
            .unwrap()
        })
    });
    group.bench_function("index_build_20k_points", |b| {
        b.iter(|| tagrasp_pipeline::score::PointIndex::new(black_box(&object.points)))
    });
    let index = tagrasp_pipeline::score::PointIndex::new(&object.points).unwrap();
    group.bench_function("index_10k_queries", |b| {
        b.iter(|| {
            archive
                .grasps
                .iter()
                .map(|g| index.nearest(black_box(&g.contact)).0)
                .sum::<usize>()
        })
    });
    group.sample_size(10);
    let small = Archive {
        grasps: archive.grasps[..1000].to_vec(),
        ..archive.clone()
    };
    group.bench_function("brute_force_1k_grasps", |b| {
        b.iter(|| brute_force(black_box(&object), &vocabulary, &small))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
