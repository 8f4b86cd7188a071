//! The render stage: PCA views of an object through the wgpu renderer.
