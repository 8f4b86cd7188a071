//! The full run on a bundled object through [`Pipeline`]: input, wgpu views (software adapter),
//! default segmentation, offline reasoner, a small QD archive written to and read back from
//! `archive.json`, score, the plan stage (`plan.json`) and every export file.

use std::sync::atomic::AtomicBool;
use tagrasp_pipeline::catalogue::Catalogue;
use tagrasp_pipeline::export::run::{RankingFile, TaskFile};
use tagrasp_pipeline::input::LoadOptions;
use tagrasp_pipeline::plan::{ObjectPlacement, PlanConfig, read_plan};
use tagrasp_pipeline::qd::{QdConfig, generate_archive};
use tagrasp_pipeline::run::Stage;
use tagrasp_pipeline::views::ViewOptions;
use tagrasp_pipeline::{
    AdapterPreference, GpuRenderer, PcaFrame, Pipeline, PipelineConfig, RunOutputs,
};

#[test]
fn hammer_run_end_to_end_with_a_given_archive_and_a_plan() {
    let opts = LoadOptions {
        num_points: 8_000,
        ..LoadOptions::default()
    };
    let object = Catalogue::bundled()
        .unwrap()
        .load_object("hammer", &opts)
        .unwrap();
    let frame = PcaFrame::from_points(&object.points).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let archive_path = dir.path().join("given_archive.json");
    let cfg = QdConfig {
        evaluations: 300,
        seed: 1,
        ..QdConfig::default()
    };
    let archive = generate_archive(&object, &cfg, &|_| {}, &AtomicBool::new(false)).unwrap();
    assert!(
        !archive.grasps.is_empty(),
        "the small search found no grasp"
    );
    tagrasp_pipeline::archive::json::write(&archive, &archive_path).unwrap();

    let renderer = GpuRenderer::new(AdapterPreference::Cpu).unwrap();
    // The run's plan stage puts the hammer 1.5 m from the base, beyond the Panda's 0.855 m
    // reach, so that every grasp on the handle is unreachable whatever the search found.
    let config = PipelineConfig {
        views: ViewOptions::with_size(256),
        plan: PlanConfig {
            placement: ObjectPlacement {
                position_xy: [1.5, 0.0],
                ..ObjectPlacement::default()
            },
            ..PlanConfig::default()
        },
        ..PipelineConfig::default()
    };
    let pipeline = Pipeline::offline(config.clone());
    let given = tagrasp_pipeline::archive::json::read(&archive_path).unwrap();
    let mut outputs = pipeline
        .run(
            &renderer.renderer,
            &object,
            "hammer",
            Some(given),
            Stage::Plan,
            &|_| {},
            &AtomicBool::new(false),
        )
        .unwrap();
    let out = dir.path().join("run");
    let files = pipeline.export(&outputs, &object, &out).unwrap();
    outputs.summary.add_files(&out, &files);
    let summary = outputs.summary.clone();
    assert_eq!(summary.until, Stage::Plan);
    assert_eq!(summary.labels, vec!["handle", "head"]);
    let parts = summary.task_parts.as_ref().unwrap();
    assert_eq!(
        (parts.grasp_label.as_str(), parts.task_label.as_str()),
        ("handle", "head")
    );
    for f in [
        "segmentation.ply",
        "vocabulary.json",
        "task.json",
        "grasps.json",
        "views/front_grasps.png",
    ] {
        assert!(
            summary.files.iter().any(|s| s == f),
            "{f} missing from {:?}",
            summary.files
        );
        assert!(out.join(f).is_file(), "{f}");
    }
    let task = TaskFile::read(&out.join("task.json")).unwrap();
    assert_eq!(task.grasp_label, "handle");
    let ranking = RankingFile::read(&out.join("grasps.json")).unwrap();
    assert_eq!(ranking.ranking.len(), archive.grasps.len());
    // The seeded search finds grasps on the handle: g* is one of them.
    let best = ranking.best.expect("no grasp on the handle");
    assert_eq!(ranking.ranking[0].archive_index, best);
    assert_eq!(ranking.ranking[0].grasped_label, "handle");
    assert!(ranking.ranking[0].score > 0.0);
    assert_eq!(outputs.ranking.unwrap().entries.len(), archive.grasps.len());
    assert_eq!(summary.timings.len(), 6);

    // The plan stage: out of reach, each grasp on the handle is reported unreachable with the
    // planner's reason, in rank order, and no plan.json is written.
    let plan_summary = summary.plan.as_ref().expect("no plan summary");
    let on_handle = ranking.ranking.iter().filter(|r| r.score > 0.0).count();
    assert_eq!(plan_summary.tried, on_handle.min(config.plan_tries));
    assert!(outputs.plan.is_none());
    assert!(
        !summary.files.iter().any(|f| f == "archive.json"),
        "a given archive is not exported"
    );
    assert_eq!(plan_summary.planned_rank, None);
    assert_eq!(plan_summary.unreachable.len(), plan_summary.tried);
    for (i, u) in plan_summary.unreachable.iter().enumerate() {
        assert_eq!(u.rank, i);
        assert_eq!(u.archive_index, ranking.ranking[i].archive_index);
        assert!(!u.reason.is_empty());
    }
    assert!(!out.join("plan.json").exists());

    // The next grasp in rank is planned when g* is unreachable: g* first, then a top-down grasp
    // across the middle of the handle (closing across the long axis, at the slice's width).
    let vocabulary = outputs.vocabulary.as_ref().unwrap();
    let handle = vocabulary.index_of("handle").unwrap();
    let handle_points: Vec<_> = object
        .points
        .iter()
        .zip(&vocabulary.point_label)
        .filter(|(_, l)| **l == handle)
        .map(|(p, _)| *p)
        .collect();
    let centre = handle_points
        .iter()
        .fold(nalgebra::Vector3::zeros(), |a, p| a + p.coords)
        / handle_points.len() as f32;
    let long_axis = frame.object_from_pca.rotation * nalgebra::Vector3::x();
    let closing = nalgebra::Vector3::z().cross(&long_axis).normalize();
    let slice: Vec<f32> = handle_points
        .iter()
        .filter(|p| (p.coords - centre).dot(&long_axis).abs() < 0.01)
        .map(|p| (p.coords - centre).dot(&closing))
        .collect();
    let width_m = slice.iter().cloned().fold(f32::MIN, f32::max)
        - slice.iter().cloned().fold(f32::MAX, f32::min);
    let approach = -nalgebra::Vector3::z();
    let rotation = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[
        closing.cross(&approach),
        closing,
        approach,
    ]));
    let mut with_top_down = archive.clone();
    let mut top_down = with_top_down.grasps[best].clone();
    top_down.object_from_hand = nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::from(centre),
        nalgebra::UnitQuaternion::from_rotation_matrix(&rotation),
    );
    top_down.width_m = width_m;
    with_top_down.grasps.push(top_down);
    let top_down_index = with_top_down.grasps.len() - 1;
    let default_placement = Pipeline::offline(PipelineConfig::default());
    let planned = default_placement
        .plan_ranked(&object, &with_top_down, &[best, top_down_index])
        .unwrap();
    let plan_summary = &planned.summary;
    assert_eq!(plan_summary.planned_rank, Some(1), "{plan_summary:?}");
    assert_eq!(plan_summary.planned_archive_index, Some(top_down_index));
    assert_eq!(plan_summary.unreachable.len(), 1);
    assert_eq!(plan_summary.unreachable[0].archive_index, best);
    let plan_dir = dir.path().join("plan");
    let plan_only = RunOutputs {
        plan: planned.plan.clone(),
        ..RunOutputs::default()
    };
    let files = default_placement
        .export(&plan_only, &object, &plan_dir)
        .unwrap();
    assert_eq!(files, vec![plan_dir.join("plan.json")]);
    let plan = read_plan(&plan_dir.join("plan.json")).unwrap();
    assert_eq!(
        plan.object_from_hand,
        with_top_down.grasps[top_down_index].object_from_hand
    );
    assert!(plan.waypoints.len() >= 2);
    assert!((plan.duration_s() - plan_summary.duration_s.unwrap()).abs() < 1e-9);
}
