//! The pictures of a headless run on the bundled knife (`tagrasp run` through the binary): each
//! `views/<view>_grasps.png` shows the parts in their colours, g* drawn in its colour with
//! nothing touching the border; the knife seen end on (`right`) is not drawn; `summary.png`.

use std::path::Path;
use std::process::Command;
use tagrasp_pipeline::export::palette;

fn near(p: &image::Rgba<u8>, c: [u8; 3], within: f32) -> bool {
    (0..3)
        .map(|k| (f32::from(p.0[k]) - f32::from(c[k])).powi(2))
        .sum::<f32>()
        .sqrt()
        <= within
}

/// Whether every pixel within `band` of the border is the top-left pixel's colour.
fn clear_border(img: &image::RgbaImage, band: u32) -> bool {
    let (w, h) = img.dimensions();
    let bg = *img.get_pixel(0, 0);
    img.enumerate_pixels()
        .filter(|(x, y, _)| *x < band || *y < band || *x >= w - band || *y >= h - band)
        .all(|(_, _, p)| *p == bg)
}

#[test]
fn a_knife_run_draws_parts_g_star_and_a_summary_and_skips_the_end_on_view() {
    let assets = tagrasp::gui::pipeline_jobs::assets_dir();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("knife-cut");
    let status = Command::new(env!("CARGO_BIN_EXE_tagrasp"))
        .args(["run", "--object", "knife", "--task", "cut", "--archive"])
        .arg(assets.join("archives/knife.json"))
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let read = |p: &Path| image::open(p).unwrap().to_rgba8();
    assert!(
        !out.join("views/right_grasps.png").exists(),
        "the knife end on shows too little of it"
    );
    assert!(out.join("views/right_segments.png").exists());
    for view in ["front", "back"] {
        let img = read(&out.join(format!("views/{view}_grasps.png")));
        for label in 0..2 {
            let c = palette::label_colour(label);
            let count = img.pixels().filter(|p| near(p, c, 60.0)).count();
            assert!(count > 500, "{view}: part {label} in {count} pixels");
        }
        let gold = img
            .pixels()
            .filter(|p| near(p, palette::BEST_GRASP, 1.0))
            .count();
        assert!(gold > 50, "{view}: g* in {gold} pixels");
        assert!(
            clear_border(&img, 4),
            "{view}: something touches the border"
        );
    }
    let summary = read(&out.join("summary.png"));
    assert!(
        summary.width() > 2 * summary.height(),
        "three tiles side by side"
    );
    assert!(summary.pixels().any(|p| near(p, palette::BEST_GRASP, 1.0)));
    assert!(clear_border(&summary, 4));
}
