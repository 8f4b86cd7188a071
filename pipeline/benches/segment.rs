//! Segmentation time per object (default geometric segmenter, 20k points, one core) against a
//! baseline measured in the same run (the PCA frame of the same points), the segmenter with the
//! offline labeler and the projection to points (`segment_and_label`, views at 256 px), on the
//! twelve development objects and one generated object per family; and, printed once, the part
//! IoU per development object and per generated family.

#![allow(missing_docs)] // `criterion_group!` generates an undocumented function.

use criterion::{Criterion, criterion_group, criterion_main};
use std::path::PathBuf;
use tagrasp_pipeline::catalogue::Catalogue;
use tagrasp_pipeline::eval::{PartRegions, part_ious};
use tagrasp_pipeline::generate::{Family, GenerateOptions, generate};
use tagrasp_pipeline::input::{LoadOptions, load_object};
use tagrasp_pipeline::label::offline::OfflineLabeler;
use tagrasp_pipeline::project::segment_and_label;
use tagrasp_pipeline::segment::{GeometricSegmenter, Segmenter};
use tagrasp_pipeline::views::{ViewOptions, render_views};
use tagrasp_pipeline::{Object, PcaFrame};
use tagrasp_render::{AdapterPreference, HeadlessRenderer, create_headless_context};

/// The bundled assets folder, found as the CLI finds it (`TAGRASP_ASSETS`, else `assets/` above
/// the working folder or the binary).
fn assets() -> PathBuf {
    Catalogue::assets_dir().expect("the bundled assets")
}

/// The development objects (gt name, mesh), sampled into 20k points, with their gt parts.
fn dev_objects() -> Vec<(Object, tagrasp_pipeline::eval::GtObject)> {
    let mut out = Vec::new();
    for file in ["parts.json", "extra-parts.json"] {
        let Ok(gt) = PartRegions::load(&assets().join("gt").join(file)) else {
            eprintln!("assets/gt/{file} not found");
            continue;
        };
        for (name, g) in gt.objects {
            let opts = LoadOptions {
                num_points: 20_000,
                seed: 0,
                ..LoadOptions::default()
            };
            let object = load_object(&assets().join("ycb").join(&g.mesh), &name, &opts)
                .expect("bundled mesh");
            out.push((object, g));
        }
    }
    out
}

/// Mean part IoU of `labels` against `gt_part` over the gt parts.
fn mean_iou(
    gt_parts: &[String],
    gt_part: &[usize],
    vocabulary: &tagrasp_pipeline::Vocabulary,
) -> f64 {
    let m = part_ious(
        gt_parts,
        gt_part,
        &vocabulary.labels,
        &vocabulary.point_label,
    );
    m.iter().map(|s| s.iou).sum::<f64>() / m.len().max(1) as f64
}

fn print_ious(dev: &[(Object, tagrasp_pipeline::eval::GtObject)], renderer: &HeadlessRenderer) {
    let segment = |o: &Object| {
        let (frame, views) =
            render_views(o, &ViewOptions::with_size(256), renderer).expect("views");
        segment_and_label(
            o,
            &frame,
            &views,
            &GeometricSegmenter::default(),
            &OfflineLabeler,
        )
        .expect("segment")
        .vocabulary
    };
    let mut sum = 0.0;
    for (o, g) in dev {
        let names: Vec<String> = g.parts.iter().map(|p| p.name.clone()).collect();
        let iou = mean_iou(&names, &g.label_points(&o.points), &segment(o));
        eprintln!("part IoU {}: {iou:.3}", o.name);
        sum += iou;
    }
    eprintln!(
        "dev set mean part IoU {:.3} over {} objects",
        sum / dev.len().max(1) as f64,
        dev.len()
    );
    for family in Family::ALL {
        let ious: Vec<f64> = (0..10)
            .map(|seed| {
                let g = generate(family, seed, &GenerateOptions::default());
                mean_iou(&g.parts, &g.point_part, &segment(&g.object))
            })
            .collect();
        eprintln!(
            "generated {family:?}: mean part IoU {:.3} over {} objects",
            ious.iter().sum::<f64>() / ious.len() as f64,
            ious.len()
        );
    }
}

fn bench(c: &mut Criterion) {
    let dev = dev_objects();
    let context = create_headless_context(AdapterPreference::Cpu).expect("an adapter");
    let renderer = HeadlessRenderer::new(&context).expect("renderer");
    print_ious(&dev, &renderer);
    let mut objects: Vec<Object> = dev.into_iter().map(|(o, _)| o).collect();
    // Scissors: the labeler also looks for finger-sized through-holes there.
    let opts = LoadOptions {
        num_points: 20_000,
        seed: 0,
        ..LoadOptions::default()
    };
    objects.push(
        load_object(&assets().join("ycb/037_scissors.stl"), "scissors", &opts)
            .expect("bundled mesh"),
    );
    for family in Family::ALL {
        let mut g = generate(family, 0, &GenerateOptions::default()).object;
        g.name = format!("generated_{family:?}").to_lowercase();
        objects.push(g);
    }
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
