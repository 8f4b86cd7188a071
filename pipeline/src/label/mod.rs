//! Labelers: candidate part labels for an object, and a label per segment.
