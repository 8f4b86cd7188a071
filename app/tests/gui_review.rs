//! The operator's first minutes, through egui_kittest on a software GPU: a bundled object opens
//! ranked (its bundled archive, its first task), the in-window file picker opens an archive and
//! the new archive clears the plan, Fit and the principal-axis views frame the object, and the
//! legend names L_grasp, L_task and g*. Snapshots live in `tests/snapshots/`; refresh them with
//! `UPDATE_SNAPSHOTS=1`.

use egui_kittest::kittest::Queryable as _;
use egui_kittest::{Harness, SnapshotOptions};
use nalgebra::Point3;
use tagrasp::gui::camera::project;
use tagrasp::gui::{FileDialogs, GuiApp, GuiOptions, PickPurpose};
use tagrasp_pipeline::views::ViewKind;

mod gui_support;

use gui_support::{SIZE, harness, settle};

fn open(object: &str, task: Option<&str>) -> Harness<'static, GuiApp> {
    let mut h = harness(GuiOptions {
        object: Some(object.into()),
        task: task.map(str::to_owned),
        file_dialogs: FileDialogs::InWindow,
        ..Default::default()
    });
    settle(&mut h);
    h.run_steps(2);
    h
}

fn assets() -> std::path::PathBuf {
    tagrasp::gui::pipeline_jobs::assets_dir()
}

#[test]
fn a_bundled_object_opens_with_its_archive_ranked_for_the_task_given() {
    let started = std::time::Instant::now();
    let h = open("knife", Some("cut"));
    let app = h.state();
    let path = app
        .document
        .archive_path
        .clone()
        .expect("an archive is open");
    assert!(path.ends_with("archives/knife.json"), "{}", path.display());
    assert_eq!(app.document.task, "cut");
    let parts = app
        .document
        .task_parts
        .as_ref()
        .expect("the reasoner answered");
    assert_eq!(parts.task, "cut");
    let ranking = &app.document.ranking;
    let archive = app.document.archive.as_ref().unwrap();
    assert_eq!(ranking.len(), archive.grasps.len());
    assert!(ranking[0].score > 0.0, "g* holds L_grasp: {:?}", ranking[0]);
    assert_eq!(ranking[0].grasped_label, parts.grasp_label);
    let ranked = app
        .open_to_ranked_frame
        .expect("a frame with ranked grasps was drawn");
    println!(
        "knife, cut: open to the first frame with ranked grasps {:.2} s (harness start to settled \
         {:.2} s)",
        ranked.as_secs_f64(),
        started.elapsed().as_secs_f64()
    );
    assert!(!app.document.dirty, "nothing was edited");
    // The ranking is in the window, g* first; the plan button names it.
    h.get_by_label("g*");
    h.get_by_label("Plan g*");
    // Without a task, a bundled object is ranked for its first Table I task.
    let h = open("mug", None);
    let app = h.state();
    assert_eq!(app.document.task, app.document.catalogue_tasks[0]);
    assert!(
        app.document
            .archive_path
            .as_ref()
            .unwrap()
            .ends_with("archives/mug.json")
    );
    assert!(!app.document.ranking.is_empty());
}

#[test]
fn the_in_window_picker_opens_an_archive_and_the_new_archive_clears_the_plan() {
    let mut h = open("mug", None);
    // A plan to one of the best grasps of the bundled archive, focused in the list.
    let candidates: Vec<usize> = h
        .state()
        .document
        .ranking
        .iter()
        .take(6)
        .map(|r| r.archive_index)
        .collect();
    let mut planned = None;
    for index in candidates {
        h.state_mut().plan_grasp(index);
        h.run_steps(2);
        settle(&mut h);
        if h.state().document.plan.is_some() {
            planned = Some(index);
            break;
        }
    }
    let planned = planned.unwrap_or_else(|| {
        panic!(
            "none of the six best grasps planned: {:?}",
            h.state().messages.last()
        )
    });
    h.state_mut().viewport.focused_grasp = Some(planned);
    // Another archive in a folder of its own: the bundled one with only its last 5 grasps.
    let dir = tempfile::tempdir().unwrap();
    let mut other = h.state().document.archive.clone().unwrap();
    let keep = other.grasps.len() - 5;
    other.grasps.drain(..keep);
    tagrasp_pipeline::archive::json::write(&other, &dir.path().join("few.json")).unwrap();
    std::fs::write(dir.path().join("notes.txt"), "not an archive").unwrap();
    std::fs::create_dir(dir.path().join("sub")).unwrap();

    // File > Open archive... opens the in-window picker.
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label("Open archive...").click();
    h.run_steps(2);
    let picker = h.state().file_picker.as_ref().expect("the picker is open");
    assert_eq!(picker.purpose, PickPurpose::OpenArchive);
    h.state_mut().file_picker.as_mut().unwrap().dir_text = dir.path().display().to_string();
    h.run_steps(2);
    h.get_by_label("Go").click();
    h.run_steps(2);
    // Folders and archives are listed, other files are not.
    h.get_by_label("sub/");
    assert!(h.query_by_label("notes.txt").is_none());
    h.get_by_label("few.json").click();
    h.run_steps(2);
    h.get_by_label("Choose").click();
    h.run_steps(3);

    let app = h.state();
    assert!(app.file_picker.is_none(), "the picker closed");
    assert_eq!(
        app.document.archive_path.as_deref(),
        Some(dir.path().join("few.json").as_path())
    );
    assert_eq!(app.document.archive.as_ref().unwrap().grasps.len(), 5);
    assert!(
        app.document.plan.is_none(),
        "the old archive's plan is dropped"
    );
    assert_eq!(app.viewport.focused_grasp, None);
    assert_eq!(app.document.ranking.len(), 5);
    // The plan button names g* of the new ranking, never an index of the old archive.
    h.get_by_label("Plan g*");
    assert!(h.query_by_label_contains("Plan grasp").is_none());
    // A path typed in the object panel opens a .json archive too.
    h.state_mut().panels.open_path = assets().join("archives/mug.json").display().to_string();
    h.run_steps(2);
    h.get_by_label("Open").click();
    h.run_steps(2);
    let app = h.state();
    assert!(
        app.document
            .archive_path
            .as_ref()
            .unwrap()
            .ends_with("archives/mug.json")
    );
    assert!(app.document.ranking.len() > 5);
    assert!(
        !app.messages.last().unwrap().is_error,
        "{:?}",
        app.messages.last()
    );
}

/// The object's points and g*'s hand model projected with the viewport's camera into its
/// rectangle: all inside, and how much of the width or height they span (the larger share).
fn framed(app: &GuiApp) -> (bool, f32) {
    let rect = app.viewport_rect();
    let (w, h) = (rect.width(), rect.height());
    let clip = app.viewport.camera.clip_from_world(w / h);
    let object = app.document.object.as_ref().unwrap();
    let hand = tagrasp::gui::scene::best_hand_points(&app.document);
    assert!(!hand.is_empty(), "g* is ranked");
    let (mut lo, mut hi) = ((f32::MAX, f32::MAX), (f32::MIN, f32::MIN));
    let mut inside = true;
    for p in object.points.iter().chain(&hand) {
        match project(&clip, &Point3::from(p.coords), w, h) {
            Some((x, y, z)) => {
                inside &= x >= 0.0 && x <= w && y >= 0.0 && y <= h && z > 0.0 && z < 1.0;
                lo = (lo.0.min(x), lo.1.min(y));
                hi = (hi.0.max(x), hi.1.max(y));
            }
            None => inside = false,
        }
    }
    (inside, ((hi.0 - lo.0) / w).max((hi.1 - lo.1) / h))
}

#[test]
fn fit_frames_the_knife_from_every_principal_view() {
    let mut h = open("knife", Some("cut"));
    let (inside, fill) = framed(h.state());
    assert!(inside, "the object and g* open framed");
    assert!(fill > 0.6, "and fills the view: {fill}");
    for (k, kind) in ViewKind::ALL.into_iter().enumerate() {
        // The keys 1-6 choose the views.
        h.key_press(
            [
                egui::Key::Num1,
                egui::Key::Num2,
                egui::Key::Num3,
                egui::Key::Num4,
                egui::Key::Num5,
                egui::Key::Num6,
            ][k],
        );
        h.run_steps(2);
        let (inside, fill) = framed(h.state());
        assert!(inside, "{kind}: the 217 mm knife or g*'s hand is cut");
        assert!(
            fill > 0.6,
            "{kind}: the knife and g* fill {fill} of the view"
        );
        // Orbit away and zoom in, then F frames it again.
        h.state_mut().viewport.camera.orbit(80.0, 40.0);
        h.state_mut().viewport.camera.distance_m *= 0.3;
        h.run_steps(2);
        assert!(!framed(h.state()).0, "{kind}: zoomed in, the knife is cut");
        h.key_press(egui::Key::F);
        h.run_steps(2);
        let (inside, fill) = framed(h.state());
        assert!(inside && fill > 0.6, "{kind}, then Fit: {inside} {fill}");
    }
}

/// Whether `p` is `colour` lit by some shade in [0.3, 1] (the headlight keeps at least 0.35).
fn shade_of(p: [u8; 4], colour: [u8; 4]) -> Option<f32> {
    let s = f32::from(p[0]) / f32::from(colour[0].max(1));
    let near = (0..3).all(|k| (f32::from(p[k]) - f32::from(colour[k]) * s).abs() <= 3.0);
    (near && (0.3..=1.01).contains(&s)).then_some(s)
}

#[test]
fn g_star_is_drawn_as_the_shaded_franka_hand_where_its_pose_puts_it() {
    let mut h = open("knife", Some("cut"));
    h.render().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("viewport.png");
    h.state_mut().save_viewport_png(&path).unwrap();
    let image = image::open(&path).unwrap().to_rgba8();
    let app = h.state();
    let rect = app.viewport_rect();
    let scale = image.width() as f32 / rect.width();
    let clip = app
        .viewport
        .camera
        .clip_from_world(rect.width() / rect.height());
    // Where g*'s hand model projects (in image pixels).
    let (mut lo, mut hi) = ((f32::MAX, f32::MAX), (f32::MIN, f32::MIN));
    for p in tagrasp::gui::scene::best_hand_points(&app.document) {
        let (x, y, _) = project(&clip, &p, rect.width(), rect.height()).unwrap();
        lo = (lo.0.min(x * scale), lo.1.min(y * scale));
        hi = (hi.0.max(x * scale), hi.1.max(y * scale));
    }
    let best = tagrasp::gui::palette::BEST_GRASP;
    let mut shades = Vec::new();
    let mut outside = 0;
    let (mut drawn_lo, mut drawn_hi) = ((f32::MAX, f32::MAX), (f32::MIN, f32::MIN));
    for (x, y, p) in image.enumerate_pixels() {
        if let Some(s) = shade_of(p.0, best) {
            shades.push((s * 50.0).round() as u32);
            let (x, y) = (x as f32 + 0.5, y as f32 + 0.5);
            if x < lo.0 - 2.0 || x > hi.0 + 2.0 || y < lo.1 - 2.0 || y > hi.1 + 2.0 {
                outside += 1;
            }
            drawn_lo = (drawn_lo.0.min(x), drawn_lo.1.min(y));
            drawn_hi = (drawn_hi.0.max(x), drawn_hi.1.max(y));
        }
    }
    let share = shades.len() as f32 / (image.width() * image.height()) as f32;
    assert!(share > 0.01, "g* covers {share} of the viewport");
    assert_eq!(outside, 0, "g*'s pixels outside its hand's projection");
    // Its faces take several shades: a lit model, not a flat silhouette.
    shades.sort_unstable();
    shades.dedup();
    assert!(shades.len() >= 4, "{shades:?}");
    // To scale: what is drawn spans most of the hand's projection (the knife or another hand
    // may hide some of it).
    let spans = [
        (drawn_hi.0 - drawn_lo.0) / (hi.0 - lo.0),
        (drawn_hi.1 - drawn_lo.1) / (hi.1 - lo.1),
    ];
    println!("g*: {share:.3} of the viewport, spanning {spans:?} of its projection");
    assert!(spans.iter().all(|&s| s > 0.7), "{spans:?}");
}

fn snapshot_options() -> SnapshotOptions {
    // lavapipe and llvmpipe rasterise text with small differences.
    SnapshotOptions::new().threshold(2.0).max_failed_pixels(400)
}

#[test]
fn the_legend_names_l_grasp_l_task_and_g_star_snapshot() {
    let mut h = open("mug", Some("pour"));
    let app = h.state();
    let parts = app
        .document
        .task_parts
        .clone()
        .expect("the reasoner answered");
    let v = app.document.vocabulary.clone().unwrap();
    let counts = v.points_per_label();
    for (label, count) in v.labels.iter().zip(&counts) {
        h.get_by_label(&format!("{label}  {count}"));
    }
    h.get_by_label("L_grasp: held");
    h.get_by_label("L_task: kept free");
    h.get_by_label("g* (best)");
    assert_ne!(parts.grasp_label, parts.task_label);
    // The weight colouring has a colour bar and says what 1 means.
    h.state_mut().viewport.style.colour_mode = tagrasp::gui::scene::ColourMode::GraspWeight;
    h.run_steps(2);
    h.get_by_label(&format!(
        "1 on L_grasp ({}), 0 elsewhere",
        parts.grasp_label
    ));
    h.state_mut().viewport.style.colour_mode = tagrasp::gui::scene::ColourMode::Segment;
    // The legend alone, for its snapshot.
    let document = std::mem::take(&mut h.state_mut().document);
    let style = h.state().viewport.style;
    let mut legend = Harness::builder()
        .with_size(egui::Vec2::new(340.0, 300.0))
        .wgpu()
        .build_ui(move |ui| {
            egui::Frame::popup(ui.style()).show(ui, |ui| {
                tagrasp::gui::legend_contents(ui, &document, &style);
            });
        });
    legend.run_steps(2);
    legend.snapshot_options("legend_mug_pour", &snapshot_options());
}

#[test]
fn every_control_is_in_the_window_at_1280_by_800() {
    let mut h = open("mug", None);
    h.run_steps(2);
    let screen = egui::Rect::from_min_size(egui::Pos2::ZERO, SIZE);
    for label in [
        "Plan g*",
        "Generate",
        "Export ranking",
        "Save viewport PNG",
        "Fit",
        "point size",
        "Colour by:",
        "top K shown",
        "Apply task",
    ] {
        let node = h
            .query_all_by_label(label)
            .next()
            .unwrap_or_else(|| panic!("no {label}"));
        let rect = node.rect();
        assert!(
            screen.contains_rect(rect),
            "{label} is outside the window: {rect:?}"
        );
    }
    // The brush radius appears with the brush, inside the window.
    h.get_by_label("Brush").click();
    h.run_steps(2);
    let radius = h
        .query_all_by_label("brush radius")
        .next()
        .expect("the brush radius slider")
        .rect();
    assert!(screen.contains_rect(radius), "{radius:?}");
}

#[test]
fn the_export_panel_writes_the_ranked_object_as_one_mcap_file() {
    let mut h = open("mug", None);
    let dir = tempfile::tempdir().unwrap();
    h.state_mut().panels.export_dir = dir.path().display().to_string();
    h.run_steps(2);
    h.get_by_label("Export MCAP").click();
    h.run_steps(2);
    let bytes = std::fs::read(dir.path().join("run.mcap")).expect("run.mcap written");
    // The MCAP magic at both ends, and the ranked grasps and g*'s hand among its channels.
    assert!(bytes.starts_with(b"\x89MCAP0\r\n") && bytes.ends_with(b"\x89MCAP0\r\n"));
    let text = String::from_utf8_lossy(&bytes);
    for topic in ["/object/points", "/object/parts", "/grasps", "/grasps/best"] {
        assert!(text.contains(topic), "no channel {topic}");
    }
    // Without a segmented object there is nothing to write, and the window says so.
    let empty = tagrasp::gui::pipeline_jobs::export_mcap(
        &dir.path().join("none.mcap"),
        &Default::default(),
    );
    assert!(format!("{:#}", empty.unwrap_err()).contains("nothing to export"));
    assert!(!dir.path().join("none.mcap").exists());
}
