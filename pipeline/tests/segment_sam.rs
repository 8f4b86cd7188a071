//! The SAM backend end to end with weights the test creates (seeded random values through a
//! candle VarMap): shapes, mask counts, NMS and errors. No download.
#![cfg(feature = "sam")]

use tagrasp_pipeline::segment::amg::mask_iou;
use tagrasp_pipeline::segment::sam::{SamOptions, SamSegmenter, SamVariant, random_var_map};
use tagrasp_pipeline::segment::{SegmentError, SegmentRegion, Segmenter};
use tagrasp_pipeline::view::NO_POINT;
use tagrasp_pipeline::{Object, OrthoCamera, PcaFrame, ViewImage};

/// MobileSAM weights with seeded random values, saved as safetensors (so that the test goes
/// through the file loader).
fn random_weights(path: &std::path::Path) {
    random_var_map(SamVariant::MobileSam, 5)
        .unwrap()
        .save(path)
        .unwrap();
}

/// A 48x48 view of a bright disc and a darker bar, with point ids on them.
fn view() -> ViewImage {
    let (w, h) = (48u32, 48u32);
    let mut rgba = vec![0u8; (w * h * 4) as usize];
    let mut point_id = vec![NO_POINT; (w * h) as usize];
    let mut depth = vec![f32::INFINITY; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let px = (y * w + x) as usize;
            let disc = (x as f32 - 16.0).powi(2) + (y as f32 - 20.0).powi(2) < 100.0;
            let bar = (28..44).contains(&x) && (18..24).contains(&y);
            if disc || bar {
                let g = if disc { 220 } else { 120 };
                rgba[px * 4..px * 4 + 4].copy_from_slice(&[g, g, g, 255]);
                point_id[px] = px as u32;
                depth[px] = 1.0;
            }
        }
    }
    let camera = OrthoCamera {
        camera_from_object: nalgebra::Isometry3::identity(),
        half_extent_m: [0.1, 0.1],
        near_m: 0.01,
        far_m: 2.0,
        width: w,
        height: h,
    };
    ViewImage {
        name: "front".into(),
        camera,
        rgba,
        depth,
        point_id,
    }
}

#[test]
fn sam_path_runs_with_generated_weights() {
    let dir = tempfile::tempdir().unwrap();
    let weights = dir.path().join("mobile_sam_random.safetensors");
    random_weights(&weights);
    let options = SamOptions {
        points_per_side: 4,
        pred_iou_threshold: f32::NEG_INFINITY,
        stability_threshold: 0.0,
        min_area_fraction: 0.0,
        nms_iou_threshold: 0.7,
        ..SamOptions::default()
    };
    let sam = SamSegmenter::load(&weights, SamVariant::MobileSam, options.clone()).unwrap();
    let view = view();
    let prompts_on_object = tagrasp_pipeline::segment::amg::prompt_grid(4)
        .iter()
        .filter(|(x, y)| {
            view.point_at((x * 48.0) as u32, (y * 48.0) as u32)
                .is_some()
        })
        .count();
    assert!(prompts_on_object >= 2);
    let masks = sam.view_masks(&view).unwrap();
    assert!(
        masks.len() <= 3 * prompts_on_object,
        "{} masks",
        masks.len()
    );
    for (i, m) in masks.iter().enumerate() {
        assert_eq!(m.pixels.len(), 48 * 48);
        assert!(m.area() > 0);
        assert!(
            m.pixels
                .iter()
                .zip(&view.point_id)
                .all(|(&on, &id)| !on || id != NO_POINT),
            "masks stay on the object"
        );
        for other in &masks[..i] {
            assert!(
                mask_iou(&m.pixels, &other.pixels) <= 0.7,
                "NMS leaves no overlapping pair"
            );
        }
    }
    // The same through the Segmenter trait: one segment per mask, deterministic.
    let object = Object::default();
    let frame = PcaFrame::from_points(&[
        nalgebra::Point3::new(0.0, 0.0, 0.0),
        nalgebra::Point3::new(1.0, 0.0, 0.0),
        nalgebra::Point3::new(0.0, 1.0, 0.1),
    ])
    .unwrap();
    let segmentation = sam
        .segment(&object, &frame, std::slice::from_ref(&view))
        .unwrap();
    assert_eq!(segmentation.segments.len(), masks.len());
    for (s, m) in segmentation.segments.iter().zip(&masks) {
        let SegmentRegion::Masks(v) = &s.region else {
            panic!("SAM gives masks")
        };
        assert_eq!(v[0].pixels, m.pixels);
    }
    // The in-memory random weights are the file's: the same masks.
    let in_memory =
        SamSegmenter::with_random_weights(SamVariant::MobileSam, 5, options.clone()).unwrap();
    assert_eq!(in_memory.view_masks(&view).unwrap(), masks);
    // Without NMS there are at least as many masks.
    let loose = SamSegmenter::load(
        &weights,
        SamVariant::MobileSam,
        SamOptions {
            nms_iou_threshold: 1.0,
            ..options
        },
    )
    .unwrap();
    assert!(loose.view_masks(&view).unwrap().len() >= masks.len());
    assert!(matches!(
        sam.segment(&object, &frame, &[]),
        Err(SegmentError::NoViews(_))
    ));
}

#[test]
fn bad_weights_are_named_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("not_weights.safetensors");
    std::fs::write(&path, b"hello").unwrap();
    let err = SamSegmenter::load(&path, SamVariant::MobileSam, SamOptions::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("not_weights.safetensors"), "{err}");
    let err = SamSegmenter::load(
        &dir.path().join("missing.safetensors"),
        SamVariant::VitB,
        SamOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("missing.safetensors"), "{err}");
}
