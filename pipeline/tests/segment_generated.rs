//! The default segmenter and offline labeler on generated composite objects
//! (`tagrasp_pipeline::generate`), whose part labels are exact by construction: part IoU per
//! family, and the partition invariant on every object.

mod segment_support;

use segment_support::vocabulary_of;
use std::collections::BTreeMap;
use tagrasp_pipeline::eval::part_ious;
use tagrasp_pipeline::generate::{Family, GenerateOptions, Generated, generate};

/// The least mean part IoU of each family: its measured figure less 0.02 (the objects are
/// seeded, so a drop below it is a change in the segmenter or labeler). Measured: hammer 0.968,
/// screwdriver 0.866, bottle 0.953, mug 0.946, knife 0.977, pliers 0.901, lid 0.981, spray
/// bottle 0.871 (0.933 over all). The aim (issue 26) is 0.85 for every family.
const LEAST_FAMILY_IOU: &[(Family, f64)] = &[
    (Family::Hammer, 0.948),
    (Family::Screwdriver, 0.846),
    (Family::Bottle, 0.933),
    (Family::Mug, 0.926),
    (Family::Knife, 0.957),
    (Family::Pliers, 0.881),
    (Family::Lid, 0.961),
    (Family::SprayBottle, 0.851),
];

/// Objects per family: 8 families, 200 objects.
const PER_FAMILY: u64 = 25;

/// Mean part IoU of one generated object as the default segmenter and labeler split it; checks
/// the partition invariant on the way.
fn part_iou(g: &Generated) -> f64 {
    let vocabulary = vocabulary_of(&g.object);
    vocabulary
        .validate(g.object.points.len())
        .unwrap_or_else(|e| panic!("{:?} {}: {e}", g.family, g.seed));
    assert_eq!(vocabulary.point_label.len(), g.object.points.len());
    assert!(
        vocabulary
            .point_label
            .iter()
            .all(|&l| (l as usize) < vocabulary.labels.len()),
        "{:?} {}: every point has exactly one label",
        g.family,
        g.seed
    );
    let matches = part_ious(
        &g.parts,
        &g.point_part,
        &vocabulary.labels,
        &vocabulary.point_label,
    );
    matches.iter().map(|m| m.iou).sum::<f64>() / matches.len() as f64
}

#[test]
fn generated_objects_segment_into_their_parts() {
    let mut per_family: BTreeMap<Family, Vec<f64>> = BTreeMap::new();
    let mut count = 0;
    for family in Family::ALL {
        for seed in 0..PER_FAMILY {
            // Every other object with 0.5 mm of noise on its points.
            let options = GenerateOptions {
                num_points: 6_000,
                noise_m: if seed % 2 == 1 { 0.0005 } else { 0.0 },
            };
            let g = generate(family, seed, &options);
            let iou = part_iou(&g);
            if iou < 0.7 {
                println!("{family:?} seed {seed}: part IoU {iou:.3}");
            }
            per_family.entry(family).or_default().push(iou);
            count += 1;
        }
    }
    assert!(count >= 200, "{count} objects");
    let mut failures = Vec::new();
    for (family, ious) in &per_family {
        let mean = ious.iter().sum::<f64>() / ious.len() as f64;
        let least = ious.iter().copied().fold(1.0, f64::min);
        println!(
            "{family:?}: mean part IoU {mean:.3} (least {least:.3}) over {} objects",
            ious.len()
        );
        let least_allowed = LEAST_FAMILY_IOU
            .iter()
            .find(|(f, _)| f == family)
            .map_or(1.0, |&(_, v)| v);
        if mean < least_allowed {
            failures.push(format!("{family:?} {mean:.3} < {least_allowed}"));
        }
    }
    assert!(
        failures.is_empty(),
        "families below their floor: {failures:?}"
    );
    let all: Vec<f64> = per_family.values().flatten().copied().collect();
    let mean = all.iter().sum::<f64>() / all.len() as f64;
    println!("all families: mean part IoU {mean:.3}");
    assert!(
        mean >= 0.92,
        "mean part IoU over the families {mean:.3} < 0.92"
    );
}

/// Fifty other seeds per family (100-149) that no rule was checked on, against the aim of 0.85
/// per family; run by hand (`-- --ignored --nocapture`). Measured: hammer 0.971, screwdriver
/// 0.889, bottle 0.934, mug 0.944, knife 0.954, pliers 0.904, lid 0.971, spray bottle 0.864.
#[test]
#[ignore = "a by-hand check on seeds the default test does not use"]
fn generated_objects_of_other_seeds_segment_into_their_parts() {
    let mut failures = Vec::new();
    for family in Family::ALL {
        let ious: Vec<f64> = (100..150u64)
            .map(|seed| {
                let options = GenerateOptions {
                    num_points: 6_000,
                    noise_m: if seed % 2 == 1 { 0.0005 } else { 0.0 },
                };
                part_iou(&generate(family, seed, &options))
            })
            .collect();
        let mean = ious.iter().sum::<f64>() / ious.len() as f64;
        println!("{family:?}: mean part IoU {mean:.3} over seeds 100-149");
        if mean < 0.85 {
            failures.push(format!("{family:?} {mean:.3}"));
        }
    }
    assert!(failures.is_empty(), "below 0.85: {failures:?}");
}
