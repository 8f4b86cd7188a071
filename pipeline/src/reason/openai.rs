//! The `openai` reasoner: the paper's prompt to an OpenAI-compatible chat model.
//!
//! The prompt P (after Section III-C of the paper) gives the object name, the task and the labels
//! of the vocabulary, and asks for two labels: L_grasp, "the label of the subpart best suited for
//! grasping", and L_task, "the label of the subpart responsible for performing the task", as JSON
//! `{"grasp_label": .., "task_label": .., "rationale": ..}`. The object name, task and labels are
//! data: they are checked (no control characters) and quoted as JSON strings in the prompt.
//!
//! The answer is validated against the labels (exact match after trimming, case-insensitive);
//! an answer that is not JSON, misses a key or names a label that does not exist is sent back to
//! the model with the error, up to `max_attempts` times, then the reasoner fails with
//! [`ReasonError::InvalidAnswer`]. Transport faults (timeouts, 429, 5xx) are retried by the
//! [`ChatClient`] with backoff.

use super::{ReasonError, Reasoner, check_inputs};
use crate::TaskParts;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::time::Duration;

/// One chat message.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChatMessage {
    /// `"system"`, `"user"` or `"assistant"`.
    pub role: String,
    /// The text.
    pub content: String,
}

impl ChatMessage {
    /// A message with the given role and text.
    pub fn new(role: &str, content: impl Into<String>) -> Self {
        Self {
            role: role.to_owned(),
            content: content.into(),
        }
    }
}

/// A chat-completions backend that answers in JSON mode with the assistant's text.
pub trait ChatClient: Send + Sync {
    /// The model name, for the reasoner's name and cache keys.
    fn model(&self) -> String;
    /// Sends `messages` and returns the assistant's reply text (which should be a JSON object).
    /// Transport faults are retried inside; the error says what failed last.
    fn complete(&self, messages: &[ChatMessage]) -> Result<String, String>;
}

/// The system prompt.
pub const SYSTEM_PROMPT: &str = "You help a robot grasp objects for a task. You are given an \
object, a task and the labels of the object's subparts. Answer with a JSON object only.";

/// The paper's prompt P for a task and the labels of the vocabulary.
pub fn prompt(object_name: &str, task: &str, labels: &[String]) -> String {
    let quote = |s: &str| serde_json::Value::String(s.to_owned()).to_string();
    let labels_json = serde_json::Value::from(labels.to_vec()).to_string();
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

/// Parses and validates a reply; returns (grasp_label, task_label, rationale) with the labels
/// spelt as in `labels`.
pub fn parse_answer(reply: &str, labels: &[String]) -> Result<(String, String, String), String> {
    let text = reply.trim();
    // Some servers wrap JSON in a Markdown fence even in JSON mode.
    let text = text
        .strip_prefix("```json")
        .or_else(|| text.strip_prefix("```"))
        .and_then(|t| t.strip_suffix("```"))
        .unwrap_or(text)
        .trim();
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|e| format!("the reply is not JSON ({e})"))?;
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
                    serde_json::Value::from(labels.to_vec())
                )
            })
    };
    let grasp = find("grasp_label")?;
    let task = find("task_label")?;
    let rationale = field("rationale").unwrap_or_default();
    Ok((grasp, task, rationale))
}

/// The reasoner over a [`ChatClient`].
pub struct OpenAiReasoner {
    client: Box<dyn ChatClient>,
    /// Answers tried before giving up (at least 1).
    pub max_attempts: usize,
}

impl OpenAiReasoner {
    /// A reasoner over `client` with 3 attempts.
    pub fn new(client: Box<dyn ChatClient>) -> Self {
        Self {
            client,
            max_attempts: 3,
        }
    }
}

impl Reasoner for OpenAiReasoner {
    fn name(&self) -> String {
        format!("openai:{}", self.client.model())
    }

    fn reason(
        &self,
        object_name: &str,
        task: &str,
        labels: &[String],
    ) -> Result<TaskParts, ReasonError> {
        check_inputs(object_name, task, labels)?;
        let mut messages = vec![
            ChatMessage::new("system", SYSTEM_PROMPT),
            ChatMessage::new("user", prompt(object_name, task, labels)),
        ];
        let attempts = self.max_attempts.max(1);
        let mut last_error = String::new();
        for attempt in 1..=attempts {
            let reply = self
                .client
                .complete(&messages)
                .map_err(ReasonError::Backend)?;
            match parse_answer(&reply, labels) {
                Ok((grasp_label, task_label, rationale)) => {
                    return Ok(TaskParts {
                        task: task.to_owned(),
                        grasp_label,
                        task_label,
                        rationale,
                        reasoner: self.name(),
                    });
                }
                Err(e) => {
                    tracing::warn!("reasoner answer {attempt}/{attempts} rejected: {e}");
                    messages.push(ChatMessage::new("assistant", reply));
                    messages.push(ChatMessage::new(
                        "user",
                        format!(
                            "That answer is invalid: {e}. Answer again with JSON whose grasp_label \
                             and task_label are exactly labels from the list."
                        ),
                    ));
                    last_error = e;
                }
            }
        }
        Err(ReasonError::InvalidAnswer {
            attempts,
            last_error,
        })
    }
}

/// A minimal OpenAI-compatible chat-completions client over HTTP (JSON mode, timeouts,
/// retries with exponential backoff on timeouts, 429 and 5xx, and an optional disk cache keyed by
/// model and messages so that runs can be replayed). The API key comes from the environment only
/// and is never logged or written.
pub struct HttpChatClient {
    /// Base URL up to and including `/v1`, e.g. `https://api.openai.com/v1`.
    pub base_url: String,
    /// Model name, e.g. `gpt-4o`.
    pub model: String,
    /// Bearer token (from the environment).
    api_key: Option<String>,
    /// Per-request timeout.
    pub timeout: Duration,
    /// Retries after the first try for transient faults.
    pub max_retries: u32,
    /// First backoff delay; doubles per retry.
    pub backoff: Duration,
    /// Where replies are cached (`<sha256>.json`), if anywhere.
    pub cache_dir: Option<PathBuf>,
    /// Sampling temperature.
    pub temperature: f32,
}

impl HttpChatClient {
    /// A client for `base_url` and `model`, with the API key read from the environment variable
    /// `api_key_env` (absent is allowed: local servers need none).
    pub fn new(base_url: &str, model: &str, api_key_env: &str) -> Self {
        Self {
            base_url: base_url.trim_end_matches('/').to_owned(),
            model: model.to_owned(),
            api_key: std::env::var(api_key_env).ok().filter(|k| !k.is_empty()),
            timeout: Duration::from_secs(60),
            max_retries: 4,
            backoff: Duration::from_millis(500),
            cache_dir: None,
            temperature: 0.0,
        }
    }

    fn cache_key(&self, body: &serde_json::Value) -> String {
        use sha2::Digest as _;
        let digest = sha2::Sha256::digest(body.to_string().as_bytes());
        digest.iter().map(|b| format!("{b:02x}")).collect()
    }

    fn send_once(&self, body: &serde_json::Value) -> Result<String, (bool, String)> {
        // The workspace builds rustls with the ring provider only (no aws-lc); install it once.
        #[allow(deprecated)]
        let _ = rustls::crypto::ring::default_provider().install_default();
        let agent: ureq::Agent = ureq::Agent::config_builder()
            .timeout_global(Some(self.timeout))
            .http_status_as_error(false)
            .build()
            .into();
        let url = format!("{}/chat/completions", self.base_url);
        let mut request = agent.post(&url).header("Content-Type", "application/json");
        if let Some(key) = &self.api_key {
            request = request.header("Authorization", &format!("Bearer {key}"));
        }
        let mut response = request
            .send_json(body)
            .map_err(|e| (true, format!("request to {url} failed: {e}")))?;
        let status = response.status().as_u16();
        let text = response
            .body_mut()
            .read_to_string()
            .map_err(|e| (true, format!("reading the reply from {url} failed: {e}")))?;
        if status == 429 || status >= 500 {
            return Err((true, format!("{url} answered HTTP {status}")));
        }
        if status != 200 {
            let snippet: String = text.chars().take(200).collect();
            return Err((false, format!("{url} answered HTTP {status}: {snippet}")));
        }
        let value: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| (true, format!("{url} sent a reply that is not JSON ({e})")))?;
        value
            .pointer("/choices/0/message/content")
            .and_then(|c| c.as_str())
            .map(str::to_owned)
            .ok_or_else(|| (true, format!("{url} sent no choices[0].message.content")))
    }
}

impl ChatClient for HttpChatClient {
    fn model(&self) -> String {
        self.model.clone()
    }

    fn complete(&self, messages: &[ChatMessage]) -> Result<String, String> {
        let body = serde_json::json!({
            "model": self.model,
            "messages": messages,
            "temperature": self.temperature,
            "response_format": {"type": "json_object"},
        });
        let cache_file = self
            .cache_dir
            .as_ref()
            .map(|d| d.join(format!("{}.json", self.cache_key(&body))));
        if let Some(path) = &cache_file
            && let Ok(text) = std::fs::read_to_string(path)
        {
            tracing::debug!("reasoner reply from cache {}", path.display());
            return Ok(text);
        }
        let mut delay = self.backoff;
        let mut last = String::new();
        for attempt in 0..=self.max_retries {
            match self.send_once(&body) {
                Ok(reply) => {
                    if let Some(path) = &cache_file
                        && let Err(e) = crate::write_atomic(path, reply.as_bytes())
                    {
                        tracing::warn!("could not cache the reply in {}: {e}", path.display());
                    }
                    return Ok(reply);
                }
                Err((retry, e)) => {
                    last = e;
                    if !retry || attempt == self.max_retries {
                        break;
                    }
                    tracing::warn!("{last}; retrying in {delay:?}");
                    std::thread::sleep(delay);
                    delay *= 2;
                }
            }
        }
        Err(last)
    }
}
