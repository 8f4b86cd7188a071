//! Time per view of the SAM backend on CPU (feature `sam`) at the real input size: the mug
//! rendered at the pipeline's default view size (1024 x 1024, SAM's input size), MobileSAM and
//! SAM ViT-B with seeded random weights (a forward pass costs the same whatever the weight
//! values), against a baseline measured in the same run (the default geometric segmenter on the
//! same object).
//!
//! Timed per view: the image encoder alone, and the whole automatic mask generation (encoder, grid
//! prompts on the object, one decoder pass per prompt, upsampling, filtering, NMS) with the
//! default [`SamOptions`]. With random weights the decoder's logits keep no mask through the
//! filters, so NMS gets nothing to do: with real weights, NMS of the kept masks comes on top.
//!
//! `cargo bench -p tagrasp-pipeline --features sam --bench sam` (geometric and MobileSAM, through
//! criterion); `... --bench sam -- vit_b` for ViT-B (timed by hand, see [`bench_vit_b`]).

#![allow(missing_docs)] // `criterion_group!` generates an undocumented function.

use criterion::{Criterion, criterion_group, criterion_main};
use std::cell::Cell;
use std::hint::black_box;
use std::sync::OnceLock;
use std::time::{Duration, Instant};
use tagrasp_pipeline::ViewImage;
use tagrasp_pipeline::catalogue::Catalogue;
use tagrasp_pipeline::input::{LoadOptions, load_object};
use tagrasp_pipeline::segment::sam::{SamOptions, SamSegmenter, SamVariant};
use tagrasp_pipeline::segment::{GeometricSegmenter, Segmenter};
use tagrasp_pipeline::view::NO_POINT;
use tagrasp_pipeline::views::{ViewOptions, render_views};
use tagrasp_pipeline::{Object, PcaFrame};
use tagrasp_render::{AdapterPreference, HeadlessRenderer, create_headless_context};

struct Scene {
    object: Object,
    frame: PcaFrame,
    views: Vec<ViewImage>,
}

/// The mug (20k points, the default) and its default views at the default size, rendered once.
fn scene() -> &'static Scene {
    static SCENE: OnceLock<Scene> = OnceLock::new();
    SCENE.get_or_init(|| {
        let path = Catalogue::assets_dir()
            .expect("the bundled assets")
            .join("ycb/025_mug.stl");
        let object = load_object(&path, "mug", &LoadOptions::default()).expect("bundled mesh");
        let context = create_headless_context(AdapterPreference::Cpu).expect("an adapter");
        let renderer = HeadlessRenderer::new(&context).expect("renderer");
        let (frame, views) =
            render_views(&object, &ViewOptions::default(), &renderer).expect("views");
        let view = &views[0];
        let grid =
            tagrasp_pipeline::segment::amg::prompt_grid(SamOptions::default().points_per_side);
        let (w, h) = (view.width() as f64, view.height() as f64);
        let on_object = grid
            .iter()
            .filter(|(x, y)| view.point_at((x * w) as u32, (y * h) as u32).is_some())
            .count();
        eprintln!(
            "view {:?}: {}x{}, {} object pixels, {} of {} grid prompts on the object",
            view.name,
            view.width(),
            view.height(),
            view.point_id.iter().filter(|&&id| id != NO_POINT).count(),
            on_object,
            grid.len()
        );
        Scene {
            object,
            frame,
            views,
        }
    })
}

fn bench_mobile_sam(c: &mut Criterion) {
    let view = &scene().views[0];
    let sam = SamSegmenter::with_random_weights(SamVariant::MobileSam, 0, SamOptions::default())
        .expect("random weights");
    let mut group = c.benchmark_group("mobile_sam");
    group
        .sample_size(10)
        .sampling_mode(criterion::SamplingMode::Flat)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(10));
    group.bench_function("encoder", |b| {
        b.iter(|| sam.image_embeddings(black_box(view)).expect("embeddings"))
    });
    let masks = Cell::new(None);
    group.bench_function("amg_default", |b| {
        b.iter(|| masks.set(Some(sam.view_masks(black_box(view)).expect("masks").len())))
    });
    group.finish();
    if let Some(n) = masks.get() {
        eprintln!("mobile_sam: {n} masks kept with the default options");
    }
}

/// Seconds taken by `f`.
fn seconds<T>(f: impl FnOnce() -> T) -> (f64, T) {
    let start = Instant::now();
    let out = black_box(f());
    (start.elapsed().as_secs_f64(), out)
}

/// ViT-B by hand: over a minute a pass on 2 cores, where criterion needs at least 10 samples.
/// Runs only when asked for (`-- vit_b`); `TAGRASP_VIT_B_RUNS` encoder passes (default 3) and
/// one whole mask generation, each time printed.
fn bench_vit_b(_c: &mut Criterion) {
    if !std::env::args().skip(1).any(|a| a.contains("vit_b")) {
        eprintln!("vit_b: skipped (slow); run it with `-- vit_b`");
        return;
    }
    let view = &scene().views[0];
    let (build_s, sam) = seconds(|| {
        SamSegmenter::with_random_weights(SamVariant::VitB, 0, SamOptions::default())
            .expect("random weights")
    });
    eprintln!("vit_b: random weights and model built in {build_s:.1} s");
    let runs: usize = std::env::var("TAGRASP_VIT_B_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    let mut encoder: Vec<f64> = (0..runs.max(1))
        .map(|i| {
            let (s, _) = seconds(|| sam.image_embeddings(view).expect("embeddings"));
            eprintln!("vit_b/encoder run {}: {s:.2} s", i + 1);
            s
        })
        .collect();
    encoder.sort_by(f64::total_cmp);
    let n = encoder.len();
    let median = (encoder[(n - 1) / 2] + encoder[n / 2]) / 2.0;
    eprintln!("vit_b/encoder: median {median:.2} s over {n} runs");
    let (amg_s, masks) = seconds(|| sam.view_masks(view).expect("masks"));
    eprintln!(
        "vit_b/amg_default: {amg_s:.2} s (one run), {} masks kept",
        masks.len()
    );
}

fn geometric(c: &mut Criterion) {
    let scene = scene();
    let segmenter = GeometricSegmenter::default();
    let mut group = c.benchmark_group("geometric");
    group.sample_size(20);
    group.bench_function("mug", |b| {
        b.iter(|| {
            segmenter
                .segment(black_box(&scene.object), &scene.frame, &scene.views)
                .expect("segment")
        })
    });
    group.finish();
}

criterion_group!(benches, geometric, bench_mobile_sam, bench_vit_b);
criterion_main!(benches);
