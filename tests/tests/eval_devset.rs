//! `tagrasp eval`'s pipeline on the development set: the bundled meshes loaded by the input
//! stage, the ground-truth parts as the segmentation, the offline reasoner, and a preference file.

use std::path::PathBuf;
use tagrasp_pipeline::catalogue::Catalogue;
use tagrasp_pipeline::eval::{self, Preferences};
use tagrasp_pipeline::input::{LoadOptions, load_object};
use tagrasp_pipeline::reason::offline::OfflineReasoner;

/// `$TAGRASP_GT_DIR`, else the repository's `assets/gt`.
fn gt_dir() -> PathBuf {
    let assets = Catalogue::assets_dir().unwrap();
    let mut candidates: Vec<PathBuf> = std::env::var("TAGRASP_GT_DIR")
        .into_iter()
        .map(PathBuf::from)
        .collect();
    candidates.push(assets.join("gt"));
    candidates
        .iter()
        .find(|d| d.join("tasks.json").is_file())
        .cloned()
        .unwrap_or_else(|| panic!("no ground truth in {candidates:?}; set TAGRASP_GT_DIR"))
}

/// `object` as the default pipeline sees it on 512 px GPU views: its points segmented by the
/// geometric segmenter and labelled by the offline labeler.
fn predicted_vocabulary(
    object: &tagrasp_pipeline::Object,
    renderer: &tagrasp_render::HeadlessRenderer,
) -> Result<tagrasp_pipeline::Vocabulary, String> {
    use tagrasp_pipeline::label::offline::OfflineLabeler;
    use tagrasp_pipeline::project::segment_and_label;
    use tagrasp_pipeline::segment::GeometricSegmenter;
    use tagrasp_pipeline::views::{ViewOptions, render_views};
    let (frame, views) =
        render_views(object, &ViewOptions::with_size(512), renderer).map_err(|e| e.to_string())?;
    let segmented = segment_and_label(
        object,
        &frame,
        &views,
        &GeometricSegmenter::default(),
        &OfflineLabeler,
    )
    .map_err(|e| e.to_string())?;
    Ok(segmented.vocabulary)
}

#[test]
fn dev_set_with_gt_parts_and_offline_reasoner() {
    let gt = gt_dir();
    let eval::GroundTruth { parts, tasks } = eval::load_dir(&gt).unwrap();
    let meshes = Catalogue::assets_dir().unwrap().join("ycb");
    let opts = LoadOptions {
        num_points: 10_000,
        ..LoadOptions::default()
    };
    let report = eval::run_eval(
        &parts,
        &tasks,
        &[],
        "ground truth",
        &OfflineReasoner,
        1,
        |name, g| {
            let object =
                load_object(&meshes.join(&g.mesh), name, &opts).map_err(|e| e.to_string())?;
            let vocabulary = eval::gt_vocabulary(g, &object.points);
            Ok((object.points, vocabulary))
        },
    )
    .unwrap();
    // The four Table I objects and the eight YCB objects outside Table I, loaded by path with
    // the ground truth's name as the category (none of the eight is in the catalogue).
    assert_eq!(report.combinations.len(), 41);
    assert!(report.mean.iou >= 0.90, "{}", report.table());
    assert!(report.mean.precision > 0.99);
    let json = serde_json::to_value(&report).unwrap();
    assert_eq!(json["format"], "tagrasp-eval/1");
}

#[test]
fn preference_file_binomial_test() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("prefs.json");
    std::fs::write(
        &path,
        r#"{"format": "tagrasp-preferences/1", "options": 5, "studies": [
            {"object": "mug", "task": "fill", "chose_best": 15, "responses": 20},
            {"object": "knife", "task": "cut", "chose_best": 4, "responses": 20}]}"#,
    )
    .unwrap();
    let results = Preferences::load(&path).unwrap().test();
    assert_eq!(results.len(), 3);
    assert!((results[0].p_value - 1.802e-7).abs() < 1e-9);
    // 4 of 20 is exactly chance: not significant.
    assert!(results[1].p_value > 0.5);
    assert_eq!((results[2].chose_best, results[2].responses), (19, 40));
    std::fs::write(&path, r#"{"format": "tagrasp-preferences/1", "options": 5, "studies": [{"object": "m", "task": "t", "chose_best": 21, "responses": 20}]}"#).unwrap();
    let err = Preferences::load(&path).unwrap_err().to_string();
    assert!(
        err.contains("prefs.json") && err.contains("21 of 20"),
        "{err}"
    );
}

#[test]
fn dev_set_with_the_default_pipeline_reaches_the_target() {
    use tagrasp_render::{AdapterPreference, HeadlessRenderer, create_headless_context};
    let context = create_headless_context(AdapterPreference::Cpu).unwrap();
    let renderer = HeadlessRenderer::new(&context).unwrap();
    let gt = gt_dir();
    let eval::GroundTruth { parts, tasks } = eval::load_dir(&gt).unwrap();
    let meshes = Catalogue::assets_dir().unwrap().join("ycb");
    let opts = LoadOptions::default();
    let report = eval::run_eval(
        &parts,
        &tasks,
        &[],
        "pipeline",
        &OfflineReasoner,
        1,
        |name, g| {
            let object =
                load_object(&meshes.join(&g.mesh), name, &opts).map_err(|e| e.to_string())?;
            let vocabulary = predicted_vocabulary(&object, &renderer)?;
            Ok((object.points, vocabulary))
        },
    )
    .unwrap();
    println!("{}", report.table());
    assert_eq!(report.combinations.len(), 41);
    // The four Table I objects of the set, on which the default segmenter was developed.
    let table_i: Vec<_> = report
        .combinations
        .iter()
        .filter(|c| ["mug", "knife", "hammer", "spoon"].contains(&c.object.as_str()))
        .collect();
    assert_eq!(table_i.len(), 22);
    let table_i_iou = table_i.iter().map(|c| c.metrics.iou).sum::<f64>() / table_i.len() as f64;
    assert!(table_i_iou >= 0.80, "{}", report.table());
    // Measured: 0.920 over the 41 combinations (the aim of issue 26 is 0.90).
    assert!(report.mean.iou >= 0.91, "{}", report.table());
}

/// g* of the default scoring on the 41 combinations with the default pipeline's predicted parts
/// (GPU views, geometric segmenter, offline labeler and reasoner) and the bundled archives: the
/// figure a user gets from `tagrasp eval --grasps`.
#[test]
fn g_star_lies_in_the_grasp_region_with_the_predicted_parts() {
    use tagrasp_pipeline::archive::json;
    use tagrasp_pipeline::score::Scoring;
    use tagrasp_render::{AdapterPreference, HeadlessRenderer, create_headless_context};
    let context = create_headless_context(AdapterPreference::Cpu).unwrap();
    let renderer = HeadlessRenderer::new(&context).unwrap();
    let eval::GroundTruth { parts, tasks } = eval::load_dir(&gt_dir()).unwrap();
    let assets = Catalogue::assets_dir().unwrap();
    let opts = LoadOptions::default();
    let report = eval::run_grasp_eval(
        &parts,
        &tasks,
        &[],
        "pipeline",
        &OfflineReasoner,
        &Scoring::ALL,
        |name, g| {
            let object = load_object(&assets.join("ycb").join(&g.mesh), name, &opts)
                .map_err(|e| e.to_string())?;
            let vocabulary = predicted_vocabulary(&object, &renderer)?;
            let archive = json::read(&assets.join(format!("archives/{name}.json")))
                .map_err(|e| e.to_string())?;
            Ok((object, vocabulary, archive))
        },
    )
    .unwrap();
    println!("{}", report.table());
    let default = report.summary(Scoring::default()).unwrap();
    assert_eq!(default.combinations, 41);
    // Measured: 40 of 41 (the paper's score, threshold and lexicographic 34); the aim
    // (issue 26) is 90 %.
    assert!(
        default.in_region >= 40,
        "g* in the grasp region for {} of 41 with the default scoring\n{}",
        default.in_region,
        report.table()
    );
}
