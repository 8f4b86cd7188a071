//! The vocabulary V(O): the object's points partitioned into labelled subparts.

use serde::{Deserialize, Serialize};

/// Labelled subparts of an object. Invariant: a partition — `point_label.len()` equals the number
/// of points, every entry indexes `labels`, and every label has at least one point.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Vocabulary {
    /// Distinct part labels, e.g. `["handle", "body"]`.
    pub labels: Vec<String>,
    /// For each point of the object, the index of its label.
    pub point_label: Vec<u32>,
}

/// Why a vocabulary is not a partition.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum VocabularyError {
    /// The label list does not match the number of points.
    #[error("vocabulary has {labels} point labels for {points} points")]
    WrongLength {
        /// Entries in `point_label`.
        labels: usize,
        /// Points in the object.
        points: usize,
    },
    /// A point refers to a label that does not exist.
    #[error("point {point} has label index {index}, but there are only {count} labels")]
    BadIndex {
        /// The point.
        point: usize,
        /// Its label index.
        index: u32,
        /// Number of labels.
        count: usize,
    },
    /// A label without points.
    #[error("label {0:?} has no points")]
    EmptyLabel(String),
    /// The same label twice.
    #[error("label {0:?} appears twice")]
    DuplicateLabel(String),
}

impl Vocabulary {
    /// Checks the partition invariant for an object of `num_points` points.
    pub fn validate(&self, num_points: usize) -> Result<(), VocabularyError> {
        if self.point_label.len() != num_points {
            return Err(VocabularyError::WrongLength {
                labels: self.point_label.len(),
                points: num_points,
            });
        }
        let mut seen = std::collections::BTreeSet::new();
        for l in &self.labels {
            if !seen.insert(l.as_str()) {
                return Err(VocabularyError::DuplicateLabel(l.clone()));
            }
        }
        let counts = self.points_per_label_checked()?;
        if let Some(i) = counts.iter().position(|&c| c == 0) {
            return Err(VocabularyError::EmptyLabel(self.labels[i].clone()));
        }
        Ok(())
    }

    fn points_per_label_checked(&self) -> Result<Vec<usize>, VocabularyError> {
        let mut counts = vec![0usize; self.labels.len()];
        for (point, &index) in self.point_label.iter().enumerate() {
            match counts.get_mut(index as usize) {
                Some(c) => *c += 1,
                None => {
                    return Err(VocabularyError::BadIndex {
                        point,
                        index,
                        count: self.labels.len(),
                    });
                }
            }
        }
        Ok(counts)
    }

    /// Number of points of each label (0 for an out-of-range index is ignored).
    pub fn points_per_label(&self) -> Vec<usize> {
        let mut counts = vec![0usize; self.labels.len()];
        for &i in &self.point_label {
            if let Some(c) = counts.get_mut(i as usize) {
                *c += 1;
            }
        }
        counts
    }

    /// Index of `label`, if present.
    pub fn index_of(&self, label: &str) -> Option<u32> {
        self.labels.iter().position(|l| l == label).map(|i| i as u32)
    }

    /// Indices of the points labelled `label` (empty if the label does not exist).
    pub fn points_of(&self, label: &str) -> Vec<usize> {
        match self.index_of(label) {
            Some(li) => (0..self.point_label.len())
                .filter(|&i| self.point_label[i] == li)
                .collect(),
            None => Vec::new(),
        }
    }
}
