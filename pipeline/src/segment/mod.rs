//! Segmenters: split an object's views or points into segments.
