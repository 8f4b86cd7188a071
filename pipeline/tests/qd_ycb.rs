//! The QD search on bundled YCB objects: enough successful grasps, on every part.
//!
//! The issue asks for at least 200 successes from 20,000 evaluations; these tests ask for 200
//! from 2,000 (ten times the success rate; the power drill from 2,500, eight times), so that
//! they run in the test profile in seconds.
//! With the default raced shakes, only the grasps held to the end count, not those whose shake
//! stopped once they could no longer beat their cell's elite.
//! `QD_EVALS=20000` runs the full budget.

mod qd_common;

use qd_common::{bundled, knife_blade, mug_handle};
use std::sync::atomic::AtomicBool;
use tagrasp_pipeline::qd::{QdConfig, run_search};

fn run(name: &str, evaluations: u64) -> tagrasp_pipeline::qd::QdRun {
    let object = bundled(name);
    let cfg = QdConfig {
        evaluations: std::env::var("QD_EVALS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(evaluations),
        seed: 0,
        ..QdConfig::default()
    };
    let t = std::time::Instant::now();
    let run = run_search(
        &object,
        &cfg,
        &|p| {
            if p.evaluations % 640 == 0 {
                eprintln!("{p:?}");
            }
        },
        &AtomicBool::new(false),
    )
    .unwrap();
    eprintln!(
        "{name}: {} successes, {} cells in {:.1} s ({:.1} s search), {} steps, {:?}",
        run.stats.successes,
        run.archive.grasps.len(),
        t.elapsed().as_secs_f64(),
        run.stats.search_s,
        run.stats.steps,
        run.stats.by_status
    );
    run
}

#[test]
fn mug_grasps_cover_handle_and_body() {
    let run = run("mug", 2_000);
    assert!(run.stats.successes >= 200, "{}", run.stats.successes);
    let on_handle = run
        .archive
        .grasps
        .iter()
        .filter(|g| mug_handle(&g.contact))
        .count();
    let on_body = run.archive.grasps.len() - on_handle;
    eprintln!("mug: handle {on_handle}, body {on_body}");
    assert!(
        on_handle >= 5 && on_body >= 5,
        "handle {on_handle}, body {on_body}"
    );
}

#[test]
fn knife_grasps_cover_handle_and_blade() {
    let run = run("knife", 2_000);
    assert!(run.stats.successes >= 200, "{}", run.stats.successes);
    let on_blade = run
        .archive
        .grasps
        .iter()
        .filter(|g| knife_blade(&g.contact))
        .count();
    let on_handle = run.archive.grasps.len() - on_blade;
    eprintln!("knife: blade {on_blade}, handle {on_handle}");
    assert!(
        on_blade >= 5 && on_handle >= 5,
        "blade {on_blade}, handle {on_handle}"
    );
}

/// The Franka housing and finger hulls rule out more of the drill's grasps than the boxes did
/// (of 3,000 random genomes, 35 of the 127 that held start in collision with them): 191
/// successes from 2,000 evaluations.
#[test]
fn power_drill_has_enough_grasps() {
    let run = run("powerdrill", 2_500);
    assert!(run.stats.successes >= 200, "{}", run.stats.successes);
}
