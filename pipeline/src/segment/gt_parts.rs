//! Ground-truth part regions (`part-regions/1`, see `gt/README.md`) and the part-IoU metric.
//!
//! A part is a union of clauses, a clause an intersection of geometric conditions (slabs and
//! cylindrical shells) in the mesh frame. Parts are tried in order; a point takes the first part
//! whose predicate holds, and the last part of every object is a catch-all.

use nalgebra::{Point3, Vector3};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Errors reading a ground-truth file.
#[derive(Debug, thiserror::Error)]
pub enum GtError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not valid `part-regions/1` JSON.
    #[error("{path}: not a part-regions/1 file: {reason}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
}

/// One geometric condition of a clause.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Condition {
    /// `min <= dot(p, axis) <= max`.
    Slab {
        /// Unit axis.
        axis: [f32; 3],
        /// Lower bound (m).
        min: f32,
        /// Upper bound (m).
        max: f32,
    },
    /// The distance from `p` to the line through `point` along `axis` is in `[r_min, r_max]`.
    Cylinder {
        /// A point of the axis line.
        point: [f32; 3],
        /// Unit direction of the axis line.
        axis: [f32; 3],
        /// Smallest distance (m).
        r_min: f32,
        /// Largest distance (m).
        r_max: f32,
    },
}

impl Condition {
    /// Whether `p` satisfies the condition.
    pub fn holds(&self, p: &Point3<f32>) -> bool {
        match self {
            Condition::Slab { axis, min, max } => {
                let d = p.coords.dot(&Vector3::from(*axis));
                *min <= d && d <= *max
            }
            Condition::Cylinder {
                point,
                axis,
                r_min,
                r_max,
            } => {
                let a = Vector3::from(*axis).normalize();
                let v = p - Point3::from(*point);
                let r = (v - a * v.dot(&a)).norm();
                *r_min <= r && r <= *r_max
            }
        }
    }
}

/// A ground-truth part: a name and a union of clauses (each an intersection of conditions).
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct GtPart {
    /// The part's name, e.g. `"handle"`.
    pub name: String,
    /// Clauses; the part holds where any clause holds.
    #[serde(rename = "where")]
    pub clauses: Vec<Vec<Condition>>,
}

impl GtPart {
    /// Whether `p` lies in this part's region (ignoring the first-match order).
    pub fn holds(&self, p: &Point3<f32>) -> bool {
        self.clauses
            .iter()
            .any(|c| c.iter().all(|cond| cond.holds(p)))
    }
}

/// The ground-truth parts of one object.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct GtObject {
    /// The mesh file name (in the YCB folder).
    pub mesh: String,
    /// Parts in matching order; the last one is a catch-all.
    pub parts: Vec<GtPart>,
}

impl GtObject {
    /// The index of the part of each point (first match; points that match none get the last part).
    pub fn label_points(&self, points: &[Point3<f32>]) -> Vec<usize> {
        let last = self.parts.len().saturating_sub(1);
        points
            .iter()
            .map(|p| {
                self.parts
                    .iter()
                    .position(|part| part.holds(p))
                    .unwrap_or(last)
            })
            .collect()
    }
}

/// A `part-regions/1` file.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct GtParts {
    /// Objects by name (sorted).
    pub objects: BTreeMap<String, GtObject>,
}

#[derive(Deserialize)]
struct GtFile {
    format: String,
    #[serde(default)]
    units: Option<String>,
    objects: BTreeMap<String, GtObject>,
}

impl GtParts {
    /// Parses a `part-regions/1` document; `path` names it in errors.
    pub fn parse(text: &str, path: &str) -> Result<Self, GtError> {
        let file: GtFile = serde_json::from_str(text).map_err(|e| GtError::Format {
            path: path.to_owned(),
            reason: e.to_string(),
        })?;
        let bad = |reason: String| GtError::Format {
            path: path.to_owned(),
            reason,
        };
        if file.format != "part-regions/1" {
            return Err(bad(format!(
                "format is {:?}, expected \"part-regions/1\"",
                file.format
            )));
        }
        if let Some(u) = &file.units
            && u != "m"
        {
            return Err(bad(format!("units are {u:?}, expected \"m\"")));
        }
        for (name, obj) in &file.objects {
            if obj.parts.is_empty() {
                return Err(bad(format!("object {name:?} has no parts")));
            }
        }
        Ok(Self {
            objects: file.objects,
        })
    }

    /// Reads a `part-regions/1` file.
    pub fn read(path: &Path) -> Result<Self, GtError> {
        let text = std::fs::read_to_string(path).map_err(|source| GtError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse(&text, &path.display().to_string())
    }
}

/// Per ground-truth part: the best IoU over points of any predicted label, and that label.
#[derive(Clone, Debug, PartialEq)]
pub struct PartScore {
    /// The ground-truth part's name.
    pub gt_name: String,
    /// The predicted label that overlaps it best (by IoU), if any.
    pub best_label: Option<String>,
    /// That IoU in [0, 1].
    pub iou: f64,
}

/// Part IoU: for every ground-truth part, the predicted label with the best IoU over points.
///
/// `gt_part[i]` indexes `gt.parts`, `predicted[i]` indexes `labels`, one entry per point.
pub fn part_scores(
    gt: &GtObject,
    gt_part: &[usize],
    labels: &[String],
    predicted: &[u32],
) -> Vec<PartScore> {
    let n_gt = gt.parts.len();
    let n_pred = labels.len();
    let mut inter = vec![vec![0usize; n_pred]; n_gt];
    let mut gt_count = vec![0usize; n_gt];
    let mut pred_count = vec![0usize; n_pred];
    for (&g, &p) in gt_part.iter().zip(predicted) {
        let p = p as usize;
        if g < n_gt && p < n_pred {
            inter[g][p] += 1;
            gt_count[g] += 1;
            pred_count[p] += 1;
        }
    }
    gt.parts
        .iter()
        .enumerate()
        .map(|(g, part)| {
            let mut best: Option<(usize, f64)> = None;
            for p in 0..n_pred {
                let union = gt_count[g] + pred_count[p] - inter[g][p];
                let iou = if union == 0 {
                    0.0
                } else {
                    inter[g][p] as f64 / union as f64
                };
                if best.is_none_or(|(_, b)| iou > b) {
                    best = Some((p, iou));
                }
            }
            PartScore {
                gt_name: part.name.clone(),
                best_label: best.map(|(p, _)| labels[p].clone()),
                iou: best.map(|(_, i)| i).unwrap_or(0.0),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = r#"{"format": "part-regions/1", "frame": "mesh", "units": "m",
      "objects": {"stick": {"mesh": "s.stl", "parts": [
        {"name": "tip", "where": [[{"slab": {"axis": [1, 0, 0], "min": 0.5, "max": 1}}],
                                  [{"cylinder": {"point": [0,0,0], "axis": [1,0,0], "r_min": 0.2, "r_max": 1}}]]},
        {"name": "handle", "where": [[]]}]}}}"#;

    #[test]
    fn predicates_first_match_and_catch_all() {
        let gt = GtParts::parse(DOC, "doc").unwrap();
        let stick = &gt.objects["stick"];
        let pts = [
            Point3::new(0.7, 0.0, 0.0),
            Point3::new(0.1, 0.0, 0.0),
            Point3::new(0.1, 0.3, 0.0),
        ];
        assert_eq!(stick.label_points(&pts), vec![0, 1, 0]);
        let labels = vec!["a".to_owned(), "b".to_owned()];
        let scores = part_scores(stick, &[0, 1, 0], &labels, &[0, 1, 1]);
        assert_eq!(scores[0].best_label.as_deref(), Some("a"));
        assert!((scores[0].iou - 0.5).abs() < 1e-9);
        assert!((scores[1].iou - 0.5).abs() < 1e-9);
    }

    #[test]
    fn bad_documents_are_named_errors() {
        let err = GtParts::parse("{", "x.json").unwrap_err().to_string();
        assert!(err.contains("x.json"), "{err}");
        let err = GtParts::parse(&DOC.replace("part-regions/1", "other/2"), "y.json")
            .unwrap_err()
            .to_string();
        assert!(err.contains("other/2"), "{err}");
    }
}
