//! Viewport renderer: paints point clouds, shaded triangles (the grasps' hand models), lines and
//! glyphs into a caller's render pass.
//!
//! The scene (points with colours, triangles, line segments) is uploaded to the GPU when it
//! changes, never per frame: [`ViewportRenderer::set_points`] once per object,
//! [`ViewportRenderer::set_point_colours`] when the colouring changes,
//! [`ViewportRenderer::set_triangles`] and [`ViewportRenderer::set_lines`] when the glyphs change.
//!
//! Each frame [`ViewportRenderer::prepare`] draws the scene into the renderer's own offscreen
//! colour image (recording into the caller's command encoder): every point as a disc of the point
//! size that takes the nearest point; every triangle flat-shaded by a headlight
//! ([`ShadedTriangle`]); the lines (all in one instanced draw); all depth tested against each
//! other. There are three ways ([`PointMethod`]):
//!
//! - [`PointMethod::CpuSplats`] (`cpu.rs`): the points, triangles and lines on the CPU, one
//!   image uploaded.
//! - [`PointMethod::ComputeSplats`] (where the device has compute shaders, `splat.rs`): a compute
//!   pass writes each point's disc into a per-pixel key buffer with `atomicMax`, a second writes
//!   the winners' colours, and one render pass draws the triangles and lines over them
//!   (`over_points.rs`). No primitive is rasterised per point.
//! - [`PointMethod::PointsThenFill`]: the triangles, the lines and every point as a 1-pixel point
//!   with a depth buffer, then a fullscreen fill pass (`shaders/viewport_fill.wgsl`) gives each
//!   pixel the nearest point within the disc.
//!
//! They give the same picture, up to the compute path's depth quantisation and the rasterisers'
//! rules at triangle edges. On a software GPU a point primitive's setup, not its pixels, is what
//! a small splat costs, which the splat paths avoid. [`ViewportRenderer::paint`] copies the offscreen image into the caller's render pass,
//! whose viewport must be the widget's rectangle.
//!
//! The points are stored in a seeded shuffled order, so that any prefix is a uniform subsample:
//! [`ViewportFrame::point_budget`] draws only that many (level of detail while the camera moves). Rendering offscreen keeps the renderer independent of whether the
//! caller's pass has a depth buffer (egui's pass often has none), and lets
//! [`ViewportRenderer::read_rgba`] return exactly what the operator sees, for screenshots.
//!
//! Camera matrices are column-major `[[f32; 4]; 4]` (`m[column][row]`), mapping world
//! coordinates to wgpu clip space (depth in [0, 1]).

mod cpu;
mod over_points;
mod splat;
mod triangles;

use bytemuck::{Pod, Zeroable};
use cpu::CpuSplats;
use over_points::OverPoints;
use splat::{ComputeSplats, SplatScene, SplatTarget};
pub use triangles::ShadedTriangle;
use triangles::{TRIANGLES_WGSL, TriangleVertex, triangle_vertex_state, triangle_vertices};
use wgpu::util::DeviceExt as _;

/// The offscreen colour format; colours are written as given (display-encoded bytes).
pub const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// The depth format of the offscreen depth buffer.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

const POINTS_WGSL: &str = include_str!("../../shaders/viewport_points.wgsl");
const LINES_WGSL: &str = include_str!("../../shaders/viewport_lines.wgsl");
const BLIT_WGSL: &str = include_str!("../../shaders/viewport_blit.wgsl");
const FILL_WGSL: &str = include_str!("../../shaders/viewport_fill.wgsl");

/// The module of the triangle and line pipelines: `viewport_lines.wgsl` (the frame uniform,
/// the lines) with `viewport_triangles.wgsl` appended.
fn scene_source() -> String {
    format!("{LINES_WGSL}\n{TRIANGLES_WGSL}")
}

/// The WGSL modules of the viewport, by name (for validation tests), as the renderer builds them.
pub fn shader_sources() -> [(&'static str, String); 6] {
    [
        ("viewport_points.wgsl", POINTS_WGSL.to_owned()),
        (
            "viewport_lines.wgsl + viewport_triangles.wgsl",
            scene_source(),
        ),
        ("viewport_blit.wgsl", BLIT_WGSL.to_owned()),
        ("viewport_fill.wgsl", FILL_WGSL.to_owned()),
        ("viewport_splat.wgsl", splat::splat_source().to_owned()),
        (
            "viewport_lines.wgsl + viewport_triangles.wgsl + viewport_resolve.wgsl",
            over_points::resolve_source(),
        ),
    ]
}

/// The vertex attributes of a [`LineSegment`] instance (`vs_line`).
const LINE_ATTRIBUTES: [wgpu::VertexAttribute; 4] = wgpu::vertex_attr_array![
    0 => Float32x3, 1 => Float32x3, 2 => Unorm8x4, 3 => Float32
];

/// The colour target of the passes that draw into the offscreen image (no blending).
const OFFSCREEN_TARGETS: [Option<wgpu::ColorTargetState>; 1] = [Some(wgpu::ColorTargetState {
    format: OFFSCREEN_FORMAT,
    blend: None,
    write_mask: wgpu::ColorWrites::ALL,
})];

/// How triangles are assembled: lists, counter-clockwise in front, backs culled
/// ([`ShadedTriangle`]).
const TRIANGLE_PRIMITIVE: wgpu::PrimitiveState = wgpu::PrimitiveState {
    topology: wgpu::PrimitiveTopology::TriangleList,
    strip_index_format: None,
    front_face: wgpu::FrontFace::Ccw,
    cull_mode: Some(wgpu::Face::Back),
    unclipped_depth: false,
    polygon_mode: wgpu::PolygonMode::Fill,
    conservative: false,
};

/// The instance buffer of `vs_line`: one [`LineSegment`] per instance.
const LINE_BUFFERS: [Option<wgpu::VertexBufferLayout<'static>>; 1] =
    [Some(wgpu::VertexBufferLayout {
        array_stride: size_of::<LineSegment>() as u64,
        step_mode: wgpu::VertexStepMode::Instance,
        attributes: &LINE_ATTRIBUTES,
    })];

/// A 2D texture read by the fragment stage at `binding`.
fn fragment_texture(
    binding: u32,
    sample_type: wgpu::TextureSampleType,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type,
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

/// The vertex stage of a line pipeline: `vs_line` of `module` over [`LINE_BUFFERS`].
fn line_vertex_state(module: &wgpu::ShaderModule) -> wgpu::VertexState<'_> {
    wgpu::VertexState {
        module,
        entry_point: Some("vs_line"),
        compilation_options: Default::default(),
        buffers: &LINE_BUFFERS,
    }
}

/// The depth test of the scene passes: nearer or equal passes, and writes its depth.
fn scene_depth() -> Option<wgpu::DepthStencilState> {
    Some(wgpu::DepthStencilState {
        format: DEPTH_FORMAT,
        depth_write_enabled: Some(true),
        depth_compare: Some(wgpu::CompareFunction::LessEqual),
        stencil: wgpu::StencilState::default(),
        bias: wgpu::DepthBiasState::default(),
    })
}

/// A pass's line and triangle pipelines into the offscreen targets with the scene's depth
/// test: `module`'s line and triangle vertex stages and its fragment entries `fragments`
/// (lines, triangles), labelled "viewport lines" and "viewport triangles" with `label_suffix`.
fn line_and_triangle_pipelines(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
    fragments: [&str; 2],
    label_suffix: &str,
) -> [wgpu::RenderPipeline; 2] {
    let pipeline = |label: String, vertex, primitive, fragment_entry| {
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(&label),
            layout: Some(layout),
            vertex,
            primitive,
            depth_stencil: scene_depth(),
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module,
                entry_point: Some(fragment_entry),
                compilation_options: Default::default(),
                targets: &OFFSCREEN_TARGETS,
            }),
            multiview_mask: None,
            cache: None,
        })
    };
    let strip = wgpu::PrimitiveState {
        topology: wgpu::PrimitiveTopology::TriangleStrip,
        ..Default::default()
    };
    [
        pipeline(
            format!("viewport lines{label_suffix}"),
            line_vertex_state(module),
            strip,
            fragments[0],
        ),
        pipeline(
            format!("viewport triangles{label_suffix}"),
            triangle_vertex_state(module),
            TRIANGLE_PRIMITIVE,
            fragments[1],
        ),
    ]
}

/// A vertex buffer that grows to the largest contents written to it (by powers of two).
#[derive(Default)]
struct GrowingBuffer {
    buffer: Option<wgpu::Buffer>,
    capacity: u64,
}

impl GrowingBuffer {
    /// Writes `bytes` at the start, first replacing the buffer if it is too small.
    fn write(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, label: &str, bytes: &[u8]) {
        if bytes.is_empty() {
            return;
        }
        if self.buffer.is_none() || self.capacity < bytes.len() as u64 {
            let capacity = (bytes.len() as u64).next_power_of_two();
            self.buffer = Some(device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: capacity,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
            self.capacity = capacity;
        }
        if let Some(buffer) = &self.buffer {
            queue.write_buffer(buffer, 0, bytes);
        }
    }

    /// The buffer and `count` if `count` is not 0.
    fn drawn(&self, count: u32) -> Option<(&wgpu::Buffer, u32)> {
        self.buffer
            .as_ref()
            .filter(|_| count > 0)
            .map(|b| (b, count))
    }
}

/// How the viewport draws its points (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointMethod {
    /// The points' discs splatted, the triangles and lines rasterised, on the CPU and uploaded
    /// as an image.
    CpuSplats,
    /// Two compute passes write each point's disc into a key buffer and the winners' colours.
    ComputeSplats,
    /// 1-pixel point primitives with a depth buffer, then a fullscreen fill pass.
    PointsThenFill,
}

impl PointMethod {
    /// The faster method on `device`: the CPU splats on a software GPU (lavapipe, llvmpipe:
    /// there the GPU is the same CPU, and a point primitive or a compute invocation per point
    /// costs far more), the compute splats on a hardware GPU that has compute shaders, the CPU
    /// splats otherwise (e.g. WebGL2).
    pub fn for_device(device: &wgpu::Device) -> Self {
        if device.adapter_info().device_type == wgpu::DeviceType::Cpu {
            Self::CpuSplats
        } else if Self::compute_splats_supported(device) {
            Self::ComputeSplats
        } else {
            Self::CpuSplats
        }
    }

    /// Whether `device` runs [`Self::ComputeSplats`]: compute shaders with storage buffers and
    /// storage images, not on wgpu's GL backend (its storage images stayed empty on llvmpipe).
    pub fn compute_splats_supported(device: &wgpu::Device) -> bool {
        device.adapter_info().backend != wgpu::Backend::Gl && ComputeSplats::supported(device)
    }
}

/// The radius in whole pixels of a disc of the frame's point size: radius r covers the offsets
/// with dx^2 + dy^2 <= r^2 + r.
fn disc_radius_px(frame: &ViewportFrame) -> u32 {
    ((frame.point_size_pt * frame.pixels_per_point - 1.0) * 0.5)
        .round()
        .clamp(0.0, 16.0) as u32
}

/// Seed of the order in which points are stored (a prefix of it is a uniform subsample).
const POINT_ORDER_SEED: u64 = 0x7a67_7261_7370;

/// Where the viewport is painted: the caller's render pass attachments.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ViewportTarget {
    /// Colour format of the caller's render pass.
    pub colour_format: wgpu::TextureFormat,
    /// Depth format of the caller's render pass, if it has a depth attachment (the copy into the
    /// pass neither tests nor writes depth, but the pipeline must declare it).
    pub depth_format: Option<wgpu::TextureFormat>,
    /// MSAA sample count of the caller's render pass (1 without MSAA).
    pub sample_count: u32,
}

/// A line segment in world coordinates with a colour and a width in pixels.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct LineSegment {
    /// Start point.
    pub a: [f32; 3],
    /// End point.
    pub b: [f32; 3],
    /// RGBA8 colour (display-encoded).
    pub colour: [u8; 4],
    /// Width on screen in pixels (scaled by [`ViewportFrame::pixels_per_point`]).
    pub width_px: f32,
}

/// Per-frame parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewportFrame {
    /// World to wgpu clip space, column-major.
    pub clip_from_world: [[f32; 4]; 4],
    /// Size of the viewport in physical pixels.
    pub size_px: [u32; 2],
    /// Point diameter in logical points.
    pub point_size_pt: f32,
    /// Physical pixels per logical point (point sizes and line widths are scaled by it).
    pub pixels_per_point: f32,
    /// Background colour, RGBA in [0, 1] (display-encoded).
    pub background: [f32; 4],
    /// Draw at most this many points, a seeded uniform subsample (e.g. while the camera moves);
    /// `None` draws them all.
    pub point_budget: Option<u32>,
}

/// An RGBA8 image read back from the viewport.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ViewportImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major RGBA8 from the top-left pixel.
    pub rgba: Vec<u8>,
}

/// What can go wrong in the viewport.
#[derive(Debug, thiserror::Error)]
pub enum ViewportError {
    /// Positions and colours differ in length.
    #[error("{positions} positions but {colours} colours")]
    LengthMismatch {
        /// Number of positions.
        positions: usize,
        /// Number of colours.
        colours: usize,
    },
    /// Nothing has been drawn yet.
    #[error("the viewport has not been drawn yet")]
    NotDrawn,
    /// Reading the image back from the GPU failed.
    #[error("reading the viewport image back failed: {0}")]
    Readback(String),
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct FrameUniform {
    clip_from_world: [[f32; 4]; 4],
    viewport_px: [f32; 2],
    point_size_px: f32,
    line_scale: f32,
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct FillUniform {
    radius_px: [u32; 4],
    background: [f32; 4],
}

struct Offscreen {
    size: [u32; 2],
    /// Lines and 1-pixel points.
    scene_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    /// The filled image that is painted and read back.
    filled: wgpu::Texture,
    filled_view: wgpu::TextureView,
    fill_bind_group: wgpu::BindGroup,
    blit_bind_group: wgpu::BindGroup,
}

/// Draws points and line segments for an interactive viewport. See the module documentation.
pub struct ViewportRenderer {
    point_pipeline: wgpu::RenderPipeline,
    line_pipeline: wgpu::RenderPipeline,
    triangle_pipeline: wgpu::RenderPipeline,
    blit_pipeline: wgpu::RenderPipeline,
    fill_pipeline: wgpu::RenderPipeline,
    /// The fill for radius 1 (unrolled).
    fill_3x3_pipeline: wgpu::RenderPipeline,
    /// The fill radius of the last frame.
    fill_radius_px: u32,
    frame_buffer: wgpu::Buffer,
    frame_bind_group: wgpu::BindGroup,
    blit_layout: wgpu::BindGroupLayout,
    fill_layout: wgpu::BindGroupLayout,
    fill_buffer: wgpu::Buffer,
    sampler: wgpu::Sampler,
    positions: Option<wgpu::Buffer>,
    colours: Option<wgpu::Buffer>,
    point_count: u32,
    /// The stored order: `order[slot]` is the index of the point stored at `slot`.
    order: Vec<u32>,
    points_drawn: u32,
    lines: GrowingBuffer,
    line_count: u32,
    /// Three [`TriangleVertex`] per triangle.
    triangles: GrowingBuffer,
    triangle_count: u32,
    offscreen: Option<Offscreen>,
    uploads: u64,
    /// The points' bounding box (min and max corners), while there are points.
    bounds: Option<[[f32; 3]; 2]>,
    /// The compute-splat path, when it is the method.
    compute: Option<ComputeSplats>,
    /// The CPU-splat path, when it is the method.
    cpu: Option<CpuSplats>,
    /// The triangles and lines over the compute splats.
    over_points: Option<OverPoints>,
}

impl ViewportRenderer {
    /// Creates the pipelines for painting into a pass described by `target`, drawing points with
    /// [`PointMethod::for_device`].
    pub fn new(device: &wgpu::Device, target: ViewportTarget) -> Self {
        Self::with_method(device, target, PointMethod::for_device(device))
    }

    /// Like [`Self::new`] with a chosen [`PointMethod`] (e.g. to compare them); `device` must
    /// support [`PointMethod::ComputeSplats`] if it is chosen.
    pub fn with_method(device: &wgpu::Device, target: ViewportTarget, method: PointMethod) -> Self {
        let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewport frame"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let blit_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewport blit"),
            entries: &[
                fragment_texture(0, wgpu::TextureSampleType::Float { filterable: true }),
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let fill_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewport fill"),
            entries: &[
                fragment_texture(0, wgpu::TextureSampleType::Float { filterable: false }),
                fragment_texture(1, wgpu::TextureSampleType::Depth),
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let fill_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("viewport fill"),
            size: size_of::<FillUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let fill_pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("viewport fill"),
            bind_group_layouts: &[Some(&fill_layout)],
            immediate_size: 0,
        });
        let fill_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("viewport_fill.wgsl"),
            source: wgpu::ShaderSource::Wgsl(FILL_WGSL.into()),
        });
        let fill_pipeline = |entry_point| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("viewport fill"),
                layout: Some(&fill_pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &fill_module,
                    entry_point: Some("vs_fill"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                primitive: wgpu::PrimitiveState::default(),
                depth_stencil: None,
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &fill_module,
                    entry_point: Some(entry_point),
                    compilation_options: Default::default(),
                    targets: &OFFSCREEN_TARGETS,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let fill_3x3_pipeline = fill_pipeline("fs_fill_3x3");
        let fill_pipeline = fill_pipeline("fs_fill");
        let frame_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("viewport frame"),
            size: size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("viewport frame"),
            layout: &frame_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: frame_buffer.as_entire_binding(),
            }],
        });
        let scene_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("viewport scene"),
            bind_group_layouts: &[Some(&frame_layout)],
            immediate_size: 0,
        });
        let blit_pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("viewport blit"),
            bind_group_layouts: &[Some(&blit_layout)],
            immediate_size: 0,
        });
        let points_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("viewport_points.wgsl"),
            source: wgpu::ShaderSource::Wgsl(POINTS_WGSL.into()),
        });
        let scene_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("viewport_lines.wgsl + viewport_triangles.wgsl"),
            source: wgpu::ShaderSource::Wgsl(scene_source().into()),
        });
        let blit_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("viewport_blit.wgsl"),
            source: wgpu::ShaderSource::Wgsl(BLIT_WGSL.into()),
        });
        let point_attributes = [wgpu::VertexAttribute {
            format: wgpu::VertexFormat::Float32x3,
            offset: 0,
            shader_location: 0,
        }];
        let colour_attributes = [wgpu::VertexAttribute {
            format: wgpu::VertexFormat::Unorm8x4,
            offset: 0,
            shader_location: 1,
        }];
        let point_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("viewport points"),
            layout: Some(&scene_layout),
            vertex: wgpu::VertexState {
                module: &points_module,
                entry_point: Some("vs_point"),
                compilation_options: Default::default(),
                buffers: &[
                    Some(wgpu::VertexBufferLayout {
                        array_stride: 12,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &point_attributes,
                    }),
                    Some(wgpu::VertexBufferLayout {
                        array_stride: 4,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &colour_attributes,
                    }),
                ],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::PointList,
                ..Default::default()
            },
            depth_stencil: scene_depth(),
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &points_module,
                entry_point: Some("fs_point"),
                compilation_options: Default::default(),
                targets: &OFFSCREEN_TARGETS,
            }),
            multiview_mask: None,
            cache: None,
        });
        let [line_pipeline, triangle_pipeline] = line_and_triangle_pipelines(
            device,
            &scene_layout,
            &scene_module,
            ["fs_line", "fs_triangle"],
            "",
        );
        let blit_entry = if target.colour_format.is_srgb() {
            "fs_blit_srgb"
        } else {
            "fs_blit"
        };
        let blit_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("viewport blit"),
            layout: Some(&blit_pipeline_layout),
            vertex: wgpu::VertexState {
                module: &blit_module,
                entry_point: Some("vs_blit"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: target.depth_format.map(|format| wgpu::DepthStencilState {
                format,
                depth_write_enabled: Some(false),
                depth_compare: Some(wgpu::CompareFunction::Always),
                stencil: wgpu::StencilState::default(),
                bias: wgpu::DepthBiasState::default(),
            }),
            multisample: wgpu::MultisampleState {
                count: target.sample_count.max(1),
                ..Default::default()
            },
            fragment: Some(wgpu::FragmentState {
                module: &blit_module,
                entry_point: Some(blit_entry),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: target.colour_format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("viewport blit"),
            mag_filter: wgpu::FilterMode::Nearest,
            min_filter: wgpu::FilterMode::Nearest,
            ..Default::default()
        });
        let compute = (method == PointMethod::ComputeSplats).then(|| ComputeSplats::new(device));
        let cpu = (method == PointMethod::CpuSplats).then(CpuSplats::default);
        let over_points =
            (method == PointMethod::ComputeSplats).then(|| OverPoints::new(device, &frame_layout));
        tracing::debug!(?target, ?method, "viewport renderer created");
        Self {
            point_pipeline,
            line_pipeline,
            triangle_pipeline,
            blit_pipeline,
            fill_pipeline,
            fill_3x3_pipeline,
            fill_radius_px: 0,
            frame_buffer,
            frame_bind_group,
            blit_layout,
            fill_layout,
            fill_buffer,
            sampler,
            positions: None,
            colours: None,
            point_count: 0,
            order: Vec::new(),
            points_drawn: 0,
            lines: GrowingBuffer::default(),
            line_count: 0,
            triangles: GrowingBuffer::default(),
            triangle_count: 0,
            offscreen: None,
            uploads: 0,
            bounds: None,
            compute,
            cpu,
            over_points,
        }
    }

    /// How this renderer draws its points.
    pub fn method(&self) -> PointMethod {
        if self.compute.is_some() {
            PointMethod::ComputeSplats
        } else if self.cpu.is_some() {
            PointMethod::CpuSplats
        } else {
            PointMethod::PointsThenFill
        }
    }

    /// Uploads a new point cloud (positions in world coordinates and RGBA8 colours, one per
    /// point). Call once per object, not per frame.
    pub fn set_points(
        &mut self,
        device: &wgpu::Device,
        positions: &[[f32; 3]],
        colours: &[[u8; 4]],
    ) -> Result<(), ViewportError> {
        if positions.len() != colours.len() {
            return Err(ViewportError::LengthMismatch {
                positions: positions.len(),
                colours: colours.len(),
            });
        }
        self.point_count = positions.len() as u32;
        if let Some(compute) = &mut self.compute {
            compute.bindings_replaced();
        }
        if positions.is_empty() {
            self.positions = None;
            self.colours = None;
            self.bounds = None;
            self.order.clear();
            return Ok(());
        }
        self.bounds = Some(positions.iter().fold(
            [[f32::INFINITY; 3], [f32::NEG_INFINITY; 3]],
            |[lo, hi], p| {
                [
                    [0, 1, 2].map(|i| lo[i].min(p[i])),
                    [0, 1, 2].map(|i| hi[i].max(p[i])),
                ]
            },
        ));
        self.order = shuffled_order(positions.len(), POINT_ORDER_SEED);
        let stored: Vec<[f32; 3]> = self.order.iter().map(|&i| positions[i as usize]).collect();
        let stored_colours: Vec<[u8; 4]> =
            self.order.iter().map(|&i| colours[i as usize]).collect();
        self.uploads += 1;
        if let Some(cpu) = &mut self.cpu {
            cpu.set_points(stored, stored_colours);
            return Ok(());
        }
        self.positions = Some(
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("viewport positions"),
                contents: bytemuck::cast_slice(&stored),
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::STORAGE,
            }),
        );
        self.colours = Some(
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("viewport colours"),
                contents: bytemuck::cast_slice(&stored_colours),
                usage: wgpu::BufferUsages::VERTEX
                    | wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_DST,
            }),
        );
        Ok(())
    }

    /// Replaces the colours of the current points (same count as uploaded).
    pub fn set_point_colours(
        &mut self,
        queue: &wgpu::Queue,
        colours: &[[u8; 4]],
    ) -> Result<(), ViewportError> {
        if colours.len() != self.point_count as usize {
            return Err(ViewportError::LengthMismatch {
                positions: self.point_count as usize,
                colours: colours.len(),
            });
        }
        if let Some(cpu) = &mut self.cpu {
            cpu.set_colours(self.order.iter().map(|&i| colours[i as usize]).collect());
            self.uploads += 1;
        } else if let Some(buffer) = &self.colours {
            let stored: Vec<[u8; 4]> = self.order.iter().map(|&i| colours[i as usize]).collect();
            queue.write_buffer(buffer, 0, bytemuck::cast_slice(&stored));
            self.uploads += 1;
        }
        Ok(())
    }

    /// Replaces the line segments (grid, axes, glyphs).
    pub fn set_lines(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, lines: &[LineSegment]) {
        self.line_count = lines.len() as u32;
        if let Some(cpu) = &mut self.cpu {
            cpu.set_lines(lines);
            self.uploads += 1;
            return;
        }
        self.lines
            .write(device, queue, "viewport lines", bytemuck::cast_slice(lines));
        self.uploads += 1;
    }

    /// Replaces the shaded triangles (the grasps' hand models).
    pub fn set_triangles(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        triangles: &[ShadedTriangle],
    ) {
        self.triangle_count = triangles.len() as u32;
        self.uploads += 1;
        if let Some(cpu) = &mut self.cpu {
            cpu.set_triangles(triangles);
            return;
        }
        let vertices = triangle_vertices(triangles);
        self.triangles.write(
            device,
            queue,
            "viewport triangles",
            bytemuck::cast_slice(&vertices),
        );
    }

    /// Number of points uploaded.
    pub fn point_count(&self) -> u32 {
        self.point_count
    }

    /// Number of points drawn by the last [`Self::prepare`] (fewer than uploaded under a
    /// [`ViewportFrame::point_budget`]).
    pub fn points_drawn(&self) -> u32 {
        self.points_drawn
    }

    /// Number of line segments uploaded.
    pub fn line_count(&self) -> u32 {
        self.line_count
    }

    /// Number of triangles uploaded.
    pub fn triangle_count(&self) -> u32 {
        self.triangle_count
    }

    /// How many times scene data has been sent to the GPU (points, colours, triangles or
    /// lines); a frame
    /// without a scene change does not increase it.
    pub fn upload_count(&self) -> u64 {
        self.uploads
    }

    /// Draws the scene offscreen for this frame, recording into `encoder` (submitted before the
    /// caller's pass that [`Self::paint`] draws into).
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        frame: &ViewportFrame,
    ) {
        let size = [frame.size_px[0].max(1), frame.size_px[1].max(1)];
        if self.offscreen.as_ref().map(|o| o.size) != Some(size) {
            self.offscreen = Some(self.create_offscreen(device, size));
        }
        let uniform = FrameUniform {
            clip_from_world: frame.clip_from_world,
            viewport_px: [size[0] as f32, size[1] as f32],
            point_size_px: frame.point_size_pt * frame.pixels_per_point,
            line_scale: frame.pixels_per_point,
        };
        queue.write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(&uniform));
        let radius_px = disc_radius_px(frame);
        let drawn = frame
            .point_budget
            .map_or(self.point_count, |b| b.min(self.point_count));
        self.points_drawn = drawn;
        self.fill_radius_px = radius_px;
        let fill = FillUniform {
            radius_px: [radius_px, drawn, size[0], size[1]],
            background: frame.background,
        };
        queue.write_buffer(&self.fill_buffer, 0, bytemuck::bytes_of(&fill));
        let Some(offscreen) = &self.offscreen else {
            return;
        };
        if let Some(cpu) = &mut self.cpu {
            cpu.record(queue, frame, drawn, &offscreen.filled);
            return;
        }
        if let Some(over_points) = &self.over_points {
            let scene = SplatScene {
                positions: self.positions.as_ref(),
                colours: self.colours.as_ref(),
                point_count: self.point_count,
                drawn,
                bounds: self.bounds,
                triangles: self.triangles.drawn(3 * self.triangle_count),
                lines: self.lines.drawn(self.line_count),
                frame_bind_group: &self.frame_bind_group,
            };
            let target = SplatTarget {
                size,
                colour: &offscreen.filled_view,
                depth: &offscreen.depth_view,
            };
            if let Some(compute) = &mut self.compute {
                compute.record(device, queue, encoder, frame, &scene, &target, over_points);
            }
            return;
        }
        let [r, g, b, _] = frame.background.map(f64::from);
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("viewport scene"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &offscreen.scene_view,
                    resolve_target: None,
                    depth_slice: None,
                    ops: wgpu::Operations {
                        // Alpha 0: not a point pixel.
                        load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 0.0 }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &offscreen.depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                ..Default::default()
            });
            pass.set_bind_group(0, &self.frame_bind_group, &[]);
            if let Some((vertices, count)) = self.triangles.drawn(3 * self.triangle_count) {
                pass.set_pipeline(&self.triangle_pipeline);
                let used = u64::from(count) * size_of::<TriangleVertex>() as u64;
                pass.set_vertex_buffer(0, vertices.slice(..used));
                pass.draw(0..count, 0..1);
            }
            if let Some((lines, count)) = self.lines.drawn(self.line_count) {
                pass.set_pipeline(&self.line_pipeline);
                let used = u64::from(count) * size_of::<LineSegment>() as u64;
                pass.set_vertex_buffer(0, lines.slice(..used));
                pass.draw(0..4, 0..count);
            }
            if let (Some(positions), Some(colours), true) =
                (&self.positions, &self.colours, drawn > 0)
            {
                pass.set_pipeline(&self.point_pipeline);
                pass.set_vertex_buffer(0, positions.slice(..u64::from(drawn) * 12));
                pass.set_vertex_buffer(1, colours.slice(..u64::from(drawn) * 4));
                pass.draw(0..drawn, 0..1);
            }
        }
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("viewport fill"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &offscreen.filled_view,
                resolve_target: None,
                depth_slice: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store: wgpu::StoreOp::Store,
                },
            })],
            ..Default::default()
        });
        pass.set_pipeline(if self.fill_radius_px == 1 {
            &self.fill_3x3_pipeline
        } else {
            &self.fill_pipeline
        });
        pass.set_bind_group(0, &offscreen.fill_bind_group, &[]);
        pass.draw(0..3, 0..1);
    }

    /// Copies the frame drawn by [`Self::prepare`] into `render_pass`, whose viewport must be set
    /// to the widget's rectangle.
    pub fn paint(&self, render_pass: &mut wgpu::RenderPass<'static>) {
        if let Some(offscreen) = &self.offscreen {
            render_pass.set_pipeline(&self.blit_pipeline);
            render_pass.set_bind_group(0, &offscreen.blit_bind_group, &[]);
            render_pass.draw(0..3, 0..1);
        }
    }

    /// Reads back the last frame drawn by [`Self::prepare`] (blocks until the GPU is done).
    pub fn read_rgba(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
    ) -> Result<ViewportImage, ViewportError> {
        let offscreen = self.offscreen.as_ref().ok_or(ViewportError::NotDrawn)?;
        read_texture_rgba8(device, queue, &offscreen.filled)
    }

    fn create_offscreen(&self, device: &wgpu::Device, size: [u32; 2]) -> Offscreen {
        let extent = wgpu::Extent3d {
            width: size[0],
            height: size[1],
            depth_or_array_layers: 1,
        };
        let texture = |label, format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: extent,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let drawn_and_read =
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING;
        let scene = texture("viewport scene", OFFSCREEN_FORMAT, drawn_and_read);
        let depth = texture("viewport depth", DEPTH_FORMAT, drawn_and_read);
        let filled = texture(
            "viewport colour",
            OFFSCREEN_FORMAT,
            drawn_and_read
                | wgpu::TextureUsages::COPY_SRC
                | match self.method() {
                    PointMethod::ComputeSplats => wgpu::TextureUsages::STORAGE_BINDING,
                    PointMethod::CpuSplats => wgpu::TextureUsages::COPY_DST,
                    PointMethod::PointsThenFill => wgpu::TextureUsages::empty(),
                },
        );
        let scene_view = scene.create_view(&wgpu::TextureViewDescriptor::default());
        let depth_view = depth.create_view(&wgpu::TextureViewDescriptor::default());
        let filled_view = filled.create_view(&wgpu::TextureViewDescriptor::default());
        let fill_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("viewport fill"),
            layout: &self.fill_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&scene_view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&depth_view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: self.fill_buffer.as_entire_binding(),
                },
            ],
        });
        let blit_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("viewport blit"),
            layout: &self.blit_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&filled_view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
            ],
        });
        Offscreen {
            size,
            scene_view,
            depth_view,
            filled,
            filled_view,
            fill_bind_group,
            blit_bind_group,
        }
    }
}

/// `0..n` in a seeded random order (Fisher-Yates with SplitMix64).
fn shuffled_order(n: usize, seed: u64) -> Vec<u32> {
    let mut state = seed;
    let mut next = move || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let mut order: Vec<u32> = (0..n as u32).collect();
    for i in (1..n).rev() {
        let j = (next() % (i as u64 + 1)) as usize;
        order.swap(i, j);
    }
    order
}

/// Reads an RGBA8 texture back into memory (blocking).
pub fn read_texture_rgba8(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
) -> Result<ViewportImage, ViewportError> {
    let (width, height) = (texture.width(), texture.height());
    let unpadded = width as usize * 4;
    let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT as usize;
    let padded = unpadded.div_ceil(align) * align;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("viewport readback"),
        size: (padded * height as usize) as u64,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("viewport readback"),
    });
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded as u32),
                rows_per_image: None,
            },
        },
        wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
    );
    let submission = queue.submit(std::iter::once(encoder.finish()));
    let (sender, receiver) = std::sync::mpsc::channel();
    buffer
        .slice(..)
        .map_async(wgpu::MapMode::Read, move |r| drop(sender.send(r)));
    device
        .poll(wgpu::PollType::Wait {
            submission_index: Some(submission),
            timeout: Some(std::time::Duration::from_secs(30)),
        })
        .map_err(|e| ViewportError::Readback(e.to_string()))?;
    receiver
        .recv()
        .map_err(|e| ViewportError::Readback(e.to_string()))?
        .map_err(|e| ViewportError::Readback(e.to_string()))?;
    let mapped = buffer
        .slice(..)
        .get_mapped_range()
        .map_err(|e| ViewportError::Readback(e.to_string()))?;
    let mut rgba = Vec::with_capacity(unpadded * height as usize);
    for row in mapped.chunks_exact(padded) {
        rgba.extend_from_slice(&row[..unpadded]);
    }
    Ok(ViewportImage {
        width,
        height,
        rgba,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viewport_shaders_validate() {
        for (name, source) in shader_sources() {
            let module = naga::front::wgsl::parse_str(&source)
                .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&source)));
            naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::empty(),
            )
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}: {e:?}"));
        }
    }

    #[test]
    fn line_segment_layout_matches_the_shader() {
        assert_eq!(size_of::<LineSegment>(), 32);
        assert_eq!(size_of::<FrameUniform>(), 80);
        assert_eq!(size_of::<FillUniform>(), 32);
    }

    #[test]
    fn the_stored_order_is_a_seeded_permutation() {
        let order = shuffled_order(1000, POINT_ORDER_SEED);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..1000).collect::<Vec<u32>>());
        assert_eq!(order, shuffled_order(1000, POINT_ORDER_SEED));
        assert_ne!(order[..10], sorted[..10]);
        // A prefix is spread over the whole range, not clustered at its start.
        let prefix_mean = order[..100].iter().map(|&i| f64::from(i)).sum::<f64>() / 100.0;
        assert!((prefix_mean - 500.0).abs() < 100.0, "{prefix_mean}");
    }
}
