//! The full pipeline run: render, segment, label, reason, QD, score, plan, export.
