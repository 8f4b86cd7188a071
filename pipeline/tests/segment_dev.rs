//! The default segmenter + offline labeler + projection on the bundled objects, against the
//! development set's ground-truth parts.

mod segment_support;

use rand::SeedableRng as _;
use segment_support::*;
use tagrasp_pipeline::label::lexicon::same_part;

/// The least part IoU of any development object (see `dev_set_part_iou_and_names`).
const LEAST_OBJECT_IOU: f64 = 0.85;

/// Mean part IoU of one object's ground-truth parts.
fn object_iou(matches: &[tagrasp_pipeline::eval::PartMatch]) -> f64 {
    matches.iter().map(|m| m.iou).sum::<f64>() / matches.len().max(1) as f64
}

#[test]
fn dev_set_part_iou_and_names() {
    // The twelve development objects (the four Table I objects of parts.json and the eight of
    // extra-parts.json), each loaded from its mesh with its gt name as the category.
    let mut per_object = Vec::new();
    let mut named = 0usize;
    let mut parts = 0usize;
    for d in dev_set(20_000) {
        let vocabulary = vocabulary_of(&d.object);
        vocabulary.validate(d.object.points.len()).unwrap();
        let matches = dev_part_ious(&d.object, &d.gt, &vocabulary);
        for s in &matches {
            let label = s.best_label.clone().unwrap_or_default();
            println!("{}: gt {} -> {label} IoU {:.3}", d.name, s.gt_part, s.iou);
            named += usize::from(same_part(&label, &s.gt_part));
            parts += 1;
        }
        per_object.push((d.name, object_iou(&matches)));
    }
    let mean = per_object.iter().map(|(_, v)| v).sum::<f64>() / per_object.len() as f64;
    let original: Vec<f64> = per_object
        .iter()
        .filter(|(n, _)| ["mug", "knife", "hammer", "spoon"].contains(&n.as_str()))
        .map(|(_, v)| *v)
        .collect();
    let original_mean = original.iter().sum::<f64>() / original.len() as f64;
    let named_share = named as f64 / parts as f64;
    println!(
        "part IoU per object {per_object:.3?}; mean {mean:.3}, the four of parts.json \
         {original_mean:.3}; named {named_share:.2} of {parts} parts"
    );
    assert_eq!(
        per_object.len(),
        12,
        "the development set has twelve objects"
    );
    assert_eq!(original.len(), 4);
    // Measured: 0.936 mean, every object at least 0.86 (the phillips screwdriver, whose 10 mm
    // tip is cut 4 mm short); the spring clamps 0.93 and 0.92, cut at their pivot's hub. The
    // aim (issue 26) is at least 0.75 each and 0.90 mean.
    for (name, iou) in &per_object {
        assert!(
            *iou >= LEAST_OBJECT_IOU,
            "{name}: part IoU {iou:.3} < {LEAST_OBJECT_IOU}"
        );
    }
    assert!(mean >= 0.93, "mean part IoU {mean:.3} < 0.93");
    assert!(
        original_mean >= 0.90,
        "mean part IoU of parts.json's objects {original_mean:.3} < 0.90"
    );
    assert!(
        named_share >= 0.95,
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

/// Mean part IoU (per object, then over the objects) of the twelve development objects, each
/// given as `objects(its mesh's sample points)` (the rest as the default segmenter and labeler
/// make them).
fn dev_set_mean_iou(
    objects: impl Fn(&tagrasp_pipeline::Object) -> tagrasp_pipeline::Object,
) -> f64 {
    let set = dev_set(20_000);
    let mut sum = 0.0;
    for d in &set {
        let object = objects(&d.object);
        let vocabulary = vocabulary_of(&object);
        let matches = dev_part_ious(&object, &d.gt, &vocabulary);
        let iou = object_iou(&matches);
        println!("{}: {iou:.3} {matches:?}", d.name);
        sum += iou;
    }
    sum / set.len() as f64
}

#[test]
fn dev_set_as_point_clouds_without_normals_segments_as_well_as_the_meshes() {
    // The meshes' sample points written as bare XYZ files, as sampled and with 0.5 mm of noise:
    // the loader estimates and orients the normals (a mug's inner wall must face inwards for its
    // rim to be found). Measured: 0.936 as sampled, with noise and as meshes.
    let dir = tempfile::tempdir().unwrap();
    let from_cloud = |object: &tagrasp_pipeline::Object, noise_m: f32| {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        as_bare_cloud(object, dir.path(), noise_m, &mut rng)
    };
    let cloud = dev_set_mean_iou(|o| from_cloud(o, 0.0));
    let noisy = dev_set_mean_iou(|o| from_cloud(o, 0.0005));
    let mesh = dev_set_mean_iou(Clone::clone);
    println!(
        "mean part IoU: point clouds {cloud:.3}, with 0.5 mm noise {noisy:.3}, meshes {mesh:.3}"
    );
    assert!(
        noisy >= 0.92,
        "point clouds with 0.5 mm noise: {noisy:.3} < 0.92"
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

#[test]
fn the_dev_set_segments_alike_whatever_the_sampling() {
    // Six samplings of each mesh (10k to 40k points, other seeds than the other tests').
    // Measured: the least object-sampling 0.801 (the large clamp, 0.80-0.93: where its hub is
    // cut decides whether its loop's rear walls come off as slivers), mean 0.936.
    let samplings = [
        (10_000, 1),
        (20_000, 2),
        (20_000, 3),
        (40_000, 4),
        (15_000, 5),
        (20_000, 0),
    ];
    let mut all = Vec::new();
    for d in dev_set(1_000) {
        let path = repo_root().join("assets/ycb").join(&d.gt.mesh);
        for (num_points, seed) in samplings {
            let opts = tagrasp_pipeline::input::LoadOptions {
                num_points,
                seed,
                ..tagrasp_pipeline::input::LoadOptions::default()
            };
            let object = tagrasp_pipeline::input::load_object(&path, &d.name, &opts).unwrap();
            let iou = object_iou(&dev_part_ious(&object, &d.gt, &vocabulary_of(&object)));
            assert!(
                iou >= 0.78,
                "{} with {num_points} points, seed {seed}: part IoU {iou:.3} < 0.78",
                d.name
            );
            all.push(iou);
        }
    }
    let mean = all.iter().sum::<f64>() / all.len() as f64;
    println!("mean part IoU over six samplings of each object: {mean:.3}");
    assert!(mean >= 0.92, "mean part IoU {mean:.3} < 0.92");
}
