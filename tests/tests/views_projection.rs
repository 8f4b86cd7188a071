//! The default headless method (`SplatMethod::PointsThenFill`) against the round splats
//! (`SplatMethod::RoundSplats`) on the development set: 2D masks of the ground-truth parts drawn
//! on the round splats' views, as an image-space segmenter would draw them, are projected back to
//! 3D through each method's point ids. The per-point labels must come out the same but for points
//! at part boundaries: a pixel's id from either method is a point visible there, so a mask lands
//! on the same part, except where a square splat's corner reaches past a round one across a
//! boundary. Measured (20,000 points, 512 x 512): agreement 0.987-1.000 per object, the share of
//! points with their ground-truth part 0.987-1.000 through the fill against 0.997-1.000 through the
//! round splats.

use tagrasp_pipeline::catalogue::Catalogue;
use tagrasp_pipeline::eval;
use tagrasp_pipeline::input::{LoadOptions, load_object};
use tagrasp_pipeline::project::project;
use tagrasp_pipeline::segment::{Segment, SegmentRegion, Segmentation, ViewMask};
use tagrasp_pipeline::view::NO_POINT;
use tagrasp_pipeline::views::{ViewOptions, render_views};
use tagrasp_render::{AdapterPreference, HeadlessRenderer, SplatMethod, create_headless_context};

/// Least share of an object's points whose projected label is the same through both methods.
const MIN_AGREEMENT: f64 = 0.985;
/// How much lower than the round splats' the share of points given their ground-truth part may be.
const MAX_ACCURACY_LOSS: f64 = 0.012;

#[test]
fn labels_projected_through_either_method_agree_on_the_development_set() {
    let context = create_headless_context(AdapterPreference::Cpu).expect("an adapter");
    let fill = HeadlessRenderer::new(&context).expect("renderer");
    assert_eq!(fill.method(), SplatMethod::PointsThenFill);
    let round =
        HeadlessRenderer::with_method(&context, SplatMethod::RoundSplats).expect("renderer");
    let assets = Catalogue::assets_dir().expect("assets");
    let eval::GroundTruth { parts, .. } = eval::load_dir(&assets.join("gt")).expect("gt");
    let opts = LoadOptions::default();
    let mut report = Vec::new();
    let mut failures = Vec::new();
    for (name, g) in &parts.objects {
        let object = load_object(&assets.join("ycb").join(&g.mesh), name, &opts).expect("mesh");
        let truth = g.label_points(&object.points);
        let view_options = ViewOptions::with_size(512);
        let (_, round_views) = render_views(&object, &view_options, &round).expect("views");
        let (_, fill_views) = render_views(&object, &view_options, &fill).expect("views");
        // One segment per part: its masks on the round splats' views.
        let segments: Vec<Segment> = (0..g.parts.len())
            .map(|part| Segment {
                region: SegmentRegion::Masks(
                    round_views
                        .iter()
                        .enumerate()
                        .map(|(view, image)| ViewMask {
                            view,
                            pixels: image
                                .point_id
                                .iter()
                                .map(|&id| id != NO_POINT && truth[id as usize] == part)
                                .collect(),
                            score: 1.0,
                        })
                        .collect(),
                ),
                hint: None,
            })
            .collect();
        let segmentation = Segmentation { segments };
        let names: Vec<String> = g.parts.iter().map(|p| p.name.clone()).collect();
        let through = |views| {
            let v = project(&object, views, &segmentation, &names).expect("projection");
            v.point_label
                .iter()
                .map(|&l| v.labels[l as usize].clone())
                .collect::<Vec<String>>()
        };
        let (by_round, by_fill) = (through(&round_views), through(&fill_views));
        let n = object.points.len() as f64;
        let share =
            |f: &dyn Fn(usize) -> bool| (0..truth.len()).filter(|&i| f(i)).count() as f64 / n;
        let agreement = share(&|i| by_round[i] == by_fill[i]);
        let round_accuracy = share(&|i| by_round[i] == names[truth[i]]);
        let fill_accuracy = share(&|i| by_fill[i] == names[truth[i]]);
        report.push(format!(
            "{name}: agreement {agreement:.4}, ground truth round {round_accuracy:.4} fill {fill_accuracy:.4}"
        ));
        if agreement < MIN_AGREEMENT || fill_accuracy < round_accuracy - MAX_ACCURACY_LOSS {
            failures.push(name.clone());
        }
    }
    println!("{}", report.join("\n"));
    assert!(parts.objects.len() >= 12, "{} objects", parts.objects.len());
    assert!(failures.is_empty(), "{failures:?}:\n{}", report.join("\n"));
}
