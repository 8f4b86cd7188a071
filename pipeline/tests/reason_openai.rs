//! The `openai` reasoner against a local replaying server: transport faults are retried, an
//! answer naming a label that does not exist is sent back with the error, and a model that never
//! answers validly fails clearly.

use std::sync::{Arc, Mutex};
use std::time::Duration;
use tagrasp_pipeline::llm::{LlmClient, LlmConfig};
use tagrasp_pipeline::reason::openai::OpenAiReasoner;
use tagrasp_pipeline::reason::{ReasonError, Reasoner as _};

/// A server that answers the queued (status, body) pairs in order (the last one repeats) and
/// records the request bodies.
struct Replay {
    url: String,
    requests: Arc<Mutex<Vec<serde_json::Value>>>,
}

fn chat_body(content: &str) -> String {
    serde_json::json!({"choices": [{"message": {"role": "assistant", "content": content}}]})
        .to_string()
}

fn serve(replies: Vec<(u16, String)>) -> Replay {
    let server = tiny_http::Server::http("127.0.0.1:0").unwrap();
    let url = format!("http://{}/v1", server.server_addr().to_ip().unwrap());
    let requests = Arc::new(Mutex::new(Vec::new()));
    let log = Arc::clone(&requests);
    std::thread::spawn(move || {
        for (i, mut request) in server.incoming_requests().enumerate() {
            let mut body = String::new();
            request.as_reader().read_to_string(&mut body).unwrap();
            log.lock()
                .unwrap()
                .push(serde_json::from_str(&body).unwrap_or_default());
            let (status, text) = replies[i.min(replies.len() - 1)].clone();
            let _ =
                request.respond(tiny_http::Response::from_string(text).with_status_code(status));
        }
    });
    Replay { url, requests }
}

fn config(url: &str) -> LlmConfig {
    LlmConfig {
        base_url: url.to_owned(),
        model: "replay-model".to_owned(),
        initial_backoff: Duration::from_millis(1),
        timeout: Duration::from_secs(5),
        ..LlmConfig::default()
    }
}

fn client(config: LlmConfig) -> LlmClient {
    LlmClient::with_key(config, "replay-key".to_owned()).unwrap()
}

fn labels() -> Vec<String> {
    ["rim", "handle", "body"].map(String::from).to_vec()
}

#[test]
fn retries_faults_and_unknown_labels() {
    let replay = serve(vec![
        (503, "busy".into()),
        (429, "slow down".into()),
        (200, "not json at all".into()),
        (
            200,
            chat_body(r#"{"grasp_label": "handle", "task_label": "spout", "rationale": "x"}"#),
        ),
        (
            200,
            chat_body(
                r#"{"grasp_label": "Handle", "task_label": "rim", "rationale": "Hold the handle."}"#,
            ),
        ),
    ]);
    let reasoner = OpenAiReasoner::new(client(config(&replay.url)));
    let answer = reasoner.reason("mug", "pour", &labels()).unwrap();
    assert_eq!(answer.grasp_label, "handle");
    assert_eq!(answer.task_label, "rim");
    assert_eq!(answer.rationale, "Hold the handle.");
    assert_eq!(answer.reasoner, "openai:replay-model");
    let requests = replay.requests.lock().unwrap();
    assert_eq!(requests.len(), 5);
    // The prompt carries the paper's two questions and the labels as JSON.
    let prompt = requests[0]["messages"][1]["content"].as_str().unwrap();
    assert!(prompt.contains("best suited for grasping"), "{prompt}");
    assert!(prompt.contains("responsible for performing the task"));
    assert!(prompt.contains(r#"["rim","handle","body"]"#));
    // Structured output: both labels an enum of the vocabulary's labels.
    let format = &requests[0]["response_format"];
    assert_eq!(format["type"], "json_schema");
    let properties = &format["json_schema"]["schema"]["properties"];
    for key in ["grasp_label", "task_label"] {
        assert_eq!(
            properties[key]["enum"],
            serde_json::json!(["rim", "handle", "body"])
        );
    }
    // The retry after the unknown label sends the error back.
    let last = requests[4]["messages"].as_array().unwrap();
    let feedback = last.last().unwrap()["content"].as_str().unwrap();
    assert!(
        feedback.contains("\"spout\" is not one of the labels"),
        "{feedback}"
    );
}

#[test]
fn a_model_that_never_answers_validly_fails_clearly() {
    let replay = serve(vec![(
        200,
        chat_body(r#"{"grasp_label": "lid", "task_label": "rim"}"#),
    )]);
    let reasoner = OpenAiReasoner::new(client(config(&replay.url)));
    let err = reasoner.reason("mug", "pour", &labels()).unwrap_err();
    match &err {
        ReasonError::InvalidAnswer {
            attempts,
            last_error,
        } => {
            assert_eq!(*attempts, 3);
            assert!(last_error.contains("\"lid\""), "{last_error}");
        }
        other => panic!("unexpected {other:?}"),
    }
    assert_eq!(replay.requests.lock().unwrap().len(), 3);
}

#[test]
fn client_errors_are_not_retried_and_are_reported() {
    let replay = serve(vec![(401, r#"{"error": "bad key"}"#.into())]);
    let reasoner = OpenAiReasoner::new(client(config(&replay.url)));
    let err = reasoner
        .reason("mug", "pour", &labels())
        .unwrap_err()
        .to_string();
    assert!(err.contains("HTTP 401"), "{err}");
    assert_eq!(replay.requests.lock().unwrap().len(), 1);
    // Persistent 5xx: retried, then reported.
    let replay = serve(vec![(500, "oops".into())]);
    let mut c = config(&replay.url);
    c.max_http_attempts = 3;
    let err = OpenAiReasoner::new(client(c))
        .reason("mug", "pour", &labels())
        .unwrap_err()
        .to_string();
    assert!(err.contains("HTTP 500"), "{err}");
    assert_eq!(replay.requests.lock().unwrap().len(), 3);
}

#[test]
fn replies_are_cached_and_replayed() {
    let dir = tempfile::tempdir().unwrap();
    let replay = serve(vec![(
        200,
        chat_body(r#"{"grasp_label": "body", "task_label": "handle", "rationale": "r"}"#),
    )]);
    let mut c = config(&replay.url);
    c.cache_dir = Some(dir.path().to_path_buf());
    let first = OpenAiReasoner::new(client(c))
        .reason("mug", "hang", &labels())
        .unwrap();
    // A client for a server that does not exist answers from the cache.
    let mut offline = config("http://127.0.0.1:9/v1");
    offline.cache_dir = Some(dir.path().to_path_buf());
    offline.max_http_attempts = 1;
    let again = OpenAiReasoner::new(client(offline))
        .reason("mug", "hang", &labels())
        .unwrap();
    assert_eq!(first, again);
    assert_eq!(replay.requests.lock().unwrap().len(), 1);
}
