//! An OpenAI-compatible chat-completions client for JSON answers: image input, timeouts,
//! retries with exponential backoff on 429/5xx/timeouts (honouring `Retry-After`), answers
//! checked by the caller and retried with the error in the conversation, and a disk cache.
//!
//! Configuration ([`LlmConfig::from_env`], one for the labeler and the reasoner):
//! `TAGRASP_LLM_BASE_URL` (default `https://api.openai.com/v1`), `TAGRASP_LLM_MODEL` (default
//! `gpt-4o`), the key from `OPENAI_API_KEY` (never logged or written), the cache in
//! `TAGRASP_CACHE_DIR` or `~/.cache/tagrasp`, the per-request timeout `TAGRASP_LLM_TIMEOUT_S`
//! (default 30) and the deadline of one answer, all retries included, `TAGRASP_LLM_DEADLINE_S`
//! (default 110). Works with OpenAI, and local Ollama, vLLM or llama.cpp servers.
//!
//! Answers are asked for as structured output (`response_format` of type `json_schema`, the
//! caller's schema, e.g. the vocabulary's labels as an `enum`), which OpenAI, vLLM, llama.cpp's
//! server and Ollama constrain decoding to; a server that refuses the schema (HTTP 400 or 422) is
//! asked again in plain JSON mode, and so is every later request of that client. The answer is
//! validated by the caller either way.

use base64::Engine as _;
use serde_json::{Value, json};
use sha2::{Digest as _, Sha256};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Default server.
pub const DEFAULT_BASE_URL: &str = "https://api.openai.com/v1";
/// Default model (the paper's).
pub const DEFAULT_MODEL: &str = "gpt-4o";
/// The environment variable holding the API key.
pub const API_KEY_VAR: &str = "OPENAI_API_KEY";
/// The environment variable of the server's base URL.
pub const BASE_URL_VAR: &str = "TAGRASP_LLM_BASE_URL";
/// The environment variable of the model name.
pub const MODEL_VAR: &str = "TAGRASP_LLM_MODEL";
/// The environment variable of the answer cache folder.
pub const CACHE_DIR_VAR: &str = "TAGRASP_CACHE_DIR";
/// The environment variable of one request's timeout, in seconds.
pub const TIMEOUT_VAR: &str = "TAGRASP_LLM_TIMEOUT_S";
/// The environment variable of one answer's deadline (every retry included), in seconds.
pub const DEADLINE_VAR: &str = "TAGRASP_LLM_DEADLINE_S";

/// Why a request to the language model failed.
#[derive(Debug, thiserror::Error)]
pub enum LlmError {
    /// No API key in the environment; no request was made.
    #[error("no API key: set {var} (for a local server without keys, any non-empty value)")]
    MissingKey {
        /// The variable.
        var: String,
    },
    /// The configuration is unusable.
    #[error("bad LLM configuration: {0}")]
    Config(String),
    /// The server refused the request (a 4xx other than 429): not retried.
    #[error("{url}: HTTP {status}: {body}")]
    Http {
        /// The endpoint.
        url: String,
        /// The status.
        status: u16,
        /// The start of the response body.
        body: String,
    },
    /// Every attempt failed with a retryable fault (429, 5xx, timeout, connection).
    #[error("{url}: gave up after {attempts} attempts: {last}")]
    RetriesExhausted {
        /// The endpoint.
        url: String,
        /// Attempts made.
        attempts: u32,
        /// The last fault.
        last: String,
    },
    /// The response is not a chat completion.
    #[error("{url}: not a chat-completions response: {reason}")]
    Malformed {
        /// The endpoint.
        url: String,
        /// What is wrong.
        reason: String,
    },
    /// The model kept answering something the caller rejects.
    #[error("the model gave no valid answer in {attempts} attempts; last problem: {last_error}")]
    InvalidAnswer {
        /// Attempts made.
        attempts: u32,
        /// The caller's last objection.
        last_error: String,
    },
    /// The answer's deadline passed before the server gave a usable reply.
    #[error(
        "{url}: no answer within the deadline of {deadline_s:.1} s ({attempts} attempts in {elapsed_s:.1} s; last: {last}); set {DEADLINE_VAR} or {TIMEOUT_VAR} to wait longer"
    )]
    DeadlineExceeded {
        /// The endpoint.
        url: String,
        /// The deadline (s).
        deadline_s: f64,
        /// Time spent (s).
        elapsed_s: f64,
        /// HTTP attempts made.
        attempts: u32,
        /// The last fault.
        last: String,
    },
    /// The cache could not be written.
    #[error("LLM cache {path}: {source}")]
    Cache {
        /// The cache file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
}

/// Where the client sends requests and how patiently.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LlmConfig {
    /// Base URL, e.g. `https://api.openai.com/v1` (the client posts to `<base>/chat/completions`).
    pub base_url: String,
    /// Model name.
    pub model: String,
    /// The environment variable the key is read from.
    pub api_key_var: String,
    /// Timeout of one HTTP request.
    pub timeout: Duration,
    /// Longest time one answer may take, every HTTP attempt, backoff and re-asked answer
    /// included; a server that stays silent is given up after it.
    pub deadline: Duration,
    /// HTTP attempts per answer (retries on 429, 5xx, timeouts and connection errors).
    pub max_http_attempts: u32,
    /// First backoff; doubled on each retry.
    pub initial_backoff: Duration,
    /// Longest wait between attempts (also caps `Retry-After`).
    pub max_backoff: Duration,
    /// Answers asked for before giving up when the caller rejects them.
    pub max_answer_attempts: u32,
    /// The disk cache folder; `None` disables the cache.
    pub cache_dir: Option<PathBuf>,
    /// Ask for `response_format: {"type": "json_object"}` when the caller gives no schema, and
    /// as the fallback for a server that refuses one.
    pub json_mode: bool,
    /// Ask for structured output (`json_schema`) when the caller gives a schema.
    pub structured_output: bool,
}

impl Default for LlmConfig {
    fn default() -> Self {
        Self {
            base_url: DEFAULT_BASE_URL.to_owned(),
            model: DEFAULT_MODEL.to_owned(),
            api_key_var: API_KEY_VAR.to_owned(),
            timeout: Duration::from_secs(30),
            deadline: Duration::from_secs(110),
            max_http_attempts: 5,
            initial_backoff: Duration::from_secs(1),
            max_backoff: Duration::from_secs(60),
            max_answer_attempts: 3,
            cache_dir: None,
            json_mode: true,
            structured_output: true,
        }
    }
}

impl LlmConfig {
    /// The defaults with the server, model, cache folder, timeout and deadline from the
    /// environment (the module documentation lists the variables); the one configuration of the
    /// labeler and the reasoner. A timeout that is not a positive number of seconds is an error.
    pub fn from_env() -> Result<Self, LlmError> {
        Self::from_vars(|k| std::env::var(k).ok())
    }

    /// [`LlmConfig::from_env`] over any source of variables (tests give a map).
    pub fn from_vars(get: impl Fn(&str) -> Option<String>) -> Result<Self, LlmError> {
        let var = |k: &str| get(k).filter(|v| !v.trim().is_empty());
        let cache_dir = var(CACHE_DIR_VAR)
            .map(PathBuf::from)
            .or_else(|| var("HOME").map(|h| PathBuf::from(h).join(".cache").join("tagrasp")));
        let mut config = Self {
            base_url: var(BASE_URL_VAR).unwrap_or_else(|| DEFAULT_BASE_URL.to_owned()),
            model: var(MODEL_VAR).unwrap_or_else(|| DEFAULT_MODEL.to_owned()),
            cache_dir,
            ..Self::default()
        };
        if let Some(v) = var(TIMEOUT_VAR) {
            config.timeout = seconds(TIMEOUT_VAR, &v)?;
        }
        if let Some(v) = var(DEADLINE_VAR) {
            config.deadline = seconds(DEADLINE_VAR, &v)?;
        }
        Ok(config)
    }
}

/// A positive, finite number of seconds given as text, or an error naming `what`.
pub fn seconds(what: &str, text: &str) -> Result<Duration, LlmError> {
    let shown: String = text.chars().take(40).collect();
    text.trim()
        .parse::<f64>()
        .ok()
        .and_then(positive_seconds)
        .ok_or_else(|| {
            LlmError::Config(format!(
                "{what} = {shown:?} is not a positive number of seconds"
            ))
        })
}

/// A positive, finite number of seconds (under about four months), or an error naming `what`.
pub fn seconds_value(what: &str, value: f64) -> Result<Duration, LlmError> {
    positive_seconds(value).ok_or_else(|| {
        LlmError::Config(format!(
            "{what} = {value} is not a positive number of seconds"
        ))
    })
}

fn positive_seconds(value: f64) -> Option<Duration> {
    (value.is_finite() && value > 0.0 && value < 1e7).then(|| Duration::from_secs_f64(value))
}

/// One part of a message.
#[derive(Clone, Debug, PartialEq)]
pub enum ContentPart {
    /// Text.
    Text(String),
    /// A PNG image (sent as a base64 data URL).
    Png(Vec<u8>),
}

/// Who says a message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Instructions.
    System,
    /// The user.
    User,
    /// The model.
    Assistant,
}

/// A chat message.
#[derive(Clone, Debug, PartialEq)]
pub struct ChatMessage {
    /// The speaker.
    pub role: Role,
    /// Its parts.
    pub content: Vec<ContentPart>,
}

impl ChatMessage {
    /// A system message of text.
    pub fn system(text: impl Into<String>) -> Self {
        Self {
            role: Role::System,
            content: vec![ContentPart::Text(text.into())],
        }
    }

    /// A user message of text.
    pub fn user(text: impl Into<String>) -> Self {
        Self {
            role: Role::User,
            content: vec![ContentPart::Text(text.into())],
        }
    }

    /// A user message of text and PNG images.
    pub fn user_with_images(text: impl Into<String>, pngs: Vec<Vec<u8>>) -> Self {
        let mut content = vec![ContentPart::Text(text.into())];
        content.extend(pngs.into_iter().map(ContentPart::Png));
        Self {
            role: Role::User,
            content,
        }
    }

    /// An assistant message of text.
    pub fn assistant(text: impl Into<String>) -> Self {
        Self {
            role: Role::Assistant,
            content: vec![ContentPart::Text(text.into())],
        }
    }

    fn to_json(&self) -> Value {
        let role = match self.role {
            Role::System => "system",
            Role::User => "user",
            Role::Assistant => "assistant",
        };
        let only_text = self.content.len() == 1 && matches!(self.content[0], ContentPart::Text(_));
        if only_text && let ContentPart::Text(t) = &self.content[0] {
            return json!({"role": role, "content": t});
        }
        let parts: Vec<Value> = self
            .content
            .iter()
            .map(|p| match p {
                ContentPart::Text(t) => json!({"type": "text", "text": t}),
                ContentPart::Png(bytes) => json!({"type": "image_url", "image_url": {
                    "url": format!("data:image/png;base64,{}", base64::engine::general_purpose::STANDARD.encode(bytes))}}),
            })
            .collect();
        json!({"role": role, "content": parts})
    }
}

/// The client. Its `Debug` output never shows the key.
pub struct LlmClient {
    config: LlmConfig,
    api_key: String,
    agent: ureq::Agent,
    /// Set once the server has refused a `json_schema` response format.
    schema_refused: AtomicBool,
}

impl std::fmt::Debug for LlmClient {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LlmClient")
            .field("config", &self.config)
            .field("api_key", &"<hidden>")
            .finish()
    }
}

/// A fault of one HTTP attempt.
enum Attempt {
    /// Worth retrying, after at least this long (from `Retry-After`), with a description.
    Retry(Option<Duration>, String),
    /// The server refused the request's `json_schema` response format (HTTP 400 or 422).
    SchemaRefused(LlmError),
    /// Not worth retrying.
    Fatal(LlmError),
}

impl LlmClient {
    /// A client with the key from the environment variable `config.api_key_var`; a missing or
    /// empty key is an error before any request.
    pub fn from_env(config: LlmConfig) -> Result<Self, LlmError> {
        let key = std::env::var(&config.api_key_var).unwrap_or_default();
        Self::with_key(config, key)
    }

    /// A client with an explicit key (for callers that hold one); an empty key is an error.
    pub fn with_key(config: LlmConfig, api_key: String) -> Result<Self, LlmError> {
        if api_key.trim().is_empty() {
            return Err(LlmError::MissingKey {
                var: config.api_key_var.clone(),
            });
        }
        if !(config.base_url.starts_with("http://") || config.base_url.starts_with("https://")) {
            return Err(LlmError::Config(format!(
                "base URL {:?} must start with http:// or https://",
                config.base_url
            )));
        }
        if config.model.trim().is_empty() {
            return Err(LlmError::Config("the model name is empty".into()));
        }
        if config.timeout.is_zero() || config.deadline.is_zero() {
            return Err(LlmError::Config(
                "the request timeout and the deadline must be positive".into(),
            ));
        }
        // ring is the workspace's rustls provider (no C toolchain needed); rustls 0.23.48 marks
        // its default set deprecated only for lacking post-quantum key exchange.
        #[allow(deprecated)]
        let provider = rustls::crypto::ring::default_provider();
        let tls = ureq::tls::TlsConfig::builder()
            .provider(ureq::tls::TlsProvider::Rustls)
            .unversioned_rustls_crypto_provider(Arc::new(provider))
            .build();
        let agent: ureq::Agent = ureq::Agent::config_builder()
            .tls_config(tls)
            .timeout_global(Some(config.timeout))
            .http_status_as_error(false)
            .build()
            .into();
        Ok(Self {
            config,
            api_key: api_key.trim().to_owned(),
            agent,
            schema_refused: AtomicBool::new(false),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &LlmConfig {
        &self.config
    }

    /// The chat-completions endpoint.
    pub fn endpoint(&self) -> String {
        format!(
            "{}/chat/completions",
            self.config.base_url.trim_end_matches('/')
        )
    }

    /// Asks for a JSON answer and checks it with `validate`; a rejected answer (or one that is not
    /// JSON) is sent back with the objection and asked again, up to
    /// [`LlmConfig::max_answer_attempts`] times. Accepted answers are cached on disk.
    pub fn chat_json<T>(
        &self,
        messages: &[ChatMessage],
        validate: &dyn Fn(&Value) -> Result<T, String>,
    ) -> Result<T, LlmError> {
        self.chat_structured(messages, None, validate)
    }

    /// As [`LlmClient::chat_json`], asking for structured output that follows `schema` (a JSON
    /// schema, `{"name": .., "schema": ..}` is built around it), falling back to plain JSON mode
    /// on a server that refuses it. The whole call, every retry included, ends by
    /// [`LlmConfig::deadline`].
    pub fn chat_structured<T>(
        &self,
        messages: &[ChatMessage],
        schema: Option<&JsonSchema>,
        validate: &dyn Fn(&Value) -> Result<T, String>,
    ) -> Result<T, LlmError> {
        let deadline = Deadline::new(self.config.deadline);
        let mut conversation = messages.to_vec();
        let mut last_error = String::new();
        let attempts = self.config.max_answer_attempts.max(1);
        for attempt in 1..=attempts {
            let (text, from_cache, key) = self.answer_text(&conversation, schema, &deadline)?;
            let checked = parse_json_answer(&text).and_then(|v| validate(&v));
            match checked {
                Ok(answer) => {
                    if !from_cache {
                        self.cache_write(&key, &text)?;
                    }
                    return Ok(answer);
                }
                Err(e) => {
                    tracing::warn!(attempt, error = %e, "the model's answer was rejected");
                    last_error = e.clone();
                    conversation.push(ChatMessage::assistant(text));
                    conversation.push(ChatMessage::user(format!(
                        "That answer is not valid: {e}. Answer again with only the JSON object asked for."
                    )));
                }
            }
        }
        Err(LlmError::InvalidAnswer {
            attempts,
            last_error,
        })
    }

    /// One answer's text for a conversation, from the cache or the server (asking again in plain
    /// JSON mode when the server refuses the schema), with the cache key of the request that
    /// produced it.
    fn answer_text(
        &self,
        conversation: &[ChatMessage],
        schema: Option<&JsonSchema>,
        deadline: &Deadline,
    ) -> Result<(String, bool, String), LlmError> {
        let use_schema = schema.filter(|_| {
            self.config.structured_output && !self.schema_refused.load(Ordering::Relaxed)
        });
        let body = self.request_body(conversation, use_schema);
        let key = self.cache_key(&body);
        if let Some(text) = self.cache_read(&key) {
            return Ok((text, true, key));
        }
        match self.complete(&body, deadline) {
            Ok(text) => Ok((text, false, key)),
            Err(Failure::SchemaRefused(e)) => {
                tracing::warn!(error = %e, "the server refused the JSON schema; asking in plain JSON mode");
                self.schema_refused.store(true, Ordering::Relaxed);
                let body = self.request_body(conversation, None);
                let key = self.cache_key(&body);
                if let Some(text) = self.cache_read(&key) {
                    return Ok((text, true, key));
                }
                self.complete(&body, deadline)
                    .map(|text| (text, false, key))
                    .map_err(Failure::into_error)
            }
            Err(Failure::Other(e)) => Err(e),
        }
    }

    /// The request body for a conversation; with a schema, structured output.
    fn request_body(&self, conversation: &[ChatMessage], schema: Option<&JsonSchema>) -> Value {
        let mut body = json!({
            "model": self.config.model,
            "messages": conversation.iter().map(ChatMessage::to_json).collect::<Vec<_>>(),
            "temperature": 0,
        });
        if let Some(schema) = schema {
            body["response_format"] = json!({
                "type": "json_schema",
                "json_schema": {"name": schema.name, "strict": true, "schema": schema.schema},
            });
        } else if self.config.json_mode {
            body["response_format"] = json!({"type": "json_object"});
        }
        body
    }

    /// sha256 of model and request body (prompt and image bytes), hex.
    fn cache_key(&self, body: &Value) -> String {
        let mut h = Sha256::new();
        h.update(self.config.model.as_bytes());
        h.update(b"\n");
        h.update(body.to_string().as_bytes());
        h.finalize().iter().map(|b| format!("{b:02x}")).collect()
    }

    fn cache_path(&self, key: &str) -> Option<PathBuf> {
        self.config
            .cache_dir
            .as_ref()
            .map(|d| d.join("llm").join(format!("{key}.json")))
    }

    fn cache_read(&self, key: &str) -> Option<String> {
        let path = self.cache_path(key)?;
        let text = std::fs::read_to_string(&path).ok()?;
        let v: Value = serde_json::from_str(&text).ok()?;
        let content = v["content"].as_str()?.to_owned();
        tracing::debug!(path = %path.display(), "LLM answer from the cache");
        Some(content)
    }

    fn cache_write(&self, key: &str, content: &str) -> Result<(), LlmError> {
        let Some(path) = self.cache_path(key) else {
            return Ok(());
        };
        let doc = json!({"format": "tagrasp-llm-cache/1", "model": self.config.model, "content": content});
        crate::write_atomic(&path, doc.to_string().as_bytes()).map_err(|source| LlmError::Cache {
            path: path.display().to_string(),
            source,
        })
    }

    /// One answer's text, with HTTP retries, each request's timeout cut to what is left of the
    /// deadline.
    fn complete(&self, body: &Value, deadline: &Deadline) -> Result<String, Failure> {
        let url = self.endpoint();
        let attempts = self.config.max_http_attempts.max(1);
        let mut last = String::new();
        let mut made = 0;
        let out_of_time = |made: u32, last: String| {
            Failure::Other(LlmError::DeadlineExceeded {
                url: url.clone(),
                deadline_s: deadline.total.as_secs_f64(),
                elapsed_s: deadline.started.elapsed().as_secs_f64(),
                attempts: made,
                last: if last.is_empty() {
                    "no request could be made".to_owned()
                } else {
                    last
                },
            })
        };
        for attempt in 0..attempts {
            let Some(left) = deadline.left() else {
                return Err(out_of_time(made, last));
            };
            made += 1;
            match self.post_once(&url, body, self.config.timeout.min(left)) {
                Ok(text) => return Ok(text),
                Err(Attempt::Retry(retry_after, why)) => {
                    last = why;
                    if attempt + 1 == attempts {
                        break;
                    }
                    let backoff = self
                        .config
                        .initial_backoff
                        .saturating_mul(1u32 << attempt.min(16));
                    let wait = retry_after
                        .unwrap_or(backoff)
                        .max(backoff)
                        .min(self.config.max_backoff);
                    match deadline.left() {
                        Some(left) if left > wait => {}
                        _ => return Err(out_of_time(made, last)),
                    }
                    tracing::warn!(attempt = attempt + 1, wait_s = wait.as_secs_f32(), fault = %last, "LLM request failed; retrying");
                    std::thread::sleep(wait);
                }
                Err(Attempt::SchemaRefused(e)) => return Err(Failure::SchemaRefused(e)),
                Err(Attempt::Fatal(e)) => return Err(Failure::Other(e)),
            }
        }
        if deadline.left().is_none() {
            return Err(out_of_time(made, last));
        }
        Err(Failure::Other(LlmError::RetriesExhausted {
            url,
            attempts,
            last,
        }))
    }

    fn post_once(&self, url: &str, body: &Value, timeout: Duration) -> Result<String, Attempt> {
        let response = self
            .agent
            .post(url)
            .config()
            .timeout_global(Some(timeout))
            .build()
            .header("Authorization", &format!("Bearer {}", self.api_key))
            .header("Content-Type", "application/json")
            .send(body.to_string().as_bytes());
        let mut response = match response {
            Ok(r) => r,
            Err(e) => return Err(Attempt::Retry(None, transport_fault(&e))),
        };
        let status = response.status().as_u16();
        let retry_after = response
            .headers()
            .get("retry-after")
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.trim().parse::<f64>().ok())
            .filter(|s| s.is_finite() && *s >= 0.0)
            .map(Duration::from_secs_f64);
        let text = match response
            .body_mut()
            .with_config()
            .limit(32 << 20)
            .read_to_string()
        {
            Ok(t) => t,
            Err(e) => {
                return Err(Attempt::Retry(
                    None,
                    format!("reading the response: {}", transport_fault(&e)),
                ));
            }
        };
        if status == 429 || status >= 500 {
            return Err(Attempt::Retry(retry_after, format!("HTTP {status}")));
        }
        if !(200..300).contains(&status) {
            let error = LlmError::Http {
                url: url.to_owned(),
                status,
                body: text.chars().take(300).collect(),
            };
            let sent_schema = body["response_format"]["type"] == "json_schema";
            if sent_schema && (status == 400 || status == 422) {
                return Err(Attempt::SchemaRefused(error));
            }
            return Err(Attempt::Fatal(error));
        }
        let malformed = |reason: String| {
            Attempt::Fatal(LlmError::Malformed {
                url: url.to_owned(),
                reason,
            })
        };
        // A body that is not JSON is a transport fault (a truncated or proxied reply): retried.
        let v: Value = serde_json::from_str(&text)
            .map_err(|e| Attempt::Retry(None, format!("the response is not JSON ({e})")))?;
        v["choices"][0]["message"]["content"]
            .as_str()
            .map(str::to_owned)
            .ok_or_else(|| malformed("no choices[0].message.content".into()))
    }
}

/// A structured-output schema: a name (letters, digits, `_` and `-`) and a JSON schema.
#[derive(Clone, Debug, PartialEq)]
pub struct JsonSchema {
    /// The schema's name, as `response_format.json_schema.name`.
    pub name: String,
    /// The JSON schema of the answer.
    pub schema: Value,
}

/// The end of one answer's time.
struct Deadline {
    started: Instant,
    total: Duration,
}

impl Deadline {
    fn new(total: Duration) -> Self {
        Self {
            started: Instant::now(),
            total,
        }
    }

    /// What is left, or `None` once it has passed.
    fn left(&self) -> Option<Duration> {
        self.total
            .checked_sub(self.started.elapsed())
            .filter(|d| !d.is_zero())
    }
}

/// Why [`LlmClient::complete`] gave no text.
enum Failure {
    /// The server refused the `json_schema` response format: ask again without it.
    SchemaRefused(LlmError),
    /// Anything else: final.
    Other(LlmError),
}

impl Failure {
    fn into_error(self) -> LlmError {
        match self {
            Self::SchemaRefused(e) | Self::Other(e) => e,
        }
    }
}

/// A transport error described without anything secret (ureq's errors carry no headers).
fn transport_fault(e: &ureq::Error) -> String {
    match e {
        ureq::Error::Timeout(t) => format!("timeout ({t})"),
        other => other.to_string(),
    }
}

/// The JSON object in a model's answer: the whole text, or inside a ``` fence, or the outermost
/// `{...}`.
pub fn parse_json_answer(text: &str) -> Result<Value, String> {
    let t = text.trim();
    if let Ok(v) = serde_json::from_str::<Value>(t) {
        return Ok(v);
    }
    if let (Some(a), Some(b)) = (t.find('{'), t.rfind('}'))
        && a < b
        && let Ok(v) = serde_json::from_str::<Value>(&t[a..=b])
    {
        return Ok(v);
    }
    let shown: String = t.chars().take(120).collect();
    Err(format!("the answer is not a JSON object: {shown:?}"))
}

/// Quotes `text` as a JSON string, the way object names and labels go into prompts: as data.
pub fn quote(text: &str) -> String {
    Value::String(text.to_owned()).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_is_found_in_fenced_answers() {
        assert_eq!(parse_json_answer("{\"a\": 1}").unwrap()["a"], 1);
        assert_eq!(
            parse_json_answer("Sure!\n```json\n{\"a\": 2}\n```").unwrap()["a"],
            2
        );
        assert!(parse_json_answer("no json here").is_err());
        assert_eq!(quote("mug \"x\""), "\"mug \\\"x\\\"\"");
    }

    #[test]
    fn missing_key_and_bad_url_are_errors() {
        let e = LlmClient::with_key(LlmConfig::default(), "  ".into()).unwrap_err();
        assert!(matches!(e, LlmError::MissingKey { .. }));
        assert!(e.to_string().contains("OPENAI_API_KEY"));
        let cfg = LlmConfig {
            base_url: "ftp://x".into(),
            ..LlmConfig::default()
        };
        assert!(matches!(
            LlmClient::with_key(cfg, "k".into()),
            Err(LlmError::Config(_))
        ));
        let client = LlmClient::with_key(LlmConfig::default(), "sk-secret".into()).unwrap();
        assert!(!format!("{client:?}").contains("sk-secret"));
    }
}
