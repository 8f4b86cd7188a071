//! The operator's edits of the vocabulary, and their undo/redo history.
//!
//! Every edit keeps the vocabulary a partition ([`Vocabulary::validate`]): a label left without
//! points is removed. Undo restores the exact vocabulary from before the edit.

use serde::{Deserialize, Serialize};
use tagrasp_pipeline::Vocabulary;

/// One edit of the vocabulary.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "op", rename_all = "snake_case")]
pub enum VocabEdit {
    /// Renames a label.
    Rename {
        /// The current name.
        from: String,
        /// The new name (not already used).
        to: String,
    },
    /// Moves every point of `absorb` into `keep` and removes `absorb`.
    Merge {
        /// The label that stays.
        keep: String,
        /// The label that disappears.
        absorb: String,
    },
    /// Makes a new label of the given points (taken from whatever labels they had).
    Split {
        /// The new label's name (not already used).
        label: String,
        /// Indices of the points.
        points: Vec<u32>,
    },
    /// Gives the points an existing label (a brush stroke or a lasso).
    Repaint {
        /// The existing label.
        label: String,
        /// Indices of the points.
        points: Vec<u32>,
    },
}

/// Why an edit cannot be applied.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum EditError {
    /// A label that does not exist.
    #[error("there is no label {0:?}")]
    NoSuchLabel(String),
    /// A new name that is already taken.
    #[error("a label {0:?} exists already")]
    LabelExists(String),
    /// An empty or blank name.
    #[error("a label needs a name")]
    EmptyName,
    /// Merging a label with itself.
    #[error("cannot merge {0:?} with itself")]
    SameLabel(String),
    /// No points selected.
    #[error("no points selected")]
    NoPoints,
    /// A point index beyond the object.
    #[error("point {point} does not exist (the object has {count} points)")]
    NoSuchPoint {
        /// The index.
        point: u32,
        /// Number of points.
        count: usize,
    },
}

impl VocabEdit {
    /// A short description for the history list.
    pub fn describe(&self) -> String {
        match self {
            Self::Rename { from, to } => format!("rename {from:?} to {to:?}"),
            Self::Merge { keep, absorb } => format!("merge {absorb:?} into {keep:?}"),
            Self::Split { label, points } => {
                format!("split {} points into {label:?}", points.len())
            }
            Self::Repaint { label, points } => format!("paint {} points {label:?}", points.len()),
        }
    }

    /// Applies the edit, returning the new vocabulary (`vocabulary` is left unchanged on error).
    pub fn apply(&self, vocabulary: &Vocabulary) -> Result<Vocabulary, EditError> {
        let mut out = vocabulary.clone();
        let index = |name: &str| {
            vocabulary
                .index_of(name)
                .ok_or_else(|| EditError::NoSuchLabel(name.to_owned()))
        };
        let check_new = |name: &str| {
            if name.trim().is_empty() {
                Err(EditError::EmptyName)
            } else if vocabulary.index_of(name).is_some() {
                Err(EditError::LabelExists(name.to_owned()))
            } else {
                Ok(())
            }
        };
        let check_points = |points: &[u32]| {
            if points.is_empty() {
                return Err(EditError::NoPoints);
            }
            let count = vocabulary.point_label.len();
            match points.iter().find(|&&p| p as usize >= count) {
                Some(&point) => Err(EditError::NoSuchPoint { point, count }),
                None => Ok(()),
            }
        };
        match self {
            Self::Rename { from, to } => {
                let i = index(from)?;
                if from == to {
                    return Ok(out);
                }
                check_new(to)?;
                out.labels[i as usize] = to.clone();
            }
            Self::Merge { keep, absorb } => {
                if keep == absorb {
                    return Err(EditError::SameLabel(keep.clone()));
                }
                let (k, a) = (index(keep)?, index(absorb)?);
                for l in &mut out.point_label {
                    if *l == a {
                        *l = k;
                    }
                }
            }
            Self::Split { label, points } => {
                check_new(label)?;
                check_points(points)?;
                let new = out.labels.len() as u32;
                out.labels.push(label.clone());
                for &p in points {
                    out.point_label[p as usize] = new;
                }
            }
            Self::Repaint { label, points } => {
                let l = index(label)?;
                check_points(points)?;
                for &p in points {
                    out.point_label[p as usize] = l;
                }
            }
        }
        Ok(drop_empty_labels(out))
    }
}

/// Removes labels without points, keeping the order of the others.
pub fn drop_empty_labels(vocabulary: Vocabulary) -> Vocabulary {
    let counts = vocabulary.points_per_label();
    if counts.iter().all(|&c| c > 0) {
        return vocabulary;
    }
    let mut remap = vec![u32::MAX; counts.len()];
    let mut labels = Vec::new();
    for (i, (label, &count)) in vocabulary.labels.into_iter().zip(&counts).enumerate() {
        if count > 0 {
            remap[i] = labels.len() as u32;
            labels.push(label);
        }
    }
    let point_label = vocabulary
        .point_label
        .iter()
        .map(|&l| remap[l as usize])
        .collect();
    Vocabulary {
        labels,
        point_label,
    }
}

/// The undo/redo history of vocabulary edits.
#[derive(Clone, Debug, Default)]
pub struct EditHistory {
    done: Vec<(VocabEdit, Vocabulary)>,
    undone: Vec<VocabEdit>,
}

impl EditHistory {
    /// Applies `edit` to `vocabulary` in place and records it (clearing the redo list).
    pub fn apply(&mut self, vocabulary: &mut Vocabulary, edit: VocabEdit) -> Result<(), EditError> {
        let next = edit.apply(vocabulary)?;
        let before = std::mem::replace(vocabulary, next);
        self.done.push((edit, before));
        self.undone.clear();
        Ok(())
    }

    /// Undoes the last edit, restoring the exact previous vocabulary; returns the edit undone.
    pub fn undo(&mut self, vocabulary: &mut Vocabulary) -> Option<VocabEdit> {
        let (edit, before) = self.done.pop()?;
        *vocabulary = before;
        self.undone.push(edit.clone());
        Some(edit)
    }

    /// Re-applies the last undone edit.
    pub fn redo(&mut self, vocabulary: &mut Vocabulary) -> Option<VocabEdit> {
        let edit = self.undone.pop()?;
        match edit.apply(vocabulary) {
            Ok(next) => {
                let before = std::mem::replace(vocabulary, next);
                self.done.push((edit.clone(), before));
                Some(edit)
            }
            Err(_) => None,
        }
    }

    /// Whether there is an edit to undo.
    pub fn can_undo(&self) -> bool {
        !self.done.is_empty()
    }

    /// Whether there is an edit to redo.
    pub fn can_redo(&self) -> bool {
        !self.undone.is_empty()
    }

    /// The edits in effect, oldest first.
    pub fn edits(&self) -> Vec<VocabEdit> {
        self.done.iter().map(|(e, _)| e.clone()).collect()
    }

    /// Forgets the history (a new object).
    pub fn clear(&mut self) {
        self.done.clear();
        self.undone.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vocab() -> Vocabulary {
        Vocabulary {
            labels: vec!["handle".into(), "body".into(), "rim".into()],
            point_label: vec![0, 0, 1, 1, 1, 2, 2, 1],
        }
    }

    #[test]
    fn merge_keeps_a_partition_and_undo_restores_exactly() {
        let original = vocab();
        let mut v = original.clone();
        let mut history = EditHistory::default();
        history
            .apply(
                &mut v,
                VocabEdit::Merge {
                    keep: "body".into(),
                    absorb: "handle".into(),
                },
            )
            .unwrap();
        v.validate(8).unwrap();
        assert_eq!(v.labels, vec!["body", "rim"]);
        assert_eq!(v.points_of("body").len(), 6);
        history.undo(&mut v).unwrap();
        assert_eq!(v, original);
        history.redo(&mut v).unwrap();
        assert_eq!(v.labels, vec!["body", "rim"]);
    }

    #[test]
    fn split_and_repaint_remove_emptied_labels() {
        let mut v = vocab();
        let mut history = EditHistory::default();
        history
            .apply(
                &mut v,
                VocabEdit::Split {
                    label: "spout".into(),
                    points: vec![5, 6],
                },
            )
            .unwrap();
        v.validate(8).unwrap();
        assert_eq!(v.labels, vec!["handle", "body", "spout"]);
        history
            .apply(
                &mut v,
                VocabEdit::Repaint {
                    label: "body".into(),
                    points: vec![0, 1],
                },
            )
            .unwrap();
        v.validate(8).unwrap();
        assert_eq!(v.labels, vec!["body", "spout"]);
        assert_eq!(history.edits().len(), 2);
    }

    #[test]
    fn bad_edits_are_refused_and_change_nothing() {
        let mut v = vocab();
        let mut history = EditHistory::default();
        let bad = [
            VocabEdit::Rename {
                from: "lid".into(),
                to: "x".into(),
            },
            VocabEdit::Rename {
                from: "body".into(),
                to: "rim".into(),
            },
            VocabEdit::Rename {
                from: "body".into(),
                to: "  ".into(),
            },
            VocabEdit::Merge {
                keep: "rim".into(),
                absorb: "rim".into(),
            },
            VocabEdit::Split {
                label: "new".into(),
                points: vec![],
            },
            VocabEdit::Repaint {
                label: "rim".into(),
                points: vec![99],
            },
        ];
        for edit in bad {
            assert!(history.apply(&mut v, edit.clone()).is_err(), "{edit:?}");
        }
        assert_eq!(v, vocab());
        assert!(!history.can_undo());
    }

    #[test]
    fn edits_round_trip_through_json() {
        let edit = VocabEdit::Split {
            label: "spout".into(),
            points: vec![3, 4],
        };
        let json = serde_json::to_string(&edit).unwrap();
        assert!(json.contains("\"op\":\"split\""));
        assert_eq!(serde_json::from_str::<VocabEdit>(&json).unwrap(), edit);
    }
}
