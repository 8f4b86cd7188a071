//! The operator GUI driven through egui_kittest on a software GPU (lavapipe or llvmpipe; pick
//! one with `WGPU_BACKEND=vulkan` or `=gl`). Snapshots live in `tests/snapshots/`; refresh them
//! with `UPDATE_SNAPSHOTS=1`.

use egui_kittest::kittest::Queryable as _;
use egui_kittest::{Harness, SnapshotOptions};
use std::time::Duration;
use tagrasp::gui::document::ObjectSource;
use tagrasp::gui::edits::VocabEdit;
use tagrasp::gui::{GuiApp, GuiOptions};

const SIZE: egui::Vec2 = egui::Vec2::new(1280.0, 800.0);

fn harness(options: GuiOptions) -> Harness<'static, GuiApp> {
    Harness::builder()
        .with_size(SIZE)
        .wgpu()
        .build_eframe(move |cc| GuiApp::new(cc, options))
}

/// Runs frames and background jobs until both are idle.
fn settle(harness: &mut Harness<'_, GuiApp>) {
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

/// Opens the bundled mug and splits it into two labels by height (upper half: "top"), through
/// the operator's split edit.
fn mug_in_two_parts() -> Harness<'static, GuiApp> {
    let mut h = harness(GuiOptions {
        object: Some("mug".into()),
        ..Default::default()
    });
    settle(&mut h);
    let app = h.state_mut();
    let object = app.document.object.as_ref().expect("mug loaded");
    let (lo, hi) = object.bounds().unwrap();
    let mid = 0.5 * (lo.z + hi.z);
    let upper: Vec<u32> = (0..object.points.len() as u32)
        .filter(|&i| object.points[i as usize].z > mid)
        .collect();
    app.edit(VocabEdit::Split {
        label: "top".into(),
        points: upper,
    });
    app.document.history.clear();
    app.viewport.invalidate();
    h.run_steps(3);
    h
}

fn snapshot_options() -> SnapshotOptions {
    // lavapipe and llvmpipe rasterise points and text with small differences: allow a colour
    // distance per pixel and a small share of differing pixels (0.5 % of 1280 x 800).
    SnapshotOptions::new()
        .threshold(2.0)
        .max_failed_pixels(5_000)
}

#[test]
fn object_coloured_by_segment_snapshot() {
    let mut h = mug_in_two_parts();
    let app = h.state();
    let info = app.render_state.as_ref().unwrap().adapter.get_info();
    println!(
        "adapter: {} ({:?}, {:?})",
        info.name, info.backend, info.device_type
    );
    let v = app.document.vocabulary.as_ref().unwrap();
    assert_eq!(v.labels.len(), 2);
    v.validate(app.document.object.as_ref().unwrap().points.len())
        .unwrap();
    // The legend lists both labels with their counts.
    let counts = v.points_per_label();
    let first = format!("{}  {}", v.labels[0], counts[0]);
    let second = format!("top  {}", counts[1]);
    h.get_by_label(&first);
    h.get_by_label(&second);
    h.snapshot_options("mug_by_segment", &snapshot_options());
}

#[test]
fn viewport_uploads_points_once() {
    let mut h = mug_in_two_parts();
    let rs = h.state().render_state.clone().expect("wgpu render state");
    h.render().unwrap();
    let before = tagrasp::gui::callback::upload_count(&rs).unwrap();
    for _ in 0..3 {
        h.step();
        h.render().unwrap();
    }
    let after = tagrasp::gui::callback::upload_count(&rs).unwrap();
    assert_eq!(
        before, after,
        "frames without a scene change upload nothing"
    );
    // A change of colouring uploads colours only.
    h.state_mut().viewport.style.colour_mode = tagrasp::gui::scene::ColourMode::Normal;
    h.state_mut().viewport.invalidate();
    h.step();
    h.render().unwrap();
    assert!(tagrasp::gui::callback::upload_count(&rs).unwrap() > after);
}

#[test]
fn a_missing_file_is_an_error_in_the_window() {
    let mut h = harness(GuiOptions::default());
    h.state_mut().open_object(ObjectSource::File {
        path: "/nonexistent/thing.stl".into(),
        name: "thing".into(),
    });
    settle(&mut h);
    let app = h.state();
    let last = app.messages.last().expect("an error is shown");
    assert!(last.is_error && last.text.contains("thing.stl"), "{last:?}");
    assert!(app.document.object.is_none());
}

#[test]
fn renaming_a_label_changes_the_legend_and_the_exported_vocabulary() {
    let mut h = mug_in_two_parts();
    let before = h.state().document.vocabulary.clone().unwrap();
    let count = before.points_of("mug").len();
    h.get_all_by_label("Rename")
        .next()
        .expect("a Rename button")
        .click();
    h.run();
    h.get_by_label("Rename to:").focus();
    h.run();
    h.get_by_label("Rename to:").type_text("body");
    h.run();
    h.snapshot_options("label_being_renamed", &snapshot_options());
    h.get_by_label("OK").click();
    h.run();
    let after = h.state().document.vocabulary.clone().unwrap();
    assert_eq!(after.labels, vec!["body", "top"]);
    assert_eq!(
        after.point_label, before.point_label,
        "a rename moves no point"
    );
    h.get_by_label(&format!("body  {count}"));
    assert!(h.query_by_label(&format!("mug  {count}")).is_none());

    let dir = tempfile::tempdir().unwrap();
    h.state().export_segmentation(dir.path()).unwrap();
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("vocabulary.json")).unwrap())
            .unwrap();
    assert_eq!(json["labels"], serde_json::json!(["body", "top"]));
    assert_eq!(json["points_per_label"][0], serde_json::json!(count));
}

#[test]
fn merging_keeps_the_partition_and_undo_restores_exactly() {
    let mut h = mug_in_two_parts();
    let before = h.state().document.vocabulary.clone().unwrap();
    let n = h.state().document.object.as_ref().unwrap().points.len();
    h.get_by_label("select mug").click();
    h.run();
    h.get_by_label("select top").click();
    h.run();
    h.get_by_label("Merge top into mug").click();
    h.run();
    let merged = h.state().document.vocabulary.clone().unwrap();
    merged.validate(n).unwrap();
    assert_eq!(merged.labels, vec!["mug"]);
    assert_eq!(merged.points_per_label(), vec![n]);
    h.get_by_label(&format!("mug  {n}"));

    h.get_by_label("Undo").click();
    h.run();
    assert_eq!(h.state().document.vocabulary.as_ref().unwrap(), &before);
    h.get_by_label("Redo").click();
    h.run();
    assert_eq!(h.state().document.vocabulary.as_ref().unwrap(), &merged);
}

#[test]
fn a_lasso_splits_off_a_new_label() {
    let mut h = mug_in_two_parts();
    let n = h.state().document.object.as_ref().unwrap().points.len();
    h.get_by_label("New label:").focus();
    h.run();
    h.get_by_label("New label:").type_text("spot");
    h.run();
    h.get_by_label("Split off").click();
    h.run();
    // Draw a lasso around the middle of the viewport.
    let centre = h.state().viewport_rect().center();
    let corners = [
        (-40.0, -40.0),
        (40.0, -40.0),
        (40.0, 40.0),
        (-40.0, 40.0),
        (-40.0, -39.0),
    ];
    h.drag_at(centre + egui::vec2(-40.0, -40.0));
    h.run();
    for (dx, dy) in corners {
        h.hover_at(centre + egui::vec2(dx, dy));
        h.step();
    }
    h.drop_at(centre + egui::vec2(-40.0, -39.0));
    h.run();
    let v = h.state().document.vocabulary.clone().unwrap();
    v.validate(n).unwrap();
    assert_eq!(v.labels.last().map(String::as_str), Some("spot"));
    let spot = v.points_of("spot").len();
    assert!(spot > 10 && spot < n / 2, "{spot} points lassoed");
}

#[test]
fn project_round_trip_restores_edits_task_and_gains() {
    let mut h = mug_in_two_parts();
    {
        let app = h.state_mut();
        app.edit(VocabEdit::Rename {
            from: "top".into(),
            to: "upper".into(),
        });
        app.document.gains.k_force = 3.5;
        app.document.task = "pour".into();
    }
    assert!(h.state().document.dirty);
    assert!(h.state().title().ends_with('*'));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("project.tagrasp.json");
    h.state_mut().save_project(&path).unwrap();
    assert!(!h.state().document.dirty);
    let saved = h.state().document.vocabulary.clone().unwrap();

    let mut again = harness(GuiOptions {
        project: Some(path.clone()),
        ..Default::default()
    });
    settle(&mut again);
    let app = again.state();
    assert_eq!(app.document.vocabulary.as_ref(), Some(&saved));
    assert_eq!(app.document.gains.k_force, 3.5);
    assert_eq!(app.document.task, "pour");
    assert!(!app.document.dirty);
    assert!(!app.title().ends_with('*'));
}
