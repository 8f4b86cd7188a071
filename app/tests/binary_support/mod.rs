//! Test helpers for the tests that run the `tagrasp` binary: the command with no model server
//! or key from the caller's environment, the repository's folders, and the run's stderr.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// The built binary, with the caller's model-server settings and key removed and warnings only.
pub fn tagrasp() -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_tagrasp"));
    command
        .env_remove("OPENAI_API_KEY")
        .env_remove("TAGRASP_LLM_BASE_URL")
        .env_remove("TAGRASP_LLM_MODEL")
        .env("RUST_LOG", "warn");
    command
}

/// The repository's root folder.
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The bundled assets.
pub fn assets() -> PathBuf {
    repo_root().join("assets")
}

/// Runs `command` to its end.
pub fn run(command: &mut Command) -> Output {
    command.output().expect("the tagrasp binary runs")
}

/// A run's stderr as text.
pub fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// The `error: ...` line of a failed run.
pub fn error_line(output: &Output) -> String {
    stderr(output)
        .lines()
        .find(|l| l.starts_with("error: "))
        .unwrap_or_else(|| panic!("no error line in {:?}", stderr(output)))
        .to_owned()
}
