//! The project file: the object, the operator's vocabulary edits, the task, gains and the archive
//! path, as JSON (`tagrasp-project/1`), written atomically.

use super::document::{Gains, ObjectSource};
use super::edits::VocabEdit;
use anyhow::{Context as _, bail};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use tagrasp_pipeline::{TaskParts, Vocabulary};

/// The `format` key of a project file.
pub const FORMAT: &str = "tagrasp-project/1";

/// Everything a project restores.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProjectFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// The object.
    pub object: ObjectSource,
    /// The operator's vocabulary edits, oldest first (replayed on the segmentation).
    pub edits: Vec<VocabEdit>,
    /// The vocabulary after the edits (restored as is when its size matches the object).
    pub vocabulary: Option<Vocabulary>,
    /// The task.
    pub task: String,
    /// L_grasp / L_task as last shown (the reasoner's or the operator's).
    pub task_parts: Option<TaskParts>,
    /// Score gains.
    pub gains: Gains,
    /// The grasp archive file, if any.
    pub archive_path: Option<PathBuf>,
}

impl ProjectFile {
    /// Writes the project as pretty JSON, atomically.
    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        let json = serde_json::to_vec_pretty(self)?;
        tagrasp_pipeline::write_atomic(path, &json)
            .with_context(|| format!("writing project {}", path.display()))
    }

    /// Reads a project file.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading project {}", path.display()))?;
        let project: Self = serde_json::from_str(&text)
            .with_context(|| format!("project {} is not valid", path.display()))?;
        if project.format != FORMAT {
            bail!(
                "project {} has format {:?}, expected {FORMAT:?}",
                path.display(),
                project.format
            );
        }
        Ok(project)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.tagrasp.json");
        let project = ProjectFile {
            format: FORMAT.into(),
            object: ObjectSource::Bundled("mug".into()),
            edits: vec![VocabEdit::Rename {
                from: "a".into(),
                to: "b".into(),
            }],
            vocabulary: Some(Vocabulary {
                labels: vec!["b".into()],
                point_label: vec![0, 0],
            }),
            task: "pour".into(),
            task_parts: None,
            gains: Gains::default(),
            archive_path: Some("archive.json".into()),
        };
        project.save(&path).unwrap();
        assert_eq!(ProjectFile::load(&path).unwrap(), project);
        std::fs::write(&path, "{ not json").unwrap();
        let err = format!("{:#}", ProjectFile::load(&path).unwrap_err());
        assert!(err.contains("p.tagrasp.json"), "{err}");
        let missing = format!(
            "{:#}",
            ProjectFile::load(&dir.path().join("none.json")).unwrap_err()
        );
        assert!(missing.contains("none.json"), "{missing}");
    }

    #[test]
    fn a_file_source_keeps_its_unit_and_older_files_read_as_metres() {
        let mm = ObjectSource::File {
            path: "bracket.stl".into(),
            name: "bracket".into(),
            unit: tagrasp_pipeline::input::LengthUnit::Millimetre,
        };
        let json = serde_json::to_string(&mm).unwrap();
        assert!(json.contains(r#""unit":"mm""#), "{json}");
        assert_eq!(serde_json::from_str::<ObjectSource>(&json).unwrap(), mm);
        let older = r#"{"file":{"path":"bracket.stl","name":"bracket"}}"#;
        let ObjectSource::File { unit, .. } = serde_json::from_str(older).unwrap() else {
            panic!("a file source");
        };
        assert_eq!(unit, tagrasp_pipeline::input::LengthUnit::Metre);
    }
}
