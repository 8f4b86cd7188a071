//! The GUI's one door into the pipeline: each stage it calls, and a runner that does long work on
//! background threads and reports back over a channel.
//!
//! Every call into `tagrasp_pipeline`'s stages is in this file, so that the panels never depend on
//! a stage's signature.

use super::document::{Document, Gains, ObjectSource, RankedGrasp};
use anyhow::{Context as _, bail};
use nalgebra::{Point3, Vector3};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tagrasp_pipeline::{Archive, Object, TaskParts, Vocabulary};

/// Points sampled on a mesh's surface.
pub const SAMPLE_POINTS: usize = 20_000;

/// The repository's `assets/` folder: `$TAGRASP_ASSETS`, else next to the workspace.
pub fn assets_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("TAGRASP_ASSETS") {
        return PathBuf::from(dir);
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets")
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

#[derive(serde::Deserialize)]
struct CatalogueFile {
    objects: Vec<BundledObject>,
}

/// The bundled objects of `assets/objects.json`.
pub fn bundled_objects() -> anyhow::Result<Vec<BundledObject>> {
    let path = assets_dir().join("objects.json");
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let file: CatalogueFile =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    Ok(file.objects)
}

/// Loads an object: a bundled one by name or a file. Returns it with its Table I tasks.
pub fn load_object(source: &ObjectSource) -> anyhow::Result<(Object, Vec<String>)> {
    let (path, name, tasks) = match source {
        ObjectSource::Bundled(name) => {
            let entry = bundled_objects()?
                .into_iter()
                .find(|o| &o.name == name)
                .with_context(|| format!("{name:?} is not a bundled object"))?;
            (assets_dir().join(&entry.mesh), entry.name, entry.tasks)
        }
        ObjectSource::File { path, name } => (path.clone(), name.clone(), Vec::new()),
    };
    let object = load_stl(&path, &name).with_context(|| format!("opening {}", path.display()))?;
    Ok((object, tasks))
}

fn load_stl(path: &Path, name: &str) -> anyhow::Result<Object> {
    use rand::{Rng as _, SeedableRng as _};
    let mut file = std::fs::File::open(path)?;
    let stl = stl_io::read_stl(&mut file).context("not a readable STL file")?;
    let vertices: Vec<Point3<f32>> = stl
        .vertices
        .iter()
        .map(|v| Point3::new(v[0], v[1], v[2]))
        .collect();
    if vertices
        .iter()
        .any(|p| !p.coords.iter().all(|c| c.is_finite()))
    {
        bail!("the mesh has non-finite vertices");
    }
    let triangles: Vec<[u32; 3]> = stl
        .faces
        .iter()
        .map(|f| f.vertices.map(|i| i as u32))
        .collect();
    let mesh = tagrasp_pipeline::TriMesh {
        vertices,
        triangles,
    };
    let areas: Vec<f64> = mesh
        .triangles
        .iter()
        .map(|t| f64::from(mesh.triangle_area(t)))
        .collect();
    let total: f64 = areas.iter().sum();
    if mesh.triangles.is_empty() || total.is_nan() || total <= 0.0 {
        bail!("the mesh has no surface area");
    }
    let mut cumulative = Vec::with_capacity(areas.len());
    let mut acc = 0.0;
    for a in &areas {
        acc += a;
        cumulative.push(acc / total);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut points = Vec::with_capacity(SAMPLE_POINTS);
    let mut normals = Vec::with_capacity(SAMPLE_POINTS);
    for _ in 0..SAMPLE_POINTS {
        let u: f64 = rng.random();
        let ti = cumulative
            .partition_point(|&c| c < u)
            .min(mesh.triangles.len() - 1);
        let [a, b, c] = mesh.triangles[ti].map(|i| mesh.vertices[i as usize]);
        let (mut r1, mut r2): (f32, f32) = (rng.random(), rng.random());
        if r1 + r2 > 1.0 {
            (r1, r2) = (1.0 - r1, 1.0 - r2);
        }
        points.push(a + (b - a) * r1 + (c - a) * r2);
        let n = (b - a).cross(&(c - a));
        normals.push(if n.norm() > 0.0 {
            n.normalize()
        } else {
            Vector3::z()
        });
    }
    Ok(Object {
        name: name.to_owned(),
        source: Some(path.to_path_buf()),
        points,
        normals,
        mesh: Some(mesh),
    })
}

/// Segments the object into a vocabulary. Until the segmentation stage is wired in, the whole
/// object is one part named after it.
pub fn segment(object: &Object) -> anyhow::Result<Vocabulary> {
    if object.points.is_empty() {
        bail!("the object has no points");
    }
    Ok(Vocabulary {
        labels: vec![object.name.clone()],
        point_label: vec![0; object.points.len()],
    })
}

/// Asks the reasoner for L_grasp and L_task; `None` where no reasoner is available yet.
pub fn reason(
    _object_name: &str,
    _task: &str,
    _vocabulary: &Vocabulary,
) -> anyhow::Result<Option<TaskParts>> {
    Ok(None)
}

/// Ranks the document's archive for its task parts and gains, best first (empty when there is no
/// archive, no vocabulary or no task parts).
pub fn rank(document: &Document) -> Vec<RankedGrasp> {
    let _gains: Gains = document.gains;
    Vec::new()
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

/// Runs QD generation; reports progress through `report`, stops early when `cancel` is set.
pub fn generate_archive(
    _object: &Object,
    _budget: u64,
    _seed: u64,
    _report: &dyn Fn(QdProgress, Option<&Archive>),
    _cancel: &AtomicBool,
) -> anyhow::Result<Archive> {
    bail!("QD generation is not available in this build yet")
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
        if let Err(err) = spawned {
            let _ = self.sender.send((
                id,
                Some(JobOutput::Failed {
                    job: "starting a thread".into(),
                    error: err.to_string(),
                }),
            ));
            let _ = self.sender.send((id, None));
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

/// Writes the annotated segmentation (`vocabulary.json`) into `dir`; returns the files written.
pub fn export_segmentation(
    dir: &Path,
    object: &Object,
    vocabulary: &Vocabulary,
) -> anyhow::Result<String> {
    vocabulary
        .validate(object.points.len())
        .context("the vocabulary is not a partition of the object's points")?;
    let json = serde_json::json!({
        "format": "tagrasp-vocabulary/1",
        "object": object.name,
        "labels": vocabulary.labels,
        "points_per_label": vocabulary.points_per_label(),
        "point_label": vocabulary.point_label,
    });
    let path = dir.join("vocabulary.json");
    tagrasp_pipeline::write_atomic(&path, &serde_json::to_vec_pretty(&json)?)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(path.display().to_string())
}

/// Writes the ranking (`grasps.json`) into `dir`; returns the files written.
pub fn export_ranking(dir: &Path, document: &Document) -> anyhow::Result<String> {
    let Some(archive) = &document.archive else {
        bail!("nothing to export: no archive");
    };
    if document.ranking.is_empty() {
        bail!("nothing to export: the archive is not ranked (needs L_grasp and L_task)");
    }
    let ranking: Vec<_> = document
        .ranking
        .iter()
        .map(|r| {
            let g = &archive.grasps[r.archive_index];
            let t = g.object_from_hand.translation.vector;
            let q = g.object_from_hand.rotation.coords;
            serde_json::json!({
                "archive_index": r.archive_index,
                "score": r.score,
                "grasped_label": r.grasped_label,
                "force": r.force,
                "d_task": r.d_task,
                "width": g.width,
                "contact": [g.contact.x, g.contact.y, g.contact.z],
                "pose": {"position": [t.x, t.y, t.z], "orientation": [q.x, q.y, q.z, q.w]},
            })
        })
        .collect();
    let json = serde_json::json!({
        "format": "tagrasp-grasps/1",
        "object": document.object_name(),
        "task": document.task,
        "ranking": ranking,
    });
    let path = dir.join("grasps.json");
    tagrasp_pipeline::write_atomic(&path, &serde_json::to_vec_pretty(&json)?)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(path.display().to_string())
}
