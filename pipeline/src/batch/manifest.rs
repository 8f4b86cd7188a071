//! The manifest (`DS/manifest.json`, format `tagrasp-batch/1`): the settings, the objects with
//! their mesh hashes, and the jobs with their keys.
//!
//! It is planned from a folder of meshes (each file's stem names its object, which is also its
//! category) or from an objects file (format `tagrasp-batch-objects/1`):
//!
//! ```json
//! {"format": "tagrasp-batch-objects/1", "objects": [
//!   {"name": "mug", "tasks": ["pour", "hand over"]},
//!   {"name": "bracket-a", "mesh": "meshes/a.stl", "category": "bracket", "units": "mm",
//!    "mass_kg": 0.21, "tasks": ["hand over"]}]}
//! ```
//!
//! An entry without `mesh` is the bundled object of that name (its catalogue mesh and mass);
//! a `mesh` path is read relative to the objects file. An object's tasks are its own, else the
//! `--tasks` given, else a bundled object's Table I tasks.

use super::{BatchError, read_json, sha256_file, write_json};
use crate::catalogue::Catalogue;
use crate::input::{LengthUnit, LoadOptions, MIN_POINTS, SUPPORTED_EXTENSIONS};
use crate::plan::PlanConfig;
use crate::qd::{QdConfig, QdGenome, QdMethod};
use crate::score::{ScoreConfig, Scoring};
use crate::views::ViewOptions;
use crate::{Object, PipelineConfig};
use serde::{Deserialize, Serialize};
use std::path::{Component, Path, PathBuf};

/// The manifest's file name inside the dataset folder.
pub const MANIFEST_FILE: &str = "manifest.json";
/// The `format` of a manifest this version reads and writes.
pub const MANIFEST_FORMAT: &str = "tagrasp-batch/1";
/// The `format` of an objects file (optional in the file; checked when given).
pub const OBJECTS_FORMAT: &str = "tagrasp-batch-objects/1";

/// The settings every job of a dataset runs with: those of `tagrasp qd` and `tagrasp run
/// --plan`. The QD search is always on a table (a task job plans the arm's motion).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BatchSettings {
    /// Points sampled from each mesh.
    pub points: usize,
    /// The seed of the sampling, the search, the control group and the planner.
    pub seed: u64,
    /// QD evaluations per object.
    pub evals: u64,
    /// The QD algorithm.
    pub method: QdMethod,
    /// The QD genome.
    pub genome: QdGenome,
    /// Noisy replays per elite.
    pub replays: usize,
    /// The gripper's force limit (N).
    pub max_force: f32,
    /// Shake every grasp to the end (no race).
    pub full_shakes: bool,
    /// Side of the rendered views (pixels).
    pub view_size: u32,
    /// The ranking.
    pub score: Scoring,
    /// Grasps on L_grasp tried by the planner, best first.
    pub plan_tries: usize,
}

impl Default for BatchSettings {
    /// `tagrasp qd`'s and `tagrasp run`'s defaults: 20,000 points, seed 0, 20,000 ME-scs
    /// evaluations of the contact genome, 4 replays, 70 N, raced shakes, 512-pixel views, the
    /// clearance scoring, 20 plan tries.
    fn default() -> Self {
        let qd = QdConfig::default();
        Self {
            points: LoadOptions::default().num_points,
            seed: 0,
            evals: 20_000,
            method: qd.method,
            genome: qd.genome,
            replays: qd.replays,
            max_force: qd.hand.max_force_n,
            full_shakes: !qd.race,
            view_size: 512,
            score: Scoring::default(),
            plan_tries: PipelineConfig::default().plan_tries,
        }
    }
}

impl BatchSettings {
    /// The QD search of an object's QD job, on `threads` worker threads (`None`: all cores;
    /// the archive does not depend on it).
    pub fn qd_config(&self, threads: Option<usize>) -> QdConfig {
        let mut qd = QdConfig {
            evaluations: self.evals,
            seed: self.seed,
            method: self.method,
            genome: self.genome,
            threads,
            replays: self.replays,
            race: !self.full_shakes,
            ..QdConfig::default()
        };
        qd.hand = qd.hand.with_max_force(self.max_force);
        qd.physics.table = true;
        qd
    }

    /// The pipeline of a task job (its QD settings are the QD job's).
    pub fn pipeline_config(&self, threads: Option<usize>) -> PipelineConfig {
        PipelineConfig {
            views: ViewOptions::with_size(self.view_size),
            qd: self.qd_config(threads),
            score: ScoreConfig {
                scoring: self.score,
                ..ScoreConfig::default()
            },
            seed: self.seed,
            plan: PlanConfig {
                seed: self.seed,
                ..PlanConfig::default()
            },
            plan_tries: self.plan_tries,
            ..PipelineConfig::default()
        }
    }

    /// The load options of an object in `unit`.
    pub fn load_options(&self, unit: LengthUnit) -> LoadOptions {
        LoadOptions {
            num_points: self.points,
            seed: self.seed,
            unit,
            ..LoadOptions::default()
        }
    }

    /// Refuses settings no job could run with.
    pub fn validate(&self) -> Result<(), BatchError> {
        let bad = |m: String| Err(BatchError::Settings(m));
        if self.points < MIN_POINTS {
            return bad(format!(
                "--points {}: at least {MIN_POINTS} are needed",
                self.points
            ));
        }
        if self.evals == 0 {
            return bad("--evals must be at least 1".into());
        }
        if self.view_size < 16 {
            return bad(format!(
                "--view-size {}: at least 16 pixels",
                self.view_size
            ));
        }
        if self.plan_tries == 0 {
            return bad("--plan-tries must be at least 1".into());
        }
        self.qd_config(None)
            .validate()
            .map_err(|e| BatchError::Settings(format!("the QD settings: {e}")))
    }
}

/// One object of the dataset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectEntry {
    /// Its name in the dataset: unique, a folder name ([`slug`]).
    pub name: String,
    /// What the labeler and the reasoner are told the object is (e.g. `"mug"`).
    pub category: String,
    /// Its mesh or cloud file, relative to the dataset folder (`/` separators) or absolute;
    /// `None` for the bundled object `category`.
    pub mesh: Option<String>,
    /// The length unit of the mesh file.
    pub units: LengthUnit,
    /// The object's mass (kg); a bundled object's is the catalogue's.
    pub mass_kg: Option<f32>,
    /// SHA-256 of the mesh file's bytes.
    pub mesh_sha256: String,
    /// Its tasks, in order.
    pub tasks: Vec<String>,
}

/// What a job makes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JobKind {
    /// An object's QD archive.
    Qd,
    /// One task of an object: the run folder, ranked with the object's archive and planned.
    Task,
}

/// One job of the manifest.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Job {
    /// `<object>/qd` or `<object>/<task slug>`; also its folder under `jobs/`.
    pub id: String,
    /// What it makes.
    pub kind: JobKind,
    /// The object's [`ObjectEntry::name`].
    pub object: String,
    /// The task (task jobs).
    pub task: Option<String>,
    /// SHA-256 of everything its outputs depend on.
    pub key: String,
}

impl Job {
    /// Its output folder, relative to the dataset folder.
    pub fn dir(&self) -> String {
        format!("jobs/{}", self.id)
    }

    /// Its status record, relative to the dataset folder.
    pub fn status_file(&self) -> String {
        format!("status/{}.json", self.id)
    }

    /// The id of its object's QD job.
    pub fn qd_job_id(&self) -> String {
        qd_job_id(&self.object)
    }
}

fn qd_job_id(object: &str) -> String {
    format!("{object}/qd")
}

/// The jobs of a dataset (see the module documentation).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// [`MANIFEST_FORMAT`].
    pub format: String,
    /// The tagrasp version that planned it (part of every key).
    pub tagrasp_version: String,
    /// The settings of every job.
    pub settings: BatchSettings,
    /// The objects, in order.
    pub objects: Vec<ObjectEntry>,
    /// For each object in order: its QD job, then one job per task.
    pub jobs: Vec<Job>,
}

/// An objects file as written by hand.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectsFile {
    #[serde(default)]
    format: Option<String>,
    objects: Vec<ObjectsFileEntry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectsFileEntry {
    name: String,
    #[serde(default)]
    category: Option<String>,
    #[serde(default)]
    mesh: Option<PathBuf>,
    #[serde(default)]
    units: LengthUnit,
    #[serde(default)]
    mass_kg: Option<f32>,
    #[serde(default)]
    tasks: Vec<String>,
}

/// An object before its tasks are settled and its mesh hashed.
struct Candidate {
    name: String,
    category: String,
    mesh: Option<PathBuf>,
    units: LengthUnit,
    mass_kg: Option<f32>,
    tasks: Vec<String>,
}

/// A name as a folder name: lower case; letters, digits, `.`, `_` and `-` kept, runs of other
/// characters one `-`; no leading or trailing `-` or `.`. Empty when nothing is left.
pub fn slug(name: &str) -> String {
    let mut out = String::new();
    for c in name.trim().chars().flat_map(char::to_lowercase) {
        if c.is_ascii_alphanumeric() || c == '_' || c == '.' || c == '-' {
            out.push(c);
        } else if !out.ends_with('-') {
            out.push('-');
        }
    }
    out.trim_matches(|c| c == '-' || c == '.').to_owned()
}

impl Manifest {
    /// Plans the jobs of the objects at `objects` (a folder of meshes or an objects file) into
    /// a manifest for the dataset folder `ds`. `tasks` are the tasks of objects that list none.
    /// Every mesh is hashed; a missing one, a duplicate name or a bad task is an error naming
    /// it. Nothing is written.
    pub fn plan(
        objects: &Path,
        tasks: &[String],
        settings: BatchSettings,
        ds: &Path,
    ) -> Result<Self, BatchError> {
        settings.validate()?;
        for task in tasks {
            crate::reason::check_task(task)
                .map_err(|e| BatchError::Settings(format!("--tasks: {e}")))?;
        }
        let candidates = if objects.is_dir() {
            candidates_of_folder(objects)?
        } else {
            candidates_of_file(objects)?
        };
        if candidates.is_empty() {
            return Err(BatchError::invalid(objects, "names no object"));
        }
        let version = env!("CARGO_PKG_VERSION").to_owned();
        let catalogue = match candidates.iter().any(|c| c.mesh.is_none()) {
            true => Some(Catalogue::bundled()?),
            false => None,
        };
        let mut entries: Vec<ObjectEntry> = Vec::new();
        let mut jobs = Vec::new();
        for c in candidates {
            let name = slug(&c.name);
            if name.is_empty() {
                return Err(BatchError::invalid(
                    objects,
                    format!("the object name {:?} has no letter or digit", c.name),
                ));
            }
            if let Some(other) = entries.iter().find(|e| e.name == name) {
                return Err(BatchError::invalid(
                    objects,
                    format!(
                        "two objects are named {name:?} (from {:?} and {:?})",
                        other.category, c.name
                    ),
                ));
            }
            let (mesh, category, mass_kg, hash, bundled_tasks) = match &c.mesh {
                Some(path) => {
                    let hash = sha256_file(path)?;
                    (
                        Some(path_for_manifest(path, ds)),
                        c.category.clone(),
                        c.mass_kg,
                        hash,
                        Vec::new(),
                    )
                }
                None => {
                    let Some(catalogue) = &catalogue else {
                        return Err(BatchError::Settings(
                            "the bundled catalogue is not loaded".into(),
                        ));
                    };
                    let entry = catalogue.find(&c.category)?;
                    if c.units != LengthUnit::Metre {
                        return Err(BatchError::invalid(
                            objects,
                            format!(
                                "object {:?}: units apply to a mesh file; the bundled objects are in metres",
                                c.name
                            ),
                        ));
                    }
                    (
                        None,
                        entry.name.clone(),
                        entry.mass_kg,
                        sha256_file(&entry.mesh)?,
                        entry.tasks.clone(),
                    )
                }
            };
            if let Some(m) = mass_kg
                && !(m.is_finite() && m > 0.0)
            {
                return Err(BatchError::invalid(
                    objects,
                    format!("object {name:?}: mass_kg {m} must be a positive number"),
                ));
            }
            let object_tasks = if !c.tasks.is_empty() {
                c.tasks.clone()
            } else if !tasks.is_empty() {
                tasks.to_vec()
            } else {
                bundled_tasks
            };
            if object_tasks.is_empty() {
                return Err(BatchError::invalid(
                    objects,
                    format!(
                        "object {name:?} has no task: list its tasks in an objects file or give --tasks"
                    ),
                ));
            }
            let entry = ObjectEntry {
                name: name.clone(),
                category,
                mesh,
                units: c.units,
                mass_kg,
                mesh_sha256: hash,
                tasks: Vec::new(),
            };
            let qd_key = qd_key(&version, &entry, &settings);
            jobs.push(Job {
                id: qd_job_id(&name),
                kind: JobKind::Qd,
                object: name.clone(),
                task: None,
                key: qd_key.clone(),
            });
            let mut kept_tasks: Vec<String> = Vec::new();
            for task in object_tasks {
                let task = task.trim().to_owned();
                crate::reason::check_task(&task)
                    .map_err(|e| BatchError::invalid(objects, format!("object {name:?}: {e}")))?;
                if kept_tasks.contains(&task) {
                    continue;
                }
                let task_slug = slug(&task);
                if task_slug.is_empty() || task_slug == "qd" {
                    return Err(BatchError::invalid(
                        objects,
                        format!("object {name:?}: the task {task:?} gives no usable folder name"),
                    ));
                }
                let id = format!("{name}/{task_slug}");
                if let Some(other) = jobs.iter().find(|j| j.id == id) {
                    return Err(BatchError::invalid(
                        objects,
                        format!(
                            "object {name:?}: the tasks {task:?} and {:?} share the folder {task_slug:?}",
                            other.task.as_deref().unwrap_or("")
                        ),
                    ));
                }
                jobs.push(Job {
                    key: task_key(&qd_key, &task, &settings),
                    id,
                    kind: JobKind::Task,
                    object: name.clone(),
                    task: Some(task.clone()),
                });
                kept_tasks.push(task);
            }
            entries.push(ObjectEntry {
                tasks: kept_tasks,
                ..entry
            });
        }
        Ok(Self {
            format: MANIFEST_FORMAT.to_owned(),
            tagrasp_version: version,
            settings,
            objects: entries,
            jobs,
        })
    }

    /// Reads `DS/manifest.json`.
    pub fn read(ds: &Path) -> Result<Self, BatchError> {
        let path = ds.join(MANIFEST_FILE);
        let manifest: Self = read_json(&path)?.ok_or_else(|| {
            BatchError::invalid(
                &path,
                "no manifest: plan the dataset first (tagrasp batch plan --objects ... --out DS)",
            )
        })?;
        if manifest.format != MANIFEST_FORMAT {
            return Err(BatchError::invalid(
                &path,
                format!("format {:?}, expected {MANIFEST_FORMAT:?}", manifest.format),
            ));
        }
        Ok(manifest)
    }

    /// Writes `DS/manifest.json` (atomically), creating the folder.
    pub fn write(&self, ds: &Path) -> Result<PathBuf, BatchError> {
        let path = ds.join(MANIFEST_FILE);
        write_json(&path, self)?;
        Ok(path)
    }

    /// The object called `name`.
    pub fn object(&self, name: &str) -> Option<&ObjectEntry> {
        self.objects.iter().find(|o| o.name == name)
    }

    /// The job `id`.
    pub fn job(&self, id: &str) -> Option<&Job> {
        self.jobs.iter().find(|j| j.id == id)
    }

    /// Loads `entry`'s object as its jobs see it, after checking that its mesh's bytes are
    /// those planned. The object's name is its category.
    pub fn load_object(&self, ds: &Path, entry: &ObjectEntry) -> Result<Object, BatchError> {
        let options = self.settings.load_options(entry.units);
        let (path, mut object) = match &entry.mesh {
            Some(mesh) => {
                let path = mesh_path(ds, mesh);
                check_hash(&path, &entry.mesh_sha256)?;
                let object = crate::input::load_object(&path, &entry.category, &options)
                    .map_err(crate::catalogue::CatalogueError::from)?;
                (path, object)
            }
            None => {
                let catalogue = Catalogue::bundled()?;
                let found = catalogue.find(&entry.category)?;
                check_hash(&found.mesh, &entry.mesh_sha256)?;
                (
                    found.mesh.clone(),
                    catalogue.load_object(&entry.category, &options)?,
                )
            }
        };
        tracing::debug!(mesh = %path.display(), points = object.points.len(), "object loaded");
        object.mass_kg = entry.mass_kg;
        Ok(object)
    }
}

fn check_hash(path: &Path, planned: &str) -> Result<(), BatchError> {
    let found = sha256_file(path)?;
    if found != planned {
        return Err(BatchError::MeshChanged {
            path: path.to_path_buf(),
            planned: planned.to_owned(),
            found,
        });
    }
    Ok(())
}

/// The key of an object's QD job: the tagrasp version, the mesh's hash, how it is read, and
/// the settings of the sampling and the search.
fn qd_key(version: &str, entry: &ObjectEntry, s: &BatchSettings) -> String {
    let inputs = serde_json::json!({
        "job": "qd",
        "format": MANIFEST_FORMAT,
        "tagrasp_version": version,
        "mesh_sha256": entry.mesh_sha256,
        "category": entry.category,
        "units": entry.units,
        "mass_kg": entry.mass_kg,
        "points": s.points,
        "seed": s.seed,
        "evals": s.evals,
        "method": s.method,
        "genome": s.genome,
        "replays": s.replays,
        "max_force": s.max_force,
        "full_shakes": s.full_shakes,
    });
    super::sha256_hex(inputs.to_string().as_bytes())
}

/// The key of a task job: its object's QD key, the task, and the settings of the views, the
/// ranking and the planner.
fn task_key(qd_key: &str, task: &str, s: &BatchSettings) -> String {
    let inputs = serde_json::json!({
        "job": "task",
        "qd_key": qd_key,
        "task": task,
        "view_size": s.view_size,
        "score": s.score,
        "plan_tries": s.plan_tries,
    });
    super::sha256_hex(inputs.to_string().as_bytes())
}

/// A mesh of the manifest as a path: a relative one is relative to the dataset folder as
/// resolved when it was planned (its `..` taken off the resolved folder, so the path works
/// before the folder exists, and errors name the file plainly).
fn mesh_path(ds: &Path, mesh: &str) -> PathBuf {
    let path = Path::new(mesh);
    if path.is_absolute() {
        return path.to_path_buf();
    }
    let mut out = std::fs::canonicalize(ds)
        .or_else(|_| std::path::absolute(ds))
        .unwrap_or_else(|_| ds.to_path_buf());
    for part in mesh.split('/') {
        match part {
            "" | "." => {}
            ".." => {
                out.pop();
            }
            name => out.push(name),
        }
    }
    out
}

/// How the manifest names `mesh`: relative to the dataset folder when both resolve (so that the
/// dataset and its meshes can move together), else absolute.
fn path_for_manifest(mesh: &Path, ds: &Path) -> String {
    let absolute = std::fs::canonicalize(mesh).unwrap_or_else(|_| mesh.to_path_buf());
    let ds_absolute = match std::fs::canonicalize(ds) {
        Ok(p) => Some(p),
        // The dataset folder may not exist yet: resolve its parent.
        Err(_) => std::path::absolute(ds).ok().and_then(|abs| {
            let name = abs.file_name()?.to_owned();
            let parent = std::fs::canonicalize(abs.parent()?).ok()?;
            Some(parent.join(name))
        }),
    };
    match ds_absolute.and_then(|base| relative_path(&absolute, &base)) {
        Some(rel) => rel,
        None => absolute.display().to_string(),
    }
}

/// `target` relative to `base` (both absolute), with `..` where needed; `None` without a common
/// root.
fn relative_path(target: &Path, base: &Path) -> Option<String> {
    let t: Vec<Component> = target.components().collect();
    let b: Vec<Component> = base.components().collect();
    if t.first() != b.first() {
        return None;
    }
    let common = t.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let mut parts: Vec<String> = std::iter::repeat_n("..".to_owned(), b.len() - common).collect();
    parts.extend(
        t[common..]
            .iter()
            .map(|c| c.as_os_str().to_string_lossy().into_owned()),
    );
    Some(parts.join("/"))
}

/// The objects of a folder: every file with a mesh or cloud extension, by file name.
fn candidates_of_folder(folder: &Path) -> Result<Vec<Candidate>, BatchError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(folder)
        .map_err(BatchError::io(folder, "cannot list the folder"))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.is_file()
                && p.extension().is_some_and(|e| {
                    SUPPORTED_EXTENSIONS.contains(&e.to_string_lossy().to_lowercase().as_str())
                })
        })
        .collect();
    files.sort();
    Ok(files
        .into_iter()
        .map(|path| {
            let stem = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            Candidate {
                name: stem.clone(),
                category: stem,
                mesh: Some(path),
                units: LengthUnit::Metre,
                mass_kg: None,
                tasks: Vec::new(),
            }
        })
        .collect())
}

/// The objects of an objects file (see the module documentation).
fn candidates_of_file(path: &Path) -> Result<Vec<Candidate>, BatchError> {
    let file: ObjectsFile = read_json(path)?.ok_or_else(|| {
        BatchError::invalid(
            path,
            "no such file or folder (give a folder of meshes or an objects file)",
        )
    })?;
    if let Some(format) = &file.format
        && format != OBJECTS_FORMAT
    {
        return Err(BatchError::invalid(
            path,
            format!("format {format:?}, expected {OBJECTS_FORMAT:?}"),
        ));
    }
    let folder = path.parent().unwrap_or(Path::new("."));
    Ok(file
        .objects
        .into_iter()
        .map(|e| Candidate {
            category: e.category.unwrap_or_else(|| e.name.clone()),
            mesh: e.mesh.map(|m| folder.join(m)),
            name: e.name,
            units: e.units,
            mass_kg: e.mass_kg,
            tasks: e.tasks,
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn objects_file(dir: &Path, text: &str) -> PathBuf {
        let path = dir.join("objects.json");
        std::fs::write(&path, text).unwrap();
        path
    }

    #[test]
    fn slugs_are_folder_names() {
        assert_eq!(slug("hand over"), "hand-over");
        assert_eq!(slug("  Power Drill! "), "power-drill");
        assert_eq!(slug("044_flat_screwdriver"), "044_flat_screwdriver");
        assert_eq!(slug("../etc"), "etc");
        assert_eq!(slug("//"), "");
    }

    #[test]
    fn relative_paths_climb_out_of_the_dataset() {
        let root = std::env::temp_dir().join("a");
        let dataset = root.join("ds");
        assert_eq!(
            relative_path(&root.join("meshes").join("m.stl"), &dataset).as_deref(),
            Some("../meshes/m.stl")
        );
        assert_eq!(
            relative_path(&dataset.join("m.stl"), &dataset).as_deref(),
            Some("m.stl")
        );
    }

    #[test]
    fn a_plan_has_one_qd_job_per_object_and_one_job_per_task() {
        let tmp = tempfile::tempdir().unwrap();
        let file = objects_file(
            tmp.path(),
            r#"{"objects": [{"name": "mug", "tasks": ["pour", "hand over", "pour"]},
                            {"name": "knife"}]}"#,
        );
        let tasks = vec!["cut".to_owned()];
        let ds = tmp.path().join("ds");
        let m = Manifest::plan(&file, &tasks, BatchSettings::default(), &ds).unwrap();
        let ids: Vec<&str> = m.jobs.iter().map(|j| j.id.as_str()).collect();
        assert_eq!(
            ids,
            [
                "mug/qd",
                "mug/pour",
                "mug/hand-over",
                "knife/qd",
                "knife/cut"
            ]
        );
        assert_eq!(m.objects[0].mesh, None);
        assert_eq!(m.objects[0].mass_kg, Some(0.118), "the catalogue's mass");
        assert_eq!(m.objects[0].mesh_sha256.len(), 64);
        // Same inputs, same keys; another seed, other keys.
        let again = Manifest::plan(&file, &tasks, BatchSettings::default(), &ds).unwrap();
        assert_eq!(m, again);
        let seeded = BatchSettings {
            seed: 1,
            ..BatchSettings::default()
        };
        let other = Manifest::plan(&file, &tasks, seeded, &ds).unwrap();
        for (a, b) in m.jobs.iter().zip(&other.jobs) {
            assert_ne!(a.key, b.key, "{}", a.id);
        }
        // The view size is not a setting of the search: the QD keys stay.
        let bigger = BatchSettings {
            view_size: 256,
            ..BatchSettings::default()
        };
        let views = Manifest::plan(&file, &tasks, bigger, &ds).unwrap();
        assert_eq!(m.jobs[0].key, views.jobs[0].key);
        assert_ne!(m.jobs[1].key, views.jobs[1].key);
    }

    #[test]
    fn a_folder_of_meshes_names_each_object_by_its_stem() {
        let tmp = tempfile::tempdir().unwrap();
        let meshes = tmp.path().join("meshes");
        std::fs::create_dir_all(&meshes).unwrap();
        let mug = Catalogue::bundled()
            .unwrap()
            .find("mug")
            .unwrap()
            .mesh
            .clone();
        std::fs::copy(&mug, meshes.join("Blue Mug.stl")).unwrap();
        std::fs::write(meshes.join("notes.txt"), "not a mesh").unwrap();
        let ds = tmp.path().join("ds");
        let tasks = vec!["pour".to_owned(), "hand over".to_owned()];
        let m = Manifest::plan(&meshes, &tasks, BatchSettings::default(), &ds).unwrap();
        assert_eq!(m.objects.len(), 1);
        let o = &m.objects[0];
        assert_eq!(o.name, "blue-mug");
        assert_eq!(o.category, "Blue Mug");
        assert_eq!(o.mesh.as_deref(), Some("../meshes/Blue Mug.stl"));
        assert_eq!(o.tasks, tasks);
        let object = m.load_object(&ds, o);
        assert!(object.is_ok(), "{:?}", object.err());
    }

    #[test]
    fn bad_inputs_name_the_object_or_the_file() {
        let tmp = tempfile::tempdir().unwrap();
        let ds = tmp.path().join("ds");
        let plan = |text: &str, tasks: &[&str]| {
            let file = objects_file(tmp.path(), text);
            let tasks: Vec<String> = tasks.iter().map(|t| t.to_string()).collect();
            Manifest::plan(&file, &tasks, BatchSettings::default(), &ds)
                .unwrap_err()
                .to_string()
        };
        let e = plan(
            r#"{"objects": [{"name": "x", "mesh": "missing.stl"}]}"#,
            &["cut"],
        );
        assert!(
            e.contains("missing.stl") && e.contains("cannot read"),
            "{e}"
        );
        let e = plan(
            r#"{"objects": [{"name": "mug"}, {"name": "Mug"}]}"#,
            &["pour"],
        );
        assert!(e.contains("two objects are named \"mug\""), "{e}");
        let e = plan(r#"{"objects": [{"name": "teapot"}]}"#, &["pour"]);
        assert!(e.contains("unknown object \"teapot\""), "{e}");
        let e = plan(
            r#"{"objects": [{"name": "mug", "tasks": ["hand over", "hand-over"]}]}"#,
            &[],
        );
        assert!(e.contains("share the folder \"hand-over\""), "{e}");
        let e = plan(r#"{"objects": [{"name": "mug", "colour": "red"}]}"#, &[]);
        assert!(e.contains("objects.json") && e.contains("colour"), "{e}");
        let e = Manifest::read(&ds).unwrap_err().to_string();
        assert!(
            e.contains("manifest.json") && e.contains("batch plan"),
            "{e}"
        );
    }
}
