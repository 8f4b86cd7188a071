//! The search is deterministic, reports progress and stops when cancelled.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use tagrasp_pipeline::Object;
use tagrasp_pipeline::catalogue::resolve_object;
use tagrasp_pipeline::input::LoadOptions;
use tagrasp_pipeline::qd::{
    GraspStatus, ObjectModel, QdConfig, QdError, QdGenome, QdMethod, QdRun, run_search,
    table_rejects,
};

fn cfg(threads: usize, method: QdMethod) -> QdConfig {
    QdConfig {
        evaluations: 192,
        seed: 5,
        threads: Some(threads),
        method,
        initial_random: 64,
        replays: 2,
        ..QdConfig::default()
    }
}

/// A search run to its budget, without progress reports.
fn search(object: &Object, cfg: &QdConfig) -> QdRun {
    run_search(object, cfg, &|_| {}, &AtomicBool::new(false)).unwrap()
}

#[test]
fn same_seed_same_archive_for_any_thread_count() {
    let object = resolve_object("knife", None, &LoadOptions::default()).unwrap();
    let a = search(&object, &cfg(2, QdMethod::MeScs));
    let b = search(&object, &cfg(1, QdMethod::MeScs));
    assert_eq!(a.archive.grasps, b.archive.grasps);
    assert_eq!(a.stats.by_status, b.stats.by_status);
    assert_eq!(a.stats.evaluations, 192);
    let c = search(
        &object,
        &QdConfig {
            seed: 6,
            ..cfg(2, QdMethod::MeScs)
        },
    );
    assert_ne!(
        a.stats.by_status, c.stats.by_status,
        "a different seed explores differently"
    );
}

#[test]
fn racing_the_shakes_keeps_the_archive_of_full_shakes() {
    // A shake stopped once its grasp slipped as far as its cell's elite could not have
    // replaced that elite (exactly so for one episode:
    // `a_shake_stops_at_its_slip_limit_and_runs_unchanged_below_it`), so the archive is that
    // of the full shakes, for fewer steps. Up to the solver's order: a stopped shake frees its
    // slot for another sooner, and other neighbours can tip a grasp at the edge of holding
    // either way, as between two lane counts. Random draws, in batches of 64, so that both
    // searches draw the same genomes (ME-scs's parents would follow the first grasp that
    // tipped), and the later batches race against the elites of the earlier ones: nearly
    // all cells are the same, and most of them hold the same grasp.
    let object = resolve_object("knife", None, &LoadOptions::default()).unwrap();
    let random = |race| QdConfig {
        evaluations: 512,
        random_batch_size: 64,
        race,
        ..cfg(2, QdMethod::Random)
    };
    let raced = search(&object, &random(true));
    let full = search(&object, &random(false));
    assert!(
        raced.stats.count(GraspStatus::Outclassed) > 0,
        "{:?}",
        raced.stats.by_status
    );
    assert_eq!(full.stats.count(GraspStatus::Outclassed), 0);
    assert!(raced.stats.steps < full.stats.steps);
    let cells = |run: &QdRun| {
        run.archive
            .grasps
            .iter()
            .map(|g| g.cell)
            .collect::<std::collections::BTreeSet<_>>()
    };
    let (raced_cells, full_cells) = (cells(&raced), cells(&full));
    let differing = raced_cells.symmetric_difference(&full_cells).count();
    assert!(
        20 * differing <= full_cells.len(),
        "{differing} of {} cells differ",
        full_cells.len()
    );
    let same_grasp = full
        .archive
        .grasps
        .iter()
        .filter(|f| {
            raced
                .archive
                .grasps
                .iter()
                .any(|r| r.cell == f.cell && r.object_from_hand == f.object_from_hand)
        })
        .count();
    eprintln!(
        "raced {:?}, full {:?}: {differing} of {} cells differ, {same_grasp} hold the same grasp",
        raced.stats.by_status,
        full.stats.by_status,
        full_cells.len()
    );
    assert!(
        4 * same_grasp >= 3 * full.archive.grasps.len(),
        "{same_grasp} of {}",
        full.archive.grasps.len()
    );
}

#[test]
fn the_pose_genome_searches_the_bounding_box() {
    // QD-Grasp-6DoF's plain 6-DoF genome: the TCP anywhere in the object's bounding box and
    // the hand turned any way. ME-scs finds and keeps held grasps with it, the same for any
    // thread count, and they are not the contact genome's.
    let object = resolve_object("mug", None, &LoadOptions::default()).unwrap();
    let model = ObjectModel::new(&object, QdConfig::default().physics.density_kg_per_m3).unwrap();
    let pose = |threads| QdConfig {
        genome: QdGenome::Pose,
        ..cfg(threads, QdMethod::MeScs)
    };
    let run = search(&object, &pose(2));
    assert!(run.stats.successes >= 20, "{:?}", run.stats.by_status);
    assert!(!run.archive.grasps.is_empty());
    let (lo, hi) = model.bounds;
    for g in &run.archive.grasps {
        assert!(g.success);
        let tcp = g.object_from_hand.translation.vector;
        assert!(
            (0..3).all(|k| lo[k] - 1e-5 <= tcp[k] && tcp[k] <= hi[k] + 1e-5),
            "{tcp:?} outside the bounds"
        );
    }
    assert_eq!(run.archive.grasps, search(&object, &pose(1)).archive.grasps);
    let contact = search(&object, &cfg(2, QdMethod::MeScs));
    assert_ne!(run.archive.grasps, contact.archive.grasps);
}

#[test]
fn progress_and_cancel() {
    let object = resolve_object("knife", None, &LoadOptions::default()).unwrap();
    let cancel = AtomicBool::new(false);
    let seen = AtomicU64::new(0);
    // Batches of 64, so that the cancel after the first one leaves most of the budget.
    let config = QdConfig {
        random_batch_size: 64,
        ..cfg(2, QdMethod::Random)
    };
    let run = run_search(
        &object,
        &config,
        &|p| {
            seen.store(p.evaluations, Ordering::Relaxed);
            if p.evaluations >= 64 {
                cancel.store(true, Ordering::Relaxed);
            }
        },
        &cancel,
    )
    .unwrap();
    assert!(run.stats.cancelled);
    assert_eq!(run.archive.evaluations, 64);
    assert_eq!(seen.load(Ordering::Relaxed), 64);
    assert!(
        run.archive
            .grasps
            .iter()
            .all(|g| g.success && (0.0..=1.0).contains(&g.robustness))
    );
}

#[test]
fn on_a_table_poses_from_below_are_drawn_again_not_evaluated() {
    // Scissors lie flat: most random poses come at them from under the table.
    let object = resolve_object("scissors", None, &LoadOptions::default()).unwrap();
    let mut on_table = cfg(2, QdMethod::Random);
    on_table.physics.table = true;
    let a = search(&object, &on_table);
    assert_eq!(a.stats.evaluations, 192);
    let table = a.stats.count(GraspStatus::Table);
    assert!(
        a.stats.table_redrawn > 10 * 192,
        "redrawn {}",
        a.stats.table_redrawn
    );
    assert!(table < 192 / 10, "{:?}", a.stats.by_status);
    // Every evaluated grasp keeps the open hand above the table.
    let model = ObjectModel::new(&object, on_table.physics.density_kg_per_m3).unwrap();
    for g in &a.archive.grasps {
        assert!(!table_rejects(
            &model,
            &on_table.hand,
            &on_table.physics,
            &g.object_from_hand
        ));
    }
    // Deterministic whatever the thread count.
    on_table.threads = Some(1);
    let b = search(&object, &on_table);
    assert_eq!(a.archive.grasps, b.archive.grasps);
    assert_eq!(a.stats.table_redrawn, b.stats.table_redrawn);
    // Without the table nothing is drawn again.
    let free = search(&object, &cfg(2, QdMethod::Random));
    assert_eq!(free.stats.table_redrawn, 0);
}

#[test]
fn bad_settings_are_rejected_before_the_search() {
    let object = resolve_object("knife", None, &LoadOptions::default()).unwrap();
    let base = cfg(1, QdMethod::Random);
    let cases = [
        (
            QdConfig {
                batch_size: 0,
                ..base.clone()
            },
            "batch sizes",
        ),
        (
            QdConfig {
                random_batch_size: 0,
                ..base.clone()
            },
            "batch sizes",
        ),
        (
            QdConfig {
                cell_size_m: 0.0,
                ..base.clone()
            },
            "cell size",
        ),
        (
            QdConfig {
                threads: Some(0),
                ..base.clone()
            },
            "threads",
        ),
    ];
    for (config, expected) in cases {
        let seen = AtomicU64::new(0);
        let result = run_search(
            &object,
            &config,
            &|_| {
                seen.fetch_add(1, Ordering::Relaxed);
            },
            &AtomicBool::new(false),
        );
        match result {
            Err(QdError::BadConfig(message)) => {
                assert!(message.contains(expected), "{message}")
            }
            other => panic!("{expected}: {:?}", other.map(|r| r.stats.evaluations)),
        }
        assert_eq!(seen.load(Ordering::Relaxed), 0, "{expected}: no batch ran");
    }
}
