//! Helpers shared by the end-to-end tests: where the repository and its assets are.

use std::path::PathBuf;

/// The repository root (the folder holding `assets/`).
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(PathBuf::from)
        .unwrap_or_default()
}
