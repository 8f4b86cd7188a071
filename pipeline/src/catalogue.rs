//! The bundled objects of `assets/objects.json`: name (and aliases) -> mesh file and Table I tasks.
//!
//! [`Catalogue::bundled`] finds the assets folder: the environment variable `TAGRASP_ASSETS` when
//! set, else the repository's `assets/` (known at compile time). [`Catalogue::find`] matches a
//! name or an alias case-insensitively, with `_`, `-` and runs of spaces treated alike.

use crate::input::{InputError, LoadOptions, load_object};
use crate::object::Object;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The `format` value of a catalogue file this version reads.
pub const CATALOGUE_FORMAT: &str = "tagrasp-objects/1";

/// Environment variable naming the assets folder (the one holding `objects.json`).
pub const ASSETS_ENV: &str = "TAGRASP_ASSETS";

/// The file name of the catalogue inside the assets folder.
pub const CATALOGUE_FILE: &str = "objects.json";

/// Why the catalogue could not be read or a name not found.
#[derive(Debug, thiserror::Error)]
pub enum CatalogueError {
    /// No assets folder could be found.
    #[error(
        "cannot find the bundled assets (tried {tried}); set {ASSETS_ENV} to the folder holding {CATALOGUE_FILE}"
    )]
    NoAssets {
        /// The folders tried, in order.
        tried: String,
    },
    /// The catalogue file could not be read.
    #[error("{}: cannot read the catalogue: {source}", .path.display())]
    Io {
        /// The catalogue file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The catalogue file is not valid.
    #[error("{}: invalid catalogue: {message}", .path.display())]
    Invalid {
        /// The catalogue file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// No entry has this name or alias.
    #[error(
        "unknown object {name:?}; the bundled objects are: {known} (or give --mesh PATH for any other object)"
    )]
    UnknownObject {
        /// The name asked for.
        name: String,
        /// The known names, comma-separated, sorted.
        known: String,
    },
    /// The entry was found but its file could not be loaded.
    #[error(transparent)]
    Input(#[from] InputError),
}

/// One bundled object.
#[derive(Clone, Debug, PartialEq)]
pub struct CatalogueEntry {
    /// The Table I name, e.g. `"powerdrill"`.
    pub name: String,
    /// Other names a user may type, e.g. `"power drill"`.
    pub aliases: Vec<String>,
    /// The mesh file, resolved against the catalogue's folder.
    pub mesh: PathBuf,
    /// The Table I tasks of this object.
    pub tasks: Vec<String>,
    /// The real object's mass (kg), when known (the YCB data set lists it).
    pub mass_kg: Option<f32>,
}

/// The bundled objects.
#[derive(Clone, Debug, PartialEq)]
pub struct Catalogue {
    /// The catalogue file it was read from.
    pub path: PathBuf,
    /// The objects, in file order.
    pub entries: Vec<CatalogueEntry>,
}

#[derive(Deserialize)]
struct CatalogueFile {
    format: String,
    objects: Vec<EntryFile>,
}

#[derive(Deserialize)]
struct EntryFile {
    name: String,
    #[serde(default)]
    aliases: Vec<String>,
    mesh: PathBuf,
    #[serde(default)]
    tasks: Vec<String>,
    #[serde(default)]
    mass_kg: Option<f32>,
}

/// A name as [`Catalogue::find`] compares it: lower case, `_`/`-`/whitespace runs as one space.
pub fn normalise_name(name: &str) -> String {
    name.split(|c: char| c.is_whitespace() || c == '_' || c == '-')
        .filter(|w| !w.is_empty())
        .map(str::to_lowercase)
        .collect::<Vec<_>>()
        .join(" ")
}

impl Catalogue {
    /// Reads a catalogue file; mesh paths are resolved against its folder. Duplicate names or
    /// aliases are an error.
    pub fn load(path: &Path) -> Result<Self, CatalogueError> {
        let text = std::fs::read_to_string(path).map_err(|source| CatalogueError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let invalid = |message: String| CatalogueError::Invalid {
            path: path.to_path_buf(),
            message,
        };
        let file: CatalogueFile =
            serde_json::from_str(&text).map_err(|e| invalid(e.to_string()))?;
        if file.format != CATALOGUE_FORMAT {
            return Err(invalid(format!(
                "format is {:?}, expected {CATALOGUE_FORMAT:?}",
                file.format
            )));
        }
        let folder = path.parent().unwrap_or(Path::new("."));
        let mut seen: Vec<(String, String)> = Vec::new();
        let mut entries = Vec::with_capacity(file.objects.len());
        for e in file.objects {
            for key in std::iter::once(&e.name).chain(&e.aliases) {
                let normal = normalise_name(key);
                if normal.is_empty() {
                    return Err(invalid(format!(
                        "object {:?} has an empty name or alias",
                        e.name
                    )));
                }
                if let Some((_, owner)) = seen.iter().find(|(n, _)| *n == normal) {
                    return Err(invalid(format!(
                        "the name {key:?} of {:?} is already used by {owner:?}",
                        e.name
                    )));
                }
                seen.push((normal, e.name.clone()));
            }
            if let Some(m) = e.mass_kg
                && !(m.is_finite() && m > 0.0)
            {
                return Err(invalid(format!(
                    "object {:?} has mass {m} kg (must be > 0)",
                    e.name
                )));
            }
            entries.push(CatalogueEntry {
                mass_kg: e.mass_kg,
                mesh: folder.join(&e.mesh),
                name: e.name,
                aliases: e.aliases,
                tasks: e.tasks,
            });
        }
        Ok(Self {
            path: path.to_path_buf(),
            entries,
        })
    }

    /// The assets folder: `$TAGRASP_ASSETS` when set (it must hold `objects.json`), else the
    /// first `assets/` holding `objects.json` in the current folder or one above it, then beside
    /// the running executable or above it (a checkout's `target/<profile>/tagrasp`). Nothing is
    /// looked up at a path fixed when the binary was built, so a moved checkout still works.
    pub fn assets_dir() -> Result<PathBuf, CatalogueError> {
        if let Some(dir) = std::env::var_os(ASSETS_ENV).filter(|d| !d.is_empty()) {
            let dir = PathBuf::from(dir);
            if dir.join(CATALOGUE_FILE).is_file() {
                return Ok(dir);
            }
            return Err(CatalogueError::NoAssets {
                tried: format!("{ASSETS_ENV}={}", dir.display()),
            });
        }
        let starts = [
            std::env::current_dir().ok(),
            std::env::current_exe()
                .ok()
                .and_then(|exe| exe.parent().map(Path::to_path_buf)),
        ];
        let mut tried = vec![format!("{ASSETS_ENV} (unset)")];
        for start in starts.into_iter().flatten() {
            if let Some(dir) = start
                .ancestors()
                .map(|d| d.join("assets"))
                .find(|d| d.join(CATALOGUE_FILE).is_file())
            {
                return Ok(dir);
            }
            tried.push(format!("assets/ in {} and above", start.display()));
        }
        Err(CatalogueError::NoAssets {
            tried: tried.join(", "),
        })
    }

    /// The bundled catalogue (see [`Catalogue::assets_dir`]).
    pub fn bundled() -> Result<Self, CatalogueError> {
        Self::load(&Self::assets_dir()?.join(CATALOGUE_FILE))
    }

    /// The entry whose name or alias is `name` (see [`normalise_name`]).
    pub fn find(&self, name: &str) -> Result<&CatalogueEntry, CatalogueError> {
        let wanted = normalise_name(name);
        self.entries
            .iter()
            .find(|e| {
                std::iter::once(&e.name)
                    .chain(&e.aliases)
                    .any(|n| normalise_name(n) == wanted)
            })
            .ok_or_else(|| CatalogueError::UnknownObject {
                name: name.to_owned(),
                known: self.names().join(", "),
            })
    }

    /// The objects' names, sorted.
    pub fn names(&self) -> Vec<&str> {
        let mut names: Vec<&str> = self.entries.iter().map(|e| e.name.as_str()).collect();
        names.sort_unstable();
        names
    }

    /// Loads the object `name` (its catalogue name becomes [`Object::name`]).
    pub fn load_object(&self, name: &str, opts: &LoadOptions) -> Result<Object, CatalogueError> {
        let entry = self.find(name)?;
        let mut object = load_object(&entry.mesh, &entry.name, opts)?;
        object.mass_kg = entry.mass_kg;
        Ok(object)
    }
}

/// Where an object comes from: `mesh` when given (any file, the object called `name`), else the
/// bundled catalogue's entry for `name`. This is what `--object NAME [--mesh PATH]` means.
pub fn resolve_object(
    name: &str,
    mesh: Option<&Path>,
    opts: &LoadOptions,
) -> Result<Object, CatalogueError> {
    match mesh {
        Some(path) => Ok(load_object(path, name, opts)?),
        None => Catalogue::bundled()?.load_object(name, opts),
    }
}
