//! A run's output folder written as one unit: a reader sees the previous set of files or the new
//! one, never a mix.
//!
//! [`OutputDir::begin`] makes a staging folder beside the target (`.<name>.tagrasp-staging-<pid>`,
//! on the same file system), where every file of the set is written. [`OutputDir::commit`] first
//! links into it every file of the old folder that the new set does not replace (so a user's
//! other files stay), then swaps it with the target in one `renameat2(RENAME_EXCHANGE)` on Linux
//! (elsewhere, or where the file system refuses the exchange: the old folder is renamed aside and
//! the new one into place, a moment in which neither is there), and removes the old folder.
//! A set that is dropped without a commit (an error, Ctrl-C) is removed; one left by a killed
//! process is removed by the next [`OutputDir::begin`] for the same target, as are the
//! `.<file>.tmp-<pid>` files of [`crate::write_atomic`] left in the target by dead processes.
//!
//! The target itself is never swapped when it is the working directory or one of its parents,
//! nor when it cannot be renamed (a mount point): then the new files are moved in one by one, each
//! rename atomic, and a warning says so.

use std::path::{Path, PathBuf};

/// Why an output folder could not be prepared or committed; each names the folder.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The target is not usable as an output folder (a file, an empty path).
    #[error("output folder {path}: {reason}")]
    NotAFolder {
        /// The target.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A file operation failed.
    #[error("output folder {path}: {what}: {source}")]
    Io {
        /// The folder or file concerned.
        path: PathBuf,
        /// What was being done.
        what: &'static str,
        /// The cause.
        source: std::io::Error,
    },
}

const STAGING_TAG: &str = ".tagrasp-staging-";
const OLD_TAG: &str = ".tagrasp-old-";

/// A staged output folder (see the module documentation).
#[derive(Debug)]
pub struct OutputDir {
    target: PathBuf,
    staging: PathBuf,
    committed: bool,
}

impl OutputDir {
    /// Prepares a staging folder for `target`, after removing the stale ones of dead processes.
    /// Fails at once where `target` is a file or its parent folder cannot be written, so a run
    /// can check its output before its first stage.
    pub fn begin(target: &Path) -> Result<Self, OutputError> {
        let name = target
            .file_name()
            .filter(|n| !n.is_empty() && *n != "." && *n != "..")
            .map(|n| n.to_string_lossy().into_owned());
        let target = match name {
            Some(_) => target.to_path_buf(),
            None => std::path::absolute(target).map_err(|source| OutputError::Io {
                path: target.to_path_buf(),
                what: "resolving the path",
                source,
            })?,
        };
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| OutputError::NotAFolder {
                path: target.clone(),
                reason: "the path names no folder".into(),
            })?;
        if target.exists() && !target.is_dir() {
            return Err(OutputError::NotAFolder {
                path: target,
                reason: "it exists and is not a folder".into(),
            });
        }
        let parent = parent_of(&target);
        std::fs::create_dir_all(&parent).map_err(|source| OutputError::Io {
            path: parent.clone(),
            what: "creating the parent folder",
            source,
        })?;
        remove_stale(&parent, &name, &target);
        let staging = parent.join(format!(".{name}{STAGING_TAG}{}", std::process::id()));
        if staging.exists() {
            let _ = std::fs::remove_dir_all(&staging);
        }
        std::fs::create_dir(&staging).map_err(|source| OutputError::Io {
            path: staging.clone(),
            what: "creating the staging folder (is the folder writable?)",
            source,
        })?;
        Ok(Self {
            target,
            staging,
            committed: false,
        })
    }

    /// Where the set's files are written until the commit.
    pub fn dir(&self) -> &Path {
        &self.staging
    }

    /// The folder the set lands in.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Puts the set in place (see the module documentation).
    pub fn commit(mut self) -> Result<(), OutputError> {
        let io = |path: &Path, what: &'static str| {
            let path = path.to_path_buf();
            move |source| OutputError::Io { path, what, source }
        };
        if !self.target.exists() {
            std::fs::rename(&self.staging, &self.target)
                .map_err(io(&self.target, "moving the new files into place"))?;
            self.committed = true;
            return Ok(());
        }
        if holds_working_dir(&self.target) {
            return self.replace_one_by_one("holds the working directory");
        }
        link_missing(&self.target, &self.staging)
            .map_err(io(&self.target, "keeping the folder's other files"))?;
        match exchange(&self.staging, &self.target) {
            Ok(()) => {}
            Err(e) => {
                tracing::debug!(error = %e, "no atomic exchange; renaming the old folder aside");
                let old = parent_of(&self.target).join(format!(
                    ".{}{OLD_TAG}{}",
                    self.target
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default(),
                    std::process::id()
                ));
                if std::fs::rename(&self.target, &old).is_ok() {
                    if let Err(e) = std::fs::rename(&self.staging, &self.target) {
                        let _ = std::fs::rename(&old, &self.target);
                        return Err(io(&self.target, "moving the new files into place")(e));
                    }
                    // The staging path now names nothing; the old folder goes below.
                    let _ = std::fs::rename(&old, &self.staging);
                } else {
                    return self.replace_one_by_one("cannot be renamed");
                }
            }
        }
        // After the exchange the staging path holds the old folder.
        let _ = std::fs::remove_dir_all(&self.staging);
        self.committed = true;
        Ok(())
    }

    /// Where the target cannot be swapped (`why`): each new file moved in by its own rename.
    fn replace_one_by_one(mut self, why: &str) -> Result<(), OutputError> {
        tracing::warn!(
            folder = %self.target.display(),
            "the output folder {why}: its files are replaced one by one, not as one set"
        );
        move_into(&self.staging, &self.target).map_err(|source| OutputError::Io {
            path: self.target.clone(),
            what: "moving the new files into place",
            source,
        })?;
        let _ = std::fs::remove_dir_all(&self.staging);
        self.committed = true;
        Ok(())
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

fn parent_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Whether the process with this id is alive (Linux: `/proc/<pid>`; elsewhere assumed alive,
/// so nothing of another process is ever removed).
fn process_alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    if cfg!(target_os = "linux") {
        Path::new("/proc").join(pid.to_string()).exists()
    } else {
        true
    }
}

/// The process id at the end of a temporary name, after `tag`.
fn pid_after(name: &str, tag: &str) -> Option<u32> {
    name.rsplit_once(tag).and_then(|(_, pid)| pid.parse().ok())
}

/// Removes the staging and old folders of `name` in `parent`, and the temporary files of
/// [`crate::write_atomic`] in `target`, that dead processes left.
fn remove_stale(parent: &Path, name: &str, target: &Path) {
    let prefix = format!(".{name}");
    if let Ok(entries) = std::fs::read_dir(parent) {
        for entry in entries.flatten() {
            let file_name = entry.file_name().to_string_lossy().into_owned();
            let Some(rest) = file_name.strip_prefix(&prefix) else {
                continue;
            };
            let pid = pid_after(rest, STAGING_TAG)
                .filter(|_| rest.starts_with(STAGING_TAG))
                .or_else(|| pid_after(rest, OLD_TAG).filter(|_| rest.starts_with(OLD_TAG)));
            if let Some(pid) = pid
                && !process_alive(pid)
            {
                tracing::info!(path = %entry.path().display(), "removing a stale staging folder");
                let _ = std::fs::remove_dir_all(entry.path());
            }
        }
    }
    let Ok(entries) = std::fs::read_dir(target) else {
        return;
    };
    for entry in entries.flatten() {
        let file_name = entry.file_name().to_string_lossy().into_owned();
        if file_name.starts_with('.')
            && let Some(pid) = pid_after(&file_name, ".tmp-")
            && !process_alive(pid)
            && entry.file_type().is_ok_and(|t| t.is_file())
        {
            tracing::info!(path = %entry.path().display(), "removing a stale temporary file");
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Links (or copies, where links are refused) every file of `from` that `to` lacks into `to`,
/// recursively; symbolic links are recreated.
fn link_missing(from: &Path, to: &Path) -> std::io::Result<()> {
    for entry in std::fs::read_dir(from)? {
        let entry = entry?;
        let dest = to.join(entry.file_name());
        let kind = entry.file_type()?;
        if kind.is_dir() {
            if dest.symlink_metadata().is_err() {
                std::fs::create_dir(&dest)?;
            }
            if dest.is_dir() {
                link_missing(&entry.path(), &dest)?;
            }
        } else if dest.symlink_metadata().is_err() {
            if kind.is_symlink() {
                copy_symlink(&entry.path(), &dest)?;
            } else if std::fs::hard_link(entry.path(), &dest).is_err() {
                std::fs::copy(entry.path(), &dest)?;
            }
        }
    }
    Ok(())
}

#[cfg(unix)]
fn copy_symlink(link: &Path, dest: &Path) -> std::io::Result<()> {
    std::os::unix::fs::symlink(std::fs::read_link(link)?, dest)
}

#[cfg(not(unix))]
fn copy_symlink(link: &Path, dest: &Path) -> std::io::Result<()> {
    std::fs::copy(link, dest).map(|_| ())
}

/// Moves every file of `from` into `to` (folders merged), each by one rename.
fn move_into(from: &Path, to: &Path) -> std::io::Result<()> {
    for entry in std::fs::read_dir(from)? {
        let entry = entry?;
        let dest = to.join(entry.file_name());
        if entry.file_type()?.is_dir() && dest.is_dir() {
            move_into(&entry.path(), &dest)?;
        } else {
            std::fs::rename(entry.path(), &dest)?;
        }
    }
    Ok(())
}

/// Whether the working directory is `folder` or inside it.
fn holds_working_dir(folder: &Path) -> bool {
    match (std::env::current_dir(), std::fs::canonicalize(folder)) {
        (Ok(cwd), Ok(folder)) => cwd.starts_with(folder),
        _ => true,
    }
}

#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use rustix::fs::{CWD, RenameFlags, renameat_with};
    renameat_with(CWD, a, CWD, b, RenameFlags::EXCHANGE).map_err(std::io::Error::from)
}

#[cfg(not(target_os = "linux"))]
fn exchange(_: &Path, _: &Path) -> std::io::Result<()> {
    Err(std::io::Error::new(
        std::io::ErrorKind::Unsupported,
        "no atomic exchange of folders here",
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(p: &Path) -> String {
        std::fs::read_to_string(p).unwrap()
    }

    #[test]
    fn a_new_set_replaces_the_old_and_keeps_other_files() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        std::fs::create_dir_all(out.join("views")).unwrap();
        std::fs::write(out.join("archive.json"), "old").unwrap();
        std::fs::write(out.join("archive.npy"), "old").unwrap();
        std::fs::write(out.join("notes.txt"), "mine").unwrap();
        std::fs::write(out.join("views/mine.png"), "mine").unwrap();
        let set = OutputDir::begin(&out).unwrap();
        std::fs::write(set.dir().join("archive.json"), "new").unwrap();
        std::fs::write(set.dir().join("archive.npy"), "new").unwrap();
        assert_eq!(
            read(&out.join("archive.json")),
            "old",
            "nothing moves before the commit"
        );
        set.commit().unwrap();
        assert_eq!(read(&out.join("archive.json")), "new");
        assert_eq!(read(&out.join("archive.npy")), "new");
        assert_eq!(read(&out.join("notes.txt")), "mine");
        assert_eq!(read(&out.join("views/mine.png")), "mine");
        let left: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().flatten().collect();
        assert_eq!(left.len(), 1, "no staging or old folder left: {left:?}");
    }

    #[test]
    fn a_set_dropped_without_commit_leaves_the_old_files() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("qd");
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(out.join("archive.json"), "complete").unwrap();
        {
            let set = OutputDir::begin(&out).unwrap();
            std::fs::write(set.dir().join("archive.json"), "partial").unwrap();
        }
        assert_eq!(read(&out.join("archive.json")), "complete");
        assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_first_set_creates_the_folder() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("a/b/new");
        let set = OutputDir::begin(&out).unwrap();
        std::fs::write(set.dir().join("x.json"), "1").unwrap();
        set.commit().unwrap();
        assert_eq!(read(&out.join("x.json")), "1");
    }

    #[test]
    fn stale_temporaries_of_dead_processes_are_removed() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        std::fs::create_dir_all(&out).unwrap();
        // No process has an id this large on Linux (pid_max is at most 2^22).
        let dead = 4_194_305u32;
        let stale_dir = tmp.path().join(format!(".run{STAGING_TAG}{dead}"));
        std::fs::create_dir_all(&stale_dir).unwrap();
        std::fs::write(stale_dir.join("archive.json"), "half").unwrap();
        let stale_file = out.join(format!(".archive.json.tmp-{dead}"));
        std::fs::write(&stale_file, "half").unwrap();
        let other_object = tmp.path().join(format!(".other{STAGING_TAG}{dead}"));
        std::fs::create_dir_all(&other_object).unwrap();
        let set = OutputDir::begin(&out).unwrap();
        if cfg!(target_os = "linux") {
            assert!(!stale_dir.exists());
            assert!(!stale_file.exists());
        }
        assert!(
            other_object.exists(),
            "another target's folders are not touched"
        );
        drop(set);
    }

    #[test]
    fn a_file_as_the_target_is_refused_before_anything_is_written() {
        let tmp = tempfile::tempdir().unwrap();
        let file = tmp.path().join("out");
        std::fs::write(&file, "x").unwrap();
        let e = OutputDir::begin(&file).unwrap_err();
        assert!(e.to_string().contains("not a folder"), "{e}");
        assert!(e.to_string().contains("out"), "{e}");
    }
}
