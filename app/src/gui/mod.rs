//! The operator GUI.
