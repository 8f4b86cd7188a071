//! Labelers: candidate part labels for an object, and one label per segment (the paper's VLM step).
//!
//! Backends: [`offline::OfflineLabeler`] (default, deterministic, a documented heuristic over a
//! lexicon) and [`openai::OpenAiLabeler`] (any OpenAI-compatible chat-completions server with image
//! input). Object names and labels are data: they are checked with [`check_text`] and quoted in
//! prompts, never followed as instructions.

pub mod lexicon;
pub mod offline;
pub mod openai;

use crate::segment::{SegmentMasks, Segmentation};
use crate::{Object, PcaFrame, ViewImage};

/// Longest object name or label accepted (characters).
pub const MAX_TEXT_CHARS: usize = 64;

/// Why labelling failed.
#[derive(Debug, thiserror::Error)]
pub enum LabelError {
    /// An object name or label is not acceptable text.
    #[error("{what} {text:?} is not acceptable: {reason}")]
    BadText {
        /// What the text is (e.g. "object name").
        what: &'static str,
        /// The text (truncated).
        text: String,
        /// Why.
        reason: String,
    },
    /// There is nothing to label.
    #[error("no segments to label")]
    NoSegments,
    /// The language-model backend failed.
    #[error(transparent)]
    Llm(#[from] crate::llm::LlmError),
    /// An image could not be encoded.
    #[error("cannot encode the image sent to the labeler: {0}")]
    Image(String),
}

/// Checks that `text` is a plausible name or label: non-empty, at most [`MAX_TEXT_CHARS`], no
/// control characters, and made of letters, digits, spaces and `-_'.()`.
pub fn check_text(what: &'static str, text: &str) -> Result<(), LabelError> {
    let bad = |reason: &str| LabelError::BadText {
        what,
        text: text.chars().take(MAX_TEXT_CHARS).collect(),
        reason: reason.to_owned(),
    };
    let trimmed = text.trim();
    if trimmed.is_empty() {
        return Err(bad("it is empty"));
    }
    if text.chars().count() > MAX_TEXT_CHARS {
        return Err(bad(&format!(
            "it is longer than {MAX_TEXT_CHARS} characters"
        )));
    }
    if text.chars().any(char::is_control) {
        return Err(bad("it contains control characters"));
    }
    if !text
        .chars()
        .all(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_' | '\'' | '.' | '(' | ')'))
    {
        return Err(bad("only letters, digits, spaces and -_'.() are allowed"));
    }
    Ok(())
}

/// Normalises a label: trimmed, lower case, inner whitespace collapsed to single spaces.
pub fn normalize_label(text: &str) -> String {
    text.split_whitespace()
        .map(str::to_lowercase)
        .collect::<Vec<_>>()
        .join(" ")
}

/// Everything a labeler may look at to label the segments.
#[derive(Clone, Copy, Debug)]
pub struct LabelInput<'a> {
    /// The object's name as the user gave it.
    pub object_name: &'a str,
    /// The candidate labels to choose from.
    pub candidates: &'a [String],
    /// The object.
    pub object: &'a Object,
    /// Its PCA frame.
    pub frame: &'a PcaFrame,
    /// Its views.
    pub views: &'a [ViewImage],
    /// The segments.
    pub segmentation: &'a Segmentation,
    /// The segments drawn on each view (see [`crate::segment::segment_masks`]).
    pub masks: &'a [SegmentMasks],
}

/// Names the parts of an object.
pub trait Labeler {
    /// A short name for logs and file metadata, e.g. `"offline"`.
    fn name(&self) -> &'static str;

    /// Candidate part labels (graspable or task-relevant subparts) for the object named
    /// `object_name`, shown in `image`: distinct, normalised, non-empty.
    fn candidate_labels(
        &self,
        object_name: &str,
        image: &ViewImage,
    ) -> Result<Vec<String>, LabelError>;

    /// One label from `input.candidates` for each segment of `input.segmentation`, in order.
    fn label_segments(&self, input: &LabelInput<'_>) -> Result<Vec<String>, LabelError>;
}
