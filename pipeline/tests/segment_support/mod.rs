//! Test helpers for the segmentation tests: YCB meshes sampled into points, CPU point views.
#![allow(dead_code)]

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use std::path::PathBuf;
use tagrasp_pipeline::catalogue::Catalogue;
use tagrasp_pipeline::input::LoadOptions;
use tagrasp_pipeline::label::offline::OfflineLabeler;
use tagrasp_pipeline::label::{LabelInput, Labeler};
use tagrasp_pipeline::project::project;
use tagrasp_pipeline::segment::{GeometricSegmenter, Segmenter, segment_masks};
use tagrasp_pipeline::view::NO_POINT;
use tagrasp_pipeline::{Object, OrthoCamera, PcaFrame, ViewImage, Vocabulary};

/// The repository root.
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The bundled objects: (name, mesh path).
pub fn bundled_objects() -> Vec<(String, PathBuf)> {
    Catalogue::bundled()
        .unwrap()
        .entries
        .into_iter()
        .map(|e| (e.name, e.mesh))
        .collect()
}

/// A bundled object (by its catalogue name) sampled into `n` points, as the CLI loads it.
pub fn load_object(name: &str, n: usize) -> Object {
    let opts = LoadOptions {
        num_points: n,
        seed: 7,
        ..LoadOptions::default()
    };
    Catalogue::bundled()
        .unwrap()
        .load_object(name, &opts)
        .unwrap_or_else(|e| panic!("bundled object {name}: {e}"))
}

/// Views along ±z and ±y of the PCA frame drawn with a CPU z-buffer of points (each point
/// splats a 2x2 pixel square), shaded by the normals.
pub fn point_views(object: &Object, frame: &PcaFrame, size: u32) -> Vec<ViewImage> {
    let pca_from_object = frame.object_from_pca.inverse();
    let local: Vec<Point3<f32>> = object.points.iter().map(|p| pca_from_object * p).collect();
    let half = local
        .iter()
        .map(|p| p.coords.abs().max())
        .fold(0.0f32, f32::max)
        * 1.05;
    // (name, rotation from PCA to camera): camera looks along -z of its frame.
    let rotations = [
        ("front", UnitQuaternion::identity()),
        (
            "back",
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f32::consts::PI),
        ),
        (
            "top",
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f32::consts::FRAC_PI_2),
        ),
        (
            "bottom",
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f32::consts::FRAC_PI_2),
        ),
    ];
    rotations
        .iter()
        .map(|(name, camera_from_pca_rot)| {
            let camera_from_pca = Isometry3::from_parts(
                Translation3::new(0.0, 0.0, -2.0 * half),
                *camera_from_pca_rot,
            );
            let camera = OrthoCamera {
                camera_from_object: camera_from_pca * pca_from_object,
                half_extent_m: [half, half],
                near_m: 0.5 * half,
                far_m: 4.0 * half,
                width: size,
                height: size,
            };
            let n = (size * size) as usize;
            let mut depth = vec![f32::INFINITY; n];
            let mut point_id = vec![NO_POINT; n];
            let mut rgba = vec![0u8; n * 4];
            for (i, p) in object.points.iter().enumerate() {
                let q = camera.project(p);
                let (u, v, d) = (q.x_px, q.y_px, q.depth_m);
                for (du, dv) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
                    let (x, y) = ((u + du - 0.5).floor(), (v + dv - 0.5).floor());
                    if x < 0.0 || y < 0.0 || x >= size as f32 || y >= size as f32 {
                        continue;
                    }
                    let px = y as usize * size as usize + x as usize;
                    if d < depth[px] {
                        depth[px] = d;
                        point_id[px] = i as u32;
                        let nc = camera.camera_from_object * object.normals[i];
                        let shade = (0.3 + 0.7 * nc.z.abs()).clamp(0.0, 1.0);
                        let g = (shade * 230.0) as u8;
                        rgba[px * 4..px * 4 + 4].copy_from_slice(&[g, g, g, 255]);
                    }
                }
            }
            ViewImage {
                name: (*name).to_owned(),
                camera,
                rgba,
                depth,
                point_id,
            }
        })
        .collect()
}

/// The default segmenter and the offline labeler on `object` (candidates from its name),
/// projected to a label per point.
pub fn vocabulary_of(object: &Object) -> Vocabulary {
    let frame = PcaFrame::from_points(&object.points).unwrap();
    let views = point_views(object, &frame, 160);
    let segmentation = GeometricSegmenter::default()
        .segment(object, &frame, &views)
        .unwrap();
    let masks = segment_masks(object.points.len(), &views, &segmentation);
    let labeler = OfflineLabeler;
    let candidates = labeler.candidate_labels(&object.name, &views[0]).unwrap();
    let input = LabelInput {
        object_name: &object.name,
        candidates: &candidates,
        object,
        frame: &frame,
        views: &views,
        segmentation: &segmentation,
        masks: &masks,
    };
    let labels = labeler.label_segments(&input).unwrap();
    assert_eq!(labels.len(), segmentation.segments.len());
    assert!(
        labels.iter().all(|l| candidates.contains(l)),
        "{labels:?} not in {candidates:?}"
    );
    project(object, &views, &segmentation, &labels).unwrap()
}

/// One object of the development set: its gt name (used as the category), its points and its
/// ground-truth parts.
pub struct DevObject {
    /// The gt name, e.g. `"medium_clamp"`.
    pub name: String,
    /// The mesh sampled into points (seed 7), as the CLI loads a mesh.
    pub object: Object,
    /// Its ground-truth parts.
    pub gt: tagrasp_pipeline::eval::GtObject,
}

/// The twelve objects of the development set (`assets/gt/parts.json` and `extra-parts.json`),
/// each loaded by its mesh path with its gt name as the category, sampled into `n` points.
pub fn dev_set(n: usize) -> Vec<DevObject> {
    let mut out = Vec::new();
    for file in ["parts.json", "extra-parts.json"] {
        let gt =
            tagrasp_pipeline::eval::PartRegions::load(&repo_root().join("assets/gt").join(file))
                .unwrap_or_else(|e| panic!("{file}: {e}"));
        for (name, g) in gt.objects {
            let path = repo_root().join("assets/ycb").join(&g.mesh);
            let opts = LoadOptions {
                num_points: n,
                seed: 7,
                ..LoadOptions::default()
            };
            let object = tagrasp_pipeline::input::load_object(&path, &name, &opts)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            out.push(DevObject {
                name,
                object,
                gt: g,
            });
        }
    }
    out
}

/// Part IoU of every ground-truth part of `gt` for `vocabulary` on `object`'s points.
pub fn dev_part_ious(
    object: &Object,
    gt: &tagrasp_pipeline::eval::GtObject,
    vocabulary: &Vocabulary,
) -> Vec<tagrasp_pipeline::eval::PartMatch> {
    let names: Vec<String> = gt.parts.iter().map(|p| p.name.clone()).collect();
    tagrasp_pipeline::eval::part_ious(
        &names,
        &gt.label_points(&object.points),
        &vocabulary.labels,
        &vocabulary.point_label,
    )
}
