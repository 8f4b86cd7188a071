//! The operator's window: panels around the 3D viewport, background jobs, the project file.

use super::callback;
use super::document::{Document, ObjectSource};
use super::edits::VocabEdit;
use super::panels::file_picker::{FilePicker, PickPurpose};
use super::pipeline_jobs::{self, BundledObject, JobOutput, Jobs, LoadedArchive, QdProgress};
use super::project_file::{self, ProjectFile};
use super::scene;
use super::viewport::{Selection, ViewportState};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tagrasp_pipeline::views::ViewKind;
use tagrasp_pipeline::{Archive, PcaFrame, TaskParts};

/// Which file dialogs the window uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FileDialogs {
    /// The system's dialog (the desktop portal on Linux); the in-window picker where it does not
    /// open.
    #[default]
    Native,
    /// Always the in-window picker.
    InWindow,
}

/// The keyboard shortcuts, shown in the menus (Cmd instead of Ctrl on macOS).
pub mod shortcuts {
    use egui::{Key, KeyboardShortcut, Modifiers};

    /// Open an object, archive or project.
    pub const OPEN: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::O);
    /// Save the project.
    pub const SAVE: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::S);
    /// Export the ranking (or the segmentation) into the export folder.
    pub const EXPORT: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::E);
    /// Undo a vocabulary edit.
    pub const UNDO: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::Z);
    /// Redo it.
    pub const REDO: KeyboardShortcut =
        KeyboardShortcut::new(Modifiers::COMMAND.plus(Modifiers::SHIFT), Key::Z);
    /// Redo, the other way.
    pub const REDO_Y: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::Y);
    /// Frame the object.
    pub const FIT: KeyboardShortcut = KeyboardShortcut::new(Modifiers::NONE, Key::F);
    /// The six principal-axis views, in `ViewKind::ALL`'s order.
    pub const VIEWS: [KeyboardShortcut; 6] = [
        KeyboardShortcut::new(Modifiers::NONE, Key::Num1),
        KeyboardShortcut::new(Modifiers::NONE, Key::Num2),
        KeyboardShortcut::new(Modifiers::NONE, Key::Num3),
        KeyboardShortcut::new(Modifiers::NONE, Key::Num4),
        KeyboardShortcut::new(Modifiers::NONE, Key::Num5),
        KeyboardShortcut::new(Modifiers::NONE, Key::Num6),
    ];
}

/// How the window was asked to start.
#[derive(Clone, Debug, Default)]
pub struct GuiOptions {
    /// A bundled object to open.
    pub object: Option<String>,
    /// The task to rank the object's archive for (else a bundled object's first task).
    pub task: Option<String>,
    /// An archive to open with the object (else a bundled object's bundled archive).
    pub archive: Option<PathBuf>,
    /// Which file dialogs to use.
    pub file_dialogs: FileDialogs,
    /// A project file to open.
    pub project: Option<PathBuf>,
    /// Save a screenshot of the window here once the object is shown.
    pub screenshot: Option<PathBuf>,
    /// Close the window after the screenshot.
    pub exit_after_screenshot: bool,
}

/// A message shown to the operator.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Message {
    /// An error (red) or information.
    pub is_error: bool,
    /// The text.
    pub text: String,
}

/// What the Vocabulary panel paints with the brush or lasso.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PaintTarget {
    /// An existing label.
    Existing(String),
    /// A new label split off with this name.
    New(String),
}

/// The widgets' transient state (text being typed and the like).
#[derive(Default)]
pub struct PanelState {
    /// The label being renamed and the name typed so far.
    pub renaming: Option<(String, String)>,
    /// Focus the rename field on its first frame.
    pub rename_focus: bool,
    /// Labels ticked for merging.
    pub merge_selection: Vec<String>,
    /// What brush and lasso paint.
    pub paint_target: Option<PaintTarget>,
    /// Name for a new label split off by brush or lasso.
    pub new_label: String,
    /// The task text being typed.
    pub task_text: String,
    /// QD evaluation budget.
    pub qd_budget: u64,
    /// QD seed.
    pub qd_seed: u64,
    /// Latest QD progress.
    pub qd_progress: Option<QdProgress>,
    /// Folder for exports.
    pub export_dir: String,
    /// Path typed for an object file.
    pub open_path: String,
    /// Category name for an object file.
    pub open_name: String,
    /// Length unit of the object files opened next (dialog, typed path or dropped).
    pub open_unit: tagrasp_pipeline::input::LengthUnit,
    /// Show the "unsaved changes" dialog.
    pub confirm_close: bool,
    /// Plan playback running.
    pub plan_playing: bool,
}

/// The operator GUI (an `eframe::App`).
pub struct GuiApp {
    /// The document.
    pub document: Document,
    /// The 3D viewport.
    pub viewport: ViewportState,
    /// Background jobs.
    pub jobs: Jobs,
    /// Panel state.
    pub panels: PanelState,
    /// Errors and notices, newest last.
    pub messages: Vec<Message>,
    /// The bundled objects.
    pub bundled: Vec<BundledObject>,
    /// The project file, once saved or opened.
    pub project_path: Option<PathBuf>,
    /// The wgpu state (for screenshots of the viewport).
    pub render_state: Option<egui_wgpu::RenderState>,
    pending_project: Option<ProjectFile>,
    options: GuiOptions,
    opened_at: Option<Instant>,
    /// Time from asking to open the object to its first coloured frame.
    pub open_to_first_frame: Option<Duration>,
    screenshot: Arc<Mutex<Option<Arc<egui::ColorImage>>>>,
    screenshot_requested: bool,
    allow_close: bool,
    title: String,
    pending_task: Option<String>,
    pending_archive: Option<PathBuf>,
    pending_fit: bool,
    /// Fit again when the first ranking of a newly opened object arrives, so that g*'s hand is
    /// framed with the object.
    fit_when_ranked: bool,
    archive_generation: u64,
    /// Time from asking to open the object to the first frame that shows ranked grasps.
    pub open_to_ranked_frame: Option<Duration>,
    /// The in-window file picker, while open.
    pub file_picker: Option<FilePicker>,
    /// Which file dialogs are used now (the in-window picker once the system's did not open).
    pub file_dialogs: FileDialogs,
}

impl GuiApp {
    /// Creates the app; installs the viewport renderer into eframe's wgpu state.
    pub fn new(cc: &eframe::CreationContext<'_>, options: GuiOptions) -> Self {
        if let Some(rs) = &cc.wgpu_render_state {
            callback::install(rs, None, 1);
        } else {
            tracing::warn!("no wgpu render state: the 3D viewport will stay empty");
        }
        let mut app = Self::headless(options);
        app.render_state = cc.wgpu_render_state.clone();
        app.jobs.set_repaint(cc.egui_ctx.clone());
        app.start();
        app
    }

    fn headless(options: GuiOptions) -> Self {
        let mut messages = Vec::new();
        let bundled = pipeline_jobs::bundled_objects().unwrap_or_else(|err| {
            messages.push(Message {
                is_error: true,
                text: format!("bundled objects: {err:#}"),
            });
            Vec::new()
        });
        Self {
            document: Document::default(),
            viewport: ViewportState::default(),
            jobs: Jobs::default(),
            panels: PanelState {
                qd_budget: 20_000,
                qd_seed: 0,
                export_dir: "tagrasp-export".into(),
                ..Default::default()
            },
            messages,
            bundled,
            project_path: None,
            render_state: None,
            pending_project: None,
            pending_task: options.task.clone(),
            pending_archive: options.archive.clone(),
            pending_fit: false,
            fit_when_ranked: false,
            archive_generation: 0,
            open_to_ranked_frame: None,
            file_picker: None,
            file_dialogs: options.file_dialogs,
            options,
            opened_at: None,
            open_to_first_frame: None,
            screenshot: Arc::new(Mutex::new(None)),
            screenshot_requested: false,
            allow_close: false,
            title: String::new(),
        }
    }

    fn start(&mut self) {
        if let Some(path) = self.options.project.clone() {
            self.open_project(&path);
        } else if let Some(name) = self.options.object.clone() {
            self.open_object(ObjectSource::Bundled(name));
        }
    }

    /// Reports an error in the window (and the log).
    pub fn error(&mut self, text: impl Into<String>) {
        let text = text.into();
        tracing::error!("{text}");
        self.messages.push(Message {
            is_error: true,
            text,
        });
    }

    /// Reports a notice in the window.
    pub fn notice(&mut self, text: impl Into<String>) {
        self.messages.push(Message {
            is_error: false,
            text: text.into(),
        });
    }

    /// Opens the object file `path` as the category `name`, in the panel's file unit (the
    /// file dialog, a typed path and a dropped file all come here).
    pub fn open_object_file(&mut self, path: PathBuf, name: String) {
        let unit = self.panels.open_unit;
        self.open_object(ObjectSource::File { path, name, unit });
    }

    /// Opens an object in the background, with its archive: the one given on the command line
    /// for the first object, else a bundled object's bundled archive (none for a project, which
    /// names its own).
    pub fn open_object(&mut self, source: ObjectSource) {
        self.opened_at = Some(Instant::now());
        self.open_to_first_frame = None;
        self.open_to_ranked_frame = None;
        let name = format!("opening {}", source.name());
        let given_archive = self.pending_archive.take();
        let bundled_archive = self.pending_project.is_none();
        self.jobs.spawn(name, move |_| {
            let (object, tasks) = pipeline_jobs::load_object(&source)?;
            let archive = match (&given_archive, &source) {
                (Some(path), _) => Some(pipeline_jobs::load_archive_for(path)),
                (None, ObjectSource::Bundled(_)) if bundled_archive => {
                    pipeline_jobs::bundled_archive_path(&object.name)
                        .map(|p| pipeline_jobs::load_archive_for(&p))
                }
                _ => None,
            }
            .map(Box::new);
            Ok(JobOutput::ObjectLoaded {
                source,
                object,
                tasks,
                archive,
            })
        });
    }

    /// Opens a project file: its object first, then its edits, task and archive.
    pub fn open_project(&mut self, path: &Path) {
        match ProjectFile::load(path) {
            Ok(project) => {
                self.project_path = Some(path.to_path_buf());
                let object = project.object.clone();
                self.pending_project = Some(project);
                self.open_object(object);
            }
            Err(err) => self.error(format!("{err:#}")),
        }
    }

    /// Opens a `.json` file: a project or an archive, by its `format` key.
    pub fn open_json(&mut self, path: &Path) {
        match pipeline_jobs::json_kind(path) {
            Ok(pipeline_jobs::JsonKind::Project) => self.open_project(path),
            Ok(pipeline_jobs::JsonKind::Archive) => self.open_archive(path),
            Err(err) => self.error(format!("{err:#}")),
        }
    }

    /// Opens any file the window knows: a `.json` project or archive, else a mesh or cloud.
    pub fn open_path(&mut self, path: PathBuf) {
        let is_json = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        if is_json {
            self.open_json(&path);
        } else {
            let name = object_name_from_path(&path);
            self.open_object_file(path, name);
        }
    }

    /// Saves the project (atomically) to `path`.
    pub fn save_project(&mut self, path: &Path) -> anyhow::Result<()> {
        let Some(source) = self.document.source.clone() else {
            anyhow::bail!("nothing to save: no object is open");
        };
        let project = ProjectFile {
            format: project_file::FORMAT.into(),
            object: source,
            edits: self.document.history.edits(),
            vocabulary: self.document.vocabulary.clone(),
            task: self.document.task.clone(),
            task_parts: self.document.task_parts.clone(),
            gains: self.document.gains,
            archive_path: self.document.archive_path.clone(),
        };
        project.save(path)?;
        self.project_path = Some(path.to_path_buf());
        self.document.dirty = false;
        self.notice(format!("saved {}", path.display()));
        Ok(())
    }

    /// Applies a vocabulary edit; an invalid one is reported, not applied.
    pub fn edit(&mut self, edit: VocabEdit) {
        match self.document.edit(edit) {
            Ok(()) => self.after_vocabulary_change(),
            Err(err) => self.error(format!("{err}")),
        }
    }

    /// Undoes the last vocabulary edit.
    pub fn undo(&mut self) {
        if self.document.undo().is_some() {
            self.after_vocabulary_change();
        }
    }

    /// Redoes the last undone vocabulary edit.
    pub fn redo(&mut self) {
        if self.document.redo().is_some() {
            self.after_vocabulary_change();
        }
    }

    fn after_vocabulary_change(&mut self) {
        if let Some(v) = &self.document.vocabulary {
            if let Some(PaintTarget::Existing(l)) = &self.panels.paint_target
                && v.index_of(l).is_none()
            {
                self.panels.paint_target = None;
            }
            self.panels
                .merge_selection
                .retain(|l| v.index_of(l).is_some());
        }
        self.rerank();
    }

    /// Sets the task and asks the reasoner (in the background) for L_grasp and L_task.
    pub fn apply_task(&mut self, task: &str) {
        let task = task.trim().to_owned();
        if task.is_empty() {
            self.error("type a task first");
            return;
        }
        self.document.task.clone_from(&task);
        self.panels.task_text.clone_from(&task);
        self.document.dirty = true;
        self.reason_task();
    }

    /// Asks the reasoner (in the background) for the document's task's L_grasp and L_task.
    fn reason_task(&mut self) {
        let task = self.document.task.clone();
        let (Some(object), Some(vocabulary)) = (
            self.document.object.clone(),
            self.document.vocabulary.clone(),
        ) else {
            return;
        };
        self.jobs
            .spawn(format!("reasoning about {task:?}"), move |_| {
                let parts = pipeline_jobs::reason(&object, &task, &vocabulary)?;
                Ok(JobOutput::Reasoned { task, parts })
            });
    }

    /// Overrides L_grasp / L_task by hand.
    pub fn override_task_parts(&mut self, grasp_label: String, task_label: String) {
        let task = self.document.task.clone();
        self.document.task_parts = Some(TaskParts {
            task,
            grasp_label,
            task_label,
            rationale: "set by the operator".into(),
            reasoner: "operator".into(),
        });
        self.document.dirty = true;
        self.rerank();
    }

    /// Recomputes the ranking (cheap: on the UI thread) and the viewport's colours and glyphs.
    pub fn rerank(&mut self) {
        let grasps = self.document.archive.as_ref().map_or(0, |a| a.grasps.len());
        if self.viewport.focused_grasp.is_some_and(|i| i >= grasps) {
            self.viewport.focused_grasp = None;
        }
        match pipeline_jobs::rank(&self.document) {
            Ok(ranking) => {
                if self.fit_when_ranked && !ranking.is_empty() {
                    self.fit_when_ranked = false;
                    self.pending_fit = true;
                }
                self.document.ranking = ranking;
            }
            Err(err) => {
                self.document.ranking.clear();
                self.error(format!("{err:#}"));
            }
        }
        self.viewport.invalidate();
    }

    /// Opens an `archive.json` and ranks it for the current task.
    pub fn open_archive(&mut self, path: &Path) {
        if self.take_archive(pipeline_jobs::load_archive_for(path)) {
            self.document.dirty = true;
        }
    }

    /// Installs an archive read from a file (checked against the object; a misfit is shown,
    /// not refused); returns whether it was installed.
    fn take_archive(&mut self, loaded: LoadedArchive) -> bool {
        let LoadedArchive { path, archive } = loaded;
        match archive {
            Ok(archive) => {
                let mismatch = self
                    .document
                    .object
                    .as_ref()
                    .and_then(|o| archive.check_fits(o).err());
                match mismatch {
                    // The operator sees the grasps and decides; the CLI refuses such an archive.
                    Some(m) => self.error(format!("{}: {m}", pipeline_jobs::display_path(&path))),
                    None => self.notice(format!(
                        "{}: {} grasps of {:?}",
                        pipeline_jobs::display_path(&path),
                        archive.grasps.len(),
                        archive.object
                    )),
                }
                self.fit_when_ranked = true;
                self.set_archive(archive, Some(path));
                true
            }
            Err(err) => {
                self.error(err);
                false
            }
        }
    }

    /// Replaces the archive: the plan and the focused grasp, which name grasps of the old one,
    /// are cleared, and the new archive is ranked.
    pub fn set_archive(&mut self, archive: Archive, path: Option<PathBuf>) {
        self.document.archive = Some(archive);
        self.document.archive_path = path;
        self.archive_generation += 1;
        self.clear_plan();
        self.rerank();
    }

    /// Drops the plan and the grasp focused in the list.
    pub fn clear_plan(&mut self) {
        self.document.plan = None;
        self.document.plan_time_s = 0.0;
        self.panels.plan_playing = false;
        self.viewport.focused_grasp = None;
        self.viewport.invalidate();
    }

    /// The rank of the archive's grasp `archive_index` in the ranking (0 = g*).
    pub fn rank_of(&self, archive_index: usize) -> Option<usize> {
        self.document
            .ranking
            .iter()
            .position(|r| r.archive_index == archive_index)
    }

    /// How the window names the archive's grasp `archive_index`: by its rank ("g*",
    /// "grasp #3"), or "an unranked grasp".
    pub fn grasp_name(&self, archive_index: usize) -> String {
        match self.rank_of(archive_index) {
            Some(0) => "g*".to_owned(),
            Some(r) => format!("grasp #{}", r + 1),
            None => "an unranked grasp".to_owned(),
        }
    }

    /// Saves the archive as an `archive.json` and remembers the path for the project file.
    pub fn save_archive(&mut self, path: &Path) -> anyhow::Result<()> {
        let Some(archive) = &self.document.archive else {
            anyhow::bail!("nothing to save: no archive");
        };
        pipeline_jobs::save_archive(path, archive)?;
        self.document.archive_path = Some(path.to_path_buf());
        self.document.dirty = true;
        self.notice(format!("saved {}", path.display()));
        Ok(())
    }

    /// Starts QD generation with the panel's budget and seed.
    pub fn start_qd(&mut self) {
        let Some(object) = self.document.object.clone() else {
            self.error("open an object first");
            return;
        };
        let (budget, seed) = (self.panels.qd_budget, self.panels.qd_seed);
        self.panels.qd_progress = Some(QdProgress {
            budget,
            ..Default::default()
        });
        self.jobs.spawn("QD generation", move |handle| {
            let report = |p: QdProgress, a: Option<&Archive>| {
                handle.set_progress(p.evaluations as f32 / p.budget.max(1) as f32);
                handle.send(JobOutput::QdProgress(p, a.cloned()));
            };
            let archive =
                pipeline_jobs::generate_archive(&object, budget, seed, &report, &handle.cancel)?;
            Ok(JobOutput::QdDone(archive))
        });
    }

    /// Handles the results of background jobs that have arrived.
    pub fn handle_jobs(&mut self) {
        for output in self.jobs.poll() {
            self.handle(output);
        }
    }

    /// Blocks until every background job has finished (or `timeout`), handling their results.
    /// For tests and the screenshot mode.
    pub fn wait_for_jobs(&mut self, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        while self.jobs.busy() {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return false;
            }
            for output in self.jobs.wait(left.min(Duration::from_millis(200))) {
                self.handle(output);
            }
        }
        self.handle_jobs();
        true
    }

    fn handle(&mut self, output: JobOutput) {
        match output {
            JobOutput::ObjectLoaded {
                source,
                object,
                tasks,
                archive,
            } => {
                self.jobs.cancel("QD");
                self.clear_plan();
                self.panels.renaming = None;
                self.panels.merge_selection.clear();
                self.panels.paint_target = None;
                self.panels.qd_progress = None;
                if self.pending_project.is_none() {
                    let task = self
                        .pending_task
                        .take()
                        .or_else(|| tasks.first().cloned())
                        .unwrap_or_else(|| self.document.task.clone());
                    self.document.task.clone_from(&task);
                    self.panels.task_text = task;
                }
                let doc = &mut self.document;
                doc.pca = PcaFrame::from_points(&object.points);
                doc.source = Some(source);
                doc.catalogue_tasks = tasks;
                doc.vocabulary = None;
                doc.history.clear();
                doc.task_parts = None;
                doc.archive = None;
                doc.archive_path = None;
                doc.ranking.clear();
                doc.plan = None;
                doc.plan_time_s = 0.0;
                doc.dirty = false;
                doc.object = Some(object.clone());
                self.viewport.set_object(&self.document);
                self.pending_fit = true;
                self.fit_when_ranked = true;
                self.archive_generation += 1;
                if let Some(loaded) = archive {
                    self.take_archive(*loaded);
                }
                self.document.dirty = false;
                let object_name = object.name.clone();
                self.jobs
                    .spawn(format!("segmenting {object_name}"), move |_| {
                        let vocabulary = pipeline_jobs::segment(&object)?;
                        Ok(JobOutput::Segmented {
                            object_name,
                            vocabulary,
                        })
                    });
            }
            JobOutput::Segmented {
                object_name,
                vocabulary,
            } => {
                if object_name != self.document.object_name() {
                    return;
                }
                self.document.vocabulary = Some(vocabulary);
                self.viewport.invalidate();
                if let Some(project) = self.pending_project.take() {
                    self.restore(project);
                } else if !self.document.task.is_empty() {
                    self.reason_task();
                }
                self.rerank();
            }
            JobOutput::Reasoned { task, parts } => {
                if task != self.document.task {
                    return;
                }
                match parts {
                    Some(parts) => self.document.task_parts = Some(parts),
                    None => self.notice(format!(
                        "no reasoner available for {task:?}: choose L_grasp and L_task by hand"
                    )),
                }
                self.rerank();
            }
            JobOutput::QdProgress(progress, archive) => {
                self.panels.qd_progress = Some(progress);
                if let Some(archive) = archive {
                    self.set_archive(archive, None);
                }
            }
            JobOutput::QdDone(archive) => {
                if archive.object != self.document.object_name() {
                    self.notice(format!(
                        "QD on {:?} ended after {:?} was opened: its archive is dropped",
                        archive.object,
                        self.document.object_name()
                    ));
                    return;
                }
                self.notice(format!(
                    "QD: {} grasps from {} evaluations",
                    archive.grasps.len(),
                    archive.evaluations
                ));
                self.set_archive(archive, None);
                self.document.dirty = true;
            }
            JobOutput::Planned {
                generation,
                archive_index,
                plan,
            } => {
                if generation != self.archive_generation {
                    self.notice("a plan for the previous archive arrived: dropped");
                    return;
                }
                self.notice(format!(
                    "planned {}: {:.1} s, {} waypoints",
                    self.grasp_name(archive_index),
                    pipeline_jobs::plan_duration_s(&plan),
                    plan.waypoints.len()
                ));
                self.document.plan = Some(*plan);
                self.document.plan_time_s = 0.0;
                self.panels.plan_playing = true;
                self.viewport.invalidate();
            }
            JobOutput::Failed { job, error } => self.error(format!("{job}: {error}")),
        }
    }

    /// Plans the arm (in the background) to the archive's grasp `archive_index`.
    pub fn plan_grasp(&mut self, archive_index: usize) {
        let (Some(object), Some(archive)) = (
            self.document.object.clone(),
            self.document
                .archive
                .clone()
                .filter(|a| archive_index < a.grasps.len()),
        ) else {
            self.error("no such grasp to plan");
            return;
        };
        let generation = self.archive_generation;
        let name = self.grasp_name(archive_index);
        self.jobs.spawn(format!("planning {name}"), move |_| {
            let plan = pipeline_jobs::plan(&object, &archive, archive_index)?;
            Ok(JobOutput::Planned {
                generation,
                archive_index,
                plan: Box::new(plan),
            })
        });
    }

    /// Moves the plan's playback to `t_s` (clamped to the plan).
    pub fn set_plan_time(&mut self, t_s: f64) {
        let Some(plan) = &self.document.plan else {
            return;
        };
        self.document.plan_time_s = t_s.clamp(0.0, pipeline_jobs::plan_duration_s(plan));
        self.viewport.invalidate();
    }

    fn advance_playback(&mut self, ctx: &egui::Context) {
        let Some(plan) = &self.document.plan else {
            return;
        };
        if !self.panels.plan_playing {
            return;
        }
        let duration = pipeline_jobs::plan_duration_s(plan);
        let dt = f64::from(ctx.input(|i| i.stable_dt).min(0.1));
        self.set_plan_time(self.document.plan_time_s + dt);
        if self.document.plan_time_s >= duration {
            self.panels.plan_playing = false;
        } else {
            ctx.request_repaint();
        }
    }

    fn restore(&mut self, project: ProjectFile) {
        let n = self.document.object.as_ref().map_or(0, |o| o.points.len());
        match project.vocabulary {
            Some(v) if v.validate(n).is_ok() => {
                self.document.vocabulary = Some(v);
            }
            _ => {
                for edit in project.edits {
                    if let Err(err) = self.document.edit(edit.clone()) {
                        self.error(format!("project edit {}: {err}", edit.describe()));
                    }
                }
            }
        }
        self.document.history.clear();
        self.document.task.clone_from(&project.task);
        self.panels.task_text = project.task;
        self.document.task_parts = project.task_parts;
        self.document.gains = project.gains;
        if let Some(path) = project.archive_path {
            self.open_archive(&path);
        }
        self.document.dirty = false;
        self.rerank();
    }

    /// Applies a finished brush stroke or lasso with the panel's paint target.
    fn apply_selection(&mut self, selection: Selection) {
        let edit = match self.panels.paint_target.clone() {
            Some(PaintTarget::Existing(label)) => VocabEdit::Repaint {
                label,
                points: selection.points,
            },
            Some(PaintTarget::New(label)) => {
                self.panels.paint_target = Some(PaintTarget::Existing(label.clone()));
                VocabEdit::Split {
                    label,
                    points: selection.points,
                }
            }
            None => {
                self.error("choose a label to paint with in the Vocabulary panel");
                return;
            }
        };
        self.edit(edit);
    }

    /// The window title: object, project and a `*` for unsaved changes.
    pub fn title(&self) -> String {
        let mut title = String::from("tagrasp");
        if let Some(s) = &self.document.source {
            title.push_str(&format!(" - {}", s.name()));
        }
        if let Some(p) = &self.project_path {
            title.push_str(&format!(" - {}", p.display()));
        }
        if self.document.dirty {
            title.push_str(" *");
        }
        title
    }

    /// Where the 3D viewport was drawn last frame.
    pub fn viewport_rect(&self) -> egui::Rect {
        self.viewport.rect
    }

    /// Saves the last frame of the 3D viewport as a PNG.
    pub fn save_viewport_png(&mut self, path: &Path) -> anyhow::Result<()> {
        let rs = self
            .render_state
            .as_ref()
            .ok_or_else(|| anyhow::anyhow!("no GPU renderer"))?;
        let image = callback::read_viewport(rs)?;
        save_png(path, image.width, image.height, &image.rgba)
    }

    /// Draws one frame of the whole window.
    pub fn frame(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        self.handle_jobs();
        self.handle_dropped_files(&ctx);
        self.handle_close(&ctx);
        self.handle_shortcuts(&ctx);
        self.advance_playback(&ctx);

        egui::Panel::top("menu").show(ui, |ui| self.menu_bar(ui));
        egui::Panel::bottom("status").show(ui, |ui| self.status_bar(ui));
        egui::Panel::left("left")
            .resizable(true)
            .default_size(290.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    self.object_panel(ui);
                    self.vocabulary_panel(ui);
                    self.task_panel(ui);
                    self.gains_panel(ui);
                });
            });
        egui::Panel::right("right")
            .resizable(true)
            .default_size(330.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    self.grasps_panel(ui);
                    self.qd_panel(ui);
                    self.export_panel(ui);
                });
            });
        egui::CentralPanel::default().show(ui, |ui| {
            self.viewport_toolbar(ui);
            let available = ui.available_size();
            if self.pending_fit && available.x > 1.0 && available.y > 1.0 {
                self.pending_fit = false;
                self.fit_view_with_aspect(available.x / available.y);
            }
            if let Some(selection) = self.viewport.show(ui, &self.document) {
                self.apply_selection(selection);
            }
            self.legend(ui, self.viewport.rect);
        });
        if self.panels.confirm_close {
            self.close_dialog(&ctx);
        }
        self.file_picker_window(&ctx);
        if let Some(opened) = self.opened_at
            && self.open_to_ranked_frame.is_none()
            && !self.document.ranking.is_empty()
        {
            let elapsed = opened.elapsed();
            self.open_to_ranked_frame = Some(elapsed);
            tracing::info!(
                ms = elapsed.as_secs_f64() * 1e3,
                "open to first frame with ranked grasps"
            );
        }

        if let (Some(opened), Some(first)) = (self.opened_at, self.viewport.first_coloured_frame)
            && self.open_to_first_frame.is_none()
            && first >= opened
        {
            self.open_to_first_frame = Some(first - opened);
            tracing::info!(
                ms = (first - opened).as_secs_f64() * 1e3,
                "open to first coloured frame"
            );
        }
        let title = self.title();
        if title != self.title {
            ctx.send_viewport_cmd(egui::ViewportCommand::Title(title.clone()));
            self.title = title;
        }
        self.handle_screenshot(&ctx);
        if self.jobs.busy() {
            ctx.request_repaint_after(Duration::from_millis(100));
        }
    }

    fn handle_dropped_files(&mut self, ctx: &egui::Context) {
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        for file in dropped {
            let path = file.path().to_path_buf();
            if !path.as_os_str().is_empty() {
                self.open_path(path);
            }
        }
    }

    fn handle_shortcuts(&mut self, ctx: &egui::Context) {
        if ctx.memory(|m| m.focused().is_some()) || self.file_picker.is_some() {
            return;
        }
        let pressed = |s: &egui::KeyboardShortcut| ctx.input_mut(|i| i.consume_shortcut(s));
        // The longer shortcut first: Ctrl+Shift+Z also matches Ctrl+Z.
        let redo = pressed(&shortcuts::REDO) || pressed(&shortcuts::REDO_Y);
        let undo = pressed(&shortcuts::UNDO);
        let open = pressed(&shortcuts::OPEN);
        let save = pressed(&shortcuts::SAVE);
        let export = pressed(&shortcuts::EXPORT);
        let fit = pressed(&shortcuts::FIT);
        let view = shortcuts::VIEWS
            .iter()
            .position(pressed)
            .map(|k| ViewKind::ALL[k]);
        if undo {
            self.undo();
        }
        if redo {
            self.redo();
        }
        if open {
            self.pick(PickPurpose::Open);
        }
        if save {
            self.save_project_or_pick();
        }
        if export {
            self.export_now();
        }
        if fit {
            self.fit_view();
        }
        if let Some(kind) = view {
            self.standard_view(kind);
        }
    }

    /// Saves the project where it was saved last, else asks where.
    pub fn save_project_or_pick(&mut self) {
        match self.project_path.clone() {
            Some(path) => {
                if let Err(err) = self.save_project(&path) {
                    self.error(format!("{err:#}"));
                }
            }
            None => self.pick(PickPurpose::SaveProject),
        }
    }

    /// Exports into the export panel's folder: the ranking when there is one, else the
    /// segmentation.
    pub fn export_now(&mut self) {
        let dir = PathBuf::from(self.panels.export_dir.trim());
        let result = if self.document.ranking.is_empty() {
            self.export_segmentation(&dir)
        } else {
            self.export_ranking(&dir)
        };
        match result {
            Ok(files) => self.notice(format!("wrote {files}")),
            Err(err) => self.error(format!("{err:#}")),
        }
    }

    /// What Fit frames: the object's points, g*'s hand, and the arm's bodies while a plan is
    /// shown.
    fn framed_points(&self) -> Vec<nalgebra::Point3<f32>> {
        let mut points = self
            .document
            .object
            .as_ref()
            .map(|o| o.points.clone())
            .unwrap_or_default();
        points.extend(scene::best_hand_points(&self.document));
        if let Some(plan) = &self.document.plan {
            use tagrasp_pipeline::plan::ShapeSpec;
            for (pose, shape) in pipeline_jobs::arm_shapes_at(plan, self.document.plan_time_s) {
                match shape {
                    ShapeSpec::Capsule { a, b, radius } => {
                        for end in [a, b] {
                            let c = pose * nalgebra::Point3::from(end);
                            for k in 0..3 {
                                let r = nalgebra::Vector3::ith(k, radius);
                                points.extend([c + r, c - r]);
                            }
                        }
                    }
                    ShapeSpec::Cuboid {
                        center,
                        half_extents,
                    } => {
                        for i in 0..8 {
                            let sign = |bit: usize| if i & bit != 0 { 1.0 } else { -1.0 };
                            let corner = nalgebra::Vector3::new(
                                sign(1) * half_extents[0],
                                sign(2) * half_extents[1],
                                sign(4) * half_extents[2],
                            );
                            points.push(pose * (nalgebra::Point3::from(center) + corner));
                        }
                    }
                }
            }
        }
        points
    }

    /// The viewport's width / height (last frame's; 1 before the first).
    fn viewport_aspect(&self) -> f32 {
        let r = self.viewport.rect;
        if r.width() > 1.0 && r.height() > 1.0 {
            r.width() / r.height()
        } else {
            1.0
        }
    }

    /// Frames the object and g*'s hand (and the arm while a plan is shown) from the current
    /// direction.
    pub fn fit_view(&mut self) {
        self.fit_view_with_aspect(self.viewport_aspect());
    }

    fn fit_view_with_aspect(&mut self, aspect: f32) {
        let points = self.framed_points();
        self.viewport.camera.frame_points(&points, aspect);
    }

    /// Looks along a principal axis as the paper's view `kind` does, and frames the object.
    pub fn standard_view(&mut self, kind: ViewKind) {
        let Some(pca) = self.document.pca else {
            return;
        };
        let points = self.framed_points();
        let aspect = self.viewport_aspect();
        self.viewport
            .camera
            .principal_view(kind, &pca, &points, aspect);
    }

    fn handle_close(&mut self, ctx: &egui::Context) {
        if ctx.input(|i| i.viewport().close_requested()) && self.document.dirty && !self.allow_close
        {
            ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
            self.panels.confirm_close = true;
        }
    }

    fn close_dialog(&mut self, ctx: &egui::Context) {
        let modal = egui::Modal::new(egui::Id::unique("tagrasp confirm close")).show(ctx, |ui| {
            ui.heading("Unsaved changes");
            ui.label("The project has changes that are not saved.");
            ui.horizontal(|ui| {
                if ui.button("Save and close").clicked() {
                    let path = self
                        .project_path
                        .clone()
                        .unwrap_or_else(|| PathBuf::from("tagrasp-project.json"));
                    match self.save_project(&path) {
                        Ok(()) => self.close_now(ctx),
                        Err(err) => self.error(format!("{err:#}")),
                    }
                }
                if ui.button("Close without saving").clicked() {
                    self.close_now(ctx);
                }
                if ui.button("Cancel").clicked() {
                    self.panels.confirm_close = false;
                }
            });
        });
        if modal.should_close() {
            self.panels.confirm_close = false;
        }
    }

    fn close_now(&mut self, ctx: &egui::Context) {
        self.allow_close = true;
        self.panels.confirm_close = false;
        ctx.send_viewport_cmd(egui::ViewportCommand::Close);
    }

    fn handle_screenshot(&mut self, ctx: &egui::Context) {
        let Some(path) = self.options.screenshot.clone() else {
            return;
        };
        let taken = self.screenshot.lock().ok().and_then(|mut s| s.take());
        if let Some(image) = taken {
            let [w, h] = image.size;
            let rgba: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
            match save_png(&path, w as u32, h as u32, &rgba) {
                Ok(()) => tracing::info!(path = %path.display(), "screenshot saved"),
                Err(err) => self.error(format!("{err:#}")),
            }
            self.options.screenshot = None;
            if self.options.exit_after_screenshot {
                self.close_now(ctx);
            }
            return;
        }
        let ready = !self.jobs.busy()
            && self.document.vocabulary.is_some()
            && self.viewport.first_coloured_frame.is_some();
        if ready && !self.screenshot_requested {
            self.screenshot_requested = true;
            let slot = self.screenshot.clone();
            let repaint = ctx.clone();
            ctx.request_screenshot(move |image| {
                if let Ok(mut s) = slot.lock() {
                    *s = Some(image);
                }
                repaint.request_repaint();
            });
        }
        ctx.request_repaint_after(Duration::from_millis(50));
    }
}

impl eframe::App for GuiApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.frame(ui);
    }
}

/// A category name from a file name: the stem without a leading YCB number (`025_mug` -> `mug`).
pub fn object_name_from_path(path: &Path) -> String {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let trimmed = stem.trim_start_matches(|c: char| c.is_ascii_digit() || c == '_');
    let name = if trimmed.is_empty() { &stem } else { trimmed };
    name.replace('_', " ")
}

/// Writes an RGBA8 image as PNG, atomically.
pub fn save_png(path: &Path, width: u32, height: u32, rgba: &[u8]) -> anyhow::Result<()> {
    use anyhow::Context as _;
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(rgba, width, height, image::ExtendedColorType::Rgba8)
        .with_context(|| format!("encoding {}", path.display()))?;
    tagrasp_pipeline::write_atomic(path, &bytes)
        .with_context(|| format!("writing {}", path.display()))
}

use image::ImageEncoder as _;
