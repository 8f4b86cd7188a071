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

/// Checks a task's text (not empty, at most 200 characters, no control characters), so that a
/// run can refuse a bad task before its first stage.
pub fn check_task(task: &str) -> Result<(), ReasonError> {
    check_text("task", task)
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

/// Which reasoner to build, as chosen on the command line or in the GUI.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ReasonerSpec {
    /// [`offline::OfflineReasoner`].
    Offline,
    /// [`openai::OpenAiReasoner`] over [`crate::llm::LlmClient`], with the same configuration as
    /// the openai labeler ([`crate::llm::LlmConfig::from_env`]).
    OpenAi {
        /// Server, model, key variable, cache, timeout and deadline.
        config: crate::llm::LlmConfig,
    },
}

impl ReasonerSpec {
    /// Parses `offline` or `openai` (also `openai:<model>`, which overrides the configured
    /// model) over the LLM configuration `llm` (usually [`crate::llm::LlmConfig::from_env`]:
    /// `TAGRASP_LLM_BASE_URL`, `TAGRASP_LLM_MODEL`, `TAGRASP_CACHE_DIR`, ...).
    pub fn parse(text: &str, llm: &crate::llm::LlmConfig) -> Result<Self, ReasonError> {
        let (kind, model) = match text.split_once(':') {
            Some((k, m)) => (k, Some(m.trim())),
            None => (text, None),
        };
        match kind.trim().to_lowercase().as_str() {
            "offline" if model.is_none() => Ok(Self::Offline),
            "openai" => {
                let mut config = llm.clone();
                if let Some(model) = model {
                    if model.is_empty() {
                        return Err(ReasonError::BadInput(
                            "\"openai:\" names no model".to_owned(),
                        ));
                    }
                    config.model = model.to_owned();
                }
                Ok(Self::OpenAi { config })
            }
            _ => Err(ReasonError::BadInput(format!(
                "unknown reasoner {:?}: use \"offline\" or \"openai\" (\"openai:<model>\")",
                text.chars().take(40).collect::<String>()
            ))),
        }
    }

    /// Builds the reasoner; the openai one needs its API key in the environment (any non-empty
    /// value for a local server without keys).
    pub fn build(&self) -> Result<Box<dyn Reasoner>, ReasonError> {
        match self {
            Self::Offline => Ok(Box::new(offline::OfflineReasoner)),
            Self::OpenAi { config } => {
                let client = crate::llm::LlmClient::from_env(config.clone())
                    .map_err(|e| ReasonError::Backend(e.to_string()))?;
                Ok(Box::new(openai::OpenAiReasoner::new(client)))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Alternating(std::sync::atomic::AtomicUsize);

    impl Reasoner for Alternating {
        fn name(&self) -> String {
            "alternating".into()
        }
        fn reason(&self, _: &str, task: &str, labels: &[String]) -> Result<TaskParts, ReasonError> {
            let n = self.0.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            let g = &labels[usize::from(n % 3 == 2)];
            Ok(TaskParts {
                task: task.into(),
                grasp_label: g.clone(),
                task_label: labels[1].clone(),
                rationale: String::new(),
                reasoner: self.name(),
            })
        }
    }

    #[test]
    fn runs_report_the_spread() {
        let labels = vec!["handle".to_owned(), "head".to_owned()];
        let r = Alternating(0.into());
        let s = reason_runs(&r, "hammer", "hammer", &labels, &[], 6).unwrap();
        assert_eq!(s.answers.len(), 6);
        assert_eq!(s.majority.grasp_label, "handle");
        assert!((s.agreement - 4.0 / 6.0).abs() < 1e-12);
        assert_eq!(s.counts.len(), 2);
    }

    #[test]
    fn specs() {
        let llm = crate::llm::LlmConfig {
            base_url: "http://127.0.0.1:9/v1".into(),
            model: "local-model".into(),
            ..crate::llm::LlmConfig::default()
        };
        assert_eq!(
            ReasonerSpec::parse("offline", &llm).unwrap(),
            ReasonerSpec::Offline
        );
        match ReasonerSpec::parse("openai:gpt-4o-mini", &llm).unwrap() {
            ReasonerSpec::OpenAi { config } => {
                assert_eq!(config.model, "gpt-4o-mini");
                assert_eq!(config.base_url, llm.base_url, "the configured server");
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(
            ReasonerSpec::parse("openai", &llm).unwrap(),
            ReasonerSpec::OpenAi {
                config: llm.clone()
            },
            "the configured model, server and cache"
        );
        assert!(ReasonerSpec::parse("openai:", &llm).is_err());
        assert!(ReasonerSpec::parse("oracle", &llm).is_err());
        assert_eq!(ReasonerSpec::Offline.build().unwrap().name(), "offline");
    }
}
