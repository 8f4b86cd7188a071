//! The default segmenter + offline labeler + projection on the bundled objects, against the
//! development set's ground-truth parts.

mod segment_support;

use rand::SeedableRng as _;
use segment_support::*;
use tagrasp_pipeline::eval::{PartRegions, part_ious};
use tagrasp_pipeline::label::lexicon::same_part;

#[test]
fn dev_set_part_iou_and_names() {
    let gt = PartRegions::load(&repo_root().join("assets/gt/parts.json"))
        .expect("gt/parts.json");
    let mut ious = Vec::new();
    let mut named = 0usize;
    for (name, gt_object) in &gt.objects {
        let object = load_object(name, 20_000);
        let vocabulary = vocabulary_of(&object);
        vocabulary.validate(object.points.len()).unwrap();
        let gt_part = gt_object.label_points(&object.points);
        for s in part_ious(
            &gt_object
                .parts
                .iter()
                .map(|p| p.name.clone())
                .collect::<Vec<_>>(),
            &gt_part,
            &vocabulary.labels,
            &vocabulary.point_label,
        ) {
            let label = s.best_label.clone().unwrap_or_default();
            println!("{name}: gt {} -> {label} IoU {:.3}", s.gt_part, s.iou);
            ious.push(s.iou);
            named += usize::from(same_part(&label, &s.gt_part));
        }
    }
    let mean = ious.iter().sum::<f64>() / ious.len() as f64;
    let named_share = named as f64 / ious.len() as f64;
    println!(
        "mean part IoU {mean:.3}, named {named_share:.2} of {} parts",
        ious.len()
    );
    assert!(ious.len() >= 9, "dev set has parts");
    assert!(mean >= 0.80, "mean part IoU {mean:.3} < 0.80");
    assert!(
        named_share >= 0.80,
        "only {named_share:.2} of the parts named as the ground truth"
    );
}

/// `object`'s points written to a bare XYZ file in `dir` (each coordinate moved by Gaussian noise
/// of `noise_m`, drawn from `rng` even when it is 0) and read back: the loader estimates and
/// orients the normals, as for a scan.
fn as_bare_cloud(
    object: &tagrasp_pipeline::Object,
    dir: &std::path::Path,
    noise_m: f32,
    rng: &mut rand_chacha::ChaCha8Rng,
) -> tagrasp_pipeline::Object {
    use rand_distr::Distribution as _;
    let path = dir.join(format!("{}.xyz", object.name));
    let text: String = object
        .points
        .iter()
        .map(|p| {
            p.coords.map(|c| {
                let z: f32 = rand_distr::StandardNormal.sample(rng);
                c + noise_m * z
            })
        })
        .map(|p| format!("{} {} {}\n", p.x, p.y, p.z))
        .collect();
    std::fs::write(&path, text).unwrap();
    let opts = tagrasp_pipeline::input::LoadOptions {
        num_points: 20_000,
        ..Default::default()
    };
    tagrasp_pipeline::input::load_object(&path, &object.name, &opts).unwrap()
}

/// Mean part IoU of the development set's objects given as `points` of each mesh (the rest as
/// the default segmenter and labeler make them).
fn dev_set_mean_iou(objects: impl Fn(&str) -> tagrasp_pipeline::Object) -> f64 {
    let gt = PartRegions::load(&repo_root().join("assets/gt/parts.json"))
        .expect("gt/parts.json");
    let mut ious = Vec::new();
    for (name, gt_object) in &gt.objects {
        let object = objects(name);
        let vocabulary = vocabulary_of(&object);
        let gt_part = gt_object.label_points(&object.points);
        let names: Vec<String> = gt_object.parts.iter().map(|p| p.name.clone()).collect();
        for s in part_ious(
            &names,
            &gt_part,
            &vocabulary.labels,
            &vocabulary.point_label,
        ) {
            println!(
                "{name}: gt {} -> {:?} IoU {:.3}",
                s.gt_part, s.best_label, s.iou
            );
            ious.push(s.iou);
        }
    }
    ious.iter().sum::<f64>() / ious.len() as f64
}

#[test]
fn dev_set_as_point_clouds_without_normals_segments_as_well_as_the_meshes() {
    // The meshes' sample points written as bare XYZ files, as sampled and with 0.5 mm of noise:
    // the loader estimates and orients the normals (a mug's inner wall must face inwards for its
    // rim to be found). Measured: 0.964 and 0.957, meshes 0.964; normals oriented away from the
    // centroid gave 0.749 without noise.
    let dir = tempfile::tempdir().unwrap();
    let from_cloud = |name: &str, noise_m: f32| {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        as_bare_cloud(&load_object(name, 20_000), dir.path(), noise_m, &mut rng)
    };
    let cloud = dev_set_mean_iou(|name| from_cloud(name, 0.0));
    let noisy = dev_set_mean_iou(|name| from_cloud(name, 0.0005));
    let mesh = dev_set_mean_iou(|name| load_object(name, 20_000));
    println!(
        "mean part IoU: point clouds {cloud:.3}, with 0.5 mm noise {noisy:.3}, meshes {mesh:.3}"
    );
    assert!(
        cloud >= mesh - 0.05,
        "point clouds {cloud:.3} vs meshes {mesh:.3}"
    );
    assert!(
        noisy >= mesh - 0.05,
        "point clouds with 0.5 mm noise {noisy:.3} vs meshes {mesh:.3}"
    );
}

#[test]
fn every_bundled_object_segments_as_a_point_cloud_as_from_its_mesh() {
    // The same points, once with the mesh's normals and once as a bare XYZ file (as sampled, and
    // with 0.5 mm of noise): the labels must agree point by point, by name.
    let dir = tempfile::tempdir().unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    for ((name, _), noise_m) in bundled_objects()
        .into_iter()
        .flat_map(|o| [(o.clone(), 0.0f32), (o, 0.0005)])
    {
        let object = load_object(&name, 20_000);
        let cloud = as_bare_cloud(&object, dir.path(), noise_m, &mut rng);
        assert_eq!(cloud.points.len(), object.points.len());
        let from_mesh = vocabulary_of(&object);
        let from_cloud = vocabulary_of(&cloud);
        let same = from_mesh
            .point_label
            .iter()
            .zip(&from_cloud.point_label)
            .filter(|(a, b)| from_mesh.labels[**a as usize] == from_cloud.labels[**b as usize])
            .count();
        let share = same as f64 / object.points.len() as f64;
        println!(
            "{name} (noise {noise_m} m): mesh {:?} cloud {:?} agree {share:.3}",
            from_mesh.labels, from_cloud.labels
        );
        // Measured: at least 0.999 as sampled; with noise at least 0.994, but 0.872 for the
        // scissors (the rims of their finger holes).
        let least = if noise_m > 0.0 { 0.85 } else { 0.99 };
        assert!(
            share >= least,
            "{name} (noise {noise_m} m): {share:.3} agree"
        );
    }
}

#[test]
fn every_bundled_object_is_a_partition() {
    for (name, _) in bundled_objects() {
        let object = load_object(&name, 5_000);
        let vocabulary = vocabulary_of(&object);
        vocabulary
            .validate(object.points.len())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(!vocabulary.labels.is_empty());
        println!(
            "{name}: {:?} {:?}",
            vocabulary.labels,
            vocabulary.points_per_label()
        );
    }
}

#[test]
fn segmentation_is_deterministic() {
    let object = load_object("mug", 5_000);
    assert_eq!(vocabulary_of(&object), vocabulary_of(&object));
}
