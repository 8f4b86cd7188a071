//! Export of the annotated segmentation: PLY round trips, vocabulary.json, view PNGs; projection
//! of 2D masks with votes.

mod segment_support;

use segment_support::*;
use tagrasp_pipeline::export::draw::{draw_numbered, write_view_segments};
use tagrasp_pipeline::export::label_colour;
use tagrasp_pipeline::export::segmentation::{
    PlyEncoding, SegmentationCloud, read_vocabulary, write_vocabulary,
};
use tagrasp_pipeline::project::{ProjectError, project};
use tagrasp_pipeline::segment::{
    GeometricSegmenter, NO_SEGMENT, Segment, SegmentRegion, Segmentation, Segmenter, ViewMask,
    segment_masks,
};
use tagrasp_pipeline::{PcaFrame, Vocabulary};

fn mug_vocabulary() -> (tagrasp_pipeline::Object, Vocabulary) {
    let object = load_object("mug", 3_000);
    let frame = PcaFrame::from_points(&object.points).unwrap();
    let seg = GeometricSegmenter::default()
        .segment(&object, &frame, &[])
        .unwrap();
    let labels: Vec<String> = (0..seg.segments.len())
        .map(|i| format!("part {i}"))
        .collect();
    let vocabulary = project(&object, &[], &seg, &labels).unwrap();
    (object, vocabulary)
}

#[test]
fn ply_round_trips_in_both_encodings() {
    let (object, vocabulary) = mug_vocabulary();
    let cloud = SegmentationCloud::new(&object, &vocabulary).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for encoding in [PlyEncoding::BinaryLittleEndian, PlyEncoding::Ascii] {
        let path = dir.path().join(format!("{encoding:?}.ply"));
        cloud.write(&path, encoding).unwrap();
        let back = SegmentationCloud::read(&path).unwrap();
        assert_eq!(back, cloud, "{encoding:?}");
        assert_eq!(back.colours[0], label_colour(back.labels[0] as usize));
    }
    let bytes = cloud.to_ply(PlyEncoding::BinaryLittleEndian);
    let header_end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .unwrap()
        + 11;
    assert_eq!(
        bytes.len() - header_end,
        object.points.len() * 31,
        "31 bytes per vertex"
    );
    // A truncated file is a clear error naming the problem.
    let path = dir.path().join("cut.ply");
    std::fs::write(&path, &bytes[..bytes.len() - 5]).unwrap();
    let err = SegmentationCloud::read(&path).unwrap_err().to_string();
    assert!(
        err.contains("cut.ply") && err.contains("truncated"),
        "{err}"
    );
    std::fs::write(&path, b"not a ply").unwrap();
    assert!(SegmentationCloud::read(&path).is_err());
}

#[test]
fn vocabulary_json_round_trips() {
    let (object, vocabulary) = mug_vocabulary();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("vocabulary.json");
    write_vocabulary(&path, &object.name, &vocabulary).unwrap();
    let tagrasp_pipeline::export::segmentation::VocabularySummary {
        object: name,
        labels,
        points_per_label: counts,
    } = read_vocabulary(&path).unwrap();
    assert_eq!(name, "mug");
    assert_eq!(labels, vocabulary.labels);
    assert_eq!(counts, vocabulary.points_per_label());
    assert_eq!(counts.iter().sum::<usize>(), object.points.len());
}

#[test]
fn view_pngs_show_the_labels_in_their_colours() {
    let (object, vocabulary) = mug_vocabulary();
    let frame = PcaFrame::from_points(&object.points).unwrap();
    let views = point_views(&object, &frame, 128);
    let dir = tempfile::tempdir().unwrap();
    let paths = write_view_segments(dir.path(), &views, &vocabulary).unwrap();
    assert_eq!(paths.len(), views.len());
    let img = image::open(&paths[0]).unwrap().to_rgba8();
    assert_eq!((img.width(), img.height()), (128, 128));
    // Pixels showing a point carry a blend towards its label's colour; background stays empty.
    let view = &views[0];
    let mut tinted = 0;
    let mut shown = 0;
    for (px, &id) in view.point_id.iter().enumerate() {
        if id == u32::MAX {
            continue;
        }
        shown += 1;
        let c = label_colour(vocabulary.point_label[id as usize] as usize);
        let p = img.get_pixel(px as u32 % 128, px as u32 / 128).0;
        let towards = (0..3).all(|k| {
            let base = view.rgba[px * 4 + k] as i32;
            let target = c[k] as i32;
            (p[k] as i32 - base).signum() == (target - base).signum()
                || (p[k] as i32 - target).abs() < 40
        });
        tinted += usize::from(towards);
    }
    assert!(
        tinted as f64 > 0.8 * shown as f64,
        "{tinted} of {shown} pixels tinted"
    );
}

#[test]
fn masks_project_with_votes_and_fill_unseen_points() {
    let object = load_object("knife", 4_000);
    let frame = PcaFrame::from_points(&object.points).unwrap();
    let views = point_views(&object, &frame, 96);
    let pca_from_object = frame.object_from_pca.inverse();
    // Two masks per view split at PCA x = 0, and a weak wrong mask on the first view.
    let mut segments = Vec::new();
    for side in [false, true] {
        let masks: Vec<ViewMask> = views
            .iter()
            .enumerate()
            .map(|(vi, view)| ViewMask {
                view: vi,
                pixels: view
                    .point_id
                    .iter()
                    .map(|&id| {
                        id != u32::MAX
                            && ((pca_from_object * object.points[id as usize]).x > 0.0) == side
                    })
                    .collect(),
                score: 0.9,
            })
            .collect();
        segments.push(Segment {
            region: SegmentRegion::Masks(masks),
            hint: None,
        });
    }
    let wrong = ViewMask {
        view: 0,
        pixels: views[0].point_id.iter().map(|&id| id != u32::MAX).collect(),
        score: 0.2,
    };
    segments.push(Segment {
        region: SegmentRegion::Masks(vec![wrong]),
        hint: None,
    });
    let segmentation = Segmentation { segments };
    let labels = vec!["left".to_owned(), "right".to_owned(), "left".to_owned()];
    let vocabulary = project(&object, &views, &segmentation, &labels).unwrap();
    vocabulary.validate(object.points.len()).unwrap();
    assert_eq!(vocabulary.labels.len(), 2);
    let right = vocabulary.index_of("right").unwrap();
    let mut correct = 0;
    for (i, p) in object.points.iter().enumerate() {
        let is_right = (pca_from_object * p).x > 0.0;
        correct += usize::from((vocabulary.point_label[i] == right) == is_right);
    }
    assert!(
        correct as f64 > 0.97 * object.points.len() as f64,
        "{correct}"
    );
    // The drawing a labeler sees: every shown pixel belongs to a segment.
    let masks = segment_masks(object.points.len(), &views, &segmentation);
    let shown = views[1]
        .point_id
        .iter()
        .filter(|&&id| id != u32::MAX)
        .count();
    let covered = masks[1]
        .segment
        .iter()
        .filter(|&&s| s != NO_SEGMENT)
        .count();
    assert_eq!(shown, covered);
    let numbered = draw_numbered(&views[1], &masks[1], 3);
    assert_eq!(numbered.width(), 96);
    // Errors: label count mismatch, nothing labelled.
    assert_eq!(
        project(&object, &views, &segmentation, &labels[..1]).unwrap_err(),
        ProjectError::LabelCount {
            labels: 1,
            segments: 3
        }
    );
    let empty = Segmentation {
        segments: vec![Segment {
            region: SegmentRegion::Points(vec![]),
            hint: None,
        }],
    };
    assert!(matches!(
        project(&object, &views, &empty, &labels[..1]),
        Err(ProjectError::NothingLabelled(_))
    ));
}
