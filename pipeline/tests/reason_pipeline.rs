//! `run_pipeline` with stand-in render/segment/archive stages: which files each `--until`
//! writes, the summary, and that a failing stage is named.

use nalgebra::Isometry3;
use std::path::{Path, PathBuf};
use tagrasp_pipeline::reason::offline::OfflineReasoner;
use tagrasp_pipeline::run::{RunConfig, Stage, StageFns, run_pipeline};
use tagrasp_pipeline::view::NO_POINT;
use tagrasp_pipeline::{Archive, Object, OrthoCamera, ViewImage};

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

#[test]
fn until_selects_the_stages_and_their_files() {
    let (object, vocabulary, archive) = hammer();
    let render = |_: &Object| Ok(vec![view()]);
    let segment =
        |_: &Object, _: &[ViewImage], _: &Path| Ok((vocabulary.clone(), Vec::<PathBuf>::new()));
    let load = |_: &Object, _: &Path| Ok((archive.clone(), Vec::<PathBuf>::new()));
    let stages = StageFns {
        render: &render,
        segment: &segment,
        archive: &load,
        plan: None,
    };

    let dir = tempfile::tempdir().unwrap();
    let mut config = RunConfig::new("hammer");
    config.until = Stage::Reason;
    let (out, summary) =
        run_pipeline(&object, &OfflineReasoner, &stages, &config, dir.path()).unwrap();
    assert_eq!(summary.until, Stage::Reason);
    assert_eq!(summary.files, vec!["task.json"]);
    assert!(out.ranking.is_none());
    assert_eq!(
        summary
            .timings
            .iter()
            .map(|t| t.stage.as_str())
            .collect::<Vec<_>>(),
        vec!["render", "segment", "reason"]
    );

    let dir = tempfile::tempdir().unwrap();
    let config = RunConfig::new("hammer");
    let (out, summary) =
        run_pipeline(&object, &OfflineReasoner, &stages, &config, dir.path()).unwrap();
    assert_eq!(summary.until, Stage::Score);
    assert_eq!(
        summary.files,
        vec!["grasps.json", "task.json", "views/front_grasps.png"]
    );
    assert_eq!(summary.best.as_ref().unwrap().archive_index, 6);
    assert_eq!(out.control_group.len(), 3);
    assert!(dir.path().join("views/front_grasps.png").is_file());
    let json = serde_json::to_value(&summary).unwrap();
    assert_eq!(json["format"], "tagrasp-run/1");
    assert_eq!(json["until"], "score");
}

#[test]
fn a_failing_stage_is_named() {
    let (object, vocabulary, _) = hammer();
    let render = |_: &Object| Ok(vec![view()]);
    let segment =
        |_: &Object, _: &[ViewImage], _: &Path| Ok((vocabulary.clone(), Vec::<PathBuf>::new()));
    let load = |_: &Object, _: &Path| {
        Err::<(Archive, Vec<PathBuf>), _>("archive.json: truncated".to_owned())
    };
    let stages = StageFns {
        render: &render,
        segment: &segment,
        archive: &load,
        plan: None,
    };
    let dir = tempfile::tempdir().unwrap();
    let err = run_pipeline(
        &object,
        &OfflineReasoner,
        &stages,
        &RunConfig::new("hammer"),
        dir.path(),
    )
    .unwrap_err()
    .to_string();
    assert_eq!(err, "qd: archive.json: truncated");
    // The reason stage had finished: its file is there, no ranking was written.
    assert!(dir.path().join("task.json").is_file());
    assert!(!dir.path().join("grasps.json").exists());
}
