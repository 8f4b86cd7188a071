//! `tagrasp batch`: a dataset of objects as resumable, shardable jobs (`plan`, `run`, `merge`,
//! `slurm`, `status`), a thin layer over `tagrasp_pipeline::batch`.

use super::common::{Interrupted, cancel_on_ctrl_c, gpu_renderer, parse_scoring};
use anyhow::Context as _;
use std::path::{Path, PathBuf};
use tagrasp_pipeline::batch::{
    self, BatchSettings, JobEvent, JobEventKind, JobStatus, Manifest, Shard, ShardRun, SlurmOptions,
};
use tagrasp_pipeline::qd::{QdGenome, QdMethod};
use tagrasp_pipeline::score::Scoring;

/// Arguments of `tagrasp batch`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// What to do with the dataset.
    #[command(subcommand)]
    pub command: BatchCommand,
}

/// The subcommands of `tagrasp batch`.
#[derive(clap::Subcommand, Debug)]
pub enum BatchCommand {
    /// Plan a dataset: one QD job per object (its archive reused by all of its tasks) and one
    /// job per object and task, written to DS/manifest.json with each mesh's hash and the
    /// settings.
    Plan(PlanArgs),
    /// Run a shard of a dataset's jobs, skipping those whose outputs check out.
    Run(RunArgs),
    /// Write the dataset's index (DS/index.jsonl) and summary table (DS/summary.md).
    Merge(DatasetArg),
    /// Write sbatch scripts for a job array of shards and a merge job that waits for it.
    Slurm(SlurmArgs),
    /// Count the jobs done, failed and pending.
    Status(DatasetArg),
}

/// Arguments of `tagrasp batch plan`.
#[derive(clap::Args, Debug)]
pub struct PlanArgs {
    /// A folder of meshes (each file's stem names its object and its category) or an objects
    /// file (JSON: objects with name, mesh, category, units, mass_kg, tasks; an object
    /// without a mesh is the bundled one of its name).
    #[arg(long, value_name = "DIR_OR_FILE")]
    pub objects: PathBuf,
    /// The tasks of the objects that list none, comma-separated (e.g. "hand over,place"); a
    /// bundled object without either gets its Table I tasks.
    #[arg(long, value_name = "TASKS", value_delimiter = ',')]
    pub tasks: Vec<String>,
    /// The dataset folder.
    #[arg(long, value_name = "DS")]
    pub out: PathBuf,
    /// QD evaluations per object.
    #[arg(long, default_value_t = 20_000)]
    pub evals: u64,
    /// QD algorithm: me-scs or random.
    #[arg(long, default_value = "me-scs")]
    pub method: QdMethod,
    /// QD genome: contact or pose.
    #[arg(long, default_value = "contact")]
    pub genome: QdGenome,
    /// Noisy replays per elite for its robustness.
    #[arg(long, default_value_t = 4)]
    pub replays: usize,
    /// Grasp force limit in N.
    #[arg(long, default_value_t = 70.0)]
    pub max_force: f32,
    /// Shake every grasp to the end.
    #[arg(long)]
    pub full_shakes: bool,
    /// Points sampled from each mesh.
    #[arg(long, value_name = "N", default_value_t = 20_000)]
    pub points: usize,
    /// Seed of the sampling, the search and the planner.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Side of the views in pixels.
    #[arg(long, default_value_t = 512)]
    pub view_size: u32,
    /// The ranking: clearance, paper, threshold or lexicographic.
    #[arg(long, value_name = "SCORING", default_value = "clearance", value_parser = parse_scoring)]
    pub score: Scoring,
    /// Grasps on L_grasp the planner tries, best first.
    #[arg(long, value_name = "N", default_value_t = BatchSettings::default().plan_tries)]
    pub plan_tries: usize,
}

/// Arguments of `tagrasp batch run`.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// The dataset folder.
    #[arg(value_name = "DS")]
    pub ds: PathBuf,
    /// Which share of the jobs: I/N (0 <= I < N), or auto for the task of a Slurm job array
    /// (SLURM_ARRAY_TASK_ID of SLURM_ARRAY_TASK_COUNT).
    #[arg(long, value_name = "I/N|auto", default_value = "0/1")]
    pub shard: String,
    /// The QD search's worker threads (default: $SLURM_CPUS_PER_TASK, else all cores); the
    /// archives do not depend on it.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
}

/// A dataset folder.
#[derive(clap::Args, Debug)]
pub struct DatasetArg {
    /// The dataset folder.
    #[arg(value_name = "DS")]
    pub ds: PathBuf,
}

/// Arguments of `tagrasp batch slurm`.
#[derive(clap::Args, Debug)]
pub struct SlurmArgs {
    /// The dataset folder.
    #[arg(value_name = "DS")]
    pub ds: PathBuf,
    /// Tasks of the job array (shards).
    #[arg(long, value_name = "N")]
    pub shards: usize,
    /// The partition (default: the cluster's).
    #[arg(long, value_name = "P")]
    pub partition: Option<String>,
    /// Time limit per shard, e.g. 02:00:00 (default: the partition's).
    #[arg(long, value_name = "T")]
    pub time: Option<String>,
    /// CPUs per shard (its QD search's threads).
    #[arg(long, value_name = "C", default_value_t = 1)]
    pub cpus: usize,
    /// Prefix of the jobs' names.
    #[arg(long, value_name = "NAME", default_value = "tagrasp")]
    pub job_name: String,
}

/// Runs `tagrasp batch`.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args.command {
        BatchCommand::Plan(a) => plan(a),
        BatchCommand::Run(a) => run_shard(a),
        BatchCommand::Merge(a) => merge(&a.ds),
        BatchCommand::Slurm(a) => slurm(a),
        BatchCommand::Status(a) => status(&a.ds),
    }
}

fn read_manifest(ds: &Path) -> anyhow::Result<Manifest> {
    Manifest::read(ds).with_context(|| format!("dataset {}", ds.display()))
}

fn plan(args: PlanArgs) -> anyhow::Result<()> {
    let settings = BatchSettings {
        points: args.points,
        seed: args.seed,
        evals: args.evals,
        method: args.method,
        genome: args.genome,
        replays: args.replays,
        max_force: args.max_force,
        full_shakes: args.full_shakes,
        view_size: args.view_size,
        score: args.score,
        plan_tries: args.plan_tries,
    };
    let tasks: Vec<String> = args
        .tasks
        .iter()
        .map(|t| t.trim().to_owned())
        .filter(|t| !t.is_empty())
        .collect();
    let manifest = Manifest::plan(&args.objects, &tasks, settings, &args.out)
        .with_context(|| format!("batch plan of {}", args.objects.display()))?;
    let path = manifest.write(&args.out)?;
    let done = batch::dataset_status(&args.out, &manifest).done();
    println!(
        "{}: {} objects, {} jobs ({} done already)",
        path.display(),
        manifest.objects.len(),
        manifest.jobs.len(),
        done
    );
    Ok(())
}

/// The shard `--shard` names.
fn shard_of(text: &str) -> anyhow::Result<Shard> {
    if text.trim() == "auto" {
        Ok(Shard::from_slurm(|name| std::env::var(name).ok())?)
    } else {
        Ok(text.parse::<Shard>()?)
    }
}

fn run_shard(args: RunArgs) -> anyhow::Result<()> {
    let manifest = read_manifest(&args.ds)?;
    let shard = shard_of(&args.shard).context("--shard")?;
    let threads = match args.threads {
        Some(0) => anyhow::bail!("--threads must be at least 1"),
        Some(n) => Some(n),
        None => std::env::var("SLURM_CPUS_PER_TASK")
            .ok()
            .and_then(|v| v.trim().parse::<usize>().ok())
            .filter(|&n| n > 0),
    };
    let cancel = cancel_on_ctrl_c();
    let renderer = gpu_renderer()?;
    let jobs = shard.jobs(&manifest).len();
    let bar = indicatif::ProgressBar::new(jobs as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let on_event = |e: &JobEvent| {
        let at = format!("[{}/{}] {}", e.position, e.total, e.job.id);
        bar.suspend(|| match &e.kind {
            JobEventKind::Skipped => tracing::info!("{at}: done before, skipped"),
            JobEventKind::Started { rerun: None } => {}
            JobEventKind::Started {
                rerun: Some(reason),
            } => tracing::warn!("{at}: its outputs do not check out ({reason}): run again"),
            JobEventKind::Done { elapsed_s } => tracing::info!("{at}: done in {elapsed_s:.1} s"),
            JobEventKind::Failed { elapsed_s, error } => {
                tracing::error!("{at}: failed after {elapsed_s:.1} s: {error}")
            }
        });
        match e.kind {
            JobEventKind::Started { .. } => bar.set_message(e.job.id.clone()),
            _ => bar.inc(1),
        }
    };
    let progress = |job: &batch::Job, p: &tagrasp_pipeline::qd::QdProgress| {
        bar.set_message(format!(
            "{}: {} evaluations, {} cells",
            job.id, p.evaluations, p.cells
        ));
    };
    let report = batch::run_shard(
        &ShardRun {
            ds: &args.ds,
            manifest: &manifest,
            shard,
            renderer: &renderer.renderer,
            threads,
            cancel,
        },
        &on_event,
        &progress,
    )
    .with_context(|| format!("shard {shard} of {}", args.ds.display()))?;
    bar.finish_and_clear();
    if report.cancelled {
        return Err(Interrupted {
            detail: format!(
                " after {} of {} jobs; the jobs done are kept: run the shard again to go on",
                report.done + report.skipped + report.failed.len(),
                report.jobs
            ),
        }
        .into());
    }
    eprintln!(
        "shard {shard} of {}: {} jobs, {} run, {} done before, {} failed",
        args.ds.display(),
        report.jobs,
        report.done + report.failed.len(),
        report.skipped,
        report.failed.len()
    );
    if !report.failed.is_empty() {
        let ids: Vec<&str> = report.failed.iter().map(|(id, _)| id.as_str()).collect();
        anyhow::bail!(
            "{} of {} jobs failed: {} (their errors are in {})",
            report.failed.len(),
            report.jobs,
            ids.join(", "),
            args.ds.join("status").display()
        );
    }
    Ok(())
}

fn merge(ds: &Path) -> anyhow::Result<()> {
    let manifest = read_manifest(ds)?;
    let report =
        batch::merge(ds, &manifest).with_context(|| format!("merge of {}", ds.display()))?;
    println!(
        "{}: {} of {} tasks; {}",
        report.index.display(),
        report.indexed,
        report.tasks,
        report.summary.display()
    );
    if !report.complete() {
        anyhow::bail!(
            "{} jobs failed and {} are pending: the index holds the tasks done (see {})",
            report.failed.len(),
            report.pending.len(),
            report.summary.display()
        );
    }
    Ok(())
}

fn slurm(args: SlurmArgs) -> anyhow::Result<()> {
    let manifest = read_manifest(&args.ds)?;
    let ds = std::fs::canonicalize(&args.ds)
        .with_context(|| format!("dataset {}", args.ds.display()))?;
    let exe = std::env::current_exe()
        .and_then(std::fs::canonicalize)
        .context("the path of the tagrasp binary")?;
    if args.shards > manifest.objects.len() {
        tracing::warn!(
            "{} shards for {} objects: {} shards will have no job",
            args.shards,
            manifest.objects.len(),
            args.shards - manifest.objects.len()
        );
    }
    let options = SlurmOptions {
        shards: args.shards,
        cpus: args.cpus,
        partition: args.partition,
        time: args.time,
        job_name: args.job_name,
    };
    let scripts = batch::slurm_scripts(&exe, &ds, &options)?;
    let [shards, merge, submit] = batch::write_slurm_scripts(&ds, &scripts)?;
    eprintln!(
        "wrote {}, {} and {}; submit the array and its merge job with:",
        shards.display(),
        merge.display(),
        submit.display()
    );
    println!("bash {}", submit.display());
    Ok(())
}

fn status(ds: &Path) -> anyhow::Result<()> {
    let manifest = read_manifest(ds)?;
    let status = batch::dataset_status(ds, &manifest);
    println!(
        "{}: {} jobs: {} done, {} failed, {} pending ({:.1} s of job time done)",
        ds.display(),
        status.jobs.len(),
        status.done(),
        status.failed(),
        status.pending(),
        status.done_seconds()
    );
    for (id, s) in &status.jobs {
        match s {
            JobStatus::Failed { error } => println!("failed   {id}: {error}"),
            JobStatus::Pending {
                reason: Some(reason),
            } => println!("pending  {id}: {reason}"),
            _ => {}
        }
    }
    Ok(())
}
