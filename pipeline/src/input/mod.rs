//! Object input: STL, OBJ, PLY, PCD and XYZ files into an [`Object`].
//!
//! [`load_object`] picks the format from the extension (case-insensitive), or from the content when
//! the extension is unknown. A mesh (STL, OBJ, PLY with faces) keeps its triangles in
//! [`Object::mesh`] (duplicate vertices merged so physics gets a connected mesh, degenerate triangles
//! dropped) and is sampled area-weighted into `num_points` points with triangle normals
//! ([`crate::sampling::sample_surface`]). A point cloud (PLY without faces, PCD, XYZ) keeps its
//! points, subsampled to `num_points` when it has more; its normals come from the file when given
//! (`nx ny nz` / `normal_x ...`), else from a robust plane through the k nearest neighbours,
//! oriented towards the views that see the point ([`normals::estimate_normals`]).
//!
//! Every failure is an [`InputError`] whose message starts with the file name; no input makes this
//! module panic.

mod normals;
mod obj;
mod pcd;
mod ply;
mod stl;
mod xyz;

pub use normals::{NORMAL_NEIGHBOURS, estimate_normals};

use crate::object::{Object, TriMesh, bounds_of};
use crate::sampling::{SamplingError, sample_surface};
use nalgebra::{Point3, Vector3};
use rand::SeedableRng as _;
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The fewest points an object may have: fewer cannot be segmented or grasped meaningfully.
pub const MIN_POINTS: usize = 100;

/// Largest plausible object: a bounding-box diagonal above this (m) means the file is not in metres.
pub const MAX_DIAGONAL_M: f32 = 10.0;

/// Smallest plausible object: a bounding-box diagonal below this (m) means the file is not in metres.
pub const MIN_DIAGONAL_M: f32 = 0.001;

/// The extensions [`load_object`] knows (lower case, without the dot).
pub const SUPPORTED_EXTENSIONS: [&str; 5] = ["stl", "obj", "ply", "pcd", "xyz"];

/// How to turn a file into an [`Object`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LoadOptions {
    /// Points to sample from a mesh, and the most kept from a point cloud (default 20,000).
    pub num_points: usize,
    /// Seed of the mesh sampling and the cloud subsampling.
    pub seed: u64,
    /// Files larger than this are refused before they are read (default 512 MiB).
    pub max_file_bytes: u64,
    /// The length unit of the file's coordinates (default metres): CAD exports are often in
    /// millimetres. The object is converted to metres as it is read.
    pub unit: LengthUnit,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self {
            num_points: 20_000,
            seed: 0,
            max_file_bytes: 512 * 1024 * 1024,
            unit: LengthUnit::Metre,
        }
    }
}

/// The length unit of an input file's coordinates; serialised as its symbol (`"mm"`).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
pub enum LengthUnit {
    /// Metres (tagrasp's own unit).
    #[default]
    #[serde(rename = "m")]
    Metre,
    /// Centimetres.
    #[serde(rename = "cm")]
    Centimetre,
    /// Millimetres (most CAD exports).
    #[serde(rename = "mm")]
    Millimetre,
    /// Inches.
    #[serde(rename = "in")]
    Inch,
}

impl LengthUnit {
    /// Every unit, in the order the CLI lists them.
    pub const ALL: [Self; 4] = [Self::Metre, Self::Centimetre, Self::Millimetre, Self::Inch];

    /// Metres in one of this unit.
    pub fn metres(self) -> f32 {
        match self {
            Self::Metre => 1.0,
            Self::Centimetre => 0.01,
            Self::Millimetre => 0.001,
            Self::Inch => 0.0254,
        }
    }

    /// The unit's plural name in messages, e.g. `"millimetres"`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Metre => "metres",
            Self::Centimetre => "centimetres",
            Self::Millimetre => "millimetres",
            Self::Inch => "inches",
        }
    }

    /// The unit's symbol, as `--units` takes it.
    pub fn symbol(self) -> &'static str {
        match self {
            Self::Metre => "m",
            Self::Centimetre => "cm",
            Self::Millimetre => "mm",
            Self::Inch => "in",
        }
    }
}

impl std::fmt::Display for LengthUnit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.symbol())
    }
}

impl std::str::FromStr for LengthUnit {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.trim();
        Self::ALL
            .into_iter()
            .find(|u| u.symbol().eq_ignore_ascii_case(s))
            .ok_or_else(|| {
                let symbols: Vec<&str> = Self::ALL.iter().map(|u| u.symbol()).collect();
                format!("unknown length unit {s:?} (one of {})", symbols.join(", "))
            })
    }
}

/// Converts coordinates in `unit` to metres, in place.
fn to_metres(points: &mut [Point3<f32>], unit: LengthUnit) {
    if unit != LengthUnit::Metre {
        let k = unit.metres();
        for p in points {
            p.coords *= k;
        }
    }
}

/// Why a file could not be loaded. The message always starts with the file's path.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The file does not exist.
    #[error("{}: no such file", .path.display())]
    NotFound {
        /// The file.
        path: PathBuf,
    },
    /// The file exists but could not be read.
    #[error("{}: cannot read the file: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The file has no content.
    #[error("{}: the file is empty", .path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// The file ends before the data its header announces.
    #[error("{}: the file is truncated: {detail}", .path.display())]
    Truncated {
        /// The file.
        path: PathBuf,
        /// What was expected and what was found.
        detail: String,
    },
    /// Neither the extension nor the content says which format the file is.
    #[error(
        "{}: unknown format (extension {extension:?}); supported: .stl .obj .ply .pcd .xyz",
        .path.display()
    )]
    UnknownFormat {
        /// The file.
        path: PathBuf,
        /// Its extension ("" when it has none).
        extension: String,
    },
    /// The content does not follow the format.
    #[error(
        "{}: not a valid {format} file{}: {message}",
        .path.display(),
        .line.map(|l| format!(" (line {l})")).unwrap_or_default()
    )]
    Parse {
        /// The file.
        path: PathBuf,
        /// The format it was read as.
        format: &'static str,
        /// 1-based line of the problem, where known.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// A coordinate is NaN or infinite.
    #[error("{}: {what} {index} has a non-finite coordinate ({value:?})", .path.display())]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// "vertex" or "point".
        what: &'static str,
        /// Its index (0-based, in file order).
        index: usize,
        /// The offending coordinates.
        value: [f32; 3],
    },
    /// The mesh has no surface: no triangles, or all of zero area.
    #[error("{}: the mesh has zero surface area ({triangles} triangles, all degenerate)", .path.display())]
    DegenerateMesh {
        /// The file.
        path: PathBuf,
        /// Triangles in the file.
        triangles: usize,
    },
    /// Too few points for the pipeline.
    #[error("{}: only {found} points, at least {min} are needed", .path.display())]
    TooFewPoints {
        /// The file.
        path: PathBuf,
        /// Points found.
        found: usize,
        /// Points needed ([`MIN_POINTS`]).
        min: usize,
    },
    /// The file is larger than [`LoadOptions::max_file_bytes`].
    #[error("{}: the file is {size_bytes} bytes, over the limit of {limit_bytes} bytes", .path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size.
        size_bytes: u64,
        /// The limit.
        limit_bytes: u64,
    },
    /// The object's size says the file is not in metres.
    #[error(
        "{}: the object is {} m across (bounding-box diagonal) with its coordinates read as {}: {hint}",
        .path.display(),
        significant(*.diagonal_m),
        .unit.name()
    )]
    Units {
        /// The file.
        path: PathBuf,
        /// Bounding-box diagonal in metres, after the conversion from `unit`.
        diagonal_m: f32,
        /// The unit the coordinates were read in.
        unit: LengthUnit,
        /// What the size suggests ("looks like millimetres", ...).
        hint: String,
    },
    /// The points do not span a surface: they lie on a line (or at one point).
    #[error(
        "{}: the {count} points lie on a line {} m long (no surface to segment or grasp: their spread across it is {} m)",
        .path.display(),
        significant(*.length_m),
        significant(*.spread_m)
    )]
    Collinear {
        /// The file.
        path: PathBuf,
        /// Points in the file.
        count: usize,
        /// The extent along the line (m).
        length_m: f32,
        /// The largest spread across the line (standard deviation, m).
        spread_m: f32,
    },
    /// The options cannot be honoured.
    #[error("{}: {message}", .path.display())]
    InvalidOptions {
        /// The file.
        path: PathBuf,
        /// What is wrong with the options.
        message: String,
    },
}

impl InputError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            Self::NotFound { path }
            | Self::Io { path, .. }
            | Self::Empty { path }
            | Self::Truncated { path, .. }
            | Self::UnknownFormat { path, .. }
            | Self::Parse { path, .. }
            | Self::NonFinite { path, .. }
            | Self::DegenerateMesh { path, .. }
            | Self::TooFewPoints { path, .. }
            | Self::TooLarge { path, .. }
            | Self::Units { path, .. }
            | Self::Collinear { path, .. }
            | Self::InvalidOptions { path, .. } => path,
        }
    }
}

/// A length with four significant digits, in plain notation from 0.001 to 10^6, else scientific.
fn significant(x: f32) -> String {
    let magnitude = x.abs();
    if (1e-3..1e6).contains(&magnitude) {
        let decimals = (3 - magnitude.log10().floor() as i32).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.3e}")
    }
}

/// The file formats [`load_object`] reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// STL, binary or ascii.
    Stl,
    /// Wavefront OBJ.
    Obj,
    /// Stanford PLY, mesh or point cloud, ascii or binary (either endianness).
    Ply,
    /// PCL's PCD, ascii, binary or binary_compressed.
    Pcd,
    /// Whitespace-separated `x y z [nx ny nz]` rows.
    Xyz,
}

impl Format {
    /// The format an extension names (case-insensitive), if any.
    pub fn from_extension(extension: &str) -> Option<Self> {
        match extension.to_ascii_lowercase().as_str() {
            "stl" => Some(Self::Stl),
            "obj" => Some(Self::Obj),
            "ply" => Some(Self::Ply),
            "pcd" => Some(Self::Pcd),
            "xyz" => Some(Self::Xyz),
            _ => None,
        }
    }

    /// The format the content looks like, if it is recognisable.
    pub fn sniff(bytes: &[u8]) -> Option<Self> {
        let head = &bytes[..bytes.len().min(4096)];
        let text = String::from_utf8_lossy(head);
        let trimmed = text.trim_start();
        if trimmed.starts_with("ply") {
            return Some(Self::Ply);
        }
        if stl::is_binary(bytes) || stl::looks_ascii(bytes) {
            return Some(Self::Stl);
        }
        let first_lines: Vec<&str> = trimmed
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .take(20)
            .collect();
        if first_lines
            .iter()
            .any(|l| l.starts_with("# .PCD") || l.starts_with("FIELDS "))
        {
            return Some(Self::Pcd);
        }
        if first_lines
            .iter()
            .any(|l| l.starts_with("v ") || l.starts_with("f "))
        {
            return Some(Self::Obj);
        }
        let data_line = first_lines
            .iter()
            .find(|l| !l.starts_with('#') && !l.starts_with("//"))?;
        xyz::parse_row(data_line).ok().map(|_| Self::Xyz)
    }

    /// The format's name in messages.
    pub fn name(self) -> &'static str {
        match self {
            Self::Stl => "STL",
            Self::Obj => "OBJ",
            Self::Ply => "PLY",
            Self::Pcd => "PCD",
            Self::Xyz => "XYZ",
        }
    }
}

/// What a format parser hands back, before sampling and checks.
#[derive(Debug)]
pub(crate) enum Raw {
    /// A triangle mesh; indices are checked by the caller.
    Mesh(TriMesh),
    /// A point cloud, with the file's normals when it has them.
    Cloud {
        points: Vec<Point3<f32>>,
        normals: Option<Vec<Vector3<f32>>>,
    },
}

/// Shorthand for a [`InputError::Parse`].
pub(crate) fn parse_error(
    path: &Path,
    format: Format,
    line: Option<usize>,
    message: impl Into<String>,
) -> InputError {
    InputError::Parse {
        path: path.to_path_buf(),
        format: format.name(),
        line,
        message: one_line(&message.into()),
    }
}

/// A library's multi-line message on one line.
fn one_line(message: &str) -> String {
    message
        .replace("\n\t", "; ")
        .replace(['\n', '\t', '\r'], " ")
        .trim()
        .to_owned()
}

/// True when a text file ends in the middle of line `line` (1-based): its last line, without a
/// final newline. A parse error there means the file was cut short.
pub(crate) fn cut_mid_line(bytes: &[u8], line: usize) -> bool {
    !bytes.ends_with(b"\n") && bytes.iter().filter(|&&b| b == b'\n').count() + 1 == line
}

/// Shorthand for a [`InputError::Truncated`].
pub(crate) fn truncated(path: &Path, detail: impl Into<String>) -> InputError {
    InputError::Truncated {
        path: path.to_path_buf(),
        detail: one_line(&detail.into()),
    }
}

/// Reads the file at `path` into an [`Object`] called `name`: a mesh is sampled into
/// `opts.num_points` points, a cloud subsampled to at most that many. See the module docs.
pub fn load_object(path: &Path, name: &str, opts: &LoadOptions) -> Result<Object, InputError> {
    if opts.num_points < MIN_POINTS {
        return Err(InputError::InvalidOptions {
            path: path.to_path_buf(),
            message: format!(
                "asked for {} points; at least {MIN_POINTS} are needed",
                opts.num_points
            ),
        });
    }
    let bytes = read_limited(path, opts.max_file_bytes)?;
    let extension = path
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_default();
    let format = Format::from_extension(&extension)
        .or_else(|| Format::sniff(&bytes))
        .ok_or_else(|| InputError::UnknownFormat {
            path: path.to_path_buf(),
            extension: extension.clone(),
        })?;
    tracing::debug!(path = %path.display(), format = format.name(), bytes = bytes.len(), "reading object");
    let raw = match format {
        Format::Stl => stl::parse(&bytes, path)?,
        Format::Obj => obj::parse(&bytes, path)?,
        Format::Ply => ply::parse(&bytes, path)?,
        Format::Pcd => pcd::parse(&bytes, path)?,
        Format::Xyz => xyz::parse(&bytes, path)?,
    };
    drop(bytes);
    let object = match raw {
        Raw::Mesh(mesh) => object_from_mesh(mesh, format, path, name, opts)?,
        Raw::Cloud { points, normals } => object_from_cloud(points, normals, path, name, opts)?,
    };
    tracing::info!(
        path = %path.display(),
        name,
        format = format.name(),
        points = object.points.len(),
        triangles = object.mesh.as_ref().map_or(0, |m| m.triangles.len()),
        diagonal_m = object.diagonal(),
        "object loaded"
    );
    Ok(object)
}

/// Reads a whole file, refusing missing, empty and oversized files with their own errors.
fn read_limited(path: &Path, max_file_bytes: u64) -> Result<Vec<u8>, InputError> {
    let io_error = |source: std::io::Error| {
        if source.kind() == std::io::ErrorKind::NotFound {
            InputError::NotFound {
                path: path.to_path_buf(),
            }
        } else {
            InputError::Io {
                path: path.to_path_buf(),
                source,
            }
        }
    };
    let meta = std::fs::metadata(path).map_err(io_error)?;
    if meta.is_dir() {
        return Err(InputError::Io {
            path: path.to_path_buf(),
            source: std::io::Error::other("it is a directory, not a file"),
        });
    }
    if meta.len() > max_file_bytes {
        return Err(InputError::TooLarge {
            path: path.to_path_buf(),
            size_bytes: meta.len(),
            limit_bytes: max_file_bytes,
        });
    }
    let bytes = std::fs::read(path).map_err(io_error)?;
    if bytes.len() as u64 > max_file_bytes {
        return Err(InputError::TooLarge {
            path: path.to_path_buf(),
            size_bytes: bytes.len() as u64,
            limit_bytes: max_file_bytes,
        });
    }
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(InputError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(bytes)
}

fn first_non_finite(points: &[Point3<f32>]) -> Option<(usize, [f32; 3])> {
    points
        .iter()
        .position(|p| !p.coords.iter().all(|c| c.is_finite()))
        .map(|i| (i, [points[i].x, points[i].y, points[i].z]))
}

/// Refuses objects whose size (after the conversion from `unit`) says the unit is wrong.
fn check_units(points: &[Point3<f32>], unit: LengthUnit, path: &Path) -> Result<(), InputError> {
    let Some((lo, hi)) = bounds_of(points) else {
        return Ok(());
    };
    let diagonal_m = (hi - lo).norm();
    let hint = if diagonal_m > MAX_DIAGONAL_M {
        let smaller = match unit {
            LengthUnit::Metre => "millimetres or centimetres",
            _ => "a smaller unit",
        };
        format!(
            "larger than 10 m, the file looks like {smaller} (give the file's unit: --units mm, or File units in the GUI)"
        )
    } else if diagonal_m < MIN_DIAGONAL_M {
        match unit {
            LengthUnit::Metre => {
                "smaller than 1 mm, the file looks like kilometres (or a scale error)".to_owned()
            }
            other => format!(
                "smaller than 1 mm: the file looks like it is in metres already, not {} (drop --units {other})",
                other.name()
            ),
        }
    } else {
        return Ok(());
    };
    Err(InputError::Units {
        path: path.to_path_buf(),
        diagonal_m,
        unit,
        hint,
    })
}

/// Refuses a cloud whose points lie on a line: its spread across its main direction is under a
/// thousandth of its length (a mesh of such points has no area and is refused the same way).
fn check_not_collinear(points: &[Point3<f32>], path: &Path) -> Result<(), InputError> {
    let n = points.len() as f64;
    let mean = points
        .iter()
        .fold(Vector3::<f64>::zeros(), |a, p| a + p.coords.cast::<f64>())
        / n;
    let mut covariance = nalgebra::Matrix3::<f64>::zeros();
    for p in points {
        let d = p.coords.cast::<f64>() - mean;
        covariance += d * d.transpose();
    }
    covariance /= n;
    let mut eigen: Vec<f64> = covariance.symmetric_eigenvalues().iter().copied().collect();
    eigen.sort_by(|a, b| b.total_cmp(a));
    let (along, across) = (eigen[0].max(0.0).sqrt(), eigen[1].max(0.0).sqrt());
    if across <= 1e-3 * along || across < 1e-7 {
        let length_m = bounds_of(points).map_or(0.0, |(lo, hi)| (hi - lo).norm());
        return Err(InputError::Collinear {
            path: path.to_path_buf(),
            count: points.len(),
            length_m,
            spread_m: across as f32,
        });
    }
    Ok(())
}

/// Signed volume enclosed by a mesh (m³): positive when its triangles are counter-clockwise seen
/// from outside. Taken about the vertex centroid, so that for an open mesh it still tells which way
/// most triangles face.
pub fn signed_volume(mesh: &TriMesh) -> f64 {
    let Some(first) = mesh.vertices.first() else {
        return 0.0;
    };
    let origin = mesh
        .vertices
        .iter()
        .fold(Vector3::<f64>::zeros(), |acc, v| {
            acc + (v - first).cast::<f64>()
        })
        / mesh.vertices.len() as f64
        + first.coords.cast::<f64>();
    mesh.triangles
        .iter()
        .filter_map(|t| {
            let [a, b, c] = t.map(|i| {
                mesh.vertices
                    .get(i as usize)
                    .map(|v| v.coords.cast::<f64>() - origin)
            });
            Some(a?.dot(&b?.cross(&c?)) / 6.0)
        })
        .sum()
}

/// Merges vertices with identical coordinates (so that a triangle soup such as STL becomes a
/// connected mesh), drops unreferenced vertices and degenerate triangles (repeated vertex or zero
/// area). Vertex order is the order of first use, so the result is deterministic.
pub fn weld_mesh(mesh: &TriMesh) -> TriMesh {
    let key = |p: &Point3<f32>| {
        // +0.0 so that -0.0 and 0.0 weld.
        [p.x + 0.0, p.y + 0.0, p.z + 0.0].map(f32::to_bits)
    };
    let mut index_of: HashMap<[u32; 3], u32> = HashMap::new();
    let mut vertices = Vec::new();
    let mut triangles = Vec::with_capacity(mesh.triangles.len());
    for t in &mesh.triangles {
        let (Some(&a), Some(&b), Some(&c)) = (
            mesh.vertices.get(t[0] as usize),
            mesh.vertices.get(t[1] as usize),
            mesh.vertices.get(t[2] as usize),
        ) else {
            continue;
        };
        let corners = [a, b, c];
        let twice_area = (b - a).cast::<f64>().cross(&(c - a).cast::<f64>()).norm();
        if !(twice_area.is_finite() && twice_area > 0.0) {
            continue;
        }
        let welded = corners.map(|p| {
            *index_of.entry(key(&p)).or_insert_with(|| {
                vertices.push(p);
                (vertices.len() - 1) as u32
            })
        });
        triangles.push([welded[0], welded[1], welded[2]]);
    }
    TriMesh {
        vertices,
        triangles,
    }
}

fn object_from_mesh(
    mut mesh: TriMesh,
    format: Format,
    path: &Path,
    name: &str,
    opts: &LoadOptions,
) -> Result<Object, InputError> {
    let file_triangles = mesh.triangles.len();
    if let Err(e) = crate::sampling::validate_mesh(&mesh) {
        return Err(match e {
            SamplingError::NonFiniteVertex { vertex } => InputError::NonFinite {
                path: path.to_path_buf(),
                what: "vertex",
                index: vertex,
                value: [
                    mesh.vertices[vertex].x,
                    mesh.vertices[vertex].y,
                    mesh.vertices[vertex].z,
                ],
            },
            other => parse_error(path, format, None, other.to_string()),
        });
    }
    to_metres(&mut mesh.vertices, opts.unit);
    let welded = weld_mesh(&mesh);
    drop(mesh);
    if welded.triangles.is_empty() {
        return Err(InputError::DegenerateMesh {
            path: path.to_path_buf(),
            triangles: file_triangles,
        });
    }
    check_units(&welded.vertices, opts.unit, path)?;
    let mut welded = welded;
    if signed_volume(&welded) < 0.0 {
        tracing::info!(path = %path.display(), "mesh is inside out (negative volume); flipping its triangles");
        for t in &mut welded.triangles {
            t.swap(1, 2);
        }
    }
    let (points, normals) =
        sample_surface(&welded, opts.num_points, opts.seed).map_err(|e| match e {
            SamplingError::ZeroArea { .. } | SamplingError::NoTriangles => {
                InputError::DegenerateMesh {
                    path: path.to_path_buf(),
                    triangles: file_triangles,
                }
            }
            other => InputError::InvalidOptions {
                path: path.to_path_buf(),
                message: other.to_string(),
            },
        })?;
    Ok(Object {
        name: name.to_owned(),
        source: Some(path.to_path_buf()),
        points,
        normals,
        mesh: Some(welded),
        mass_kg: None,
    })
}

fn object_from_cloud(
    mut points: Vec<Point3<f32>>,
    file_normals: Option<Vec<Vector3<f32>>>,
    path: &Path,
    name: &str,
    opts: &LoadOptions,
) -> Result<Object, InputError> {
    if let Some((index, value)) = first_non_finite(&points) {
        return Err(InputError::NonFinite {
            path: path.to_path_buf(),
            what: "point",
            index,
            value,
        });
    }
    if points.len() < MIN_POINTS {
        return Err(InputError::TooFewPoints {
            path: path.to_path_buf(),
            found: points.len(),
            min: MIN_POINTS,
        });
    }
    to_metres(&mut points, opts.unit);
    check_units(&points, opts.unit, path)?;
    check_not_collinear(&points, path)?;
    let kept: Vec<usize> = if points.len() > opts.num_points {
        let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
        let mut kept = rand::seq::index::sample(&mut rng, points.len(), opts.num_points).into_vec();
        kept.sort_unstable();
        kept
    } else {
        (0..points.len()).collect()
    };
    // File normals where they are usable; the rest estimated from the full cloud's neighbours.
    let mut normals: Vec<Option<Vector3<f32>>> = kept
        .iter()
        .map(|&i| {
            file_normals
                .as_ref()
                .and_then(|n| n.get(i))
                .filter(|n| n.iter().all(|c| c.is_finite()))
                .and_then(|n| n.try_normalize(1e-12))
        })
        .collect();
    let missing: Vec<usize> = (0..kept.len()).filter(|&k| normals[k].is_none()).collect();
    if !missing.is_empty() {
        let queries: Vec<usize> = missing.iter().map(|&k| kept[k]).collect();
        let estimated = normals::estimate_normals_at(&points, &queries, NORMAL_NEIGHBOURS);
        for (k, n) in missing.into_iter().zip(estimated) {
            normals[k] = Some(n);
        }
    }
    let normals = normals
        .into_iter()
        .map(|n| n.unwrap_or_else(Vector3::z))
        .collect();
    let points = kept.iter().map(|&i| points[i]).collect();
    Ok(Object {
        name: name.to_owned(),
        source: Some(path.to_path_buf()),
        points,
        normals,
        mesh: None,
        mass_kg: None,
    })
}

/// A Wavefront OBJ mesh from bytes in memory, read as [`load_object`] reads an OBJ file (every
/// group in one mesh, polygons triangulated); `path` only names the data in errors.
pub fn mesh_from_obj_bytes(bytes: &[u8], path: &Path) -> Result<TriMesh, InputError> {
    match obj::parse(bytes, path)? {
        Raw::Mesh(mesh) => Ok(mesh),
        Raw::Cloud { .. } => Err(InputError::DegenerateMesh {
            path: path.to_path_buf(),
            triangles: 0,
        }),
    }
}
