//! Ground truth in the formats of `gt/README.md`: `part-regions/1` (parts as geometric
//! predicates in the mesh frame) and `task-regions/1` (task regions as weights over parts).

use nalgebra::{Point3, Vector3};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Why a ground-truth file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum GtError {
    /// The file could not be read.
    #[error("cannot read {path}: {cause}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        cause: std::io::Error,
    },
    /// The file is not valid JSON of the expected shape.
    #[error("{path} is not valid {format} JSON: {cause}")]
    Json {
        /// The file.
        path: String,
        /// The expected format.
        format: &'static str,
        /// The cause.
        cause: serde_json::Error,
    },
    /// The content breaks a rule of the format.
    #[error("{path}: {problem}")]
    Invalid {
        /// The file.
        path: String,
        /// What is wrong.
        problem: String,
    },
}

/// One condition of a clause.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(rename_all = "lowercase", deny_unknown_fields)]
pub enum Condition {
    /// `lo <= dot(p, axis) <= hi`.
    Slab {
        /// Unit axis.
        axis: [f32; 3],
        /// Lower bound (m).
        min: f32,
        /// Upper bound (m).
        max: f32,
    },
    /// The distance from p to the line through `point` along `axis` is within [r_min, r_max].
    Cylinder {
        /// A point on the axis (m).
        point: [f32; 3],
        /// Unit axis direction.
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
            Self::Slab { axis, min, max } => {
                let d = Vector3::from(*axis).dot(&p.coords);
                *min <= d && d <= *max
            }
            Self::Cylinder {
                point,
                axis,
                r_min,
                r_max,
            } => {
                let a = Vector3::from(*axis);
                let v = p - Point3::from(*point);
                let r = (v - a * v.dot(&a)).norm();
                *r_min <= r && r <= *r_max
            }
        }
    }

    fn axis(&self) -> [f32; 3] {
        match self {
            Self::Slab { axis, .. } | Self::Cylinder { axis, .. } => *axis,
        }
    }

    fn all_finite(&self) -> bool {
        match self {
            Self::Slab { axis, min, max } => {
                axis.iter().all(|v| v.is_finite()) && min.is_finite() && max.is_finite()
            }
            Self::Cylinder {
                point,
                axis,
                r_min,
                r_max,
            } => {
                point.iter().chain(axis).all(|v| v.is_finite())
                    && r_min.is_finite()
                    && r_max.is_finite()
            }
        }
    }
}

/// A ground-truth part: a point is in it if ANY clause holds; a clause holds if ALL its
/// conditions hold (the empty clause always holds).
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct GtPart {
    /// Part name, e.g. `"handle"`.
    pub name: String,
    /// Clauses.
    #[serde(rename = "where")]
    pub clauses: Vec<Vec<Condition>>,
}

impl GtPart {
    /// Whether `p` is in the part (before first-match ordering).
    pub fn contains(&self, p: &Point3<f32>) -> bool {
        self.clauses
            .iter()
            .any(|c| c.iter().all(|cond| cond.holds(p)))
    }
}

/// An object's ground-truth parts, tried in order (first match wins; the last is a catch-all).
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct GtObject {
    /// Mesh file name (of the YCB set).
    pub mesh: String,
    /// The parts, in matching order.
    pub parts: Vec<GtPart>,
}

impl GtObject {
    /// The index of the first part containing `p` (the catch-all guarantees one).
    pub fn part_of(&self, p: &Point3<f32>) -> usize {
        self.parts
            .iter()
            .position(|part| part.contains(p))
            .unwrap_or(self.parts.len().saturating_sub(1))
    }

    /// The part of every point.
    pub fn label_points(&self, points: &[Point3<f32>]) -> Vec<usize> {
        points.iter().map(|p| self.part_of(p)).collect()
    }

    /// Index of a part by name.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.parts.iter().position(|p| p.name == name)
    }
}

/// A `part-regions/1` file.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct PartRegions {
    /// `"part-regions/1"`.
    pub format: String,
    /// `"mesh"`.
    #[serde(default)]
    pub frame: Option<String>,
    /// `"m"`.
    #[serde(default)]
    pub units: Option<String>,
    /// Objects by name.
    pub objects: BTreeMap<String, GtObject>,
}

/// A `task-regions/1` file: object -> task -> part -> weight in [0, 1].
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct TaskRegions {
    /// `"task-regions/1"`.
    pub format: String,
    /// Weights.
    pub objects: BTreeMap<String, BTreeMap<String, BTreeMap<String, f32>>>,
}

fn read(path: &Path) -> Result<String, GtError> {
    std::fs::read_to_string(path).map_err(|cause| GtError::Io {
        path: path.display().to_string(),
        cause,
    })
}

impl PartRegions {
    /// Reads and checks a `part-regions/1` file.
    pub fn load(path: &Path) -> Result<Self, GtError> {
        Self::parse(&read(path)?, &path.display().to_string())
    }

    /// Parses and checks `text`; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, GtError> {
        let regions: Self = serde_json::from_str(text).map_err(|cause| GtError::Json {
            path: origin.to_owned(),
            format: "part-regions/1",
            cause,
        })?;
        let invalid = |problem: String| GtError::Invalid {
            path: origin.to_owned(),
            problem,
        };
        if regions.format != "part-regions/1" {
            return Err(invalid(format!(
                "format is {:?}, expected \"part-regions/1\"",
                regions.format
            )));
        }
        if let Some(units) = &regions.units
            && units != "m"
        {
            return Err(invalid(format!("units are {units:?}, expected \"m\"")));
        }
        for (name, object) in &regions.objects {
            let Some(last) = object.parts.last() else {
                return Err(invalid(format!("object {name:?} has no parts")));
            };
            if !last.clauses.iter().any(Vec::is_empty) {
                return Err(invalid(format!(
                    "the last part {:?} of {name:?} is not a catch-all (it needs an empty clause [])",
                    last.name
                )));
            }
            let mut seen = std::collections::BTreeSet::new();
            for part in &object.parts {
                if !seen.insert(part.name.as_str()) {
                    return Err(invalid(format!(
                        "object {name:?} names part {:?} twice",
                        part.name
                    )));
                }
                for cond in part.clauses.iter().flatten() {
                    let norm = Vector3::from(cond.axis()).norm();
                    if !cond.all_finite() || (norm - 1.0).abs() > 1e-3 {
                        return Err(invalid(format!(
                            "part {:?} of {name:?}: a condition has a non-unit axis (|a| = {norm}) or a non-finite number",
                            part.name
                        )));
                    }
                }
            }
        }
        Ok(regions)
    }
}

impl TaskRegions {
    /// Reads and checks a `task-regions/1` file.
    pub fn load(path: &Path) -> Result<Self, GtError> {
        Self::parse(&read(path)?, &path.display().to_string())
    }

    /// Parses and checks `text`; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, GtError> {
        let regions: Self = serde_json::from_str(text).map_err(|cause| GtError::Json {
            path: origin.to_owned(),
            format: "task-regions/1",
            cause,
        })?;
        if regions.format != "task-regions/1" {
            return Err(GtError::Invalid {
                path: origin.to_owned(),
                problem: format!(
                    "format is {:?}, expected \"task-regions/1\"",
                    regions.format
                ),
            });
        }
        for (object, tasks) in &regions.objects {
            for (task, weights) in tasks {
                for (part, w) in weights {
                    if !(w.is_finite() && (0.0..=1.0).contains(w)) {
                        return Err(GtError::Invalid {
                            path: origin.to_owned(),
                            problem: format!(
                                "{object:?} / {task:?} / {part:?}: weight {w} is not in [0, 1]"
                            ),
                        });
                    }
                }
            }
        }
        Ok(regions)
    }

    /// Checks that every part named here exists in `parts` for its object, and that every object
    /// has parts.
    pub fn check_against(&self, parts: &PartRegions, origin: &str) -> Result<(), GtError> {
        for (object, tasks) in &self.objects {
            let Some(gt) = parts.objects.get(object) else {
                return Err(GtError::Invalid {
                    path: origin.to_owned(),
                    problem: format!("object {object:?} has no parts in the part regions"),
                });
            };
            for (task, weights) in tasks {
                for part in weights.keys() {
                    if gt.index_of(part).is_none() {
                        return Err(GtError::Invalid {
                            path: origin.to_owned(),
                            problem: format!(
                                "{object:?} / {task:?} weighs part {part:?}, which is not a part of {object:?}"
                            ),
                        });
                    }
                }
            }
        }
        Ok(())
    }

    /// Per-point weights for `object`'s `task`, given each point's ground-truth part.
    pub fn point_weights(
        &self,
        gt: &GtObject,
        object: &str,
        task: &str,
        point_part: &[usize],
    ) -> Option<Vec<f32>> {
        let weights = self.objects.get(object)?.get(task)?;
        let per_part: Vec<f32> = gt
            .parts
            .iter()
            .map(|p| weights.get(&p.name).copied().unwrap_or(0.0))
            .collect();
        Some(
            point_part
                .iter()
                .map(|&i| per_part.get(i).copied().unwrap_or(0.0))
                .collect(),
        )
    }
}

/// A ground-truth folder's parts and tasks, as [`load_dir`] reads them.
#[derive(Clone, Debug)]
pub struct GroundTruth {
    /// The part regions of every object.
    pub parts: PartRegions,
    /// The task regions of every object.
    pub tasks: TaskRegions,
}

/// Reads a ground-truth folder: `parts.json` and `tasks.json`, merged with every
/// `<prefix>-parts.json` and its `<prefix>-tasks.json` beside them (the development set's
/// `extra-*.json`), in file-name order. An object named by two files is an error naming both.
pub fn load_dir(dir: &Path) -> Result<GroundTruth, GtError> {
    let mut parts = PartRegions::load(&dir.join("parts.json"))?;
    let mut tasks = TaskRegions::load(&dir.join("tasks.json"))?;
    let mut extra: Vec<String> = std::fs::read_dir(dir)
        .map_err(|cause| GtError::Io {
            path: dir.display().to_string(),
            cause,
        })?
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with("-parts.json"))
        .collect();
    extra.sort();
    for name in extra {
        let prefix = name.trim_end_matches("-parts.json");
        let parts_path = dir.join(&name);
        let tasks_path = dir.join(format!("{prefix}-tasks.json"));
        let more_parts = PartRegions::load(&parts_path)?;
        let more_tasks = TaskRegions::load(&tasks_path)?;
        for (object, gt) in more_parts.objects {
            if parts.objects.contains_key(&object) {
                return Err(GtError::Invalid {
                    path: parts_path.display().to_string(),
                    problem: format!("object {object:?} is also in parts.json"),
                });
            }
            parts.objects.insert(object, gt);
        }
        for (object, t) in more_tasks.objects {
            if tasks.objects.contains_key(&object) {
                return Err(GtError::Invalid {
                    path: tasks_path.display().to_string(),
                    problem: format!("object {object:?} is also in another task file"),
                });
            }
            tasks.objects.insert(object, t);
        }
    }
    tasks.check_against(&parts, &dir.display().to_string())?;
    Ok(GroundTruth { parts, tasks })
}

#[cfg(test)]
mod tests {
    use super::*;

    const PARTS: &str = r#"{"format": "part-regions/1", "frame": "mesh", "units": "m",
      "objects": {"knife": {"mesh": "032_knife.stl", "parts": [
        {"name": "blade",  "where": [[{"slab": {"axis": [1, 0, 0], "min": -1, "max": -0.0135}}]]},
        {"name": "ring", "where": [[{"cylinder": {"point": [0, 0, 0], "axis": [0, 0, 1], "r_min": 0.5, "r_max": 1}}]]},
        {"name": "handle", "where": [[]]}]}}}"#;

    #[test]
    fn first_match_and_catch_all() {
        let parts = PartRegions::parse(PARTS, "parts").unwrap();
        let knife = &parts.objects["knife"];
        assert_eq!(knife.part_of(&Point3::new(-0.05, 0.0, 0.0)), 0);
        assert_eq!(knife.part_of(&Point3::new(0.05, 0.0, 0.0)), 2);
        assert_eq!(knife.part_of(&Point3::new(0.0, 0.7, 3.0)), 1);
        // Blade wins over ring (first match).
        assert_eq!(knife.part_of(&Point3::new(-0.7, 0.0, 0.0)), 0);
    }

    #[test]
    fn bad_files_are_clear_errors() {
        let e = PartRegions::parse("{", "p.json").unwrap_err().to_string();
        assert!(e.contains("p.json"), "{e}");
        let no_catch_all = PARTS.replace(
            r#"[[]]"#,
            r#"[[{"slab": {"axis": [0, 1, 0], "min": 0, "max": 1}}]]"#,
        );
        let e = PartRegions::parse(&no_catch_all, "p.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("catch-all"), "{e}");
        let bad_axis = PARTS.replace("[1, 0, 0]", "[2, 0, 0]");
        assert!(PartRegions::parse(&bad_axis, "p").is_err());
        let wrong_format = PARTS.replace("part-regions/1", "part-regions/9");
        assert!(PartRegions::parse(&wrong_format, "p").is_err());
        let tasks =
            r#"{"format": "task-regions/1", "objects": {"knife": {"cut": {"handle": 1.5}}}}"#;
        assert!(TaskRegions::parse(tasks, "t").is_err());
        let tasks = r#"{"format": "task-regions/1", "objects": {"knife": {"cut": {"hilt": 1.0}}}}"#;
        let t = TaskRegions::parse(tasks, "t").unwrap();
        let parts = PartRegions::parse(PARTS, "parts").unwrap();
        assert!(t.check_against(&parts, "t").is_err());
    }

    #[test]
    fn a_folder_merges_its_extra_files() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("parts.json"), PARTS).unwrap();
        std::fs::write(
            dir.path().join("tasks.json"),
            r#"{"format": "task-regions/1", "objects": {"knife": {"cut": {"handle": 1.0}}}}"#,
        )
        .unwrap();
        let GroundTruth { parts: p, tasks: t } = load_dir(dir.path()).unwrap();
        assert_eq!(p.objects.len(), 1);
        assert_eq!(t.objects.len(), 1);
        std::fs::write(
            dir.path().join("extra-parts.json"),
            PARTS.replace("\"knife\"", "\"saw\""),
        )
        .unwrap();
        std::fs::write(
            dir.path().join("extra-tasks.json"),
            r#"{"format": "task-regions/1", "objects": {"saw": {"cut": {"handle": 1.0}}}}"#,
        )
        .unwrap();
        let GroundTruth { parts: p, tasks: t } = load_dir(dir.path()).unwrap();
        assert_eq!(p.objects.keys().collect::<Vec<_>>(), ["knife", "saw"]);
        assert_eq!(t.objects.keys().collect::<Vec<_>>(), ["knife", "saw"]);
        // The same object twice is an error naming the file.
        std::fs::write(dir.path().join("extra-parts.json"), PARTS).unwrap();
        let e = load_dir(dir.path()).unwrap_err().to_string();
        assert!(e.contains("extra-parts.json") && e.contains("knife"), "{e}");
    }

    #[test]
    fn weights_per_point() {
        let parts = PartRegions::parse(PARTS, "parts").unwrap();
        let tasks = r#"{"format": "task-regions/1", "objects": {"knife": {"hand over": {"blade": 1.0, "handle": 0.3}}}}"#;
        let t = TaskRegions::parse(tasks, "t").unwrap();
        t.check_against(&parts, "t").unwrap();
        let w = t
            .point_weights(&parts.objects["knife"], "knife", "hand over", &[0, 1, 2])
            .unwrap();
        assert_eq!(w, vec![1.0, 0.0, 0.3]);
        assert!(
            t.point_weights(&parts.objects["knife"], "knife", "cut", &[0])
                .is_none()
        );
    }
}
