//! The default segmenter and offline labeler on the Table I objects outside the development
//! set (no ground truth here): each is a partition of two to five parts, and its parts (label, share of the points,
//! extent along the object's first principal axis) are printed for inspection.

mod segment_support;

use segment_support::{load_object, point_views, vocabulary_of};
use tagrasp_pipeline::PcaFrame;
use tagrasp_pipeline::segment::{GeometricSegmenter, Segmenter};

/// The Table I objects that the development set's ground truth does not cover.
const OTHER_TABLE_I: [&str; 8] = [
    "screwdriver",
    "powerdrill",
    "bowl",
    "pitcher",
    "marker",
    "spatula",
    "fork",
    "scissors",
];

#[test]
fn other_table_i_objects_split_into_a_few_parts() {
    for name in OTHER_TABLE_I {
        let object = load_object(name, 20_000);
        let vocabulary = vocabulary_of(&object);
        vocabulary
            .validate(object.points.len())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let frame = PcaFrame::from_points(&object.points).unwrap();
        let pca_from_object = frame.object_from_pca.inverse();
        let x: Vec<f32> = object
            .points
            .iter()
            .map(|p| (pca_from_object * p).x)
            .collect();
        let (lo, hi) = x
            .iter()
            .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        let length = (hi - lo).max(1e-6);
        let mut parts = Vec::new();
        for (l, label) in vocabulary.labels.iter().enumerate() {
            let xs: Vec<f32> = vocabulary
                .point_label
                .iter()
                .zip(&x)
                .filter(|(p, _)| **p as usize == l)
                .map(|(_, v)| (v - lo) / length)
                .collect();
            let (a, b) = xs
                .iter()
                .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
            parts.push(format!(
                "{label} {:.1} % [{a:.2}, {b:.2}]",
                100.0 * xs.len() as f32 / x.len() as f32
            ));
        }
        let views = point_views(&object, &frame, 160);
        let start = std::time::Instant::now();
        let segments = GeometricSegmenter::default()
            .segment(&object, &frame, &views)
            .unwrap()
            .segments
            .len();
        let ms = start.elapsed().as_secs_f64() * 1e3;
        println!(
            "{name}: {} ({segments} segments in {ms:.0} ms, this profile)",
            parts.join("; ")
        );
        // Every Table I object has two to five parts (handle and working end at least).
        assert!(
            (2..=5).contains(&vocabulary.labels.len()),
            "{name}: {:?}",
            vocabulary.labels
        );
    }
}
