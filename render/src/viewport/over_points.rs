//! The triangles and line segments drawn over points that were splatted outside the rasteriser
//! ([`super::PointMethod::ComputeSplats`]): the splats leave the offscreen colour image and an
//! image of the NDC depth of the point that won each pixel; this pass draws the triangles, then
//! the lines, into the colour image, each hidden where a point is nearer and depth tested among
//! themselves (`shaders/viewport_resolve.wgsl`).

use super::LineSegment;
use super::triangles::TriangleVertex;

const RESOLVE_WGSL: &str = include_str!("../../../shaders/viewport_resolve.wgsl");

/// Format of the image that holds the NDC depth of the point that won each pixel.
pub(crate) const POINT_DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;

/// The point depth of a pixel that no point won: beyond the clip volume's far plane (1).
pub(crate) const NO_POINT_DEPTH: f32 = 2.0;

/// The WGSL of the pass over the points: the scene shader ([`super::scene_source`]) with
/// `viewport_resolve.wgsl` appended.
pub(crate) fn resolve_source() -> String {
    format!("{}\n{RESOLVE_WGSL}", super::scene_source())
}

/// What the pass draws: a vertex buffer and how many of its items (triangle vertices or line
/// instances) are used.
pub(crate) type Drawn<'a> = Option<(&'a wgpu::Buffer, u32)>;

/// The point-depth image of one size and its bind group.
pub(crate) struct PointDepth {
    pub size: [u32; 2],
    pub view: wgpu::TextureView,
    group: wgpu::BindGroup,
}

/// The triangle and line pipelines over splatted points.
pub(crate) struct OverPoints {
    line_pipeline: wgpu::RenderPipeline,
    triangle_pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
}

impl OverPoints {
    /// Creates the pipelines; `frame_layout` is group 0 of the scene shader.
    pub(crate) fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout) -> Self {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewport over splats"),
            entries: &[super::fragment_texture(
                0,
                wgpu::TextureSampleType::Float { filterable: false },
            )],
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("viewport scene + viewport_resolve.wgsl"),
            source: wgpu::ShaderSource::Wgsl(resolve_source().into()),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("viewport over splats"),
            bind_group_layouts: &[Some(frame_layout), Some(&layout)],
            immediate_size: 0,
        });
        let [line_pipeline, triangle_pipeline] = super::line_and_triangle_pipelines(
            device,
            &pipeline_layout,
            &module,
            ["fs_line_over_points", "fs_triangle_over_points"],
            " over splats",
        );
        Self {
            line_pipeline,
            triangle_pipeline,
            layout,
        }
    }

    /// A point-depth image of `size`, with `usage` besides being read by the line pass.
    pub(crate) fn point_depth(
        &self,
        device: &wgpu::Device,
        size: [u32; 2],
        usage: wgpu::TextureUsages,
    ) -> PointDepth {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("viewport point depth"),
            size: wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: POINT_DEPTH_FORMAT,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | usage,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("viewport over splats"),
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&view),
            }],
        });
        PointDepth { size, view, group }
    }

    /// Draws the triangles, then the lines, into `colour` (kept) over the points of
    /// `point_depth`; nothing when there are neither.
    #[expect(clippy::too_many_arguments, reason = "one pass's inputs, named")]
    pub(crate) fn draw(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        frame_bind_group: &wgpu::BindGroup,
        point_depth: &PointDepth,
        colour: &wgpu::TextureView,
        depth: &wgpu::TextureView,
        triangles: Drawn<'_>,
        lines: Drawn<'_>,
    ) {
        if triangles.is_none() && lines.is_none() {
            return;
        }
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("viewport over splats"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: colour,
                resolve_target: None,
                depth_slice: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Load,
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        pass.set_bind_group(0, frame_bind_group, &[]);
        pass.set_bind_group(1, &point_depth.group, &[]);
        if let Some((vertices, count)) = triangles {
            pass.set_pipeline(&self.triangle_pipeline);
            let used = u64::from(count) * size_of::<TriangleVertex>() as u64;
            pass.set_vertex_buffer(0, vertices.slice(..used));
            pass.draw(0..count, 0..1);
        }
        if let Some((lines, count)) = lines {
            pass.set_pipeline(&self.line_pipeline);
            let used = u64::from(count) * size_of::<LineSegment>() as u64;
            pass.set_vertex_buffer(0, lines.slice(..used));
            pass.draw(0..4, 0..count);
        }
    }
}
