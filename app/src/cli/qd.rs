//! `tagrasp qd`: generate a Quality-Diversity grasp archive for the Panda hand.
//!
//! Writes `DIR/archive.json` (format `tagrasp-archive/1`), `DIR/archive.npy` (graspnetAPI layout)
//! and `DIR/archive.png` (elites around the object coloured by robustness, and a heat map of the
//! filled cells), as one set (a reader sees the previous set or this one). Ctrl-C stops the
//! search after the current batch and exits with 130, keeping the previous files unless
//! `--keep-partial` asks for what was found; a second Ctrl-C stops at once.

use super::common::{Interrupted, ObjectArgs, cancel_on_ctrl_c};
use anyhow::Context as _;
use image::{Rgb, RgbImage};
use nalgebra::{Point3, Vector3};
use std::path::{Path, PathBuf};
use tagrasp_pipeline::archive::{graspnet, json};
use tagrasp_pipeline::output::OutputDir;
use tagrasp_pipeline::qd::{GraspStatus, QdConfig, QdGenome, QdMethod, QdProgress, run_search};
use tagrasp_pipeline::{Archive, Object};

/// Arguments of `tagrasp qd`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The object.
    #[command(flatten)]
    pub object: ObjectArgs,
    /// Evaluation budget.
    #[arg(long, default_value_t = 20_000)]
    pub evals: u64,
    /// Output folder.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Search algorithm: me-scs or random.
    #[arg(long, default_value = "me-scs")]
    pub method: QdMethod,
    /// Genome: contact (QD-Grasp-6DoF's `contact_me_scs`: a surface point, the hand straddling
    /// the material there) or pose (its plain 6-DoF genome: the TCP anywhere in the object's
    /// bounding box, any orientation).
    #[arg(long, default_value = "contact")]
    pub genome: QdGenome,
    /// Worker threads (default: all cores); the archive does not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Grasp force limit in N.
    #[arg(long, default_value_t = 70.0)]
    pub max_force: f32,
    /// Noisy replays per elite for its robustness.
    #[arg(long, default_value_t = 4)]
    pub replays: usize,
    /// Object id written into the graspnet export.
    #[arg(long, default_value_t = 0)]
    pub object_id: u32,
    /// The object stands on a table (a plane through its lowest point): grasps whose open hand
    /// reaches below it are rejected, so that every grasp can be approached by an arm.
    #[arg(long)]
    pub table: bool,
    /// Shake every grasp to the end, so that every success is counted. By default a shake
    /// stops once its grasp has slipped as far as the elite of its cell, which it then cannot
    /// replace: the same archive, sooner.
    #[arg(long)]
    pub full_shakes: bool,
    /// The fingers meet the object as their contact boxes (19 mm pads from the joints to the
    /// tips) instead of as the hulls of the Franka finger mesh (see BENCHMARKS.md, "Finger
    /// hulls").
    #[arg(long)]
    pub finger_boxes: bool,
    /// On Ctrl-C, write the archive found so far in place of the folder's previous files (by
    /// default they are kept and nothing is written).
    #[arg(long)]
    pub keep_partial: bool,
}

/// Runs `tagrasp qd`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let object = args.object.load()?;
    let mut cfg = QdConfig {
        evaluations: args.evals,
        seed: args.object.seed,
        method: args.method,
        genome: args.genome,
        threads: args.threads,
        replays: args.replays,
        race: !args.full_shakes,
        ..QdConfig::default()
    };
    cfg.hand = cfg.hand.with_max_force(args.max_force);
    cfg.physics.table = args.table;
    cfg.physics.finger_hulls = !args.finger_boxes;
    cfg.validate().context("the QD settings")?;
    let output = OutputDir::begin(&args.out)?;
    let cancel = cancel_on_ctrl_c();
    let bar = indicatif::ProgressBar::new(args.evals);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let progress = |p: &QdProgress| {
        bar.set_position(p.evaluations);
        bar.set_message(format!(
            "{}: {} successes, {} cells, {:.0} evals/s",
            p.phase, p.successes, p.cells, p.evals_per_s
        ));
    };
    let result = run_search(&object, &cfg, &progress, cancel)
        .with_context(|| format!("QD search on {:?}", object.name))?;
    bar.finish();
    let archive = &result.archive;
    if result.stats.cancelled && !args.keep_partial {
        drop(output);
        return Err(Interrupted {
            detail: format!(
                " after {} evaluations; the previous files in {} were kept (--keep-partial writes what was found)",
                archive.evaluations,
                args.out.display()
            ),
        }
        .into());
    }
    json::write(archive, &output.dir().join("archive.json"))?;
    graspnet::write(archive, args.object_id, &output.dir().join("archive.npy"))?;
    write_picture(&object, archive, &output.dir().join("archive.png"))?;
    output.commit()?;
    if result.stats.cancelled {
        return Err(Interrupted {
            detail: format!(
                " after {} evaluations; the partial archive was written to {}",
                archive.evaluations,
                args.out.display()
            ),
        }
        .into());
    }
    let outclassed = match result.stats.count(GraspStatus::Outclassed) {
        0 => String::new(),
        n => format!(" (and {n} shakes stopped once outclassed)"),
    };
    println!(
        "{}: {} evaluations, {} successes{outclassed}, {} cells, {:.1} s -> {}",
        object.name,
        archive.evaluations,
        result.stats.successes,
        archive.grasps.len(),
        archive.elapsed_s,
        args.out.display()
    );
    tracing::info!(
        by_status = ?result.stats.by_status,
        table_redrawn = result.stats.table_redrawn,
        "outcomes of the evaluations (genomes whose pose the table rejected were drawn again)"
    );
    Ok(())
}

/// Red (robustness 0) to green (1).
fn robustness_colour(r: f32) -> Rgb<u8> {
    let r = r.clamp(0.0, 1.0);
    Rgb([(255.0 * (1.0 - r)) as u8, (200.0 * r + 40.0) as u8, 40])
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>, radius: i64) {
    for dy in -radius..=radius {
        for dx in -radius..=radius {
            let (px, py) = (x + dx, y + dy);
            if px >= 0 && py >= 0 && (px as u32) < img.width() && (py as u32) < img.height() {
                img.put_pixel(px as u32, py as u32, c);
            }
        }
    }
}

fn line(img: &mut RgbImage, a: (f32, f32), b: (f32, f32), c: Rgb<u8>) {
    let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()) as usize).max(1);
    for i in 0..=n {
        let t = i as f32 / n as f32;
        put(
            img,
            (a.0 + (b.0 - a.0) * t) as i64,
            (a.1 + (b.1 - a.1) * t) as i64,
            c,
            0,
        );
    }
}

/// The archive picture: left, an orthographic 3D view (azimuth 35°, elevation 25°) of the
/// object's points in grey and every elite's contact point with a short approach stroke,
/// coloured by robustness; right, the filled cells seen from above (count per column).
fn write_picture(object: &Object, archive: &Archive, path: &Path) -> anyhow::Result<()> {
    let (w, h) = (1200u32, 600u32);
    let mut img = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
    let (lo, hi) = object.bounds().context("the object has no points")?;
    let centre = nalgebra::center(&lo, &hi);
    let size = object.diagonal().max(1e-6);
    let (az, el) = (35f32.to_radians(), 25f32.to_radians());
    let right = Vector3::new(az.cos(), az.sin(), 0.0);
    let fwd = Vector3::new(-az.sin() * el.cos(), az.cos() * el.cos(), -el.sin());
    let up = right.cross(&fwd);
    let scale = 0.8 * h as f32 / (size * 1.3);
    let project = |p: &Point3<f32>| {
        let d = p - centre;
        (
            0.25 * w as f32 + d.dot(&right) * scale,
            0.5 * h as f32 - d.dot(&up) * scale,
        )
    };
    for p in object.points.iter().step_by(2) {
        let (x, y) = project(p);
        put(&mut img, x as i64, y as i64, Rgb([170, 170, 170]), 0);
    }
    for g in &archive.grasps {
        let c = robustness_colour(g.robustness);
        let tcp = Point3::from(g.object_from_hand.translation.vector);
        let back = tcp - g.object_from_hand.rotation * Vector3::z() * 0.03;
        line(&mut img, project(&back), project(&tcp), c);
        let (x, y) = project(&g.contact);
        put(&mut img, x as i64, y as i64, c, 2);
    }
    // Heat map of filled cells (x right, y up), count of cells per column.
    let mut counts: std::collections::BTreeMap<(i32, i32), u32> = Default::default();
    for g in &archive.grasps {
        *counts.entry((g.cell[0], g.cell[1])).or_insert(0) += 1;
    }
    if let (Some(&max), false) = (counts.values().max(), counts.is_empty()) {
        let (i0, i1) = (
            counts.keys().map(|k| k.0).min().unwrap_or(0),
            counts.keys().map(|k| k.0).max().unwrap_or(0),
        );
        let (j0, j1) = (
            counts.keys().map(|k| k.1).min().unwrap_or(0),
            counts.keys().map(|k| k.1).max().unwrap_or(0),
        );
        let cols = (i1 - i0 + 1).max(j1 - j0 + 1) as f32;
        let cell_px = (0.8 * h as f32 / cols).max(2.0);
        let x0 = 0.55 * w as f32;
        let y0 = 0.1 * h as f32;
        for (&(i, j), &n) in &counts {
            let t = n as f32 / max as f32;
            let c = Rgb([
                (255.0 * t) as u8,
                (80.0 + 100.0 * (1.0 - t)) as u8,
                (255.0 * (1.0 - t)) as u8,
            ]);
            let px = x0 + (i - i0) as f32 * cell_px;
            let py = y0 + (j1 - j) as f32 * cell_px;
            for y in py as i64..(py + cell_px - 1.0) as i64 {
                for x in px as i64..(px + cell_px - 1.0) as i64 {
                    put(&mut img, x, y, c, 0);
                }
            }
        }
    }
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .context("encoding the archive picture")?;
    tagrasp_pipeline::write_atomic(path, &bytes)
        .with_context(|| format!("cannot write {}", path.display()))
}
