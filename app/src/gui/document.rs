//! What the operator works on: the object, its vocabulary and edits, the task, gains, archive and
//! ranking. Plain data; the panels read and change it, [`super::pipeline_jobs`] fills it.

use super::edits::{EditError, EditHistory, VocabEdit};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use tagrasp_pipeline::input::LengthUnit;
use tagrasp_pipeline::plan::Plan;
use tagrasp_pipeline::{Archive, Object, PcaFrame, TaskParts, Vocabulary};

/// Where the object came from.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectSource {
    /// A bundled Table I object, by name.
    Bundled(String),
    /// A file, with the category name the operator gave it.
    File {
        /// The mesh or point cloud.
        path: PathBuf,
        /// The object's category name.
        name: String,
        /// The length unit of the file's coordinates (metres when absent).
        #[serde(default)]
        unit: LengthUnit,
    },
}

impl ObjectSource {
    /// The object's category name.
    pub fn name(&self) -> &str {
        match self {
            Self::Bundled(name) | Self::File { name, .. } => name,
        }
    }
}

/// The score's gains (the paper: K_force = 10, K_dist = 1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// Gain on the contact force F.
    pub k_force: f32,
    /// Gain on the distance d_task to the task part.
    pub k_dist: f32,
    /// Use F / max F and d_task / object diagonal instead of N and m.
    pub normalised: bool,
}

impl Default for Gains {
    fn default() -> Self {
        Self {
            k_force: 10.0,
            k_dist: 1.0,
            normalised: false,
        }
    }
}

/// One grasp of the ranking, as the GUI lists it.
#[derive(Clone, Debug, PartialEq)]
pub struct RankedGrasp {
    /// Index into the archive's grasps.
    pub archive_index: usize,
    /// C(g, T).
    pub score: f32,
    /// The label of the point nearest to the contact.
    pub grasped_label: String,
    /// Contact force F (N).
    pub force_n: f32,
    /// Distance from the contact to the task part (m).
    pub d_task_m: f32,
}

/// The document of one GUI session.
#[derive(Default)]
pub struct Document {
    /// Where the object came from (`None` before one is opened).
    pub source: Option<ObjectSource>,
    /// The object.
    pub object: Option<Object>,
    /// Its principal-axis frame (the standard views).
    pub pca: Option<PcaFrame>,
    /// The Table I tasks of the object (empty for an object outside the catalogue).
    pub catalogue_tasks: Vec<String>,
    /// The vocabulary: segmentation plus the operator's edits.
    pub vocabulary: Option<Vocabulary>,
    /// Undo/redo of vocabulary edits.
    pub history: EditHistory,
    /// The task the operator typed or picked.
    pub task: String,
    /// The reasoner's (or the operator's) L_grasp and L_task.
    pub task_parts: Option<TaskParts>,
    /// Score gains.
    pub gains: Gains,
    /// The grasp archive.
    pub archive: Option<Archive>,
    /// Where the archive was read from or saved to.
    pub archive_path: Option<PathBuf>,
    /// The ranking of the archive for the current task, best first.
    pub ranking: Vec<RankedGrasp>,
    /// Unsaved changes since the project was last saved or opened.
    pub dirty: bool,
    /// The arm's plan to a grasp of the archive, for playback.
    pub plan: Option<Plan>,
    /// Playback time in the plan (s from its start).
    pub plan_time_s: f64,
}

impl Document {
    /// Applies a vocabulary edit (undoable) and keeps the task parts pointing at the same parts.
    pub fn edit(&mut self, edit: VocabEdit) -> Result<(), EditError> {
        let vocabulary = self.vocabulary.as_mut().ok_or(EditError::NoPoints)?;
        self.history.apply(vocabulary, edit.clone())?;
        self.follow_labels(&edit);
        self.dirty = true;
        Ok(())
    }

    /// Undoes the last vocabulary edit.
    pub fn undo(&mut self) -> Option<VocabEdit> {
        let edit = self.history.undo(self.vocabulary.as_mut()?)?;
        if let VocabEdit::Rename { from, to } = &edit {
            self.follow_labels(&VocabEdit::Rename {
                from: to.clone(),
                to: from.clone(),
            });
        }
        self.dirty = true;
        Some(edit)
    }

    /// Redoes the last undone edit.
    pub fn redo(&mut self) -> Option<VocabEdit> {
        let edit = self.history.redo(self.vocabulary.as_mut()?)?;
        self.follow_labels(&edit);
        self.dirty = true;
        Some(edit)
    }

    /// After a rename or merge, L_grasp / L_task follow the part to its new name.
    fn follow_labels(&mut self, edit: &VocabEdit) {
        let (old, new) = match edit {
            VocabEdit::Rename { from, to } => (from, to),
            VocabEdit::Merge { keep, absorb } => (absorb, keep),
            _ => return,
        };
        if let Some(parts) = &mut self.task_parts {
            for label in [&mut parts.grasp_label, &mut parts.task_label] {
                if label == old {
                    label.clone_from(new);
                }
            }
        }
    }

    /// The label of point `i`.
    pub fn label_of_point(&self, i: usize) -> Option<&str> {
        let v = self.vocabulary.as_ref()?;
        let l = *v.point_label.get(i)?;
        v.labels.get(l as usize).map(String::as_str)
    }

    /// The object's name, or "" before one is opened.
    pub fn object_name(&self) -> &str {
        self.source.as_ref().map(ObjectSource::name).unwrap_or("")
    }
}
