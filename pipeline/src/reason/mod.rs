//! Reasoners: which part to grasp and which part performs the task.
