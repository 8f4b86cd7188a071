//! Segmentation time per object (default geometric segmenter, 20k points, one core) against a
//! baseline measured in the same run (the PCA frame of the same points), the segmenter with the
//! offline labeler and the projection to points (`segment_and_label`, views at 256 px), and the
//! dev set's mean part IoU (printed once).

#![allow(missing_docs)] // `criterion_group!` generates an undocumented function.

use criterion::{Criterion, criterion_group, criterion_main};
use std::path::PathBuf;
use tagrasp_pipeline::eval::{PartRegions, part_ious};
use tagrasp_pipeline::input::{LoadOptions, load_object};
use tagrasp_pipeline::label::offline::OfflineLabeler;
use tagrasp_pipeline::project::segment_and_label;
use tagrasp_pipeline::segment::{GeometricSegmenter, Segmenter};
use tagrasp_pipeline::views::{ViewOptions, render_views};
use tagrasp_pipeline::{Object, PcaFrame};
use tagrasp_render::{AdapterPreference, HeadlessRenderer, create_headless_context};

const DEV: [(&str, &str); 4] = [
    ("mug", "025_mug.stl"),
    ("knife", "032_knife.stl"),
    ("hammer", "048_hammer.stl"),
    ("spoon", "031_spoon.stl"),
];

fn object(name: &str, mesh: &str) -> Object {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/ycb")
        .join(mesh);
    let opts = LoadOptions {
        num_points: 20_000,
        seed: 0,
        ..LoadOptions::default()
    };
    load_object(&path, name, &opts).expect("bundled mesh")
}

fn print_dev_iou(objects: &[Object]) {
    let gt_path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/gt/parts.json");
    let Ok(gt) = PartRegions::load(&gt_path) else {
        eprintln!("gt/parts.json not found: no part IoU");
        return;
    };
    let context = create_headless_context(AdapterPreference::Cpu).expect("an adapter");
    let renderer = HeadlessRenderer::new(&context).expect("renderer");
    let mut ious = Vec::new();
    for o in objects {
        let Some(g) = gt.objects.get(&o.name) else {
            continue;
        };
        let (frame, views) =
            render_views(o, &ViewOptions::with_size(256), &renderer).expect("views");
        let out = segment_and_label(
            o,
            &frame,
            &views,
            &GeometricSegmenter::default(),
            &OfflineLabeler,
        )
        .expect("segment");
        let gt_part = g.label_points(&o.points);
        for s in part_ious(
            &g.parts.iter().map(|p| p.name.clone()).collect::<Vec<_>>(),
            &gt_part,
            &out.vocabulary.labels,
            &out.vocabulary.point_label,
        ) {
            eprintln!(
                "part IoU {} {} -> {:?} {:.3}",
                o.name, s.gt_part, s.best_label, s.iou
            );
            ious.push(s.iou);
        }
    }
    eprintln!(
        "dev set mean part IoU {:.3} over {} parts",
        ious.iter().sum::<f64>() / ious.len().max(1) as f64,
        ious.len()
    );
}

fn bench(c: &mut Criterion) {
    let mut objects: Vec<Object> = DEV.iter().map(|(n, m)| object(n, m)).collect();
    print_dev_iou(&objects);
    // Scissors: the labeler also looks for finger-sized through-holes there.
    objects.push(object("scissors", "037_scissors.stl"));
    let context = create_headless_context(AdapterPreference::Cpu).expect("an adapter");
    let renderer = HeadlessRenderer::new(&context).expect("renderer");
    let segmenter = GeometricSegmenter::default();
    let mut group = c.benchmark_group("segment");
    group.sample_size(20);
    for o in &objects {
        let frame = PcaFrame::from_points(&o.points).expect("frame");
        group.bench_function(format!("baseline_pca_frame/{}", o.name), |b| {
            b.iter(|| PcaFrame::from_points(std::hint::black_box(&o.points)))
        });
        group.bench_function(format!("geometric/{}", o.name), |b| {
            b.iter(|| {
                segmenter
                    .segment(std::hint::black_box(o), &frame, &[])
                    .expect("segment")
            })
        });
        let (frame, views) =
            render_views(o, &ViewOptions::with_size(256), &renderer).expect("views");
        group.bench_function(format!("segment_and_label/{}", o.name), |b| {
            b.iter(|| {
                segment_and_label(
                    std::hint::black_box(o),
                    &frame,
                    &views,
                    &segmenter,
                    &OfflineLabeler,
                )
                .expect("segment")
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
