//! The egui_wgpu paint callback around the render crate's viewport renderer.
//!
//! The renderer lives in egui_wgpu's `callback_resources` ([`ViewportResources`], installed once
//! per wgpu render state by [`install`]); each frame the viewport widget emits a
//! [`ViewportCallback`] that carries the camera and shared (`Arc`) scene data with versions. The
//! callback uploads a part of the scene only when its version changed.

use super::scene::SceneData;
use tagrasp_render::viewport::{ViewportFrame, ViewportImage, ViewportRenderer, ViewportTarget};

/// The renderer and what it has uploaded, kept in egui_wgpu's callback resources.
pub struct ViewportResources {
    /// The renderer.
    pub renderer: ViewportRenderer,
    uploaded: Option<[u64; 4]>,
}

/// Installs the viewport renderer into `render_state` (once; again replaces it).
pub fn install(
    render_state: &egui_wgpu::RenderState,
    depth_format: Option<wgpu::TextureFormat>,
    sample_count: u32,
) {
    let target = ViewportTarget {
        colour_format: render_state.target_format,
        depth_format,
        sample_count,
    };
    tracing::info!(
        adapter = %egui_wgpu::adapter_info_summary(&render_state.adapter.get_info()),
        ?target,
        "viewport renderer"
    );
    let renderer = ViewportRenderer::new(&render_state.device, target);
    render_state
        .renderer
        .write()
        .callback_resources
        .insert(ViewportResources {
            renderer,
            uploaded: None,
        });
}

/// Reads back the last viewport frame drawn with `render_state`.
pub fn read_viewport(render_state: &egui_wgpu::RenderState) -> anyhow::Result<ViewportImage> {
    let renderer = render_state.renderer.read();
    let resources = renderer
        .callback_resources
        .get::<ViewportResources>()
        .ok_or_else(|| anyhow::anyhow!("the viewport renderer is not installed"))?;
    Ok(resources
        .renderer
        .read_rgba(&render_state.device, &render_state.queue)?)
}

/// How many times scene data went to the GPU (for tests: a frame without change uploads nothing).
pub fn upload_count(render_state: &egui_wgpu::RenderState) -> Option<u64> {
    let renderer = render_state.renderer.read();
    renderer
        .callback_resources
        .get::<ViewportResources>()
        .map(|r| r.renderer.upload_count())
}

/// One frame of the viewport.
pub struct ViewportCallback {
    /// The scene (shared, versioned).
    pub scene: SceneData,
    /// World to clip, column-major.
    pub clip_from_world: [[f32; 4]; 4],
    /// The widget's size in logical points.
    pub size_points: [f32; 2],
    /// Point diameter in logical points.
    pub point_size_pt: f32,
    /// Background colour (display-encoded RGBA in [0, 1]).
    pub background: [f32; 4],
    /// Draw at most this many points (a seeded uniform subsample), e.g. while the camera moves.
    pub point_budget: Option<u32>,
}

impl egui_wgpu::CallbackTrait for ViewportCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        screen_descriptor: &egui_wgpu::ScreenDescriptor,
        egui_encoder: &mut wgpu::CommandEncoder,
        callback_resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(resources) = callback_resources.get_mut::<ViewportResources>() else {
            tracing::warn!("viewport renderer not installed; nothing drawn");
            return Vec::new();
        };
        let scene = &self.scene;
        let versions = [
            scene.positions_version,
            scene.colours_version,
            scene.lines_version,
            scene.triangles_version,
        ];
        let previous = resources.uploaded;
        if previous.map(|p| p[0]) != Some(versions[0]) {
            if let Err(err) =
                resources
                    .renderer
                    .set_points(device, &scene.positions, &scene.colours)
            {
                tracing::error!(%err, "uploading points");
            }
        } else if previous.map(|p| p[1]) != Some(versions[1])
            && let Err(err) = resources.renderer.set_point_colours(queue, &scene.colours)
        {
            tracing::error!(%err, "uploading colours");
        }
        if previous.map(|p| p[2]) != Some(versions[2]) {
            resources.renderer.set_lines(device, queue, &scene.lines);
        }
        if previous.map(|p| p[3]) != Some(versions[3]) {
            resources
                .renderer
                .set_triangles(device, queue, &scene.triangles);
        }
        resources.uploaded = Some(versions);
        let ppp = screen_descriptor.pixels_per_point;
        let size_px = [
            (self.size_points[0] * ppp).round().max(1.0) as u32,
            (self.size_points[1] * ppp).round().max(1.0) as u32,
        ];
        resources.renderer.prepare(
            device,
            queue,
            egui_encoder,
            &ViewportFrame {
                clip_from_world: self.clip_from_world,
                size_px,
                point_size_pt: self.point_size_pt,
                pixels_per_point: ppp,
                background: self.background,
                point_budget: self.point_budget,
            },
        );
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        render_pass: &mut wgpu::RenderPass<'static>,
        callback_resources: &egui_wgpu::CallbackResources,
    ) {
        if let Some(resources) = callback_resources.get::<ViewportResources>() {
            resources.renderer.paint(render_pass);
        }
    }
}
