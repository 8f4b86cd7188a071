//! `Pipeline`'s reason and score stages on hand-built data, and which files `export` writes for
//! the outputs of each `--until`.

use nalgebra::Isometry3;
use tagrasp_pipeline::pipeline::ArchiveSource;
use tagrasp_pipeline::run::{RunSummary, Stage};
use tagrasp_pipeline::view::NO_POINT;
use tagrasp_pipeline::{OrthoCamera, Pipeline, PipelineConfig, RunOutputs, ViewImage};

mod reason_support;
use reason_support::hammer;

fn view() -> ViewImage {
    ViewImage {
        name: "front".into(),
        camera: OrthoCamera {
            camera_from_object: Isometry3::translation(-0.1, 0.0, -1.0),
            half_extent_m: [0.12, 0.12],
            near_m: 0.1,
            far_m: 2.0,
            width: 64,
            height: 64,
        },
        rgba: vec![200; 64 * 64 * 4],
        depth: vec![f32::INFINITY; 64 * 64],
        point_id: vec![NO_POINT; 64 * 64],
    }
}

/// The files `export` writes for `outputs`, relative to the folder, sorted.
fn exported(pipeline: &Pipeline, outputs: &RunOutputs) -> Vec<String> {
    let (object, _, _) = hammer();
    let dir = tempfile::tempdir().unwrap();
    let files = pipeline.export(outputs, &object, dir.path()).unwrap();
    let mut summary = RunSummary::new(&object.name, "hammer");
    summary.add_files(dir.path(), &files);
    for f in &summary.files {
        assert!(dir.path().join(f).is_file(), "{f}");
    }
    summary.files
}

#[test]
fn export_writes_the_files_of_the_stages_run() {
    let (object, vocabulary, archive) = hammer();
    let pipeline = Pipeline::offline(PipelineConfig::default());
    let parts = pipeline.reason(&object, &vocabulary, "hammer").unwrap();
    assert_eq!(
        (parts.grasp_label.as_str(), parts.task_label.as_str()),
        ("handle", "head")
    );
    let scored = pipeline
        .score(&object, &vocabulary, &archive, &parts)
        .unwrap();
    assert_eq!(scored.ranking.best().unwrap().archive_index, 6);
    assert_eq!(scored.control_group.len(), 3);

    let mut outputs = RunOutputs {
        views: vec![view()],
        vocabulary: Some(vocabulary),
        ..RunOutputs::default()
    };
    outputs.summary.until = Stage::Segment;
    assert_eq!(
        exported(&pipeline, &outputs),
        vec![
            "segmentation.ply",
            "views/front_segments.png",
            "vocabulary.json"
        ]
    );
    outputs.task_parts = Some(parts);
    assert!(exported(&pipeline, &outputs).contains(&"task.json".to_owned()));
    outputs.archive = Some(archive.clone());
    outputs.archive_source = ArchiveSource::Given;
    assert!(!exported(&pipeline, &outputs).contains(&"archive.json".to_owned()));
    outputs.archive_source = ArchiveSource::Searched;
    assert!(exported(&pipeline, &outputs).contains(&"archive.json".to_owned()));
    outputs.ranking = Some(scored.ranking);
    outputs.control_group = scored.control_group;
    assert_eq!(
        exported(&pipeline, &outputs),
        vec![
            "archive.json",
            "grasps.json",
            "segmentation.ply",
            "summary.png",
            "task.json",
            "views/front_grasps.png",
            "views/front_segments.png",
            "vocabulary.json"
        ]
    );
}

#[test]
fn a_ranking_without_its_vocabulary_is_not_exported() {
    let (object, vocabulary, archive) = hammer();
    let pipeline = Pipeline::offline(PipelineConfig::default());
    let parts = pipeline.reason(&object, &vocabulary, "hammer").unwrap();
    let scored = pipeline
        .score(&object, &vocabulary, &archive, &parts)
        .unwrap();
    let outputs = RunOutputs {
        task_parts: Some(parts),
        archive: Some(archive),
        archive_source: ArchiveSource::Given,
        ranking: Some(scored.ranking),
        ..RunOutputs::default()
    };
    let dir = tempfile::tempdir().unwrap();
    let err = pipeline
        .export(&outputs, &object, dir.path())
        .unwrap_err()
        .to_string();
    assert!(err.starts_with("export: "), "{err}");
    assert!(!dir.path().join("grasps.json").exists());
}
