//! The full run on a bundled object: input, wgpu views (software adapter), default segmentation, offline reasoner,
//! a small QD archive written to and read back from `archive.json`, score and every export file.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use tagrasp_pipeline::catalogue::Catalogue;
use tagrasp_pipeline::export::run::{RankingFile, TaskFile};
use tagrasp_pipeline::export::segmentation::{PlyEncoding, write_annotated_segmentation};
use tagrasp_pipeline::input::LoadOptions;
use tagrasp_pipeline::label::offline::OfflineLabeler;
use tagrasp_pipeline::project::segment_and_label;
use tagrasp_pipeline::qd::{QdConfig, generate_archive};
use tagrasp_pipeline::reason::offline::OfflineReasoner;
use tagrasp_pipeline::run::{RunConfig, Stage, StageFns, run_pipeline};
use tagrasp_pipeline::segment::GeometricSegmenter;
use tagrasp_pipeline::views::{ViewOptions, render_views};
use tagrasp_pipeline::{Archive, Object, PcaFrame, ViewImage, Vocabulary};
use tagrasp_render::{AdapterPreference, HeadlessRenderer, create_headless_context};

#[test]
fn hammer_run_end_to_end_with_a_given_archive() {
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

    let context = create_headless_context(AdapterPreference::Cpu).unwrap();
    let renderer = HeadlessRenderer::new(&context).unwrap();
    let render = |o: &Object| {
        render_views(o, &ViewOptions::with_size(256), &renderer)
            .map(|(_, views)| views)
            .map_err(|e| e.to_string())
    };
    let segment = |o: &Object,
                   views: &[ViewImage],
                   out: &Path|
     -> Result<(Vocabulary, Vec<PathBuf>), String> {
        let s = segment_and_label(
            o,
            &frame,
            views,
            &GeometricSegmenter::default(),
            &OfflineLabeler,
        )
        .map_err(|e| e.to_string())?;
        let files = write_annotated_segmentation(
            out,
            o,
            &s.vocabulary,
            views,
            PlyEncoding::BinaryLittleEndian,
        )
        .map_err(|e| e.to_string())?;
        Ok((s.vocabulary, files))
    };
    let load = |_: &Object, _: &Path| -> Result<(Archive, Vec<PathBuf>), String> {
        Ok((
            tagrasp_pipeline::archive::json::read(&archive_path).map_err(|e| e.to_string())?,
            Vec::new(),
        ))
    };
    let stages = StageFns {
        render: &render,
        segment: &segment,
        archive: &load,
        plan: None,
    };
    let out = dir.path().join("run");
    let (outputs, summary) = run_pipeline(
        &object,
        &OfflineReasoner,
        &stages,
        &RunConfig::new("hammer"),
        &out,
    )
    .unwrap();
    assert_eq!(summary.until, Stage::Score);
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
    assert_eq!(summary.timings.len(), 5);
}
