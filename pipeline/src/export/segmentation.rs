//! The annotated segmentation: `segmentation.ply` (points, normals, colour and label index, in
//! the input frame) and `vocabulary.json`.
//!
//! The PLY has one standard `vertex` element with `float x y z nx ny nz`, `uchar red green blue`
//! and `int label`, as CloudCompare, MeshLab and Open3D read it; binary little endian by default,
//! ascii on request.

use super::{ExportError, label_colour};
use crate::{Object, Vocabulary, write_atomic};
use nalgebra::{Point3, Vector3};
use std::io::{BufRead as _, Read as _};
use std::path::Path;

/// The `format` of `vocabulary.json`.
pub const VOCABULARY_FORMAT: &str = "tagrasp-vocabulary/1";

/// PLY encodings.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PlyEncoding {
    /// `binary_little_endian 1.0` (default).
    #[default]
    BinaryLittleEndian,
    /// `ascii 1.0`.
    Ascii,
}

/// The content of a `segmentation.ply`.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentationCloud {
    /// Points (input frame, metres).
    pub points: Vec<Point3<f32>>,
    /// Unit normals.
    pub normals: Vec<Vector3<f32>>,
    /// Colour of each point (its label's).
    pub colours: Vec<[u8; 3]>,
    /// Label index of each point.
    pub labels: Vec<i32>,
}

impl SegmentationCloud {
    /// The cloud of an object and its vocabulary, coloured by [`label_colour`].
    pub fn new(object: &Object, vocabulary: &Vocabulary) -> Result<Self, ExportError> {
        vocabulary
            .validate(object.points.len())
            .map_err(|e| ExportError::Invalid(e.to_string()))?;
        if object.normals.len() != object.points.len() {
            return Err(ExportError::Invalid(format!(
                "{} normals for {} points",
                object.normals.len(),
                object.points.len()
            )));
        }
        Ok(Self {
            points: object.points.clone(),
            normals: object.normals.clone(),
            colours: vocabulary
                .point_label
                .iter()
                .map(|&l| label_colour(l as usize))
                .collect(),
            labels: vocabulary.point_label.iter().map(|&l| l as i32).collect(),
        })
    }

    /// Encodes the cloud as PLY bytes.
    pub fn to_ply(&self, encoding: PlyEncoding) -> Vec<u8> {
        let n = self.points.len();
        let format = match encoding {
            PlyEncoding::BinaryLittleEndian => "binary_little_endian",
            PlyEncoding::Ascii => "ascii",
        };
        let mut out = format!(
            "ply\nformat {format} 1.0\ncomment tagrasp annotated segmentation (label = index into vocabulary.json labels)\n\
             element vertex {n}\nproperty float x\nproperty float y\nproperty float z\n\
             property float nx\nproperty float ny\nproperty float nz\n\
             property uchar red\nproperty uchar green\nproperty uchar blue\nproperty int label\nend_header\n"
        )
        .into_bytes();
        for i in 0..n {
            let (p, nv, c, l) = (
                self.points[i],
                self.normals[i],
                self.colours[i],
                self.labels[i],
            );
            match encoding {
                PlyEncoding::BinaryLittleEndian => {
                    for v in [p.x, p.y, p.z, nv.x, nv.y, nv.z] {
                        out.extend_from_slice(&v.to_le_bytes());
                    }
                    out.extend_from_slice(&c);
                    out.extend_from_slice(&l.to_le_bytes());
                }
                PlyEncoding::Ascii => {
                    // `{:?}` of f32 is the shortest text that reads back to the same value.
                    out.extend_from_slice(
                        format!(
                            "{:?} {:?} {:?} {:?} {:?} {:?} {} {} {} {}\n",
                            p.x, p.y, p.z, nv.x, nv.y, nv.z, c[0], c[1], c[2], l
                        )
                        .as_bytes(),
                    );
                }
            }
        }
        out
    }

    /// Writes the cloud to `path` atomically.
    pub fn write(&self, path: &Path, encoding: PlyEncoding) -> Result<(), ExportError> {
        write_atomic(path, &self.to_ply(encoding)).map_err(|source| ExportError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    /// Reads a `segmentation.ply` as written by [`Self::write`] (either encoding).
    pub fn read(path: &Path) -> Result<Self, ExportError> {
        let bytes = std::fs::read(path).map_err(|source| ExportError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse(&bytes).map_err(|reason| ExportError::Format {
            path: path.display().to_string(),
            reason,
        })
    }

    /// Parses PLY bytes in the layout [`Self::to_ply`] writes.
    pub fn parse(bytes: &[u8]) -> Result<Self, String> {
        let mut reader = std::io::Cursor::new(bytes);
        let mut line = String::new();
        let mut header = Vec::new();
        loop {
            line.clear();
            let got = reader
                .read_line(&mut line)
                .map_err(|e| format!("header: {e}"))?;
            if got == 0 {
                return Err("no end_header: truncated or not a PLY file".into());
            }
            let l = line.trim_end().to_owned();
            if l == "end_header" {
                break;
            }
            header.push(l);
        }
        if header.first().map(String::as_str) != Some("ply") {
            return Err("does not start with \"ply\"".into());
        }
        let encoding = match header.get(1).map(String::as_str) {
            Some("format binary_little_endian 1.0") => PlyEncoding::BinaryLittleEndian,
            Some("format ascii 1.0") => PlyEncoding::Ascii,
            other => return Err(format!("unsupported format line {other:?}")),
        };
        let body: Vec<&String> = header
            .iter()
            .filter(|l| !l.starts_with("comment"))
            .skip(2)
            .collect();
        let n: usize = body
            .first()
            .and_then(|l| l.strip_prefix("element vertex "))
            .and_then(|c| c.trim().parse().ok())
            .ok_or("missing \"element vertex N\"")?;
        let expected = [
            "property float x",
            "property float y",
            "property float z",
            "property float nx",
            "property float ny",
            "property float nz",
            "property uchar red",
            "property uchar green",
            "property uchar blue",
            "property int label",
        ];
        let props: Vec<&str> = body[1..].iter().map(|s| s.as_str()).collect();
        if props != expected {
            return Err(format!("unexpected vertex properties {props:?}"));
        }
        let mut cloud = Self {
            points: Vec::with_capacity(n),
            normals: Vec::with_capacity(n),
            colours: Vec::with_capacity(n),
            labels: Vec::with_capacity(n),
        };
        match encoding {
            PlyEncoding::BinaryLittleEndian => {
                let mut rec = [0u8; 31];
                for i in 0..n {
                    reader
                        .read_exact(&mut rec)
                        .map_err(|_| format!("truncated at vertex {i} of {n}"))?;
                    let f = |k: usize| {
                        f32::from_le_bytes(rec[4 * k..4 * k + 4].try_into().unwrap_or([0; 4]))
                    };
                    cloud.points.push(Point3::new(f(0), f(1), f(2)));
                    cloud.normals.push(Vector3::new(f(3), f(4), f(5)));
                    cloud.colours.push([rec[24], rec[25], rec[26]]);
                    cloud
                        .labels
                        .push(i32::from_le_bytes(rec[27..31].try_into().unwrap_or([0; 4])));
                }
            }
            PlyEncoding::Ascii => {
                for i in 0..n {
                    line.clear();
                    reader
                        .read_line(&mut line)
                        .map_err(|e| format!("vertex {i}: {e}"))?;
                    let t: Vec<&str> = line.split_whitespace().collect();
                    if t.len() != 10 {
                        return Err(format!("vertex {i}: {} values, expected 10", t.len()));
                    }
                    let f = |k: usize| t[k].parse::<f32>().map_err(|e| format!("vertex {i}: {e}"));
                    let u = |k: usize| t[k].parse::<u8>().map_err(|e| format!("vertex {i}: {e}"));
                    cloud.points.push(Point3::new(f(0)?, f(1)?, f(2)?));
                    cloud.normals.push(Vector3::new(f(3)?, f(4)?, f(5)?));
                    cloud.colours.push([u(6)?, u(7)?, u(8)?]);
                    cloud
                        .labels
                        .push(t[9].parse().map_err(|e| format!("vertex {i}: {e}"))?);
                }
            }
        }
        Ok(cloud)
    }
}

/// `vocabulary.json`: `{"format", "object", "labels", "points_per_label"}`.
pub fn vocabulary_json(object_name: &str, vocabulary: &Vocabulary) -> serde_json::Value {
    serde_json::json!({
        "format": VOCABULARY_FORMAT,
        "object": object_name,
        "labels": vocabulary.labels,
        "points_per_label": vocabulary.points_per_label(),
    })
}

/// Writes `vocabulary.json` atomically.
pub fn write_vocabulary(
    path: &Path,
    object_name: &str,
    vocabulary: &Vocabulary,
) -> Result<(), ExportError> {
    let text = serde_json::to_string_pretty(&vocabulary_json(object_name, vocabulary))
        .map_err(|e| ExportError::Invalid(e.to_string()))?;
    write_atomic(path, format!("{text}\n").as_bytes()).map_err(|source| ExportError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// What `vocabulary.json` says: the object, its labels and the points of each.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct VocabularySummary {
    /// The object's name.
    pub object: String,
    /// The labels, in vocabulary order.
    pub labels: Vec<String>,
    /// Points per label (same order).
    pub points_per_label: Vec<usize>,
}

/// Reads `vocabulary.json`.
pub fn read_vocabulary(path: &Path) -> Result<VocabularySummary, ExportError> {
    let bad = |reason: String| ExportError::Format {
        path: path.display().to_string(),
        reason,
    };
    let text = std::fs::read_to_string(path).map_err(|source| ExportError::Io {
        path: path.display().to_string(),
        source,
    })?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    if v["format"] != VOCABULARY_FORMAT {
        return Err(bad(format!(
            "format is {}, expected {VOCABULARY_FORMAT:?}",
            v["format"]
        )));
    }
    let object = v["object"]
        .as_str()
        .ok_or_else(|| bad("no \"object\"".into()))?
        .to_owned();
    let labels: Vec<String> =
        serde_json::from_value(v["labels"].clone()).map_err(|e| bad(format!("labels: {e}")))?;
    let counts: Vec<usize> = serde_json::from_value(v["points_per_label"].clone())
        .map_err(|e| bad(format!("points_per_label: {e}")))?;
    if counts.len() != labels.len() {
        return Err(bad(format!(
            "{} counts for {} labels",
            counts.len(),
            labels.len()
        )));
    }
    Ok(VocabularySummary {
        object,
        labels,
        points_per_label: counts,
    })
}

/// Writes the annotated segmentation into `dir`: `segmentation.ply`, `vocabulary.json` and
/// `views/<view>_segments.png`; returns the paths written.
pub fn write_annotated_segmentation(
    dir: &Path,
    object: &Object,
    vocabulary: &Vocabulary,
    views: &[crate::ViewImage],
    encoding: PlyEncoding,
) -> Result<Vec<std::path::PathBuf>, ExportError> {
    let cloud = SegmentationCloud::new(object, vocabulary)?;
    let ply = dir.join("segmentation.ply");
    cloud.write(&ply, encoding)?;
    let json = dir.join("vocabulary.json");
    write_vocabulary(&json, &object.name, vocabulary)?;
    let mut written = vec![ply, json];
    written.extend(super::draw::write_view_segments(dir, views, vocabulary)?);
    Ok(written)
}
