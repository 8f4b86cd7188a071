//! The offline reasoner and the scorings on the development set (41 combinations of 12
//! objects), with the ground-truth parts as the segmentation: this measures the reasoner alone
//! (the paper's weighted IoU of the predicted grasp region) and the ranking alone (g* in the
//! ground-truth grasp region).

use nalgebra::Point3;
use rand::{Rng as _, SeedableRng as _};
use std::path::PathBuf;
use tagrasp_pipeline::archive::json;
use tagrasp_pipeline::eval::{self, PartRegions, TaskRegions};
use tagrasp_pipeline::input::{LoadOptions, load_object};
use tagrasp_pipeline::reason::offline::OfflineReasoner;
use tagrasp_pipeline::score::Scoring;

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The ground-truth folder: `$TAGRASP_GT_DIR`, else the repository's `assets/gt`.
fn gt_dir() -> PathBuf {
    let mut candidates = Vec::new();
    if let Ok(d) = std::env::var("TAGRASP_GT_DIR") {
        candidates.push(PathBuf::from(d));
    }
    candidates.push(workspace().join("assets/gt"));
    candidates
        .iter()
        .find(|d| d.join("tasks.json").is_file())
        .cloned()
        .unwrap_or_else(|| panic!("no ground truth found in {candidates:?}; set TAGRASP_GT_DIR"))
}

/// 20,000 area-weighted samples of an STL mesh (seeded).
fn sample_stl(path: &std::path::Path, n: usize) -> Vec<Point3<f32>> {
    let mut file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mesh = stl_io::read_stl(&mut file).unwrap();
    let v: Vec<Point3<f32>> = mesh
        .vertices
        .iter()
        .map(|p| Point3::new(p[0], p[1], p[2]))
        .collect();
    let tris: Vec<[Point3<f32>; 3]> = mesh
        .faces
        .iter()
        .map(|f| f.vertices.map(|i| v[i]))
        .collect();
    let mut cumulative = Vec::with_capacity(tris.len());
    let mut total = 0.0f64;
    for [a, b, c] in &tris {
        total += f64::from((b - a).cross(&(c - a)).norm() * 0.5);
        cumulative.push(total);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    (0..n)
        .map(|_| {
            let r = rng.random::<f64>() * total;
            let t = cumulative.partition_point(|&c| c < r).min(tris.len() - 1);
            let [a, b, c] = tris[t];
            let (mut u, mut w) = (rng.random::<f32>(), rng.random::<f32>());
            if u + w > 1.0 {
                (u, w) = (1.0 - u, 1.0 - w);
            }
            a + (b - a) * u + (c - a) * w
        })
        .collect()
}

#[test]
fn offline_reasoner_on_the_dev_set_with_gt_parts() {
    let gt = gt_dir();
    let eval::GroundTruth { parts, tasks } = eval::load_dir(&gt).unwrap();
    let report = eval::run_eval(
        &parts,
        &tasks,
        &[],
        "ground truth",
        &OfflineReasoner,
        2,
        |_, gt_object| {
            let points = sample_stl(
                &workspace().join("assets/ycb").join(&gt_object.mesh),
                20_000,
            );
            let vocabulary = eval::gt_vocabulary(gt_object, &points);
            Ok((points, vocabulary))
        },
    )
    .unwrap();
    println!("{}", report.table());
    // The four Table I objects (22) and the eight YCB objects outside Table I (19).
    assert_eq!(report.combinations.len(), 41);
    assert_eq!(report.objects.len(), 12);
    // The ground-truth segmentation matches itself; a deterministic reasoner always agrees.
    assert!(
        report.objects.iter().all(|o| o.mean_iou > 0.999),
        "{:?}",
        report.objects
    );
    assert!(
        report
            .combinations
            .iter()
            .all(|c| c.agreement == 1.0 && c.runs == 2)
    );
    assert!(report.mean.iou >= 0.90, "weighted IoU {}", report.mean.iou);
    // Every answer holds a part that most people hold for that task (weight 1): the only
    // shortfall of the IoU is the weight below 1 that some parts get.
    assert!(
        report
            .combinations
            .iter()
            .all(|c| c.metrics.precision > 0.99),
        "{}",
        report.table()
    );
    // The bottles are poured by their body, never by the cap; the spray bottle is held by
    // its sprayer to spray.
    for (object, task, grasp) in [
        ("mustard_bottle", "pour", "body"),
        ("bleach_cleanser", "pour", "body"),
        ("windex_bottle", "spray", "sprayer"),
        ("medium_clamp", "clamp", "handles"),
        ("adjustable_wrench", "tighten", "handle"),
        ("phillips_screwdriver", "screw", "handle"),
        ("skillet_lid", "hand over", "handle"),
    ] {
        let c = report
            .combinations
            .iter()
            .find(|c| c.object == object && c.task == task)
            .unwrap_or_else(|| panic!("{object} / {task} is evaluated"));
        assert_eq!(c.grasp_label, grasp, "{object} / {task}");
    }
    // The Table I part of the set alone (parts.json, tasks.json).
    let table_i = eval::run_eval(
        &PartRegions::load(&gt.join("parts.json")).unwrap(),
        &TaskRegions::load(&gt.join("tasks.json")).unwrap(),
        &[],
        "ground truth",
        &OfflineReasoner,
        1,
        |_, g| {
            let points = sample_stl(&workspace().join("assets/ycb").join(&g.mesh), 5_000);
            Ok((points.clone(), eval::gt_vocabulary(g, &points)))
        },
    )
    .unwrap();
    assert_eq!(table_i.combinations.len(), 22);
    assert!(table_i.mean.iou >= 0.90, "{}", table_i.table());
    // One object only.
    let knife = eval::run_eval(
        &parts,
        &tasks,
        &["knife".to_owned()],
        "gt",
        &OfflineReasoner,
        1,
        |_, g| {
            let points = sample_stl(&workspace().join("assets/ycb").join(&g.mesh), 5_000);
            Ok((points.clone(), eval::gt_vocabulary(g, &points)))
        },
    )
    .unwrap();
    assert_eq!(knife.combinations.len(), 6);
    assert!(
        eval::run_eval(
            &parts,
            &tasks,
            &["teapot".to_owned()],
            "gt",
            &OfflineReasoner,
            1,
            |_, _| { Err("unused".to_owned()) }
        )
        .is_err()
    );
}

/// g* of every scoring on the 41 combinations, with the ground-truth parts as the segmentation
/// (so that the ranking is measured alone) and the offline reasoner's answers; the objects'
/// archives are the bundled ones (`assets/archives/<object>.json`, 10,000 evaluations on a
/// table, seed 0).
#[test]
fn g_star_lies_in_the_grasp_region_with_the_default_scoring() {
    let gt = gt_dir();
    let eval::GroundTruth { parts, tasks } = eval::load_dir(&gt).unwrap();
    let opts = LoadOptions::default();
    let report = eval::run_grasp_eval(
        &parts,
        &tasks,
        &[],
        "ground truth",
        &OfflineReasoner,
        &Scoring::ALL,
        |name, g| {
            let object = load_object(&workspace().join("assets/ycb").join(&g.mesh), name, &opts)
                .map_err(|e| e.to_string())?;
            let vocabulary = eval::gt_vocabulary(g, &object.points);
            let archive = json::read(&workspace().join(format!("assets/archives/{name}.json")))
                .map_err(|e| e.to_string())?;
            Ok((object, vocabulary, archive))
        },
    )
    .unwrap();
    println!("{}", report.table());
    let default = report.summary(Scoring::default()).unwrap();
    let paper = report.summary(Scoring::Paper).unwrap();
    assert_eq!(default.combinations, 41);
    assert_eq!(default.with_best, 41, "every combination has a g*");
    assert!(
        default.in_region_share >= 0.90,
        "g* in the grasp region for {} of 41 with the default scoring\n{}",
        default.in_region,
        report.table()
    );
    // The default is the measured best of the scorings, and keeps g* farther from L_task
    // than the paper's score, whose force term decides alone.
    for s in &report.summaries {
        assert!(
            default.in_region >= s.in_region,
            "{:?} puts more g* in the region ({} vs {})",
            s.scoring,
            s.in_region,
            default.in_region
        );
    }
    assert!(
        default.mean_d_task_m > paper.mean_d_task_m,
        "mean d_task {} (default) vs {} (paper)",
        default.mean_d_task_m,
        paper.mean_d_task_m
    );
}
