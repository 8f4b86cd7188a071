//! The offline reasoner on the development set, with the ground-truth parts as the segmentation:
//! this measures the reasoner alone (the paper's weighted IoU of the predicted grasp region).

use nalgebra::Point3;
use rand::{Rng as _, SeedableRng as _};
use std::path::PathBuf;
use tagrasp_pipeline::eval::{self, PartRegions, TaskRegions};
use tagrasp_pipeline::reason::offline::OfflineReasoner;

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
    let parts = PartRegions::load(&gt.join("parts.json")).unwrap();
    let tasks = TaskRegions::load(&gt.join("tasks.json")).unwrap();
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
    assert_eq!(report.combinations.len(), 22);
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
    assert!(report.mean.iou >= 0.85, "weighted IoU {}", report.mean.iou);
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
