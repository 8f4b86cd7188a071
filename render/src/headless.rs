//! Offscreen rendering of a point cloud into RGBA, depth and point-id images.
//!
//! Two methods draw the same picture, [`SplatMethod`]:
//!
//! - [`SplatMethod::PointsThenFill`] (the default on a software rasteriser), on the CPU
//!   (`fill.rs`): a visibility pass
//!   keeps, per pixel, the nearest point that falls in it (a 1-pixel point with a depth test),
//!   then a screen-space fill gives each pixel the nearest of those within a square window of the
//!   splat's area, and shades it. This is a render of flat square splats with one depth test, at
//!   a cost that does not grow with the splat size. On lavapipe the same visibility pass as GPU
//!   point primitives, with its readback, alone takes longer than this whole method.
//! - [`SplatMethod::RoundSplats`] (the default on a hardware GPU): each point is drawn as a round, screen-aligned splat at its own
//!   depth (`shaders/splat_points.wgsl`) into three targets at once: shaded colour (RGBA8), point
//!   id (R32Uint, id + 1 so that 0 is empty) and depth in metres (the f32 bits in an R32Uint
//!   target), with one depth test for all three. On a software GPU its fragment work (each pixel
//!   covered by about 30 splats per surface layer) makes it about ten times slower.
//!
//! Either way the id and depth at a pixel belong to the splat nearest to the camera there.
//!
//! The pipelines are built once per [`HeadlessRenderer`]; render targets and readback buffers are
//! cached per image size, the point buffers grow as needed and are uploaded once per call.
//! [`HeadlessRenderer::render_many`] draws several cameras of one cloud in one submission.

use crate::adapter::{GpuContext, RenderError};
use crate::fill;
use std::sync::Mutex;

/// Point id of a pixel where no point is visible.
pub const NO_POINT: u32 = u32::MAX;

/// Colour of points when the cloud has none (RGBA8): a neutral light grey, so that shading alone
/// separates the parts.
pub const DEFAULT_POINT_RGBA: [u8; 4] = [214, 208, 198, 255];

/// Colour of pixels where no point is visible (RGBA8, opaque white).
pub const BACKGROUND_RGBA: [u8; 4] = [255, 255, 255, 255];

/// How [`HeadlessRenderer`] draws the splats (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SplatMethod {
    /// One-pixel points and a square min-depth fill, on the CPU (`fill.rs`).
    #[default]
    PointsThenFill,
    /// Round splats with a discarding fragment shader, all on the GPU.
    RoundSplats,
}

impl SplatMethod {
    /// The faster method on `adapter`: the CPU fill where the GPU is a software rasteriser
    /// (lavapipe, llvmpipe: there it is about 18 times faster), the round splats on a hardware
    /// GPU, whose fragment work is cheap.
    pub fn for_adapter(adapter: &crate::adapter::AdapterSummary) -> Self {
        if adapter.is_software() {
            Self::PointsThenFill
        } else {
            Self::RoundSplats
        }
    }
}

/// A point cloud to render: plain slices in the object frame (metres). The id of a point is its
/// index in `positions`.
#[derive(Clone, Copy, Debug)]
pub struct SplatCloud<'a> {
    /// Point positions.
    pub positions: &'a [[f32; 3]],
    /// Unit normals, one per point (used for shading; the sign does not matter).
    pub normals: &'a [[f32; 3]],
    /// RGBA8 colours, one per point; [`DEFAULT_POINT_RGBA`] when `None`.
    pub colors: Option<&'a [[u8; 4]]>,
    /// Splat radius in metres, e.g. from [`splat_radius_for`]. Round splats are never drawn
    /// smaller than 0.75 px; [`SplatMethod::PointsThenFill`] draws squares of the same area, in
    /// whole pixels (a radius under 0.56 px covers each point's own pixel only).
    pub splat_radius_m: f32,
    /// Whether the normals are outward (e.g. sampled from a consistently wound mesh): splats that
    /// clearly face away from the camera (cosine below -0.25) are then skipped, which halves the
    /// work for closed surfaces. Leave `false` for normals of unknown sign.
    pub cull_back_facing: bool,
}

/// An orthographic camera as plain data.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SplatCamera {
    /// wgpu clip space (depth 0..1 from near to far) from the object frame, column-major
    /// (`clip_from_object[column][row]`).
    pub clip_from_object: [[f32; 4]; 4],
    /// Rigid camera frame from the object frame, column-major; the camera looks along its -z,
    /// x to the right of the image, y up.
    pub camera_from_object: [[f32; 4]; 4],
    /// Size of a pixel in metres (orthographic: the same everywhere).
    pub metres_per_pixel: f32,
    /// Near clip distance (metres in front of the camera); also where the depth cue starts.
    pub near_m: f32,
    /// Far clip distance; also where the depth cue is darkest.
    pub far_m: f32,
}

/// One rendered image, row-major from the top-left pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderedImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// RGBA8, `width * height * 4` bytes; [`BACKGROUND_RGBA`] where empty.
    pub rgba: Vec<u8>,
    /// Depth in metres in front of the camera; `f32::INFINITY` where empty.
    pub depth_m: Vec<f32>,
    /// Index of the visible point; [`NO_POINT`] where empty.
    pub point_id: Vec<u32>,
}

/// The splat radius that closes the surface of a uniformly sampled cloud: 3 times the mean
/// distance from a point to its nearest neighbour, which leaves under 0.1 % of a randomly sampled
/// surface uncovered (a point of the surface is missed by all splats with probability
/// `exp(-pi * 3^2 / 4)` for Poisson sampling, where the mean spacing is `0.5 / sqrt(density)`).
///
/// The spacing is measured on up to 4,096 evenly strided query points against all points, with a
/// uniform grid; 0 for fewer than two distinct points.
pub fn splat_radius_for(positions: &[[f32; 3]]) -> f32 {
    3.0 * mean_nearest_neighbour_distance(positions, 4096)
}

/// Mean distance from up to `max_queries` evenly strided points to their nearest other point.
pub fn mean_nearest_neighbour_distance(positions: &[[f32; 3]], max_queries: usize) -> f32 {
    let finite: Vec<[f32; 3]> = positions
        .iter()
        .copied()
        .filter(|p| p.iter().all(|c| c.is_finite()))
        .collect();
    if finite.len() < 2 || max_queries == 0 {
        return 0.0;
    }
    let (lo, hi) = finite.iter().fold(
        ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]),
        |(mut lo, mut hi), p| {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
            (lo, hi)
        },
    );
    let extent: [f32; 3] = std::array::from_fn(|k| hi[k] - lo[k]);
    let diagonal = extent.iter().map(|e| e * e).sum::<f32>().sqrt();
    if diagonal <= 0.0 {
        return 0.0;
    }
    // Cells of about the expected spacing of a surface sampling: area ~ diagonal^2, so about
    // 2 points per cell on average for a surface.
    let cell = (diagonal / (finite.len() as f32).sqrt()).max(diagonal * 1e-5);
    let dims: [usize; 3] = std::array::from_fn(|k| ((extent[k] / cell) as usize + 1).min(1 << 10));
    let cell_of = |p: &[f32; 3]| -> [usize; 3] {
        std::array::from_fn(|k| (((p[k] - lo[k]) / cell) as usize).min(dims[k] - 1))
    };
    let key = |c: [usize; 3]| (c[0] * dims[1] + c[1]) * dims[2] + c[2];
    let mut order: Vec<(usize, u32)> = finite
        .iter()
        .enumerate()
        .map(|(i, p)| (key(cell_of(p)), i as u32))
        .collect();
    order.sort_unstable();
    let keys: Vec<usize> = order.iter().map(|(k, _)| *k).collect();
    let cell_points = |k: usize| -> &[(usize, u32)] {
        let start = keys.partition_point(|&x| x < k);
        let end = keys.partition_point(|&x| x <= k);
        &order[start..end]
    };
    let stride = finite.len().div_ceil(max_queries).max(1);
    let mut sum = 0.0f64;
    let mut count = 0usize;
    for qi in (0..finite.len()).step_by(stride) {
        let q = finite[qi];
        let c = cell_of(&q);
        let mut best = f32::INFINITY;
        // Grow the searched shell of cells until the nearest found lies inside it.
        for ring in 0usize.. {
            let lo_c: [usize; 3] = std::array::from_fn(|k| c[k].saturating_sub(ring));
            let hi_c: [usize; 3] = std::array::from_fn(|k| (c[k] + ring).min(dims[k] - 1));
            for x in lo_c[0]..=hi_c[0] {
                for y in lo_c[1]..=hi_c[1] {
                    for z in lo_c[2]..=hi_c[2] {
                        let on_shell = [x, y, z]
                            .iter()
                            .zip(c.iter())
                            .any(|(&a, &b)| a.abs_diff(b) == ring);
                        if !on_shell {
                            continue;
                        }
                        for &(_, j) in cell_points(key([x, y, z])) {
                            if j as usize == qi {
                                continue;
                            }
                            let p = finite[j as usize];
                            let d2 = (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f32>();
                            best = best.min(d2);
                        }
                    }
                }
            }
            let covered = ring as f32 * cell;
            let whole_grid = (0..3).all(|k| lo_c[k] == 0 && hi_c[k] == dims[k] - 1);
            if (best.is_finite() && best.sqrt() <= covered) || whole_grid {
                break;
            }
        }
        if best.is_finite() {
            sum += f64::from(best.sqrt());
            count += 1;
        }
    }
    if count == 0 {
        0.0
    } else {
        (sum / count as f64) as f32
    }
}

const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const ID_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
/// Depth in metres as f32 bits in an integer target: `R32Float` is not renderable on every
/// backend (wgpu's GL backend), `R32Uint` is.
const DEPTH_M_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
const DEPTH_TEST_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Every target has 4 bytes per pixel.
const BYTES_PER_PIXEL: u32 = 4;
/// Size of one view's uniforms in the uniform buffer (std140 layout of `ViewUniforms`).
const UNIFORM_SIZE: u64 = 2 * 64 + 4 * 16;

/// Uniforms of one view, matching `ViewUniforms` in `shaders/splat_points.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ViewUniforms {
    clip_from_object: [[f32; 4]; 4],
    camera_from_object: [[f32; 4]; 4],
    splat_offset_x: [f32; 4],
    splat_offset_y: [f32; 4],
    depth_range: [f32; 4],
    base_color: [f32; 4],
}

/// Render targets of one size.
struct Targets {
    width: u32,
    height: u32,
    color: wgpu::TextureView,
    color_texture: wgpu::Texture,
    id: wgpu::TextureView,
    id_texture: wgpu::Texture,
    depth_m: wgpu::TextureView,
    depth_m_texture: wgpu::Texture,
    depth_test: wgpu::TextureView,
    /// One readback buffer per view slot: colour, id and depth one after the other.
    readback: Vec<wgpu::Buffer>,
}

impl Targets {
    fn padded_row_bytes(&self) -> u32 {
        padded_row_bytes(self.width)
    }

    fn plane_bytes(&self) -> u64 {
        u64::from(self.padded_row_bytes()) * u64::from(self.height)
    }
}

/// The per-call buffers, grown as needed.
struct PointBuffers {
    capacity: u64,
    positions: wgpu::Buffer,
    normals: wgpu::Buffer,
    colors: wgpu::Buffer,
}

struct Uniforms {
    slots: u64,
    buffer: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

#[derive(Default)]
struct Cache {
    targets: Option<Targets>,
    points: Option<PointBuffers>,
    uniforms: Option<Uniforms>,
}

/// Renders point clouds offscreen; see the module docs. Build one per device and reuse it.
pub struct HeadlessRenderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    method: SplatMethod,
    pipeline: wgpu::RenderPipeline,
    bind_group_layout: wgpu::BindGroupLayout,
    uniform_stride: u64,
    max_size: u32,
    cache: Mutex<Cache>,
}

impl std::fmt::Debug for HeadlessRenderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HeadlessRenderer")
            .field("method", &self.method)
            .field("max_size", &self.max_size)
            .finish_non_exhaustive()
    }
}

/// The WGSL source of the splat shader.
pub const SPLAT_SHADER_WGSL: &str = include_str!("../../shaders/splat_points.wgsl");

impl HeadlessRenderer {
    /// Builds the shaders and pipelines on the context's device; draws with the method for its
    /// adapter ([`SplatMethod::for_adapter`]).
    pub fn new(context: &GpuContext) -> Result<Self, RenderError> {
        Self::with_method(context, SplatMethod::for_adapter(&context.info))
    }

    /// As [`Self::new`], drawing with `method`.
    pub fn with_method(context: &GpuContext, method: SplatMethod) -> Result<Self, RenderError> {
        let device = context.device.clone();
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("splat_points.wgsl"),
            source: wgpu::ShaderSource::Wgsl(SPLAT_SHADER_WGSL.into()),
        });
        let bind_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("splat view uniforms"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: true,
                    min_binding_size: wgpu::BufferSize::new(UNIFORM_SIZE),
                },
                count: None,
            }],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("splat"),
            bind_group_layouts: &[Some(&bind_group_layout)],
            immediate_size: 0,
        });
        let vertex_buffers = [
            Some(wgpu::VertexBufferLayout {
                array_stride: 12,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3],
            }),
            Some(wgpu::VertexBufferLayout {
                array_stride: 12,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &wgpu::vertex_attr_array![1 => Float32x3],
            }),
            Some(wgpu::VertexBufferLayout {
                array_stride: 4,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &wgpu::vertex_attr_array![2 => Unorm8x4],
            }),
        ];
        let target = |format| {
            Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })
        };
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("splat"),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_splat"),
                compilation_options: Default::default(),
                buffers: &vertex_buffers,
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleStrip,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_TEST_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_splat"),
                compilation_options: Default::default(),
                targets: &[
                    target(COLOR_FORMAT),
                    target(ID_FORMAT),
                    target(DEPTH_M_FORMAT),
                ],
            }),
            multiview_mask: None,
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(RenderError::Gpu(format!(
                "building the splat pipeline on {}: {e}",
                context.info
            )));
        }
        let limits = device.limits();
        let uniform_stride =
            UNIFORM_SIZE.next_multiple_of(u64::from(limits.min_uniform_buffer_offset_alignment));
        Ok(Self {
            max_size: limits.max_texture_dimension_2d,
            device,
            queue: context.queue.clone(),
            method,
            pipeline,
            bind_group_layout,
            uniform_stride,
            cache: Mutex::new(Cache::default()),
        })
    }

    /// How this renderer draws.
    pub fn method(&self) -> SplatMethod {
        self.method
    }

    /// The largest image side this device can render.
    pub fn max_size(&self) -> u32 {
        self.max_size
    }

    /// Renders one view of `cloud`.
    pub fn render(
        &self,
        cloud: &SplatCloud<'_>,
        camera: &SplatCamera,
        width: u32,
        height: u32,
    ) -> Result<RenderedImage, RenderError> {
        let mut images = self.render_many(cloud, std::slice::from_ref(camera), width, height)?;
        images
            .pop()
            .ok_or_else(|| RenderError::Gpu("no image came back".to_owned()))
    }

    /// Renders `cloud` from every camera in one submission (the points are uploaded once), all at
    /// the same size; one image per camera, in order.
    pub fn render_many(
        &self,
        cloud: &SplatCloud<'_>,
        cameras: &[SplatCamera],
        width: u32,
        height: u32,
    ) -> Result<Vec<RenderedImage>, RenderError> {
        self.check_input(cloud, cameras, width, height)?;
        if cameras.is_empty() {
            return Ok(Vec::new());
        }
        if self.method == SplatMethod::PointsThenFill {
            return Ok(fill::render_views(cloud, cameras, width, height));
        }
        let mut cache = self
            .cache
            .lock()
            .map_err(|_| RenderError::Gpu("renderer cache poisoned by a panic".to_owned()))?;
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom_scope = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);

        let n = cloud.positions.len();
        self.upload_points(&mut cache, cloud);
        self.upload_uniforms(&mut cache, cloud, cameras);
        self.ensure_targets(&mut cache, width, height, cameras.len());
        let (Some(targets), Some(points), Some(uniforms)) =
            (&cache.targets, &cache.points, &cache.uniforms)
        else {
            return Err(RenderError::Gpu("render resources missing".to_owned()));
        };

        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("splat views"),
            });
        let extent = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        for slot in 0..cameras.len() {
            let offset = (slot as u64 * self.uniform_stride) as u32;
            let depth_attachment = Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth_test,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            });
            {
                let [br, bg, bb, ba] = BACKGROUND_RGBA.map(|c| f64::from(c) / 255.0);
                let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("splats"),
                    color_attachments: &[
                        clear(
                            &targets.color,
                            wgpu::Color {
                                r: br,
                                g: bg,
                                b: bb,
                                a: ba,
                            },
                        ),
                        clear(&targets.id, wgpu::Color::TRANSPARENT),
                        clear(&targets.depth_m, wgpu::Color::TRANSPARENT),
                    ],
                    depth_stencil_attachment: depth_attachment,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &uniforms.bind_group, &[offset]);
                if n > 0 {
                    let bytes3 = n as u64 * 12;
                    pass.set_vertex_buffer(0, points.positions.slice(..bytes3));
                    pass.set_vertex_buffer(1, points.normals.slice(..bytes3));
                    pass.set_vertex_buffer(2, points.colors.slice(..n as u64 * 4));
                    pass.draw(0..4, 0..n as u32);
                }
            }
            let buffer = &targets.readback[slot];
            for (plane, texture) in [
                &targets.color_texture,
                &targets.id_texture,
                &targets.depth_m_texture,
            ]
            .into_iter()
            .enumerate()
            {
                encoder.copy_texture_to_buffer(
                    wgpu::TexelCopyTextureInfo {
                        texture,
                        mip_level: 0,
                        origin: wgpu::Origin3d::ZERO,
                        aspect: wgpu::TextureAspect::All,
                    },
                    wgpu::TexelCopyBufferInfo {
                        buffer,
                        layout: wgpu::TexelCopyBufferLayout {
                            offset: plane as u64 * targets.plane_bytes(),
                            bytes_per_row: Some(targets.padded_row_bytes()),
                            rows_per_image: Some(height),
                        },
                    },
                    extent,
                );
            }
        }
        let submission = self.queue.submit([encoder.finish()]);

        let used = &targets.readback[..cameras.len()];
        let (sender, receiver) = std::sync::mpsc::channel();
        for (slot, buffer) in used.iter().enumerate() {
            let sender = sender.clone();
            buffer.map_async(wgpu::MapMode::Read, .., move |result| {
                let _ = sender.send((slot, result));
            });
        }
        drop(sender);
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(submission),
                timeout: None,
            })
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        let mut failure = None;
        for (slot, result) in receiver.iter() {
            if let Err(e) = result {
                failure = Some(format!("view {slot}: {e}"));
            }
        }
        if let Some(e) = pollster::block_on(oom_scope.pop()) {
            unmap_all(used);
            return Err(RenderError::Gpu(format!("out of GPU memory: {e}")));
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            unmap_all(used);
            return Err(RenderError::Gpu(e.to_string()));
        }
        if let Some(e) = failure {
            unmap_all(used);
            return Err(RenderError::Readback(e));
        }
        let images = used
            .iter()
            .map(|buffer| read_image(buffer, targets))
            .collect::<Result<Vec<_>, _>>();
        unmap_all(used);
        images
    }

    fn check_input(
        &self,
        cloud: &SplatCloud<'_>,
        cameras: &[SplatCamera],
        width: u32,
        height: u32,
    ) -> Result<(), RenderError> {
        let n = cloud.positions.len();
        if width == 0 || height == 0 || width > self.max_size || height > self.max_size {
            return Err(RenderError::InvalidInput(format!(
                "image size {width}x{height} is outside 1..={} on this device",
                self.max_size
            )));
        }
        if cloud.normals.len() != n {
            return Err(RenderError::InvalidInput(format!(
                "{n} positions but {} normals",
                cloud.normals.len()
            )));
        }
        if let Some(c) = cloud.colors
            && c.len() != n
        {
            return Err(RenderError::InvalidInput(format!(
                "{n} positions but {} colours",
                c.len()
            )));
        }
        if n >= u32::MAX as usize {
            return Err(RenderError::InvalidInput(format!("{n} points is too many")));
        }
        if !(cloud.splat_radius_m.is_finite() && cloud.splat_radius_m >= 0.0) {
            return Err(RenderError::InvalidInput(format!(
                "splat radius {} m is not a finite non-negative number",
                cloud.splat_radius_m
            )));
        }
        for (i, c) in cameras.iter().enumerate() {
            let finite = c
                .clip_from_object
                .iter()
                .chain(c.camera_from_object.iter())
                .flatten()
                .chain([&c.metres_per_pixel, &c.near_m, &c.far_m])
                .all(|v| v.is_finite());
            if !finite || c.metres_per_pixel <= 0.0 || c.far_m <= c.near_m {
                return Err(RenderError::InvalidInput(format!(
                    "camera {i} is not valid (non-finite values, pixel size <= 0 or far <= near)"
                )));
            }
        }
        Ok(())
    }

    fn upload_points(&self, cache: &mut Cache, cloud: &SplatCloud<'_>) {
        let n = cloud.positions.len() as u64;
        let needed = n.max(1);
        if cache.points.as_ref().is_none_or(|p| p.capacity < needed) {
            let capacity = needed.next_power_of_two();
            let buffer = |label, bytes_per_point: u64| {
                self.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size: capacity * bytes_per_point,
                    usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                })
            };
            cache.points = Some(PointBuffers {
                capacity,
                positions: buffer("splat positions", 12),
                normals: buffer("splat normals", 12),
                colors: buffer("splat colours", 4),
            });
        }
        let Some(points) = &cache.points else { return };
        if n == 0 {
            return;
        }
        self.queue
            .write_buffer(&points.positions, 0, bytemuck::cast_slice(cloud.positions));
        self.queue
            .write_buffer(&points.normals, 0, bytemuck::cast_slice(cloud.normals));
        match cloud.colors {
            Some(colors) => {
                self.queue
                    .write_buffer(&points.colors, 0, bytemuck::cast_slice(colors))
            }
            None => {
                let colors = vec![DEFAULT_POINT_RGBA; n as usize];
                self.queue
                    .write_buffer(&points.colors, 0, bytemuck::cast_slice(&colors));
            }
        }
    }

    fn upload_uniforms(&self, cache: &mut Cache, cloud: &SplatCloud<'_>, cameras: &[SplatCamera]) {
        let slots = cameras.len() as u64;
        if cache.uniforms.as_ref().is_none_or(|u| u.slots < slots) {
            let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("splat view uniforms"),
                size: slots * self.uniform_stride,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("splat view uniforms"),
                layout: &self.bind_group_layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &buffer,
                        offset: 0,
                        size: wgpu::BufferSize::new(UNIFORM_SIZE),
                    }),
                }],
            });
            cache.uniforms = Some(Uniforms {
                slots,
                buffer,
                bind_group,
            });
        }
        let Some(uniforms) = &cache.uniforms else {
            return;
        };
        let mut bytes = vec![0u8; (slots * self.uniform_stride) as usize];
        for (slot, camera) in cameras.iter().enumerate() {
            let u = view_uniforms(cloud, camera);
            let start = slot * self.uniform_stride as usize;
            bytes[start..start + UNIFORM_SIZE as usize].copy_from_slice(bytemuck::bytes_of(&u));
        }
        self.queue.write_buffer(&uniforms.buffer, 0, &bytes);
    }

    fn ensure_targets(&self, cache: &mut Cache, width: u32, height: u32, views: usize) {
        let same_size = cache
            .targets
            .as_ref()
            .is_some_and(|t| t.width == width && t.height == height);
        if !same_size {
            cache.targets = Some(self.create_targets(width, height));
        }
        let Some(targets) = &mut cache.targets else {
            return;
        };
        while targets.readback.len() < views {
            targets
                .readback
                .push(self.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("splat readback"),
                    size: 3 * targets.plane_bytes(),
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }));
        }
    }

    fn create_targets(&self, width: u32, height: u32) -> Targets {
        let texture = |label, format, usage| {
            self.device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let read = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
        let color_texture = texture("splat colour", COLOR_FORMAT, read);
        let id_texture = texture("splat ids", ID_FORMAT, read);
        let depth_m_texture = texture("splat depth (m)", DEPTH_M_FORMAT, read);
        let depth_test = texture(
            "splat depth test",
            DEPTH_TEST_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let view = |t: &wgpu::Texture| t.create_view(&Default::default());
        Targets {
            width,
            height,
            color: view(&color_texture),
            id: view(&id_texture),
            depth_m: view(&depth_m_texture),
            depth_test: view(&depth_test),
            color_texture,
            id_texture,
            depth_m_texture,
            readback: Vec::new(),
        }
    }
}

/// A colour attachment cleared to `color` and stored.
fn clear(
    view: &wgpu::TextureView,
    color: wgpu::Color,
) -> Option<wgpu::RenderPassColorAttachment<'_>> {
    Some(wgpu::RenderPassColorAttachment {
        view,
        depth_slice: None,
        resolve_target: None,
        ops: wgpu::Operations {
            load: wgpu::LoadOp::Clear(color),
            store: wgpu::StoreOp::Store,
        },
    })
}

fn unmap_all(buffers: &[wgpu::Buffer]) {
    for b in buffers {
        b.unmap();
    }
}

/// Bytes per row of a readback plane: `width * 4` rounded up to wgpu's 256-byte alignment.
fn padded_row_bytes(width: u32) -> u32 {
    (width * BYTES_PER_PIXEL).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
}

fn read_image(buffer: &wgpu::Buffer, targets: &Targets) -> Result<RenderedImage, RenderError> {
    let (w, h) = (targets.width as usize, targets.height as usize);
    let row = targets.padded_row_bytes() as usize;
    let plane = targets.plane_bytes() as usize;
    let mapped = buffer
        .get_mapped_range(..)
        .map_err(|e| RenderError::Readback(e.to_string()))?;
    let bytes: &[u8] = &mapped;
    let mut rgba = Vec::with_capacity(w * h * 4);
    let mut point_id = Vec::with_capacity(w * h);
    let mut depth_m = Vec::with_capacity(w * h);
    for y in 0..h {
        let color_row = &bytes[y * row..y * row + w * 4];
        let id_row = &bytes[plane + y * row..plane + y * row + w * 4];
        let depth_row = &bytes[2 * plane + y * row..2 * plane + y * row + w * 4];
        rgba.extend_from_slice(color_row);
        for (id4, d4) in id_row.chunks_exact(4).zip(depth_row.chunks_exact(4)) {
            let id_plus_one = u32::from_le_bytes([id4[0], id4[1], id4[2], id4[3]]);
            point_id.push(id_plus_one.wrapping_sub(1));
            depth_m.push(if id_plus_one == 0 {
                f32::INFINITY
            } else {
                f32::from_le_bytes([d4[0], d4[1], d4[2], d4[3]])
            });
        }
    }
    Ok(RenderedImage {
        width: targets.width,
        height: targets.height,
        rgba,
        depth_m,
        point_id,
    })
}

/// The uniforms of one camera.
fn view_uniforms(cloud: &SplatCloud<'_>, camera: &SplatCamera) -> ViewUniforms {
    let radius = cloud.splat_radius_m.max(0.75 * camera.metres_per_pixel);
    let m = camera.camera_from_object;
    // Rows 0 and 1 of the rotation (column-major storage: m[column][row]) are the camera's x and y
    // axes in the object frame.
    let axis = |row: usize| -> [f32; 3] { [m[0][row], m[1][row], m[2][row]] };
    let scaled = |a: [f32; 3]| -> [f32; 4] {
        let len = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt().max(1e-30);
        [
            a[0] / len * radius,
            a[1] / len * radius,
            a[2] / len * radius,
            radius,
        ]
    };
    let base = DEFAULT_POINT_RGBA.map(|c| f32::from(c) / 255.0);
    ViewUniforms {
        clip_from_object: camera.clip_from_object,
        camera_from_object: camera.camera_from_object,
        splat_offset_x: scaled(axis(0)),
        splat_offset_y: scaled(axis(1)),
        depth_range: [
            camera.near_m,
            camera.far_m,
            if cloud.colors.is_some() { 1.0 } else { 0.0 },
            if cloud.cull_back_facing { 1.0 } else { 0.0 },
        ],
        base_color: base,
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn the_cpu_fill_on_a_software_rasteriser_and_round_splats_on_a_gpu() {
        let adapter = |device_type: &str| crate::adapter::AdapterSummary {
            name: "test".into(),
            backend: "vulkan".into(),
            device_type: device_type.into(),
            driver: String::new(),
        };
        assert_eq!(
            SplatMethod::for_adapter(&adapter("cpu")),
            SplatMethod::PointsThenFill
        );
        for gpu in ["discrete_gpu", "integrated_gpu"] {
            assert_eq!(
                SplatMethod::for_adapter(&adapter(gpu)),
                SplatMethod::RoundSplats
            );
        }
    }

    use super::*;

    #[test]
    fn uniforms_match_the_shader_layout() {
        assert_eq!(size_of::<ViewUniforms>() as u64, UNIFORM_SIZE);
    }

    #[test]
    fn row_padding_is_256_aligned() {
        assert_eq!(padded_row_bytes(1024), 4096);
        assert_eq!(padded_row_bytes(100), 512);
        assert_eq!(padded_row_bytes(1), 256);
    }

    #[test]
    fn nearest_neighbour_spacing_of_a_grid() {
        // A 50 x 50 grid with 2 mm spacing: every point's nearest neighbour is 2 mm away.
        let pts: Vec<[f32; 3]> = (0..2500)
            .map(|i| [(i % 50) as f32 * 0.002, (i / 50) as f32 * 0.002, 0.1])
            .collect();
        let d = mean_nearest_neighbour_distance(&pts, 10_000);
        assert!((d - 0.002).abs() < 1e-5, "{d}");
        assert!((splat_radius_for(&pts) - 0.006).abs() < 3e-5);
        assert_eq!(mean_nearest_neighbour_distance(&pts[..1], 10), 0.0);
        assert_eq!(mean_nearest_neighbour_distance(&[[1.0; 3]; 4], 10), 0.0);
    }

    #[test]
    fn nearest_neighbour_of_sparse_outliers() {
        // Two clusters far apart: the search must grow beyond the first rings.
        let pts = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.3]];
        let d = mean_nearest_neighbour_distance(&pts, 10);
        let expected = (0.3 + (1.0f32 + 0.09).sqrt().min(1.0) + 0.3) / 3.0;
        assert!((d - expected).abs() < 1e-5, "{d} vs {expected}");
    }
}
