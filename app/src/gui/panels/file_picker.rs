//! File dialogs: the system's (rfd: the desktop portal on Linux) where it opens, else an
//! in-window picker that lists a folder's subfolders and the files that match.

use crate::gui::app::{FileDialogs, GuiApp};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Mesh and point-cloud files the window opens.
pub const OBJECT_EXTENSIONS: [&str; 5] = ["stl", "obj", "ply", "pcd", "xyz"];

/// A system dialog that returns nothing sooner than this did not open (nobody cancels a dialog
/// that fast): the in-window picker is used instead.
const NATIVE_FAILED_WITHIN: Duration = Duration::from_millis(400);

/// What a file dialog is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PickPurpose {
    /// Any file the window opens: an object, an archive or a project.
    Open,
    /// A mesh or point cloud.
    OpenObject,
    /// An `archive.json`.
    OpenArchive,
    /// A project file.
    OpenProject,
    /// Where to save the archive.
    SaveArchive,
    /// Where to save the project.
    SaveProject,
}

impl PickPurpose {
    /// The dialog's title.
    pub fn title(self) -> &'static str {
        match self {
            Self::Open => "Open an object, archive or project",
            Self::OpenObject => "Open an object",
            Self::OpenArchive => "Open an archive",
            Self::OpenProject => "Open a project",
            Self::SaveArchive => "Save the archive",
            Self::SaveProject => "Save the project",
        }
    }

    /// The extensions listed (lower case, without the dot).
    pub fn extensions(self) -> Vec<&'static str> {
        match self {
            Self::Open => {
                let mut e = OBJECT_EXTENSIONS.to_vec();
                e.push("json");
                e
            }
            Self::OpenObject => OBJECT_EXTENSIONS.to_vec(),
            Self::OpenArchive | Self::OpenProject | Self::SaveArchive | Self::SaveProject => {
                vec!["json"]
            }
        }
    }

    /// Whether the dialog picks a file to write.
    pub fn saves(self) -> bool {
        matches!(self, Self::SaveArchive | Self::SaveProject)
    }

    fn default_name(self) -> &'static str {
        match self {
            Self::SaveArchive => "archive.json",
            Self::SaveProject => "project.tagrasp.json",
            _ => "",
        }
    }
}

/// One entry of the listed folder.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Entry {
    /// The file or folder name.
    pub name: String,
    /// Whether it is a folder.
    pub is_dir: bool,
}

/// The in-window picker's state.
#[derive(Clone, Debug)]
pub struct FilePicker {
    /// What it is for.
    pub purpose: PickPurpose,
    /// The folder listed.
    pub dir: PathBuf,
    /// The folder as typed in its field.
    pub dir_text: String,
    /// The file name chosen or typed.
    pub name: String,
    /// The folder's subfolders, then its matching files, each sorted by name.
    pub entries: Vec<Entry>,
    /// Why the folder could not be listed.
    pub error: Option<String>,
}

impl FilePicker {
    /// A picker for `purpose` listing `dir`.
    pub fn new(purpose: PickPurpose, dir: &Path) -> Self {
        let mut picker = Self {
            purpose,
            dir: PathBuf::new(),
            dir_text: String::new(),
            name: purpose.default_name().to_owned(),
            entries: Vec::new(),
            error: None,
        };
        picker.change_dir(dir);
        picker
    }

    /// Lists `dir` (an error is kept for the window, and the old listing stays).
    pub fn change_dir(&mut self, dir: &Path) {
        match list_dir(dir, &self.purpose.extensions()) {
            Ok(entries) => {
                self.dir = dir.to_path_buf();
                self.entries = entries;
                self.error = None;
            }
            Err(err) => self.error = Some(err),
        }
        self.dir_text = self.dir.display().to_string();
    }

    /// The path chosen: the folder joined with the file name (`None` without a name).
    pub fn chosen(&self) -> Option<PathBuf> {
        let name = self.name.trim();
        (!name.is_empty()).then(|| self.dir.join(name))
    }
}

/// The subfolders and the files with one of `extensions` in `dir`, folders first, each sorted;
/// hidden entries are left out.
pub fn list_dir(dir: &Path, extensions: &[&str]) -> Result<Vec<Entry>, String> {
    let read = std::fs::read_dir(dir).map_err(|e| format!("cannot list {}: {e}", dir.display()))?;
    let mut entries: Vec<Entry> = read
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') {
                return None;
            }
            let is_dir = e.path().is_dir();
            let matches = Path::new(&name)
                .extension()
                .map(|x| x.to_string_lossy().to_lowercase())
                .is_some_and(|x| extensions.contains(&x.as_str()));
            (is_dir || matches).then_some(Entry { name, is_dir })
        })
        .collect();
    entries.sort_by(|a, b| b.is_dir.cmp(&a.is_dir).then_with(|| a.name.cmp(&b.name)));
    Ok(entries)
}

/// What the system's dialog gave.
enum Native {
    Picked(PathBuf),
    Cancelled,
    Unavailable,
}

/// Whether a system dialog can open at all: on Linux, rfd asks the desktop portal over the
/// session bus.
fn native_possible() -> bool {
    if !cfg!(target_os = "linux") {
        return true;
    }
    std::env::var_os("DBUS_SESSION_BUS_ADDRESS").is_some()
        || std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| Path::new(&d).join("bus").exists())
}

fn native_dialog(purpose: PickPurpose, dir: &Path) -> Native {
    if !native_possible() {
        return Native::Unavailable;
    }
    let extensions = purpose.extensions();
    let dialog = rfd::FileDialog::new()
        .set_title(purpose.title())
        .set_directory(dir)
        .add_filter("tagrasp", &extensions);
    let started = Instant::now();
    let picked = if purpose.saves() {
        dialog.set_file_name(purpose.default_name()).save_file()
    } else {
        dialog.pick_file()
    };
    match picked {
        Some(path) => Native::Picked(path),
        None if started.elapsed() < NATIVE_FAILED_WITHIN => Native::Unavailable,
        None => Native::Cancelled,
    }
}

impl GuiApp {
    /// Asks for a file for `purpose`: the system's dialog, or the in-window picker where that
    /// does not open (from then on for the rest of the session, with a notice).
    pub fn pick(&mut self, purpose: PickPurpose) {
        let dir = std::env::current_dir().unwrap_or_else(|_| PathBuf::from("."));
        if self.file_dialogs == FileDialogs::Native {
            match native_dialog(purpose, &dir) {
                Native::Picked(path) => {
                    self.picked(purpose, path);
                    return;
                }
                Native::Cancelled => return,
                Native::Unavailable => {
                    self.file_dialogs = FileDialogs::InWindow;
                    self.notice(
                        "the system file dialog did not open (no desktop portal?): using the \
                         in-window picker",
                    );
                }
            }
        }
        let start = self.file_picker.as_ref().map_or(dir, |p| p.dir.clone());
        self.file_picker = Some(FilePicker::new(purpose, &start));
    }

    /// Does what `purpose` asked with the chosen `path`.
    pub fn picked(&mut self, purpose: PickPurpose, path: PathBuf) {
        match purpose {
            PickPurpose::Open => self.open_path(path),
            PickPurpose::OpenObject => {
                let name = crate::gui::app::object_name_from_path(&path);
                self.open_object_file(path, name);
            }
            PickPurpose::OpenArchive => self.open_archive(&path),
            PickPurpose::OpenProject => self.open_project(&path),
            PickPurpose::SaveArchive => {
                if let Err(err) = self.save_archive(&path) {
                    self.error(format!("{err:#}"));
                }
            }
            PickPurpose::SaveProject => {
                if let Err(err) = self.save_project(&path) {
                    self.error(format!("{err:#}"));
                }
            }
        }
    }

    /// The in-window picker, while one is open.
    pub(crate) fn file_picker_window(&mut self, ctx: &egui::Context) {
        let Some(mut picker) = self.file_picker.take() else {
            return;
        };
        let mut done: Option<Option<PathBuf>> = None;
        let mut open = true;
        egui::Window::new(picker.purpose.title())
            .id(egui::Id::unique("tagrasp file picker"))
            .open(&mut open)
            .collapsible(false)
            .resizable(true)
            .default_size([520.0, 420.0])
            .anchor(egui::Align2::CENTER_CENTER, [0.0, 0.0])
            .show(ctx, |ui| {
                ui.horizontal(|ui| {
                    let label = ui.label("Folder:");
                    let response = ui
                        .add(egui::TextEdit::singleline(&mut picker.dir_text).desired_width(330.0))
                        .labelled_by(label.id);
                    let enter =
                        response.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                    if ui.button("Go").clicked() || enter {
                        let dir = PathBuf::from(picker.dir_text.trim());
                        picker.change_dir(&dir);
                    }
                    if ui.button("Up").clicked()
                        && let Some(parent) = picker.dir.parent().map(Path::to_path_buf)
                    {
                        picker.change_dir(&parent);
                    }
                });
                if let Some(err) = &picker.error {
                    ui.colored_label(egui::Color32::from_rgb(255, 110, 110), err);
                }
                let mut enter_dir = None;
                egui::ScrollArea::vertical()
                    .max_height(260.0)
                    .auto_shrink([false, false])
                    .show(ui, |ui| {
                        if picker.entries.is_empty() {
                            ui.weak(format!(
                                "no folders or .{} files here",
                                picker.purpose.extensions().join(", .")
                            ));
                        }
                        for entry in &picker.entries {
                            if entry.is_dir {
                                if ui
                                    .selectable_label(false, format!("{}/", entry.name))
                                    .clicked()
                                {
                                    enter_dir = Some(picker.dir.join(&entry.name));
                                }
                            } else {
                                let response =
                                    ui.selectable_label(picker.name == entry.name, &entry.name);
                                if response.clicked() {
                                    picker.name.clone_from(&entry.name);
                                }
                                if response.double_clicked() {
                                    done = Some(Some(picker.dir.join(&entry.name)));
                                }
                            }
                        }
                    });
                if let Some(dir) = enter_dir {
                    picker.change_dir(&dir);
                }
                ui.horizontal(|ui| {
                    let label = ui.label("File:");
                    ui.add(egui::TextEdit::singleline(&mut picker.name).desired_width(330.0))
                        .labelled_by(label.id);
                });
                ui.horizontal(|ui| {
                    let action = if picker.purpose.saves() {
                        "Save here"
                    } else {
                        "Choose"
                    };
                    let chosen = picker.chosen();
                    if ui
                        .add_enabled(chosen.is_some(), egui::Button::new(action))
                        .clicked()
                    {
                        done = Some(chosen);
                    }
                    if ui.button("Cancel").clicked() {
                        done = Some(None);
                    }
                });
            });
        match done {
            Some(Some(path)) => {
                let purpose = picker.purpose;
                if !purpose.saves() && !path.is_file() {
                    self.error(format!("{} is not a file", path.display()));
                    self.file_picker = Some(picker);
                } else {
                    self.picked(purpose, path);
                }
            }
            Some(None) => {}
            None if open => self.file_picker = Some(picker),
            None => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_lists_subfolders_then_matching_files() {
        let dir = tempfile::tempdir().unwrap();
        for f in ["b.json", "a.JSON", "mesh.stl", "notes.txt", ".hidden.json"] {
            std::fs::write(dir.path().join(f), "{}").unwrap();
        }
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        let names = |e: Vec<Entry>| e.into_iter().map(|e| e.name).collect::<Vec<_>>();
        assert_eq!(
            names(list_dir(dir.path(), &PickPurpose::OpenArchive.extensions()).unwrap()),
            ["sub", "a.JSON", "b.json"]
        );
        assert_eq!(
            names(list_dir(dir.path(), &PickPurpose::Open.extensions()).unwrap()),
            ["sub", "a.JSON", "b.json", "mesh.stl"]
        );
        let mut picker = FilePicker::new(PickPurpose::OpenArchive, dir.path());
        picker.change_dir(&dir.path().join("missing"));
        assert!(picker.error.as_deref().unwrap().contains("missing"));
        assert_eq!(picker.dir, dir.path());
    }
}
