//! The operator GUI driven through egui_kittest on a software GPU (lavapipe or llvmpipe; pick
//! one with `WGPU_BACKEND=vulkan` or `=gl`). Snapshots live in `tests/snapshots/`; refresh them
//! with `UPDATE_SNAPSHOTS=1`.

use egui_kittest::kittest::Queryable as _;
use egui_kittest::{Harness, SnapshotOptions};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::f32::consts::PI;
use std::time::Duration;
use tagrasp::gui::document::ObjectSource;
use tagrasp::gui::edits::VocabEdit;
use tagrasp::gui::{GuiApp, GuiOptions};
use tagrasp_pipeline::hand::PandaHand;
use tagrasp_pipeline::{Archive, Grasp};

mod gui_support;

use gui_support::{harness, settle};

/// Opens the bundled mug; it is segmented by the pipeline's default segmenter and labeler.
fn mug_segmented() -> Harness<'static, GuiApp> {
    let mut h = harness(GuiOptions {
        object: Some("mug".into()),
        ..Default::default()
    });
    settle(&mut h);
    let v = h
        .state()
        .document
        .vocabulary
        .clone()
        .expect("the mug is segmented");
    assert!(v.labels.len() >= 2, "the mug in one part: {:?}", v.labels);
    h.run_steps(3);
    h
}

/// The segmented mug's labels.
fn labels(h: &Harness<'_, GuiApp>) -> Vec<String> {
    h.state()
        .document
        .vocabulary
        .as_ref()
        .unwrap()
        .labels
        .clone()
}

/// One hand-made successful grasp per label: the contact on the label's first point, the hand
/// approaching along the inward normal, force 20 + 5 i N for label i.
fn grasp_on_every_label(app: &GuiApp) -> Archive {
    let object = app.document.object.as_ref().unwrap();
    let v = app.document.vocabulary.as_ref().unwrap();
    let grasps = v
        .labels
        .iter()
        .enumerate()
        .map(|(i, label)| {
            let p = v.points_of(label)[0];
            let contact = object.points[p];
            let normal = object.normals[p];
            let rotation = UnitQuaternion::rotation_between(&Vector3::z(), &(-normal))
                .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI));
            let tcp = contact + normal * 0.01;
            Grasp {
                object_from_hand: Isometry3::from_parts(Translation3::from(tcp.coords), rotation),
                width_m: 0.03,
                contact,
                force_n: 20.0 + 5.0 * i as f32,
                success: true,
                robustness: 1.0,
                cell: [i as i32, 0, 0],
            }
        })
        .collect();
    Archive {
        object: object.name.clone(),
        seed: 3,
        evaluations: v.labels.len() as u64,
        elapsed_s: 0.0,
        gripper: PandaHand::default().spec(),
        grasps,
    }
}

/// Types `task` into the Task panel, applies it and waits for the reasoner.
fn type_and_apply_task(h: &mut Harness<'static, GuiApp>, task: &str) {
    h.state_mut().panels.task_text.clear();
    h.run();
    h.get_by_label("Task:").focus();
    h.run();
    h.get_by_label("Task:").type_text(task);
    h.run();
    h.get_by_label("Apply task").click();
    h.run_steps(2);
    settle(h);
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
    let mut h = mug_segmented();
    let app = h.state();
    let info = app.render_state.as_ref().unwrap().adapter.get_info();
    println!(
        "adapter: {} ({:?}, {:?})",
        info.name, info.backend, info.device_type
    );
    let v = app.document.vocabulary.as_ref().unwrap();
    v.validate(app.document.object.as_ref().unwrap().points.len())
        .unwrap();
    // The legend lists every label with its count.
    let counts = v.points_per_label();
    let entries: Vec<String> = v
        .labels
        .iter()
        .zip(&counts)
        .map(|(l, c)| format!("{l}  {c}"))
        .collect();
    for entry in &entries {
        h.get_by_label(entry);
    }
    h.snapshot_options("mug_by_segment", &snapshot_options());
}

#[test]
fn viewport_uploads_points_once() {
    let mut h = mug_segmented();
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
    let missing = std::env::temp_dir()
        .join("tagrasp-no-such-folder")
        .join("thing.stl");
    h.state_mut().open_object(ObjectSource::File {
        path: missing,
        name: "thing".into(),
        unit: Default::default(),
    });
    settle(&mut h);
    let app = h.state();
    let last = app.messages.last().expect("an error is shown");
    assert!(last.is_error && last.text.contains("thing.stl"), "{last:?}");
    assert!(app.document.object.is_none());
}

/// A binary STL of an axis-aligned cube `size` across (in the file's units), from the origin.
fn cube_stl(size: f32) -> Vec<u8> {
    let corner =
        |i: usize| [i & 1, (i >> 1) & 1, (i >> 2) & 1].map(|b| if b == 1 { size } else { 0.0 });
    // Two triangles per face, counter-clockwise seen from outside.
    let faces = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let mut bytes = vec![0u8; 80];
    bytes.extend_from_slice(&12u32.to_le_bytes());
    for [a, b, c, d] in faces {
        for t in [[a, b, c], [a, c, d]] {
            bytes.extend_from_slice(&[0u8; 12]);
            for v in t {
                for x in corner(v) {
                    bytes.extend_from_slice(&x.to_le_bytes());
                }
            }
            bytes.extend_from_slice(&[0u8; 2]);
        }
    }
    bytes
}

#[test]
fn a_millimetre_file_opens_at_its_size_with_its_unit() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("block_mm.stl");
    std::fs::write(&path, cube_stl(40.0)).unwrap();
    let mut h = harness(GuiOptions::default());
    // Typed path, metres: 69 m across is refused, naming the file and the option.
    h.state_mut().panels.open_path = path.display().to_string();
    h.state_mut().panels.open_name = "block".into();
    h.run();
    h.get_by_label("Open").click();
    settle(&mut h);
    let last = h
        .state()
        .messages
        .last()
        .expect("an error is shown")
        .clone();
    assert!(
        last.is_error && last.text.contains("block_mm.stl") && last.text.contains("--units mm"),
        "{last:?}"
    );
    assert!(h.state().document.object.is_none());
    // The same file in millimetres: a 40 mm block.
    h.state_mut().panels.open_unit = tagrasp_pipeline::input::LengthUnit::Millimetre;
    h.run();
    h.get_by_label("Open").click();
    settle(&mut h);
    let app = h.state();
    let object = app.document.object.as_ref().expect("the block is open");
    assert_eq!(object.name, "block");
    let expected = 0.04 * 3f32.sqrt();
    assert!(
        (object.diagonal() - expected).abs() < 1e-4,
        "{}",
        object.diagonal()
    );
}

#[test]
fn renaming_a_label_changes_the_legend_and_the_exported_vocabulary() {
    let mut h = mug_segmented();
    let before = h.state().document.vocabulary.clone().unwrap();
    let first = before.labels[0].clone();
    let count = before.points_of(&first).len();
    h.get_all_by_label("Rename")
        .next()
        .expect("a Rename button")
        .click();
    h.run();
    h.get_by_label("Rename to:").focus();
    h.run();
    h.get_by_label("Rename to:").type_text("renamed");
    h.run();
    h.snapshot_options("label_being_renamed", &snapshot_options());
    h.get_by_label("OK").click();
    h.run();
    let after = h.state().document.vocabulary.clone().unwrap();
    let mut expected = before.labels.clone();
    expected[0] = "renamed".into();
    assert_eq!(after.labels, expected);
    assert_eq!(
        after.point_label, before.point_label,
        "a rename moves no point"
    );
    h.get_by_label(&format!("renamed  {count}"));
    assert!(h.query_by_label(&format!("{first}  {count}")).is_none());

    // The pipeline's exporter writes the renamed vocabulary and a segmentation.ply that reads
    // back with the same labels per point.
    let dir = tempfile::tempdir().unwrap();
    h.state().export_segmentation(dir.path()).unwrap();
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("vocabulary.json")).unwrap())
            .unwrap();
    assert_eq!(json["labels"], serde_json::json!(expected));
    assert_eq!(json["points_per_label"][0], serde_json::json!(count));
    let cloud = tagrasp_pipeline::export::segmentation::SegmentationCloud::read(
        &dir.path().join("segmentation.ply"),
    )
    .unwrap();
    let labels: Vec<u32> = cloud.labels.iter().map(|&l| l as u32).collect();
    assert_eq!(labels, after.point_label);
}

#[test]
fn merging_keeps_the_partition_and_undo_restores_exactly() {
    let mut h = mug_segmented();
    let before = h.state().document.vocabulary.clone().unwrap();
    let (keep, absorb) = (before.labels[0].clone(), before.labels[1].clone());
    let n = h.state().document.object.as_ref().unwrap().points.len();
    h.get_by_label(&format!("select {keep}")).click();
    h.run();
    h.get_by_label(&format!("select {absorb}")).click();
    h.run();
    h.get_by_label(&format!("Merge {absorb} into {keep}"))
        .click();
    h.run();
    let merged = h.state().document.vocabulary.clone().unwrap();
    merged.validate(n).unwrap();
    assert_eq!(merged.labels.len(), before.labels.len() - 1);
    assert!(merged.index_of(&absorb).is_none());
    assert_eq!(
        merged.points_of(&keep).len(),
        before.points_of(&keep).len() + before.points_of(&absorb).len()
    );

    h.get_by_label("Undo").click();
    h.run();
    assert_eq!(h.state().document.vocabulary.as_ref().unwrap(), &before);
    h.get_by_label("Redo").click();
    h.run();
    assert_eq!(h.state().document.vocabulary.as_ref().unwrap(), &merged);
}

#[test]
fn a_lasso_splits_off_a_new_label() {
    let mut h = mug_segmented();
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
fn project_round_trip_restores_edits_task_gains_and_archive() {
    let mut h = mug_segmented();
    let last = labels(&h).last().unwrap().clone();
    let dir = tempfile::tempdir().unwrap();
    let archive_path = dir.path().join("archive.json");
    {
        let app = h.state_mut();
        app.edit(VocabEdit::Rename {
            from: last,
            to: "upper".into(),
        });
        app.document.gains.k_force = 3.5;
        app.document.task = "pour".into();
        app.document.archive = Some(grasp_on_every_label(app));
        app.save_archive(&archive_path).unwrap();
    }
    assert!(h.state().document.dirty);
    assert!(h.state().title().ends_with('*'));
    let path = dir.path().join("project.tagrasp.json");
    h.state_mut().save_project(&path).unwrap();
    assert!(!h.state().document.dirty);
    let saved = h.state().document.vocabulary.clone().unwrap();
    let archive = h.state().document.archive.clone().unwrap();

    let mut again = harness(GuiOptions {
        project: Some(path.clone()),
        ..Default::default()
    });
    settle(&mut again);
    let app = again.state();
    assert_eq!(app.document.vocabulary.as_ref(), Some(&saved));
    assert_eq!(app.document.gains.k_force, 3.5);
    assert_eq!(app.document.task, "pour");
    // archive.json keeps every number to f32 precision (quaternions renormalised on reading).
    let loaded = app
        .document
        .archive
        .as_ref()
        .expect("the project's archive is loaded");
    assert_eq!(loaded.grasps.len(), archive.grasps.len());
    for (a, b) in loaded.grasps.iter().zip(&archive.grasps) {
        assert_eq!(
            (a.contact, a.force_n, a.cell),
            (b.contact, b.force_n, b.cell)
        );
        assert!(
            a.object_from_hand
                .rotation
                .angle_to(&b.object_from_hand.rotation)
                < 1e-5
        );
        assert!(
            (a.object_from_hand.translation.vector - b.object_from_hand.translation.vector).norm()
                < 1e-6
        );
    }
    assert_eq!(app.document.archive_path.as_ref(), Some(&archive_path));
    assert!(!app.document.dirty);
    assert!(!app.title().ends_with('*'));
}

#[test]
fn a_broken_archive_file_is_an_error_naming_it() {
    let mut h = mug_segmented();
    let before = h.state().document.archive_path.clone();
    assert!(before.is_some(), "the mug opens with its bundled archive");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("archive.json");
    std::fs::write(&path, "{\"format\": \"tagrasp-archive/1\", \"grasps\": 3}").unwrap();
    h.state_mut().open_archive(&path);
    let app = h.state();
    let last = app.messages.last().expect("an error is shown");
    assert!(
        last.is_error && last.text.contains("archive.json"),
        "{last:?}"
    );
    // The archive open before stays.
    assert_eq!(app.document.archive_path, before);
}

/// The grasp of `archive` whose contact lies on `label` (one per label by construction).
fn grasp_on(app: &GuiApp, label: &str) -> usize {
    let v = app.document.vocabulary.as_ref().unwrap();
    let p = v.points_of(label)[0];
    let object = app.document.object.as_ref().unwrap();
    app.document
        .archive
        .as_ref()
        .unwrap()
        .grasps
        .iter()
        .position(|g| g.contact == object.points[p])
        .unwrap()
}

#[test]
fn applying_a_task_reruns_the_reasoner_and_changes_the_ranking() {
    let mut h = mug_segmented();
    let archive = grasp_on_every_label(h.state());
    h.state_mut().document.archive = Some(archive);
    // The mug opened ranked for its first task; without task parts nothing is ranked.
    h.state_mut().document.task_parts = None;
    h.state_mut().rerank();
    assert!(
        h.state().document.ranking.is_empty(),
        "no task parts: nothing ranked"
    );
    // Two Table I tasks of the mug whose offline answers grasp different parts.
    let v = h.state().document.vocabulary.clone().unwrap();
    let reasoner = tagrasp_pipeline::reason::ReasonerSpec::Offline
        .build()
        .expect("the offline reasoner needs nothing");
    let tasks = h.state().document.catalogue_tasks.clone();
    let answers: Vec<(String, String)> = tasks
        .iter()
        .map(|t| {
            let parts = reasoner
                .reason_with_sizes("mug", t, &v.labels, &v.points_per_label())
                .unwrap();
            (t.clone(), parts.grasp_label)
        })
        .collect();
    let (first_task, first_grasp) = answers[0].clone();
    let (second_task, second_grasp) = answers
        .iter()
        .find(|(_, g)| *g != first_grasp)
        .cloned()
        .unwrap_or_else(|| panic!("every task grasps the same part: {answers:?}"));

    for (task, grasp_label) in [(&first_task, &first_grasp), (&second_task, &second_grasp)] {
        type_and_apply_task(&mut h, task);
        let app = h.state();
        let parts = app
            .document
            .task_parts
            .as_ref()
            .expect("the reasoner answered");
        assert_eq!(parts.reasoner, "offline");
        assert_eq!(&parts.task, task);
        assert_eq!(&parts.grasp_label, grasp_label);
        let ranking = &app.document.ranking;
        assert_eq!(ranking.len(), v.labels.len());
        // Only the grasp on L_grasp scores; it is g*.
        assert_eq!(ranking[0].archive_index, grasp_on(app, grasp_label));
        assert_eq!(&ranking[0].grasped_label, grasp_label);
        assert!(ranking[0].score > 0.0);
        assert!(ranking[1..].iter().all(|r| r.score == 0.0));
        h.get_by_label("g*");
    }

    // The gains are live: a larger K_force raises g*'s score by the force term.
    let before = h.state().document.ranking[0].clone();
    h.state_mut().document.gains.k_force += 1.0;
    h.state_mut().rerank();
    let after = &h.state().document.ranking[0];
    assert_eq!(after.archive_index, before.archive_index);
    assert!((after.score - before.score - before.force_n).abs() < 1e-3);

    // Export: task.json and grasps.json read back through the pipeline's run files.
    let dir = tempfile::tempdir().unwrap();
    h.state().export_ranking(dir.path()).unwrap();
    let task =
        tagrasp_pipeline::export::run::TaskFile::read(&dir.path().join("task.json")).unwrap();
    assert_eq!(task.task, second_task);
    assert_eq!(task.grasp_label, second_grasp);
    let ranking =
        tagrasp_pipeline::export::run::RankingFile::read(&dir.path().join("grasps.json")).unwrap();
    assert_eq!(ranking.best, Some(after.archive_index));
    assert_eq!(ranking.ranking.len(), v.labels.len());
}

#[test]
fn grasps_ranked_with_g_star_highlighted_snapshot() {
    let mut h = mug_segmented();
    let archive = grasp_on_every_label(h.state());
    h.state_mut().document.archive = Some(archive);
    let task = h.state().document.catalogue_tasks[0].clone();
    type_and_apply_task(&mut h, &task);
    assert!(h.state().document.ranking[0].score > 0.0);
    // Fit frames the object with g*'s hand.
    h.get_by_label("Fit").click();
    h.run_steps(3);
    h.snapshot_options("mug_grasps_ranked", &snapshot_options());
}

#[test]
fn qd_runs_on_a_job_thread_and_its_archive_arrives() {
    let mut h = mug_segmented();
    h.state_mut().panels.qd_budget = 200;
    h.state_mut().panels.qd_seed = 1;
    h.get_by_label("Generate").click();
    h.run_steps(2);
    assert!(
        h.state().jobs.running().any(|j| j.name.starts_with("QD")),
        "QD runs in the background"
    );
    settle(&mut h);
    let app = h.state();
    let archive = app.document.archive.as_ref().expect("QD made an archive");
    assert_eq!(archive.evaluations, 200);
    assert_eq!(archive.object, "mug");
    let progress = app.panels.qd_progress.expect("progress was reported");
    assert_eq!(progress.budget, 200);
    assert!(progress.evaluations > 0 && progress.evaluations <= 200);
    let last = app.messages.last().expect("a notice");
    assert!(!last.is_error && last.text.starts_with("QD:"), "{last:?}");
}

#[test]
fn plan_a_top_grasp_and_play_it() {
    let mut h = mug_segmented();
    // A top-down grasp of the rim's highest point (hand +z pointing down).
    let mut archive = grasp_on_every_label(h.state());
    {
        let object = h.state().document.object.as_ref().unwrap();
        let top = object
            .points
            .iter()
            .copied()
            .max_by(|a, b| a.z.total_cmp(&b.z))
            .unwrap();
        let grasp = &mut archive.grasps[0];
        grasp.contact = top;
        grasp.object_from_hand = Isometry3::from_parts(
            Translation3::new(top.x, top.y, top.z - 0.01),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI),
        );
        grasp.width_m = 0.02;
    }
    h.state_mut().document.archive = Some(archive.clone());
    h.state_mut().plan_grasp(0);
    h.run_steps(2);
    settle(&mut h);
    let app = h.state();
    let plan = app
        .document
        .plan
        .as_ref()
        .unwrap_or_else(|| panic!("not planned: {:?}", app.messages.last()));
    assert_eq!(plan.object_from_hand, archive.grasps[0].object_from_hand);
    assert!(app.panels.plan_playing);
    h.run_steps(5);
    assert!(h.state().document.plan_time_s > 0.0, "playback advances");
    h.get_by_label("Pause").click();
    h.run_steps(2);
    let paused = h.state().document.plan_time_s;
    h.run_steps(3);
    assert_eq!(h.state().document.plan_time_s, paused, "paused");
    // The arm is drawn: its glyphs are in the scene's lines.
    let mut lines = Vec::new();
    tagrasp::gui::scene::arm_glyphs(&h.state().document, &mut lines);
    assert!(lines.len() > 50, "{} arm lines", lines.len());
    // At the end of the plan the hand is at the grasp: the arm above the mug.
    let app = h.state_mut();
    let end = tagrasp::gui::pipeline_jobs::plan_duration_s(app.document.plan.as_ref().unwrap());
    app.set_plan_time(end);
    // Zoom out to see the whole arm.
    h.state_mut().viewport.camera.distance_m *= 5.0;
    h.state_mut().viewport.invalidate();
    h.run_steps(3);
    h.snapshot_options("mug_arm_at_grasp", &snapshot_options());
}

#[test]
fn an_unreachable_grasp_is_an_error_in_the_window() {
    let mut h = mug_segmented();
    let archive = grasp_on_every_label(h.state());
    h.state_mut().document.archive = Some(archive);
    let task = h.state().document.catalogue_tasks[0].clone();
    type_and_apply_task(&mut h, &task);
    // A grasp from under the table: the hand below the mug's lowest point, approaching upwards.
    let index = {
        let app = h.state_mut();
        let object = app.document.object.as_ref().unwrap();
        let bottom = object
            .points
            .iter()
            .copied()
            .min_by(|a, b| a.z.total_cmp(&b.z))
            .unwrap();
        let grasp = &mut app.document.archive.as_mut().unwrap().grasps[0];
        grasp.object_from_hand = Isometry3::translation(bottom.x, bottom.y, bottom.z - 0.02);
        0
    };
    h.state_mut().plan_grasp(index);
    h.run_steps(2);
    settle(&mut h);
    let app = h.state();
    let last = app.messages.last().expect("a message");
    assert!(
        last.is_error && last.text.contains("cannot plan"),
        "{last:?}"
    );
    assert!(app.document.plan.is_none());
}

#[test]
fn an_idle_window_repaints_nothing_over_a_second() {
    let mut h = mug_segmented();
    // A camera move asks for one more frame to draw the full detail; then nothing.
    let centre = h.state().viewport.rect.center();
    h.hover_at(centre);
    h.drag_at(centre);
    h.step();
    h.hover_at(centre + egui::vec2(40.0, 10.0));
    h.step();
    h.drop_at(centre + egui::vec2(40.0, 10.0));
    h.step();
    std::thread::sleep(Duration::from_millis(200));
    h.run_steps(3);
    let start = std::time::Instant::now();
    let mut repaints = 0;
    while start.elapsed() < Duration::from_secs(1) {
        if h.ctx.has_requested_repaint() {
            repaints += 1;
            h.step();
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(repaints, 0, "causes: {:?}", h.ctx.repaint_causes());
}

#[test]
fn viewport_after_a_camera_move_snapshot() {
    let mut h = mug_segmented();
    let centre = h.state().viewport.rect.center();
    h.hover_at(centre);
    h.drag_at(centre);
    h.step();
    for k in 1..=4 {
        h.hover_at(centre + egui::vec2(30.0 * k as f32, -8.0 * k as f32));
        h.step();
    }
    // While the camera moves, the frame time is known and shown in the status bar.
    let frame_ms = h.state().viewport.frame_time_ms().expect("a frame time");
    assert!(frame_ms > 0.0 && frame_ms < 1000.0, "{frame_ms}");
    h.hover_at(centre + egui::vec2(150.0, -40.0));
    h.step();
    h.get_by_label_contains("frame ");
    h.drop_at(centre + egui::vec2(120.0, -32.0));
    h.step();
    std::thread::sleep(Duration::from_millis(200));
    settle(&mut h);
    // Once it stands still the label goes, so the picture does not depend on the machine's speed.
    assert!(h.state().viewport.frame_time_ms().is_none());
    assert!(h.query_by_label_contains("frame ").is_none());
    h.snapshot_options("mug_after_orbit", &snapshot_options());
}
