//! Arguments and helpers shared by the subcommands.

use anyhow::Context as _;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use tagrasp_pipeline::Object;
use tagrasp_pipeline::catalogue::resolve_object;
use tagrasp_pipeline::input::{LengthUnit, LoadOptions};
use tagrasp_pipeline::label::Labeler;
use tagrasp_pipeline::label::offline::OfflineLabeler;
use tagrasp_pipeline::label::openai::OpenAiLabeler;
use tagrasp_pipeline::llm::{self, LlmClient, LlmConfig};
use tagrasp_pipeline::pipeline::{AdapterPreference, GpuRenderer};
use tagrasp_pipeline::score::Scoring;

/// Which object to work on: a bundled one by name (`--object mug`), or any mesh or point cloud file
/// (`--mesh PATH --object NAME`). Subcommands `#[command(flatten)]` it.
#[derive(clap::Args, Clone, Debug, PartialEq, Eq)]
pub struct ObjectArgs {
    /// The object's name: a bundled object (e.g. mug, knife, powerdrill), or with --mesh the
    /// category of the object in that file.
    #[arg(long, value_name = "NAME")]
    pub object: String,
    /// A mesh (STL, OBJ, PLY) or point cloud (PLY, PCD, XYZ) file, in metres, instead of the
    /// bundled mesh.
    #[arg(long, value_name = "PATH")]
    pub mesh: Option<PathBuf>,
    /// Points to sample from a mesh (the most kept from a point cloud).
    #[arg(long, value_name = "N", default_value_t = 20_000)]
    pub points: usize,
    /// Seed of the sampling (same seed, same points).
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// The length unit of the --mesh file's coordinates (m, cm, mm or in): CAD exports are
    /// often in millimetres. The object is converted to metres as it is read.
    #[arg(long, value_name = "UNIT", default_value_t = LengthUnit::Metre)]
    pub units: LengthUnit,
}

// The subcommands that flatten `ObjectArgs` are written by other modules; until they exist the
// binary does not call these.
#[allow(dead_code)]
impl ObjectArgs {
    /// The load options these arguments ask for.
    pub fn load_options(&self) -> LoadOptions {
        LoadOptions {
            num_points: self.points,
            seed: self.seed,
            unit: self.units,
            ..LoadOptions::default()
        }
    }

    /// Loads the object: `--mesh` when given, else the bundled catalogue's `--object`.
    /// The error names the file (or lists the bundled names for an unknown object).
    pub fn load(&self) -> anyhow::Result<Object> {
        let name = self.object.trim();
        anyhow::ensure!(
            !name.is_empty(),
            "--object needs a name (a bundled object, or the category of the object in --mesh)"
        );
        anyhow::ensure!(
            self.mesh.is_some() || self.units == LengthUnit::Metre,
            "--units {} applies to a --mesh file; the bundled objects are in metres",
            self.units
        );
        // Reading a large scan and estimating its normals takes a while: say so as it goes.
        let spinner = indicatif::ProgressBar::new_spinner().with_message(format!(
            "loading {}",
            self.mesh
                .as_ref()
                .map_or_else(|| name.to_owned(), |p| p.display().to_string())
        ));
        spinner.set_style(
            indicatif::ProgressStyle::with_template("{spinner} {msg} ({elapsed})")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
        );
        spinner.enable_steady_tick(std::time::Duration::from_millis(200));
        let object = resolve_object(name, self.mesh.as_deref(), &self.load_options())
            .with_context(|| format!("cannot load object {name:?}"));
        spinner.finish_and_clear();
        object
    }
}

/// The error of a command stopped by Ctrl-C: the process exits with 130, as shells expect.
#[derive(Debug, thiserror::Error)]
#[error("interrupted by Ctrl-C{detail}")]
pub struct Interrupted {
    /// What was done about the output, e.g. "; the previous files in out/ were kept".
    pub detail: String,
}

static CANCEL: AtomicBool = AtomicBool::new(false);

/// The flag long work polls to stop: set by the first Ctrl-C (the work stops after its current
/// step); a second Ctrl-C ends the process at once with exit code 130, leaving the output folder
/// as it was (the staged files are removed by the next run).
pub fn cancel_on_ctrl_c() -> &'static AtomicBool {
    static INSTALLED: std::sync::Once = std::sync::Once::new();
    INSTALLED.call_once(|| {
        let handler = || {
            if CANCEL.swap(true, Ordering::SeqCst) {
                eprintln!("\ninterrupted again: stopping now");
                std::process::exit(130);
            }
            eprintln!("\ninterrupted: stopping after the current step (Ctrl-C again to stop now)");
        };
        if let Err(e) = ctrlc::set_handler(handler) {
            tracing::warn!("Ctrl-C will not stop the work cleanly: {e}");
        }
    });
    &CANCEL
}

/// The labeler backends.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LabelerKind {
    /// Deterministic lexicon heuristic, no network.
    #[default]
    Offline,
    /// An OpenAI-compatible chat-completions server with images (the same server, model and
    /// cache as the openai reasoner: see `LlmArgs`).
    Openai,
}

impl LabelerKind {
    /// Builds the labeler; the openai one over `llm` (its key must be in the environment).
    pub fn build(self, llm: &LlmConfig) -> anyhow::Result<Box<dyn Labeler>> {
        Ok(match self {
            Self::Offline => Box::new(OfflineLabeler),
            Self::Openai => Box::new(OpenAiLabeler::new(
                LlmClient::from_env(llm.clone()).context("the openai labeler")?,
            )),
        })
    }
}

/// How the openai labeler and reasoner reach their server: one configuration for both, from
/// the environment (`TAGRASP_LLM_BASE_URL`, `TAGRASP_LLM_MODEL`, `OPENAI_API_KEY`,
/// `TAGRASP_CACHE_DIR`, `TAGRASP_LLM_TIMEOUT_S`, `TAGRASP_LLM_DEADLINE_S`), the flags winning.
#[derive(clap::Args, Clone, Debug, Default, PartialEq)]
pub struct LlmArgs {
    /// Seconds one request to the model server may take (default: $TAGRASP_LLM_TIMEOUT_S, else
    /// 30).
    #[arg(long, value_name = "S")]
    pub llm_timeout_s: Option<f64>,
    /// Seconds one answer may take, every retry included; a silent server is given up after it
    /// (default: $TAGRASP_LLM_DEADLINE_S, else 110).
    #[arg(long, value_name = "S")]
    pub llm_deadline_s: Option<f64>,
}

impl LlmArgs {
    /// The configuration: the environment's, with these flags applied.
    pub fn config(&self) -> anyhow::Result<LlmConfig> {
        let mut config = LlmConfig::from_env()?;
        if let Some(s) = self.llm_timeout_s {
            config.timeout = llm::seconds_value("--llm-timeout-s", s)?;
        }
        if let Some(s) = self.llm_deadline_s {
            config.deadline = llm::seconds_value("--llm-deadline-s", s)?;
        }
        Ok(config)
    }
}

/// The render stage's GPU: a wgpu context on the preferred adapter (a real GPU first, a software
/// rasteriser such as lavapipe when there is nothing else; `WGPU_BACKEND` and `WGPU_ADAPTER_NAME`
/// honoured) and the headless splat renderer on it. A clear error when no adapter exists.
pub fn gpu_renderer() -> anyhow::Result<GpuRenderer> {
    GpuRenderer::new(AdapterPreference::Gpu).context("the render stage needs a wgpu adapter")
}

/// `--score`'s value.
pub fn parse_scoring(name: &str) -> Result<Scoring, String> {
    Scoring::parse(name).ok_or_else(|| {
        format!(
            "unknown scoring {name:?}; one of {}",
            Scoring::ALL.map(Scoring::name).join(", ")
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        object: ObjectArgs,
    }

    fn parse(args: &[&str]) -> ObjectArgs {
        Cli::try_parse_from(std::iter::once("tagrasp").chain(args.iter().copied()))
            .unwrap()
            .object
    }

    #[test]
    fn defaults_and_flags() {
        let a = parse(&["--object", "mug"]);
        assert_eq!(a.points, 20_000);
        assert_eq!(a.seed, 0);
        assert_eq!(a.mesh, None);
        let b = parse(&[
            "--object", "x", "--mesh", "m.stl", "--points", "500", "--seed", "3",
        ]);
        assert_eq!(b.mesh, Some(PathBuf::from("m.stl")));
        assert_eq!(b.load_options().num_points, 500);
        assert_eq!(b.load_options().seed, 3);
        assert_eq!(a.units, LengthUnit::Metre);
        let mm = parse(&["--object", "x", "--mesh", "m.stl", "--units", "mm"]);
        assert_eq!(mm.load_options().unit, LengthUnit::Millimetre);
        let bad = Cli::try_parse_from(["tagrasp", "--object", "x", "--units", "ft"]);
        let err = bad.err().expect("an unknown unit is refused").to_string();
        assert!(err.contains("unknown length unit \"ft\""), "{err}");
        assert!(
            Cli::try_parse_from(["tagrasp"]).is_err(),
            "--object is required"
        );
    }

    #[test]
    fn bundled_object_loads_by_alias() {
        let object = parse(&["--object", "Cup", "--points", "1000"])
            .load()
            .unwrap();
        assert_eq!(object.name, "mug");
        assert_eq!(object.points.len(), 1000);
        assert!(object.mesh.is_some());
    }

    #[test]
    fn missing_mesh_error_names_the_file() {
        let err = parse(&["--object", "x", "--mesh", "missing.stl"])
            .load()
            .unwrap_err();
        let line = err
            .chain()
            .map(|e| e.to_string())
            .collect::<Vec<_>>()
            .join(": ");
        assert!(line.contains("missing.stl"), "{line}");
        assert!(line.contains("no such file"), "{line}");
    }

    #[test]
    fn units_apply_to_mesh_files_only() {
        let err = parse(&["--object", "mug", "--units", "mm"])
            .load()
            .unwrap_err()
            .to_string();
        assert!(err.contains("--units mm applies to a --mesh file"), "{err}");
    }

    #[test]
    fn unknown_object_lists_the_bundled_names() {
        let err = parse(&["--object", "teapot"]).load().unwrap_err();
        let line = err
            .chain()
            .map(|e| e.to_string())
            .collect::<Vec<_>>()
            .join(": ");
        assert!(
            line.contains("teapot") && line.contains("knife") && line.contains("mug"),
            "{line}"
        );
    }
}
