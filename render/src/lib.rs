//! wgpu point-splat renderer for tagrasp, independent of the pipeline and of any GUI.
//!
//! [`headless`] renders a point cloud offscreen into RGBA, depth and point-id images (the
//! pipeline's render stage and the tests); [`viewport`] paints points, lines and grasp glyphs
//! into a render pass that the caller owns (the GUI's egui_wgpu callback). [`adapter`] is the one
//! place where a GPU adapter is chosen; [`raster`] is the triangle coverage rule that the
//! viewport's CPU method and the pipeline's figures share. Inputs are plain slices and
//! column-major matrices.

pub mod adapter;
mod fill;
pub mod headless;
pub mod raster;
pub mod viewport;

pub use adapter::{
    AdapterPreference, AdapterRequest, AdapterSummary, GpuContext, RenderError, create_context,
    create_headless_context,
};
pub use headless::{
    HeadlessRenderer, NO_POINT, RenderedImage, SplatCamera, SplatCloud, SplatMethod,
    splat_radius_for,
};
