//! `tagrasp render`: the principal-axis views of an object, rendered offscreen.
//!
//! Writes, under `--out DIR`:
//! - `DIR/views/<view>.png`: the shaded colour image (RGBA8, white background);
//! - `DIR/views/<view>_ids.png`: the point ids, RGBA8 with id + 1 as a 24-bit little-endian integer
//!   in R (low byte), G, B and A = 255; 0 = no point (see
//!   `tagrasp_pipeline::views::ID_PNG_ENCODING`);
//! - `DIR/views.json` (`tagrasp-views/1`): image size, the PCA frame, each view's camera
//!   (`camera_from_object` pose, half extents, near/far) and the adapter that rendered them.
//!
//! The files land as one set (a reader sees the previous views or these).

use super::common::{ObjectArgs, gpu_renderer};
use anyhow::Context as _;
use std::path::PathBuf;
use tagrasp_pipeline::output::OutputDir;
use tagrasp_pipeline::views::{ViewKind, ViewOptions, render_views, write_views_dir};

/// Arguments of `tagrasp render`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The object: a bundled name or `--mesh PATH` with a name.
    #[command(flatten)]
    pub object: ObjectArgs,
    /// Output folder (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Side of the square images in pixels.
    #[arg(long, default_value_t = 1024, value_parser = clap::value_parser!(u32).range(16..=16384))]
    pub size: u32,
    /// Views to render, comma separated: front (the paper's), back, top, bottom, right, left.
    #[arg(long, value_delimiter = ',', default_values_t = ViewKind::DEFAULT.to_vec())]
    pub views: Vec<ViewKind>,
}

/// Runs `tagrasp render`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let output = OutputDir::begin(&args.out)?;
    let object = args.object.load()?;
    let gpu = gpu_renderer()?;
    let (context, renderer) = (&gpu.context, &gpu.renderer);
    let opts = ViewOptions {
        size: args.size,
        views: dedup_views(&args.views),
    };
    let started = std::time::Instant::now();
    let (frame, views) = render_views(&object, &opts, renderer)
        .with_context(|| format!("rendering the views of {:?}", object.name))?;
    let render_s = started.elapsed().as_secs_f64();
    let file = write_views_dir(output.dir(), &object, &frame, &views, &context.info)
        .with_context(|| format!("writing the views to {}", args.out.display()))?;
    output.commit()?;
    tracing::info!(
        object = %object.name,
        points = object.points.len(),
        views = views.len(),
        size = args.size,
        render_s,
        adapter = %context.info,
        "rendered"
    );
    println!(
        "rendered {} views of {} ({} points, {}x{} px) on {} in {:.3} s -> {}",
        file.views.len(),
        object.name,
        object.points.len(),
        args.size,
        args.size,
        context.info,
        render_s,
        args.out.join("views.json").display()
    );
    Ok(())
}

/// The views in the order given, each once.
fn dedup_views(views: &[ViewKind]) -> Vec<ViewKind> {
    let mut out: Vec<ViewKind> = Vec::with_capacity(views.len());
    for &v in views {
        if !out.contains(&v) {
            out.push(v);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(object: &str, mesh: Option<&str>, out: &std::path::Path) -> Args {
        Args {
            object: ObjectArgs {
                object: object.to_owned(),
                mesh: mesh.map(PathBuf::from),
                points: 3000,
                seed: 1,
                units: tagrasp_pipeline::input::LengthUnit::Metre,
            },
            out: out.to_path_buf(),
            size: 64,
            views: vec![ViewKind::Front, ViewKind::Top],
        }
    }

    #[test]
    fn writes_the_views_and_their_record() {
        let dir = tempfile::tempdir().expect("temp dir");
        run(args("knife", None, dir.path())).expect("render");
        for f in ["front.png", "front_ids.png", "top.png", "top_ids.png"] {
            assert!(dir.path().join("views").join(f).is_file(), "{f}");
        }
        let (file, views) =
            tagrasp_pipeline::views::read_views_dir(dir.path(), None).expect("readable");
        assert_eq!(file.format, "tagrasp-views/1");
        assert_eq!(file.points, 3000);
        assert_eq!(file.image_size, [64, 64]);
        assert!(!file.adapter.name.is_empty());
        let names: Vec<&str> = views.iter().map(|v| v.name.as_str()).collect();
        assert_eq!(names, ["front", "top"]);
        assert!(
            views[0]
                .point_id
                .iter()
                .any(|&id| id != tagrasp_pipeline::view::NO_POINT)
        );
    }

    #[test]
    fn a_missing_mesh_is_a_one_line_error_naming_it() {
        let dir = tempfile::tempdir().expect("temp dir");
        let err = run(args("x", Some("missing.stl"), dir.path())).expect_err("no such file");
        let line = super::super::one_line(&err);
        assert!(
            line.contains("missing.stl") && !line.contains('\n'),
            "{line}"
        );
        assert!(!dir.path().join("views.json").exists());
    }

    #[test]
    fn views_are_kept_in_order_once() {
        use ViewKind::*;
        assert_eq!(
            dedup_views(&[Top, Front, Top, Back]),
            vec![Top, Front, Back]
        );
    }
}
