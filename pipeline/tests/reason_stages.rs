//! The reason and score stages of a run on hand-built data, and the files they write.

use tagrasp_pipeline::export::run::{RankingFile, TaskFile};
use tagrasp_pipeline::pipeline::ArchiveSource;
use tagrasp_pipeline::run::{RunSummary, StageTimer};
use tagrasp_pipeline::{Pipeline, PipelineConfig, RunOutputs};

mod reason_support;
use reason_support::hammer;

#[test]
fn reason_score_and_export() {
    let (object, vocabulary, archive) = hammer();
    let pipeline = Pipeline::offline(PipelineConfig::default());
    let mut timer = StageTimer::default();
    let parts = timer
        .time(
            "reason",
            || pipeline.reason(&object, &vocabulary, "hammer"),
            |p| p.grasp_label.clone(),
        )
        .unwrap();
    assert_eq!(
        (parts.grasp_label.as_str(), parts.task_label.as_str()),
        ("handle", "head")
    );
    let scored = timer
        .time(
            "score",
            || pipeline.score(&object, &vocabulary, &archive, &parts),
            |s| format!("{} on L_grasp", s.ranking.num_on_grasp_part()),
        )
        .unwrap();
    let (ranking, control) = (&scored.ranking, &scored.control_group);
    assert_eq!(timer.timings.len(), 2);
    let best = ranking.best().unwrap();
    let g = &archive.grasps[best.archive_index];
    // g* is a successful grasp on the handle with the largest force (26 N), and of those the
    // farthest from the head.
    assert!(
        g.success && g.contact.x < 0.15 && g.force_n == 26.0,
        "{g:?}"
    );
    assert_eq!(best.archive_index, 6);
    assert_eq!(control.len(), 3);
    for &c in control {
        assert!(archive.grasps[c].success && archive.grasps[c].contact.x >= 0.15);
    }

    // The reason and score stages' files (the segmentation's, written too, are left aside).
    let outputs = RunOutputs {
        task_parts: Some(parts.clone()),
        archive: Some(archive.clone()),
        archive_source: ArchiveSource::Given,
        vocabulary: Some(vocabulary.clone()),
        ranking: Some(ranking.clone()),
        control_group: control.clone(),
        ..RunOutputs::default()
    };
    let export = |dir: &std::path::Path| {
        let files = pipeline.export(&outputs, &object, dir).unwrap();
        files
            .into_iter()
            .filter(|f| f.ends_with("task.json") || f.ends_with("grasps.json"))
            .collect::<Vec<_>>()
    };
    let dir = tempfile::tempdir().unwrap();
    let files = export(dir.path());
    let task = TaskFile::read(&dir.path().join("task.json")).unwrap();
    assert_eq!(task.format, "tagrasp-task/1");
    assert_eq!(task.task_parts(), parts);
    let file = RankingFile::read(&dir.path().join("grasps.json")).unwrap();
    assert_eq!(file.best, Some(6));
    assert_eq!(&file.control_group, control);
    assert_eq!(file.ranking.len(), 40);
    assert_eq!(
        (file.k_force, file.k_dist, file.normalized),
        (10.0, 1.0, false)
    );
    let text = std::fs::read_to_string(dir.path().join("grasps.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["format"], "tagrasp-ranking/1");
    assert_eq!(v["ranking"][0]["archive_index"], 6);
    assert!(
        v["ranking"][0]["pose"]["orientation"]
            .as_array()
            .unwrap()
            .len()
            == 4
    );

    let mut summary = RunSummary::new("hammer", "hammer");
    summary.set_ranking(&archive, ranking, control);
    summary.add_files(dir.path(), &files);
    assert_eq!(summary.files, vec!["grasps.json", "task.json"]);
    assert_eq!(summary.best.as_ref().unwrap().archive_index, 6);

    // Same inputs and seed: byte-identical files.
    let dir2 = tempfile::tempdir().unwrap();
    export(dir2.path());
    for f in ["task.json", "grasps.json"] {
        assert_eq!(
            std::fs::read(dir.path().join(f)).unwrap(),
            std::fs::read(dir2.path().join(f)).unwrap()
        );
    }
}

#[test]
fn a_label_outside_the_vocabulary_is_an_error() {
    let (object, vocabulary, archive) = hammer();
    let pipeline = Pipeline::offline(PipelineConfig::default());
    let mut parts = pipeline.reason(&object, &vocabulary, "hammer").unwrap();
    parts.grasp_label = "grip".into();
    let err = pipeline
        .score(&object, &vocabulary, &archive, &parts)
        .unwrap_err()
        .to_string();
    assert!(err.contains("\"grip\""), "{err}");
}
