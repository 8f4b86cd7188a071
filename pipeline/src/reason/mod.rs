//! Reasoners: which part to grasp (L_grasp) and which part performs the task (L_task).
//!
//! A [`Reasoner`] gets the object's name, the task and the vocabulary's labels, and answers with
//! [`TaskParts`] whose labels are always labels of the vocabulary. Backends:
//! - [`offline::OfflineReasoner`] (the default): deterministic rules over part roles, no network;
//! - [`openai::OpenAiReasoner`]: an OpenAI-compatible chat model with the paper's prompt, its
//!   answer validated against the labels and retried with the error.

pub mod lexicon;
pub mod offline;
pub mod openai;

use crate::TaskParts;
use std::collections::BTreeMap;

/// Why a reasoner could not answer.
#[derive(Debug, thiserror::Error)]
pub enum ReasonError {
    /// The vocabulary has no labels to choose from.
    #[error("the vocabulary has no labels to choose from")]
    NoLabels,
    /// A label, the object name or the task is not usable text (empty, too long, control
    /// characters) or a label appears twice.
    #[error("bad reasoner input: {0}")]
    BadInput(String),
    /// The model kept answering with something that is not a valid pair of labels.
    #[error("the reasoner's answer was invalid after {attempts} attempts: {last_error}")]
    InvalidAnswer {
        /// Attempts made.
        attempts: usize,
        /// What was wrong with the last answer.
        last_error: String,
    },
    /// The chat backend failed (network, HTTP status, malformed response).
    #[error("chat backend: {0}")]
    Backend(String),
}

/// Names L_grasp and L_task for an object, a task and the labels of its vocabulary.
pub trait Reasoner: Send + Sync {
    /// A short name for files and logs, e.g. `"offline"` or `"openai:gpt-4o"`.
    fn name(&self) -> String;

    /// The paper's question: the label of the subpart best suited for grasping and the label of
    /// the subpart that performs `task`. Both labels of the answer are elements of `labels`.
    fn reason(
        &self,
        object_name: &str,
        task: &str,
        labels: &[String],
    ) -> Result<TaskParts, ReasonError>;

    /// As [`Reasoner::reason`], with the number of points of each label (same order), which a
    /// reasoner may use to break ties between parts of the same kind. The default ignores them.
    fn reason_with_sizes(
        &self,
        object_name: &str,
        task: &str,
        labels: &[String],
        points_per_label: &[usize],
    ) -> Result<TaskParts, ReasonError> {
        let _ = points_per_label;
        self.reason(object_name, task, labels)
    }
}

/// Checks the reasoner's inputs: at least one label, no duplicate, all usable text.
pub fn check_inputs(object_name: &str, task: &str, labels: &[String]) -> Result<(), ReasonError> {
    if labels.is_empty() {
        return Err(ReasonError::NoLabels);
    }
    check_text("object name", object_name)?;
    check_text("task", task)?;
    let mut seen = std::collections::BTreeSet::new();
    for label in labels {
        check_text("label", label)?;
        if !seen.insert(label.as_str()) {
            return Err(ReasonError::BadInput(format!(
                "label {label:?} appears twice"
            )));
        }
    }
    Ok(())
}

fn check_text(what: &str, text: &str) -> Result<(), ReasonError> {
    if text.trim().is_empty() {
        return Err(ReasonError::BadInput(format!("the {what} is empty")));
    }
    if text.chars().count() > 200 {
        return Err(ReasonError::BadInput(format!(
            "the {what} {:?}... is longer than 200 characters",
            text.chars().take(40).collect::<String>()
        )));
    }
    if text.chars().any(char::is_control) {
        return Err(ReasonError::BadInput(format!(
            "the {what} {text:?} contains control characters"
        )));
    }
    Ok(())
}

/// The answers of several runs of a (possibly non-deterministic) reasoner, as the paper's 10 runs.
#[derive(Clone, Debug, PartialEq)]
pub struct RunsSummary {
    /// Every answer, in run order.
    pub answers: Vec<TaskParts>,
    /// The most frequent (grasp_label, task_label) pair; ties go to the pair seen first.
    pub majority: TaskParts,
    /// Share of runs that gave the majority pair, in (0, 1].
    pub agreement: f64,
    /// How often each (grasp_label, task_label) pair was answered, sorted by pair.
    pub counts: BTreeMap<(String, String), usize>,
}

/// Asks `reasoner` `runs` times (at least once) and summarises the spread of the answers.
pub fn reason_runs(
    reasoner: &dyn Reasoner,
    object_name: &str,
    task: &str,
    labels: &[String],
    points_per_label: &[usize],
    runs: usize,
) -> Result<RunsSummary, ReasonError> {
    let mut answers = Vec::new();
    for _ in 0..runs.max(1) {
        answers.push(reasoner.reason_with_sizes(object_name, task, labels, points_per_label)?);
    }
    let mut counts: BTreeMap<(String, String), usize> = BTreeMap::new();
    for a in &answers {
        *counts
            .entry((a.grasp_label.clone(), a.task_label.clone()))
            .or_default() += 1;
    }
    let best_count = counts.values().copied().max().unwrap_or(0);
    let majority = answers
        .iter()
        .find(|a| counts[&(a.grasp_label.clone(), a.task_label.clone())] == best_count)
        .cloned()
        .ok_or(ReasonError::NoLabels)?;
    Ok(RunsSummary {
        agreement: best_count as f64 / answers.len() as f64,
        answers,
        majority,
        counts,
    })
}
