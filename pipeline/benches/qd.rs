//! QD search throughput on bundled YCB objects: evaluations/s per core, successes per 1000
//! evaluations, cells filled, wall time of a budget on all cores; ME-scs against random
//! sampling with the same budget. Budget from `QD_BENCH_EVALS` (default 20,000), objects from
//! `QD_BENCH_OBJECTS` (default mug,knife,powerdrill,hammer). Criterion then times a fixed set
//! of 200 random-genome evaluations on the mug (single thread) for a median.

#![allow(missing_docs)] // `criterion_group!` generates an undocumented function.

use criterion::{Criterion, criterion_group, criterion_main};
use rand::{Rng as _, SeedableRng as _};
use std::sync::atomic::AtomicBool;
use tagrasp_pipeline::catalogue::resolve_object;
use tagrasp_pipeline::input::LoadOptions;
use tagrasp_pipeline::qd::{
    Genome, ObjectModel, QdConfig, QdMethod, decode_genome, evaluate_grasp, run_search,
};

fn report() {
    let evals: u64 = std::env::var("QD_BENCH_EVALS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20_000);
    let objects = std::env::var("QD_BENCH_OBJECTS")
        .unwrap_or_else(|_| "mug,knife,powerdrill,hammer".to_owned());
    let threads = rayon::current_num_threads();
    println!(
        "| object | method | evals | wall s | evals/s/core | successes/1000 | cells | status counts |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for name in objects.split(',') {
        let object = resolve_object(name, None, &LoadOptions::default()).expect("bundled object");
        for method in [QdMethod::MeScs, QdMethod::Random] {
            let cfg = QdConfig {
                evaluations: evals,
                method,
                ..QdConfig::default()
            };
            let t = std::time::Instant::now();
            let run = run_search(&object, &cfg, &|_| {}, &AtomicBool::new(false)).expect("search");
            let wall = t.elapsed().as_secs_f64();
            println!(
                "| {name} | {method:?} | {evals} | {wall:.1} | {:.0} | {:.1} | {} | {:?} |",
                evals as f64 / run.stats.search_s / threads as f64,
                run.stats.successes as f64 * 1000.0 / evals as f64,
                run.archive.grasps.len(),
                run.stats.by_status
            );
        }
    }
}

fn bench(c: &mut Criterion) {
    report();
    let object = resolve_object("mug", None, &LoadOptions::default()).expect("mug");
    let cfg = QdConfig::default();
    let model = ObjectModel::new(&object, cfg.physics.density).expect("model");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let poses: Vec<_> = (0..200)
        .map(|_| {
            let g: Genome = std::array::from_fn(|_| rng.random_range(-1.0f32..=1.0));
            decode_genome(&model, &cfg, &g)
        })
        .collect();
    let mut group = c.benchmark_group("qd");
    group.sample_size(10);
    group.bench_function("mug_200_random_evaluations_1_thread", |b| {
        b.iter(|| {
            poses
                .iter()
                .filter(|p| {
                    evaluate_grasp(&model, &cfg.hand, &cfg.physics, p, cfg.friction).success()
                })
                .count()
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
