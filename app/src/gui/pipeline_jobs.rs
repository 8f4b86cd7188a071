//! The GUI's one door into the pipeline: each stage it calls, and a runner that does long work on
//! background threads and reports back over a channel.
//!
//! Every call into `tagrasp_pipeline`'s stages is in this file, so that the panels never depend on
//! a stage's signature.

use super::document::{Document, Gains, ObjectSource, RankedGrasp};
use anyhow::{Context as _, bail};
use nalgebra::Isometry3;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tagrasp_pipeline::catalogue::Catalogue;
use tagrasp_pipeline::pipeline::{ArchiveSource, Rendered, Scored};
use tagrasp_pipeline::plan::{Plan, ShapeSpec};
use tagrasp_pipeline::qd::QdConfig;
use tagrasp_pipeline::score::ScoreConfig;
use tagrasp_pipeline::views::ViewOptions;
use tagrasp_pipeline::{
    AdapterPreference, Archive, GpuRenderer, Object, Pipeline, PipelineConfig, RunOutputs,
    TaskParts, Vocabulary,
};

/// The bundled `assets/` folder ([`Catalogue::assets_dir`]); `assets` in the current folder
/// when none is found (opening a bundled object then names the missing file).
pub fn assets_dir() -> PathBuf {
    Catalogue::assets_dir().unwrap_or_else(|_| PathBuf::from("assets"))
}

/// `path` for the operator: a file under the bundled [`assets_dir`] as `assets/...` (where the
/// checkout lies says nothing), any other as given.
pub fn display_path(path: &Path) -> String {
    let assets = std::fs::canonicalize(assets_dir()).unwrap_or_else(|_| assets_dir());
    let full = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    match full.strip_prefix(&assets) {
        Ok(rest) => Path::new("assets").join(rest).display().to_string(),
        Err(_) => path.display().to_string(),
    }
}

/// A bundled Table I object.
#[derive(Clone, Debug, PartialEq, Eq, serde::Deserialize)]
pub struct BundledObject {
    /// Table I name.
    pub name: String,
    /// Mesh file, relative to `assets/`.
    pub mesh: PathBuf,
    /// Its Table I tasks.
    pub tasks: Vec<String>,
}

/// The bundled objects of `assets/objects.json` (the pipeline's catalogue).
pub fn bundled_objects() -> anyhow::Result<Vec<BundledObject>> {
    let catalogue = Catalogue::bundled()?;
    Ok(catalogue
        .entries
        .into_iter()
        .map(|e| BundledObject {
            name: e.name,
            mesh: e.mesh,
            tasks: e.tasks,
        })
        .collect())
}

/// Loads an object through the pipeline's input stage: a bundled one by name or a file.
/// Returns it with its Table I tasks.
pub fn load_object(source: &ObjectSource) -> anyhow::Result<(Object, Vec<String>)> {
    use tagrasp_pipeline::input::LoadOptions;
    match source {
        ObjectSource::Bundled(name) => {
            let catalogue = Catalogue::bundled()?;
            let entry = catalogue.find(name)?;
            let options = LoadOptions::default();
            let object = tagrasp_pipeline::input::load_object(&entry.mesh, &entry.name, &options)?;
            Ok((object, entry.tasks.clone()))
        }
        ObjectSource::File { path, name, unit } => {
            let options = LoadOptions {
                unit: *unit,
                ..LoadOptions::default()
            };
            let object = tagrasp_pipeline::input::load_object(path, name, &options)?;
            Ok((object, Vec::new()))
        }
    }
}

/// The bundled archive of a bundled object (by its catalogue name): `assets/archives/<name>.json`,
/// if there is one.
pub fn bundled_archive_path(name: &str) -> Option<PathBuf> {
    let path = assets_dir().join("archives").join(format!("{name}.json"));
    path.is_file()
        .then(|| std::fs::canonicalize(&path).unwrap_or(path))
}

/// An archive read along with its object: where from, and the archive or why it could not be
/// read.
pub struct LoadedArchive {
    /// The file.
    pub path: PathBuf,
    /// The archive, or the error (with its causes).
    pub archive: Result<Archive, String>,
}

/// Reads the archive at `path` for [`LoadedArchive`].
pub fn load_archive_for(path: &Path) -> LoadedArchive {
    LoadedArchive {
        path: path.to_path_buf(),
        archive: load_archive(path).map_err(|e| format!("{e:#}")),
    }
}

/// What a `.json` file is, by its `format` key.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JsonKind {
    /// A project file (`tagrasp-project/1`).
    Project,
    /// An archive (`tagrasp-archive/1`).
    Archive,
}

/// Reads the `format` key of a `.json` file to tell a project from an archive.
pub fn json_kind(path: &Path) -> anyhow::Result<JsonKind> {
    #[derive(serde::Deserialize)]
    struct Format {
        format: Option<String>,
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let format: Format = serde_json::from_str(&text)
        .with_context(|| format!("{} is not a JSON object", path.display()))?;
    match format.format.as_deref() {
        Some(super::project_file::FORMAT) => Ok(JsonKind::Project),
        Some(tagrasp_pipeline::archive::json::FORMAT) => Ok(JsonKind::Archive),
        Some(other) => bail!(
            "{}: format {other:?} is neither a project ({}) nor an archive ({})",
            path.display(),
            super::project_file::FORMAT,
            tagrasp_pipeline::archive::json::FORMAT
        ),
        None => bail!(
            "{}: no \"format\" key (expected a project or an archive)",
            path.display()
        ),
    }
}

/// Size in pixels of the views the segment stage labels and exports (the CLI's default, so the
/// GUI's segmentation equals `tagrasp segment`'s).
pub const VIEW_SIZE_PX: u32 = 512;

/// The GUI's pipeline configuration: [`VIEW_SIZE_PX`] views, the paper's score weighed by
/// `gains` (the gains panel), a control group of [`CONTROL_GROUP_SIZE`] seeded by `seed`, and the
/// object on the table in front of the robot for QD and the plan.
fn config(gains: Gains, seed: u64) -> PipelineConfig {
    let mut qd = QdConfig::default();
    // Only grasps the arm can approach from above the table are searched (`tagrasp run --plan`
    // does the same).
    qd.physics.table = true;
    PipelineConfig {
        views: ViewOptions::with_size(VIEW_SIZE_PX),
        qd,
        score: score_config(gains),
        control_group: CONTROL_GROUP_SIZE,
        seed,
        ..PipelineConfig::default()
    }
}

/// The GUI's pipeline: the offline backends with [`config`].
fn pipeline(gains: Gains, seed: u64) -> Pipeline {
    Pipeline::offline(config(gains, seed))
}

/// The pipeline's render stage on a wgpu device of the job's own, so that the GUI thread's
/// device is never blocked.
fn render(pipeline: &Pipeline, object: &Object) -> anyhow::Result<Rendered> {
    let gpu = GpuRenderer::new(AdapterPreference::Gpu)
        .context("the render stage needs a wgpu adapter")?;
    pipeline
        .render(&gpu.renderer, object)
        .with_context(|| format!("cannot render the views of {:?}", object.name))
}

/// Segments the object into a vocabulary with the pipeline's render and segment stages (the
/// geometric segmenter and the offline labeler, as `tagrasp segment` does by default).
pub fn segment(object: &Object) -> anyhow::Result<Vocabulary> {
    if object.points.is_empty() {
        bail!("the object has no points");
    }
    let pipeline = pipeline(Gains::default(), 0);
    let rendered = render(&pipeline, object)?;
    let segmented = pipeline
        .segment(object, &rendered)
        .with_context(|| format!("cannot segment {:?}", object.name))?;
    Ok(segmented.vocabulary)
}

/// Asks the offline reasoner for L_grasp and L_task (always `Some`; an error where the reasoner
/// cannot answer, e.g. an empty vocabulary).
pub fn reason(
    object: &Object,
    task: &str,
    vocabulary: &Vocabulary,
) -> anyhow::Result<Option<TaskParts>> {
    let parts = pipeline(Gains::default(), 0)
        .reason(object, vocabulary, task)
        .with_context(|| format!("the offline reasoner on {task:?}"))?;
    Ok(Some(parts))
}

/// The score configuration of the document's gains: the paper's score, which the gains panel
/// weighs.
fn score_config(gains: Gains) -> ScoreConfig {
    ScoreConfig {
        scoring: tagrasp_pipeline::score::Scoring::Paper,
        k_force: gains.k_force,
        k_dist: gains.k_dist,
        normalized: gains.normalised,
    }
}

/// Scores the document's archive with the pipeline's score stage (the control group seeded by
/// the archive's seed); `Ok(None)` when there is no archive, object, vocabulary or task parts yet.
fn score(document: &Document) -> anyhow::Result<Option<Scored>> {
    let (Some(object), Some(vocabulary), Some(archive), Some(parts)) = (
        &document.object,
        &document.vocabulary,
        &document.archive,
        &document.task_parts,
    ) else {
        return Ok(None);
    };
    let scored = pipeline(document.gains, archive.seed)
        .score(object, vocabulary, archive, parts)
        .context("cannot rank the archive")?;
    Ok(Some(scored))
}

/// Ranks the document's archive for its task parts and gains, best first, with C(g, T) of the
/// pipeline's score (empty when there is no archive, no vocabulary or no task parts).
pub fn rank(document: &Document) -> anyhow::Result<Vec<RankedGrasp>> {
    let Some(Scored { ranking, .. }) = score(document)? else {
        return Ok(Vec::new());
    };
    let (Some(archive), Some(vocabulary)) = (&document.archive, &document.vocabulary) else {
        return Ok(Vec::new());
    };
    Ok(ranking
        .entries
        .iter()
        .map(|e| RankedGrasp {
            archive_index: e.archive_index,
            score: e.score,
            grasped_label: vocabulary
                .labels
                .get(e.grasped_label as usize)
                .cloned()
                .unwrap_or_default(),
            force_n: archive
                .grasps
                .get(e.archive_index)
                .map_or(0.0, |g| g.force_n),
            d_task_m: e.d_task_m,
        })
        .collect())
}

/// Progress of a QD run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QdProgress {
    /// Evaluations done.
    pub evaluations: u64,
    /// Of which held the object.
    pub successes: u64,
    /// Archive cells filled.
    pub cells: u64,
    /// Evaluation budget.
    pub budget: u64,
}

/// Runs the pipeline's QD stage (ME-SCS, on a table, `budget` evaluations, seeded) on the
/// calling thread; reports progress through `report` (the pipeline reports no partial archive,
/// so the archive argument is `None`), stops early when `cancel` is set and returns what was
/// found by then.
pub fn generate_archive(
    object: &Object,
    budget: u64,
    seed: u64,
    report: &dyn Fn(QdProgress, Option<&Archive>),
    cancel: &AtomicBool,
) -> anyhow::Result<Archive> {
    let mut qd_config = config(Gains::default(), seed);
    qd_config.qd.evaluations = budget;
    qd_config.qd.seed = seed;
    let progress = |p: &tagrasp_pipeline::qd::QdProgress| {
        report(
            QdProgress {
                evaluations: p.evaluations,
                successes: p.successes,
                cells: p.cells as u64,
                budget: p.budget,
            },
            None,
        );
    };
    Pipeline::offline(qd_config)
        .qd(object, &progress, cancel)
        .with_context(|| format!("QD generation on {:?}", object.name))
}

/// Plans the Panda arm to the archive's grasp `archive_index` with the pipeline's plan stage
/// (the default planner, the object on the table in front of the robot); an error that says why
/// when the arm cannot reach it.
pub fn plan(object: &Object, archive: &Archive, archive_index: usize) -> anyhow::Result<Plan> {
    let planned = pipeline(Gains::default(), 0)
        .plan_ranked(object, archive, &[archive_index])
        .with_context(|| format!("cannot plan the grasp on {:?}", object.name))?;
    match (planned.plan, planned.summary.unreachable.first()) {
        (Some(plan), _) => Ok(plan),
        (None, Some(unreachable)) => bail!(
            "cannot plan the grasp on {:?}: {}",
            object.name,
            unreachable.reason
        ),
        (None, None) => bail!("cannot plan the grasp on {:?}", object.name),
    }
}

/// The plan's duration (s).
pub fn plan_duration_s(plan: &Plan) -> f64 {
    plan.waypoints.last().map_or(0.0, |w| w.t_s)
}

/// The arm's collision bodies at time `t_s` of the plan, in the object frame: each link's
/// capsules and boxes (from `arm_body_shapes` placed by `link_poses` of the sampled joints).
pub fn arm_shapes_at(plan: &Plan, t_s: f64) -> Vec<(Isometry3<f32>, ShapeSpec)> {
    let Some(waypoint) = plan.sample(t_s) else {
        return Vec::new();
    };
    let object_from_base = plan.object_in_base.inverse();
    let poses = tagrasp_pipeline::plan::link_poses(&waypoint.q);
    tagrasp_pipeline::plan::arm_body_shapes(waypoint.gripper_width_m)
        .into_iter()
        .filter_map(|s| poses.get(s.frame).map(|p| (object_from_base * p, s.shape)))
        .collect()
}

/// Reads an `archive.json` (format `tagrasp-archive/1`).
pub fn load_archive(path: &Path) -> anyhow::Result<Archive> {
    Ok(tagrasp_pipeline::archive::json::read(path)?)
}

/// Writes the archive as `archive.json` (atomically).
pub fn save_archive(path: &Path, archive: &Archive) -> anyhow::Result<()> {
    Ok(tagrasp_pipeline::archive::json::write(archive, path)?)
}

/// A result sent back by a background job.
pub enum JobOutput {
    /// An object was opened.
    ObjectLoaded {
        /// Where from.
        source: ObjectSource,
        /// The object.
        object: Object,
        /// Its Table I tasks.
        tasks: Vec<String>,
        /// Its archive: the one asked for, else a bundled object's bundled archive.
        archive: Option<Box<LoadedArchive>>,
    },
    /// The object was segmented.
    Segmented {
        /// Which object (ignored if another was opened meanwhile).
        object_name: String,
        /// The vocabulary.
        vocabulary: Vocabulary,
    },
    /// The reasoner answered.
    Reasoned {
        /// The task asked.
        task: String,
        /// Its answer, `None` if no reasoner is available.
        parts: Option<TaskParts>,
    },
    /// QD progress with the archive so far.
    QdProgress(QdProgress, Option<Archive>),
    /// QD finished.
    QdDone(Archive),
    /// The arm was planned to a grasp.
    Planned {
        /// The archive's generation when the plan was asked for (a plan for an archive since
        /// replaced is dropped).
        generation: u64,
        /// The grasp's archive index.
        archive_index: usize,
        /// The plan.
        plan: Box<Plan>,
    },
    /// A job failed.
    Failed {
        /// What was running.
        job: String,
        /// The error, with its causes.
        error: String,
    },
}

/// A job that is running.
pub struct RunningJob {
    /// What it does.
    pub name: String,
    /// When it started.
    pub started: Instant,
    /// Set to ask it to stop.
    pub cancel: Arc<AtomicBool>,
    /// Progress in [0, 1], if it reports any.
    pub progress: Arc<Mutex<Option<f32>>>,
    /// Its thread, joined once it says it is done: by then its last repaint request is made,
    /// so a frame that sees the job gone is not followed by one more wake-up from it.
    thread: Option<std::thread::JoinHandle<()>>,
}

/// What a job's closure gets: a way to report, and the cancel flag.
pub struct JobHandle {
    id: u64,
    sender: Sender<(u64, Option<JobOutput>)>,
    repaint: Option<egui::Context>,
    /// Set when the operator cancels.
    pub cancel: Arc<AtomicBool>,
    /// Progress in [0, 1].
    pub progress: Arc<Mutex<Option<f32>>>,
}

impl JobHandle {
    /// Sends a partial result (progress).
    pub fn send(&self, output: JobOutput) {
        let _ = self.sender.send((self.id, Some(output)));
        if let Some(ctx) = &self.repaint {
            ctx.request_repaint();
        }
    }

    /// Whether the operator asked to stop.
    pub fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// Records progress in [0, 1].
    pub fn set_progress(&self, fraction: f32) {
        if let Ok(mut p) = self.progress.lock() {
            *p = Some(fraction.clamp(0.0, 1.0));
        }
    }
}

/// Runs jobs on background threads.
pub struct Jobs {
    sender: Sender<(u64, Option<JobOutput>)>,
    receiver: Receiver<(u64, Option<JobOutput>)>,
    running: BTreeMap<u64, RunningJob>,
    next_id: u64,
    repaint: Option<egui::Context>,
}

impl Default for Jobs {
    fn default() -> Self {
        let (sender, receiver) = channel();
        Self {
            sender,
            receiver,
            running: BTreeMap::new(),
            next_id: 0,
            repaint: None,
        }
    }
}

impl Jobs {
    /// Asks for a repaint of `ctx` whenever a job reports.
    pub fn set_repaint(&mut self, ctx: egui::Context) {
        self.repaint = Some(ctx);
    }

    /// Starts `work` on a new thread; its result (or error) comes back through [`Self::poll`].
    pub fn spawn(
        &mut self,
        name: impl Into<String>,
        work: impl FnOnce(&JobHandle) -> anyhow::Result<JobOutput> + Send + 'static,
    ) -> u64 {
        let name = name.into();
        let id = self.next_id;
        self.next_id += 1;
        let handle = JobHandle {
            id,
            sender: self.sender.clone(),
            repaint: self.repaint.clone(),
            cancel: Arc::new(AtomicBool::new(false)),
            progress: Arc::new(Mutex::new(None)),
        };
        self.running.insert(
            id,
            RunningJob {
                name: name.clone(),
                started: Instant::now(),
                cancel: handle.cancel.clone(),
                progress: handle.progress.clone(),
                thread: None,
            },
        );
        tracing::info!(job = %name, "started");
        let spawned = std::thread::Builder::new()
            .name(format!("tagrasp-job-{id}"))
            .spawn(move || {
                let output = match work(&handle) {
                    Ok(output) => output,
                    Err(err) => JobOutput::Failed {
                        job: name,
                        error: err
                            .chain()
                            .map(ToString::to_string)
                            .collect::<Vec<_>>()
                            .join(": "),
                    },
                };
                handle.send(output);
                let _ = handle.sender.send((handle.id, None));
                if let Some(ctx) = &handle.repaint {
                    ctx.request_repaint();
                }
            });
        match spawned {
            Ok(thread) => {
                if let Some(job) = self.running.get_mut(&id) {
                    job.thread = Some(thread);
                }
            }
            Err(err) => {
                let _ = self.sender.send((
                    id,
                    Some(JobOutput::Failed {
                        job: "starting a thread".into(),
                        error: err.to_string(),
                    }),
                ));
                let _ = self.sender.send((id, None));
            }
        }
        id
    }

    /// Results that arrived since the last call (never blocks).
    pub fn poll(&mut self) -> Vec<JobOutput> {
        let mut out = Vec::new();
        while let Ok((id, output)) = self.receiver.try_recv() {
            self.receive(id, output, &mut out);
        }
        out
    }

    /// Waits up to `timeout` for the next result or for all jobs to end.
    pub fn wait(&mut self, timeout: Duration) -> Vec<JobOutput> {
        let mut out = Vec::new();
        if self.running.is_empty() {
            return out;
        }
        if let Ok((id, output)) = self.receiver.recv_timeout(timeout) {
            self.receive(id, output, &mut out);
        }
        out.extend(self.poll());
        out
    }

    fn receive(&mut self, id: u64, output: Option<JobOutput>, out: &mut Vec<JobOutput>) {
        match output {
            Some(o) => out.push(o),
            None => {
                if let Some(job) = self.running.remove(&id) {
                    tracing::info!(job = %job.name, elapsed_s = job.started.elapsed().as_secs_f64(), "finished");
                    // The thread has sent its last message; all it has left to do is wake the
                    // UI, so this returns at once.
                    if let Some(thread) = job.thread {
                        let _ = thread.join();
                    }
                }
            }
        }
    }

    /// The jobs running now, oldest first.
    pub fn running(&self) -> impl Iterator<Item = &RunningJob> {
        self.running.values()
    }

    /// Whether any job is running.
    pub fn busy(&self) -> bool {
        !self.running.is_empty()
    }

    /// Asks every running job whose name starts with `prefix` to stop.
    pub fn cancel(&self, prefix: &str) {
        for job in self.running.values().filter(|j| j.name.starts_with(prefix)) {
            job.cancel.store(true, Ordering::Relaxed);
        }
    }
}

/// Size of the control group written into `grasps.json` (the paper's end-to-end study).
pub const CONTROL_GROUP_SIZE: usize = 5;

/// Writes the annotated segmentation (`segmentation.ply`, `vocabulary.json` and the views'
/// segment pictures) into `dir` with the pipeline's export; returns the files written.
pub fn export_segmentation(
    dir: &Path,
    object: &Object,
    vocabulary: &Vocabulary,
) -> anyhow::Result<String> {
    vocabulary
        .validate(object.points.len())
        .context("the vocabulary is not a partition of the object's points")?;
    let pipeline = pipeline(Gains::default(), 0);
    let outputs = RunOutputs {
        views: render(&pipeline, object)?.views,
        vocabulary: Some(vocabulary.clone()),
        ..RunOutputs::default()
    };
    let written = pipeline
        .export(&outputs, object, dir)
        .with_context(|| format!("cannot write the segmentation into {}", dir.display()))?;
    Ok(list(&written))
}

/// Writes the ranking with the pipeline's export into `dir`: `task.json`, `grasps.json` (with a
/// seeded control group) and the vocabulary its labels refer to (`segmentation.ply`,
/// `vocabulary.json`); returns the files written.
pub fn export_ranking(dir: &Path, document: &Document) -> anyhow::Result<String> {
    let (Some(object), Some(archive)) = (&document.object, &document.archive) else {
        bail!("nothing to export: no archive");
    };
    let Some(parts) = &document.task_parts else {
        bail!("nothing to export: no L_grasp and L_task (apply a task first)");
    };
    let (Some(scored), Some(vocabulary)) = (score(document)?, &document.vocabulary) else {
        bail!("nothing to export: the archive is not ranked");
    };
    let outputs = RunOutputs {
        vocabulary: Some(vocabulary.clone()),
        task_parts: Some(parts.clone()),
        archive: Some(archive.clone()),
        archive_source: ArchiveSource::Given,
        ranking: Some(scored.ranking),
        control_group: scored.control_group,
        ..RunOutputs::default()
    };
    let written = pipeline(document.gains, archive.seed)
        .export(&outputs, object, dir)
        .with_context(|| format!("cannot write the ranking into {}", dir.display()))?;
    Ok(list(&written))
}

/// Writes the document as one MCAP file at `path` (Foxglove's schemas; see
/// [`tagrasp_pipeline::export::mcap`]): the labelled points, the mesh, the parts, and the
/// ranking, g* and the arm plan where there are; returns what was written.
pub fn export_mcap(path: &Path, document: &Document) -> anyhow::Result<String> {
    let (Some(object), Some(vocabulary)) = (&document.object, &document.vocabulary) else {
        bail!("nothing to export: no segmented object");
    };
    let ranked = match (&document.archive, &document.task_parts) {
        (Some(_), Some(_)) => score(document)?.map(|s| s.ranking),
        _ => None,
    };
    let outputs = RunOutputs {
        vocabulary: Some(vocabulary.clone()),
        task_parts: document.task_parts.clone(),
        archive: ranked.as_ref().and(document.archive.clone()),
        archive_source: ArchiveSource::Given,
        ranking: ranked,
        plan: document.plan.clone(),
        ..RunOutputs::default()
    };
    let summary = tagrasp_pipeline::export::mcap::write_run_mcap(path, &outputs, object)
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(format!(
        "{} ({} messages, {} bytes)",
        path.display(),
        summary.messages,
        summary.bytes
    ))
}

fn list(paths: &[PathBuf]) -> String {
    paths
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}
