//! The openai reasoner against a real model server on loopback (a llama.cpp server with a small
//! instruct model, an Ollama or a vLLM), on every development combination.
//!
//! Not in the default test command: it needs a running server. Start one, e.g.
//!
//! ```text
//! pip install 'llama-cpp-python[server]'
//! python -m llama_cpp.server --model SmolLM2-135M-Instruct-Q8_0.gguf --port 8080
//! TAGRASP_TEST_LLM_BASE_URL=http://127.0.0.1:8080/v1 TAGRASP_TEST_LLM_MODEL=smollm2 \
//!   cargo test -p tagrasp-pipeline --test llm_local_server -- --ignored --nocapture
//! ```
//!
//! Every combination must end in labels of the vocabulary (structured output constrains a
//! small model to them) or a clear error; the count of valid answers is printed.

use std::time::Duration;
use tagrasp_pipeline::catalogue::Catalogue;
use tagrasp_pipeline::eval;
use tagrasp_pipeline::llm::{LlmClient, LlmConfig};
use tagrasp_pipeline::reason::openai::OpenAiReasoner;
use tagrasp_pipeline::reason::{ReasonError, Reasoner as _};

#[test]
#[ignore = "needs a model server: set TAGRASP_TEST_LLM_BASE_URL (see the file's documentation)"]
fn a_local_model_server_answers_every_development_combination_with_vocabulary_labels() {
    let base_url = std::env::var("TAGRASP_TEST_LLM_BASE_URL").expect(
        "set TAGRASP_TEST_LLM_BASE_URL to the server's base URL, e.g. http://127.0.0.1:8080/v1",
    );
    let config = LlmConfig {
        base_url,
        model: std::env::var("TAGRASP_TEST_LLM_MODEL").unwrap_or_else(|_| "local".to_owned()),
        timeout: Duration::from_secs(120),
        deadline: Duration::from_secs(600),
        cache_dir: None,
        ..LlmConfig::default()
    };
    let reasoner = OpenAiReasoner::new(LlmClient::with_key(config, "local".to_owned()).unwrap());
    let gt = Catalogue::assets_dir()
        .expect("the bundled assets")
        .join("gt");
    let eval::GroundTruth { parts, tasks } = eval::load_dir(&gt).expect("the development set");
    let (mut valid, mut refused, mut total) = (0, 0, 0);
    for (object, by_task) in &tasks.objects {
        let labels: Vec<String> = parts.objects[object]
            .parts
            .iter()
            .map(|p| p.name.clone())
            .collect();
        for task in by_task.keys() {
            total += 1;
            match reasoner.reason(object, task, &labels) {
                Ok(answer) => {
                    assert!(labels.contains(&answer.grasp_label), "{answer:?}");
                    assert!(labels.contains(&answer.task_label), "{answer:?}");
                    valid += 1;
                    println!(
                        "{object} / {task}: grasp {}, task {}",
                        answer.grasp_label, answer.task_label
                    );
                }
                Err(e @ (ReasonError::InvalidAnswer { .. } | ReasonError::Backend(_))) => {
                    assert!(!e.to_string().is_empty());
                    refused += 1;
                    println!("{object} / {task}: {e}");
                }
                Err(other) => panic!("{object} / {task}: unexpected error {other}"),
            }
        }
    }
    println!("{valid} valid answers of {total} combinations ({refused} clear errors)");
    assert_eq!(valid + refused, total);
    assert_eq!(total, 41, "the development set's combinations");
}
