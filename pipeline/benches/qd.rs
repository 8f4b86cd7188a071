//! QD search throughput on bundled YCB objects: evaluations/s per core, successes per 1000
//! evaluations, cells filled, wall time of a budget on all cores; ME-scs against random sampling
//! with the same budget, each with its shakes raced (the default, `QdConfig::race`: successes are
//! the grasps held to the end) and with full shakes, and random sampling on QD-Grasp-6DoF's plain
//! 6-DoF pose genome (`QdGenome::Pose`) with full shakes, on all cores and on one thread (the rate
//! of one core, without the wait at the end of a batch for the other cores' last chunks). Budget
//! from `QD_BENCH_EVALS` (default 20,000),
//! objects from `QD_BENCH_OBJECTS` (default mug,knife,powerdrill,hammer; `none` skips the report).
//! Criterion then times a fixed set of 100 random-genome evaluations of the mug and the knife
//! (single thread) against the collision mesh at the default 1 mm and at 0.5 mm, one at a time, and
//! at 1 mm eight side by side in one world as the search runs them, and one at a time with parry's
//! default finger-mesh triangles (every triangle in a finger's grown bounds examined).
//! `QD_BENCH_BASELINE=1` adds report rows with uniform steps (`uniform_120hz_steps`: 1/120 s x 16
//! substeps for the shake too), the baseline of
//! the step settings' ratios in BENCHMARKS.md; criterion always times those steps eight side by
//! side.
//!
//! `evals/s/core` divides by the search's wall time times the threads; `evals/cpu-s` by the CPU
//! time the process was given over the search (`cpu-time`'s process clock), which leaves out the
//! time a busy host takes from this virtual machine (top's `st`): the rate of the cores as
//! they ran.
//!
//! The `x anchor` column compares with the pybullet re-implementation of QD-Grasp-6DoF's
//! evaluation (its per-outcome times, as BENCHMARKS.md quotes them) on the run's own outcomes: its time per outcome (0.5 ms for a pose
//! rejected for overlap, 3.9 ms for a closing that misses, 60-100 ms for a grasp that touches
//! and is shaken) summed over this run's status counts, divided by this run's search time times
//! its threads (idle time included); raced rows have none, since a stopped shake is not a
//! whole evaluation. Its blended 220 evaluations/s came from its own random poses of the
//! mug, which touch about as rarely as the pose genome's.

#![allow(missing_docs)] // `criterion_group!` generates an undocumented function.

use cpu_time::ProcessTime;
use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng as _;
use std::cell::Cell;
use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;
use tagrasp_pipeline::catalogue::resolve_object;
use tagrasp_pipeline::input::LoadOptions;
use tagrasp_pipeline::qd::{
    COLLISION_MESH_ERROR, EpisodeSpec, Genome, GraspStatus, MAX_LANES, ObjectModel, PhysicsConfig,
    QdConfig, QdGenome, QdMethod, QdProgress, decode_genome, evaluate_grasp, random_genome,
    run_search, simulate_batch,
};

/// Uniform steps, the baseline of the step settings: 1/120 s with 16 substeps, for the closing
/// and the shake alike.
fn uniform_120hz_steps() -> PhysicsConfig {
    PhysicsConfig {
        substeps: 16,
        shake_dt_s: 1.0 / 120.0,
        shake_substeps: 16,
        ..PhysicsConfig::default()
    }
}

/// The anchor's time per evaluation (ms) of an outcome of ours: shaken (its touching grasp,
/// 60-100 ms: the range's ends), closed without a grasp (its miss), or rejected before
/// simulation (its overlap test). Exhaustive, so that a new outcome must be placed here.
fn anchor_ms(status: GraspStatus) -> [f64; 2] {
    match status {
        GraspStatus::Held
        | GraspStatus::Dropped
        | GraspStatus::Unsettled
        | GraspStatus::Anomaly
        // Only in raced rows, which report no anchor.
        | GraspStatus::Outclassed => [60.0, 100.0],
        GraspStatus::Miss | GraspStatus::NoContact => [3.9; 2],
        GraspStatus::Collision
        | GraspStatus::Inside
        | GraspStatus::Table
        | GraspStatus::Approach => [0.5; 2],
    }
}

/// How many times faster than the anchor the run was on its own outcomes (`by_status`), at
/// both ends of the anchor's range for a touching grasp.
fn times_anchor(by_status: &BTreeMap<GraspStatus, u64>, core_s: f64) -> [f64; 2] {
    let anchor_s = |end: usize| {
        by_status
            .iter()
            .map(|(&status, &n)| n as f64 * anchor_ms(status)[end] / 1e3)
            .sum::<f64>()
    };
    [anchor_s(0) / core_s, anchor_s(1) / core_s]
}

fn report() {
    let evals: u64 = std::env::var("QD_BENCH_EVALS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20_000);
    let objects = std::env::var("QD_BENCH_OBJECTS")
        .unwrap_or_else(|_| "mug,knife,powerdrill,hammer".to_owned());
    let baseline = std::env::var("QD_BENCH_BASELINE").is_ok_and(|v| v == "1");
    let threads = rayon::current_num_threads();
    println!(
        "| object | solver | method | evals | wall s | evals/s/core | evals/cpu-s | successes/1000 | x anchor | cells | status counts |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let mut solvers = vec![("default", PhysicsConfig::default())];
    if baseline {
        solvers.push(("uniform 120 Hz steps", uniform_120hz_steps()));
    }
    for name in objects.split(',').filter(|n| *n != "none") {
        let object = resolve_object(name, None, &LoadOptions::default()).expect("bundled object");
        // ME-scs and random sampling on the contact genome, raced and with full shakes, on all
        // cores; then random sampling on the plain 6-DoF pose genome with full shakes, the kind
        // of poses the anchor's blended rate was measured over, on all cores and on one.
        let runs = solvers.iter().flat_map(|s| {
            [QdMethod::MeScs, QdMethod::Random]
                .into_iter()
                .flat_map(move |m| {
                    [true, false].map(|race| (s, m, QdGenome::Contact, race, threads))
                })
                .chain([threads, 1].map(|t| (s, QdMethod::Random, QdGenome::Pose, false, t)))
        });
        for ((solver, physics), method, genome, race, threads) in runs {
            let cfg = QdConfig {
                evaluations: evals,
                method,
                genome,
                physics: physics.clone(),
                race,
                threads: Some(threads),
                ..QdConfig::default()
            };
            let t = std::time::Instant::now();
            let cpu = ProcessTime::now();
            // The process's CPU time at the search's last report, just before the replays.
            let search_cpu = Cell::new(None);
            let progress = |p: &QdProgress| {
                if p.phase == "search" {
                    search_cpu.set(Some(cpu.elapsed()));
                }
            };
            let run =
                run_search(&object, &cfg, &progress, &AtomicBool::new(false)).expect("search");
            let wall = t.elapsed().as_secs_f64();
            let search_cpu_s = search_cpu.get().expect("a search report").as_secs_f64();
            // A raced shake is not a whole evaluation, which the anchor's times are of.
            let anchor = if race {
                "-".to_owned()
            } else {
                let [low, high] =
                    times_anchor(&run.stats.by_status, run.stats.search_s * threads as f64);
                format!("{low:.1}-{high:.1}")
            };
            println!(
                "| {name} | {solver} | {method:?}{}{}{} | {evals} | {wall:.1} | {:.0} | {:.0} | {:.1} | {anchor} | {} | {:?} |",
                if genome == QdGenome::Pose {
                    ", pose genome"
                } else {
                    ""
                },
                if race { ", raced" } else { "" },
                if threads == 1 { ", 1 thread" } else { "" },
                evals as f64 / run.stats.search_s / threads as f64,
                evals as f64 / search_cpu_s,
                run.stats.successes as f64 * 1000.0 / evals as f64,
                run.archive.grasps.len(),
                run.stats.by_status
            );
        }
    }
}

fn bench(c: &mut Criterion) {
    report();
    let cfg = QdConfig::default();
    let mut group = c.benchmark_group("qd");
    group.sample_size(10);
    for name in ["mug", "knife"] {
        let object = resolve_object(name, None, &LoadOptions::default()).expect("bundled object");
        // The same 100 random genomes against the collision mesh at the default accuracy and
        // at the previous 0.5 mm (the baseline of the ratio in BENCHMARKS.md).
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let genomes: Vec<Genome> = (0..100).map(|_| random_genome(&mut rng)).collect();
        for (label, error) in [("mesh_0.5mm", 0.0005), ("mesh_1mm", COLLISION_MESH_ERROR)] {
            let model =
                ObjectModel::with_collision_error(&object, cfg.physics.density_kg_per_m3, error)
                    .expect("model");
            let poses: Vec<_> = genomes
                .iter()
                .map(|g| decode_genome(&model, &cfg, g))
                .collect();
            group.bench_function(
                format!("{name}_100_random_evaluations_1_thread_{label}"),
                |b| {
                    b.iter(|| {
                        poses
                            .iter()
                            .filter(|p| {
                                evaluate_grasp(&model, &cfg.hand, &cfg.physics, p, cfg.friction)
                                    .success()
                            })
                            .count()
                    })
                },
            );
        }
        // The same genomes at 1 mm, eight episodes side by side in one world (as the search
        // runs them) against the one-at-a-time baseline above, and parry's default narrow phase
        // (one at a time, every triangle in parry's grown bounds of a finger examined).
        let model = ObjectModel::new(&object, cfg.physics.density_kg_per_m3).expect("model");
        let parry_triangles = PhysicsConfig {
            tight_finger_triangles: false,
            ..cfg.physics.clone()
        };
        let poses: Vec<_> = genomes
            .iter()
            .map(|g| decode_genome(&model, &cfg, g))
            .collect();
        group.bench_function(
            format!("{name}_100_random_evaluations_1_thread_mesh_1mm_parry_triangles"),
            |b| {
                b.iter(|| {
                    poses
                        .iter()
                        .filter(|p| {
                            evaluate_grasp(&model, &cfg.hand, &parry_triangles, p, cfg.friction)
                                .success()
                        })
                        .count()
                })
            },
        );
        let specs: Vec<EpisodeSpec> = genomes
            .iter()
            .map(|g| EpisodeSpec::nominal(decode_genome(&model, &cfg, g), cfg.friction))
            .collect();
        for (label, physics) in [
            ("", cfg.physics.clone()),
            ("_uniform_120hz_steps", uniform_120hz_steps()),
        ] {
            group.bench_function(
                format!("{name}_100_random_evaluations_1_thread_mesh_1mm_{MAX_LANES}_lanes{label}"),
                |b| {
                    b.iter(|| {
                        simulate_batch(&model, &cfg.hand, &physics, &specs, MAX_LANES)
                            .iter()
                            .filter(|o| o.success())
                            .count()
                    })
                },
            );
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
