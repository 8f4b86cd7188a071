//! Test helpers for the GUI tests: the app in an egui_kittest harness on a software GPU, run
//! until its background jobs are done.
#![allow(dead_code)]

use egui_kittest::Harness;
use std::time::Duration;
use tagrasp::gui::{GuiApp, GuiOptions};

/// The window size of every GUI test (and of its snapshots).
pub const SIZE: egui::Vec2 = egui::Vec2::new(1280.0, 800.0);

/// The app with `options` in a harness of [`SIZE`] on the wgpu renderer.
pub fn harness(options: GuiOptions) -> Harness<'static, GuiApp> {
    Harness::builder()
        .with_size(SIZE)
        .wgpu()
        .build_eframe(move |cc| GuiApp::new(cc, options))
}

/// Runs frames and background jobs until both are idle.
pub fn settle(harness: &mut Harness<'_, GuiApp>) {
    for _ in 0..20 {
        assert!(
            harness.state_mut().wait_for_jobs(Duration::from_secs(120)),
            "jobs did not finish"
        );
        harness.run_steps(3);
        if !harness.state().jobs.busy() {
            break;
        }
    }
}
