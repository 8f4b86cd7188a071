//! The reasoner's answer for a task: which part to grasp and which part does the task.

use serde::{Deserialize, Serialize};

/// L_grasp and L_task for an object and task, with the reasoner's rationale.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct TaskParts {
    /// The task, as given (e.g. `"pour"`).
    pub task: String,
    /// L_grasp: the label of the part to hold.
    pub grasp_label: String,
    /// L_task: the label of the part that performs the task.
    pub task_label: String,
    /// Why, in a sentence.
    pub rationale: String,
    /// Which reasoner answered (e.g. `"offline"`, `"openai:gpt-4o"`, `"operator"`).
    pub reasoner: String,
}
