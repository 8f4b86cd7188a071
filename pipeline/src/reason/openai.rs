//! The `openai` reasoner: the paper's prompt to an OpenAI-compatible chat model.
//!
//! The prompt P (after Section III-C of the paper) gives the object name, the task and the labels
//! of the vocabulary, and asks for two labels: L_grasp, "the label of the subpart best suited for
//! grasping", and L_task, "the label of the subpart responsible for performing the task", as JSON
//! `{"grasp_label": .., "task_label": .., "rationale": ..}`. The object name, task and labels are
//! data: they are checked (no control characters) and quoted as JSON strings in the prompt.
//!
//! The requests go through the shared [`crate::llm::LlmClient`] (JSON mode, timeouts, retries
//! with backoff on timeouts, 429, 5xx and malformed replies, the disk cache). The answer is
//! validated against the labels (exact match after trimming, case-insensitive); an answer that is
//! not JSON, misses a key or names a label that does not exist is sent back to the model with the
//! error, up to [`crate::llm::LlmConfig::max_answer_attempts`] times, then the reasoner fails
//! with [`ReasonError::InvalidAnswer`].

use super::{ReasonError, Reasoner, check_inputs};
use crate::TaskParts;
use crate::llm::{ChatMessage, JsonSchema, LlmClient, LlmError, parse_json_answer};
use serde_json::Value;

/// The system prompt.
pub const SYSTEM_PROMPT: &str = "You help a robot grasp objects for a task. You are given an \
object, a task and the labels of the object's subparts. Answer with a JSON object only.";

/// The paper's prompt P for a task and the labels of the vocabulary.
pub fn prompt(object_name: &str, task: &str, labels: &[String]) -> String {
    let quote = |s: &str| Value::String(s.to_owned()).to_string();
    let labels_json = Value::from(labels.to_vec()).to_string();
    format!(
        "Object: {}\nTask: {}\nSubpart labels: {}\n\n\
         Return the following two labels, each exactly one of the subpart labels above:\n\
         - \"grasp_label\": the label of the subpart best suited for grasping the object in order \
         to do the task;\n\
         - \"task_label\": the label of the subpart responsible for performing the task.\n\
         Also give a one-sentence \"rationale\".\n\
         Answer as JSON: {{\"grasp_label\": \"...\", \"task_label\": \"...\", \"rationale\": \"...\"}}",
        quote(object_name),
        quote(task),
        labels_json
    )
}

/// The structured-output schema of the answer: both labels an `enum` of the vocabulary's labels.
pub fn answer_schema(labels: &[String]) -> JsonSchema {
    let label = serde_json::json!({"type": "string", "enum": labels});
    JsonSchema {
        name: "task_parts".to_owned(),
        schema: serde_json::json!({
            "type": "object",
            "properties": {
                "grasp_label": label,
                "task_label": label,
                "rationale": {"type": "string"},
            },
            "required": ["grasp_label", "task_label", "rationale"],
            "additionalProperties": false,
        }),
    }
}

/// A model's answer, its labels spelt as in the vocabulary.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ModelAnswer {
    /// L_grasp.
    pub grasp_label: String,
    /// L_task.
    pub task_label: String,
    /// The model's one-sentence reason (empty when it gave none).
    pub rationale: String,
}

/// Parses and validates a reply text, the labels spelt as in `labels`.
pub fn parse_answer(reply: &str, labels: &[String]) -> Result<ModelAnswer, String> {
    validate_answer(&parse_json_answer(reply)?, labels)
}

/// Validates a JSON answer against the labels, the labels spelt as in `labels`.
pub fn validate_answer(value: &Value, labels: &[String]) -> Result<ModelAnswer, String> {
    let field = |key: &str| -> Result<String, String> {
        value
            .get(key)
            .and_then(|v| v.as_str())
            .map(str::to_owned)
            .ok_or_else(|| format!("the reply has no string field {key:?}"))
    };
    let find = |key: &str| -> Result<String, String> {
        let answer = field(key)?;
        labels
            .iter()
            .find(|l| l.trim().eq_ignore_ascii_case(answer.trim()))
            .cloned()
            .ok_or_else(|| {
                format!(
                    "{key} {answer:?} is not one of the labels {}",
                    Value::from(labels.to_vec())
                )
            })
    };
    let grasp = find("grasp_label")?;
    let task = find("task_label")?;
    let rationale = field("rationale").unwrap_or_default();
    Ok(ModelAnswer {
        grasp_label: grasp,
        task_label: task,
        rationale,
    })
}

/// The reasoner over the shared [`LlmClient`].
#[derive(Debug)]
pub struct OpenAiReasoner {
    client: LlmClient,
}

impl OpenAiReasoner {
    /// A reasoner over `client` (its configuration sets the answer attempts).
    pub fn new(client: LlmClient) -> Self {
        Self { client }
    }
}

impl Reasoner for OpenAiReasoner {
    fn name(&self) -> String {
        format!("openai:{}", self.client.config().model)
    }

    fn reason(
        &self,
        object_name: &str,
        task: &str,
        labels: &[String],
    ) -> Result<TaskParts, ReasonError> {
        check_inputs(object_name, task, labels)?;
        let messages = [
            ChatMessage::system(SYSTEM_PROMPT),
            ChatMessage::user(prompt(object_name, task, labels)),
        ];
        let ModelAnswer {
            grasp_label,
            task_label,
            rationale,
        } = self
            .client
            .chat_structured(&messages, Some(&answer_schema(labels)), &|v| {
                validate_answer(v, labels)
            })
            .map_err(|e| match e {
                LlmError::InvalidAnswer {
                    attempts,
                    last_error,
                } => ReasonError::InvalidAnswer {
                    attempts: attempts as usize,
                    last_error,
                },
                other => ReasonError::Backend(other.to_string()),
            })?;
        Ok(TaskParts {
            task: task.to_owned(),
            grasp_label,
            task_label,
            rationale,
            reasoner: self.name(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn answers_are_parsed_into_the_vocabularys_spelling_or_refused() {
        let labels = vec!["Handle".to_owned(), "body".to_owned()];
        let answer = parse_answer(
            "```json\n{\"grasp_label\": \" handle\", \"task_label\": \"BODY\", \"rationale\": \"r\"}\n```",
            &labels,
        )
        .unwrap();
        assert_eq!(
            answer,
            ModelAnswer {
                grasp_label: "Handle".into(),
                task_label: "body".into(),
                rationale: "r".into(),
            }
        );
        let no_rationale =
            parse_answer(r#"{"grasp_label": "body", "task_label": "body"}"#, &labels).unwrap();
        assert_eq!(no_rationale.rationale, "");
        let unknown =
            parse_answer(r#"{"grasp_label": "spout", "task_label": "body"}"#, &labels).unwrap_err();
        assert!(
            unknown.contains("\"spout\" is not one of the labels"),
            "{unknown}"
        );
        let missing = parse_answer(r#"{"grasp_label": "body"}"#, &labels).unwrap_err();
        assert!(missing.contains("task_label"), "{missing}");
        assert!(parse_answer("the handle", &labels).is_err());
        let schema = answer_schema(&labels).schema;
        assert_eq!(
            schema["properties"]["task_label"]["enum"],
            serde_json::json!(["Handle", "body"])
        );
    }
}
