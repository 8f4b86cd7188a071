//! [`super::PointMethod::ComputeSplats`]: the viewport's points as compute splats.
//!
//! Per frame: a clear pass sets the offscreen colour to the background and the point-depth image
//! to "no point"; `cs_splat` (`shaders/viewport_splat.wgsl`) writes every drawn point's disc into
//! a per-pixel key buffer with `atomicMax`, `cs_shade` lets the point that won each pixel write
//! its shaded colour and depth there, and a render pass draws the triangles and line segments over them
//! (`shaders/viewport_resolve.wgsl`), into the offscreen image that
//! [`super::ViewportRenderer::paint`] copies. A key is the point's depth, quantised over the
//! scene's depth range, above its slot ([`index_bits`]); so a pixel keeps the nearest point, as
//! one depth test would, ties (within the quantisation) going to the smaller slot.
//!
//! Invariants: both compute passes project a point with the same function, so `cs_shade` finds
//! exactly the pixels `cs_splat` wrote; the work is per point and per triangle or line fragment, never a
//! shader invocation per pixel (a software GPU's cost is there).

use super::over_points::{Drawn, NO_POINT_DEPTH, OverPoints, POINT_DEPTH_FORMAT, PointDepth};
use super::{OFFSCREEN_FORMAT, ViewportFrame};
use bytemuck::{Pod, Zeroable};

const SPLAT_WGSL: &str = include_str!("../../../shaders/viewport_splat.wgsl");

/// Invocations per workgroup of the compute passes (the shader's `@workgroup_size`).
const WORKGROUP_SIZE: u32 = 256;

/// The WGSL of the compute passes.
pub(crate) fn splat_source() -> &'static str {
    SPLAT_WGSL
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct SplatUniform {
    clip_from_world: [[f32; 4]; 4],
    background: [f32; 4],
    size_px: [u32; 2],
    radius_px: u32,
    index_bits: u32,
    drawn: u32,
    depth_min: f32,
    depth_scale: f32,
    depth_max_q: u32,
}

/// Bits of a key that hold the point's slot: enough for `point_count` slots (at least 1), so
/// that `32 - index_bits` remain for depth (12 for a million points, 15 for 100k).
pub(crate) fn index_bits(point_count: u32) -> u32 {
    (u32::BITS - point_count.saturating_sub(1).leading_zeros()).max(1)
}

/// The NDC depth range `[min, max]` of the box `bounds` (min and max corners, world frame)
/// under `clip_from_world` (column-major), clamped to the clip volume's [0, 1]: all points
/// inside the box that are in front of the camera project inside it. A box reaching behind the
/// camera starts at the near plane.
pub(crate) fn depth_range(clip_from_world: &[[f32; 4]; 4], bounds: [[f32; 3]; 2]) -> [f32; 2] {
    let m = clip_from_world;
    let mut range = [f32::INFINITY, f32::NEG_INFINITY];
    for corner in 0..8 {
        let p = [0, 1, 2].map(|axis| bounds[(corner >> axis) & 1][axis]);
        let row = |r: usize| m[0][r] * p[0] + m[1][r] * p[1] + m[2][r] * p[2] + m[3][r];
        let w = row(3);
        if w <= 1e-6 {
            range[0] = 0.0;
            continue;
        }
        let z = (row(2) / w).clamp(0.0, 1.0);
        range = [range[0].min(z), range[1].max(z)];
    }
    if range[0] > range[1] {
        return [0.0, 1.0];
    }
    range
}

/// The images and buffers of one image size.
struct SizedTargets {
    keys: wgpu::Buffer,
    point_depth: PointDepth,
}

/// The compute-splat path's pipelines and per-size images.
pub(crate) struct ComputeSplats {
    splat_pipeline: wgpu::ComputePipeline,
    shade_pipeline: wgpu::ComputePipeline,
    splat_layout: wgpu::BindGroupLayout,
    uniform: wgpu::Buffer,
    /// Stands in for the point buffers while there are no points (a binding cannot be empty).
    placeholder: wgpu::Buffer,
    sized: Option<SizedTargets>,
    /// The compute passes' bind group; rebuilt when the point buffers or the images change.
    splat_group: Option<wgpu::BindGroup>,
}

/// The scene a frame draws, as the renderer holds it.
pub(crate) struct SplatScene<'a> {
    pub positions: Option<&'a wgpu::Buffer>,
    pub colours: Option<&'a wgpu::Buffer>,
    pub point_count: u32,
    pub drawn: u32,
    pub bounds: Option<[[f32; 3]; 2]>,
    /// The triangles' vertex buffer and vertex count, if there are any.
    pub triangles: Drawn<'a>,
    /// The lines' instance buffer and count, if there are any.
    pub lines: Drawn<'a>,
    pub frame_bind_group: &'a wgpu::BindGroup,
}

/// Where a frame is drawn: the offscreen colour image and the depth buffer of the triangles and lines.
pub(crate) struct SplatTarget<'a> {
    pub size: [u32; 2],
    pub colour: &'a wgpu::TextureView,
    pub depth: &'a wgpu::TextureView,
}

fn entry(binding: u32, buffer: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding,
        resource: buffer.as_entire_binding(),
    }
}

impl ComputeSplats {
    /// Whether `device` runs this path: compute shaders with storage buffers and storage
    /// textures (not, e.g., WebGL2).
    pub(crate) fn supported(device: &wgpu::Device) -> bool {
        let limits = device.limits();
        limits.max_storage_buffers_per_shader_stage >= 3
            && limits.max_storage_textures_per_shader_stage >= 2
            && limits.max_compute_invocations_per_workgroup >= WORKGROUP_SIZE
            && limits.max_compute_workgroup_size_x >= WORKGROUP_SIZE
            && limits.max_compute_workgroups_per_dimension >= 1
    }

    /// Creates the pipelines.
    pub(crate) fn new(device: &wgpu::Device) -> Self {
        let compute = wgpu::ShaderStages::COMPUTE;
        let buffer = |binding, ty| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: compute,
            ty: wgpu::BindingType::Buffer {
                ty,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let storage = |read_only| wgpu::BufferBindingType::Storage { read_only };
        let image = |binding, format| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: compute,
            ty: wgpu::BindingType::StorageTexture {
                access: wgpu::StorageTextureAccess::WriteOnly,
                format,
                view_dimension: wgpu::TextureViewDimension::D2,
            },
            count: None,
        };
        let splat_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewport splat"),
            entries: &[
                buffer(0, wgpu::BufferBindingType::Uniform),
                buffer(1, storage(true)),
                buffer(2, storage(false)),
                buffer(3, storage(true)),
                image(4, OFFSCREEN_FORMAT),
                image(5, POINT_DEPTH_FORMAT),
            ],
        });
        let splat_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("viewport_splat.wgsl"),
            source: wgpu::ShaderSource::Wgsl(SPLAT_WGSL.into()),
        });
        let splat_pipeline_layout =
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("viewport splat"),
                bind_group_layouts: &[Some(&splat_layout)],
                immediate_size: 0,
            });
        let compute_pipeline = |entry_point| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry_point),
                layout: Some(&splat_pipeline_layout),
                module: &splat_module,
                entry_point: Some(entry_point),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let splat_pipeline = compute_pipeline("cs_splat");
        let shade_pipeline = compute_pipeline("cs_shade");
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("viewport splat"),
            size: size_of::<SplatUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let placeholder = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("viewport no points"),
            size: 16,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        Self {
            splat_pipeline,
            shade_pipeline,
            splat_layout,
            uniform,
            placeholder,
            sized: None,
            splat_group: None,
        }
    }

    /// Forgets the compute bind group (the point buffers or the colour image were replaced).
    pub(crate) fn bindings_replaced(&mut self) {
        self.splat_group = None;
    }

    fn sized_targets(
        device: &wgpu::Device,
        over_points: &OverPoints,
        size: [u32; 2],
    ) -> SizedTargets {
        let keys = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("viewport splat keys"),
            size: u64::from(size[0]) * u64::from(size[1]) * 4,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let point_depth = over_points.point_depth(
            device,
            size,
            wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        SizedTargets { keys, point_depth }
    }

    /// Records this frame: clears, splats and shades the drawn points into `target.colour` and
    /// draws the triangles and lines over them.
    pub(crate) fn record(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        frame: &ViewportFrame,
        scene: &SplatScene<'_>,
        target: &SplatTarget<'_>,
        over_points: &OverPoints,
    ) {
        let size = target.size;
        if self.sized.as_ref().map(|s| s.point_depth.size) != Some(size) {
            self.sized = Some(Self::sized_targets(device, over_points, size));
            self.splat_group = None;
        }
        let Some(sized) = &self.sized else {
            return;
        };
        let index_bits = index_bits(scene.point_count);
        let depth_max_q = (1u32 << (32 - index_bits)) - 2;
        let [depth_min, depth_max] = scene.bounds.map_or([0.0, 1.0], |bounds| {
            depth_range(&frame.clip_from_world, bounds)
        });
        let uniform = SplatUniform {
            clip_from_world: frame.clip_from_world,
            background: frame.background,
            size_px: size,
            radius_px: super::disc_radius_px(frame),
            index_bits,
            drawn: scene.drawn,
            depth_min,
            depth_scale: depth_max_q as f32 / (depth_max - depth_min).max(1e-9),
            depth_max_q,
        };
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&uniform));
        let splat_group = self.splat_group.get_or_insert_with(|| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("viewport splat"),
                layout: &self.splat_layout,
                entries: &[
                    entry(0, &self.uniform),
                    entry(1, scene.positions.unwrap_or(&self.placeholder)),
                    entry(2, &sized.keys),
                    entry(3, scene.colours.unwrap_or(&self.placeholder)),
                    wgpu::BindGroupEntry {
                        binding: 4,
                        resource: wgpu::BindingResource::TextureView(target.colour),
                    },
                    wgpu::BindGroupEntry {
                        binding: 5,
                        resource: wgpu::BindingResource::TextureView(&sized.point_depth.view),
                    },
                ],
            })
        });
        let [r, g, b, _] = frame.background.map(f64::from);
        let clear = |view, colour| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                resolve_target: None,
                depth_slice: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(colour),
                    store: wgpu::StoreOp::Store,
                },
            })
        };
        drop(encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("viewport clear"),
            color_attachments: &[
                clear(target.colour, wgpu::Color { r, g, b, a: 1.0 }),
                clear(
                    &sized.point_depth.view,
                    wgpu::Color {
                        r: f64::from(NO_POINT_DEPTH),
                        g: 0.0,
                        b: 0.0,
                        a: 0.0,
                    },
                ),
            ],
            ..Default::default()
        }));
        if scene.drawn > 0 {
            encoder.clear_buffer(&sized.keys, 0, None);
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("viewport splat"),
                timestamp_writes: None,
            });
            pass.set_bind_group(0, &*splat_group, &[]);
            let groups = scene
                .drawn
                .div_ceil(WORKGROUP_SIZE)
                .min(device.limits().max_compute_workgroups_per_dimension);
            pass.set_pipeline(&self.splat_pipeline);
            pass.dispatch_workgroups(groups, 1, 1);
            pass.set_pipeline(&self.shade_pipeline);
            pass.dispatch_workgroups(groups, 1, 1);
        }
        over_points.draw(
            encoder,
            scene.frame_bind_group,
            &sized.point_depth,
            target.colour,
            target.depth,
            scene.triangles,
            scene.lines,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_bits_hold_every_slot() {
        assert_eq!(index_bits(0), 1);
        assert_eq!(index_bits(1), 1);
        assert_eq!(index_bits(2), 1);
        assert_eq!(index_bits(3), 2);
        assert_eq!(index_bits(100_000), 17);
        assert_eq!(index_bits(1 << 20), 20);
        assert_eq!(index_bits((1 << 20) + 1), 21);
        for n in [2u32, 3, 1000, 1 << 20, 3_000_000] {
            assert!(u64::from(n - 1) < 1u64 << index_bits(n), "{n}");
        }
    }

    #[test]
    fn the_uniform_matches_the_shaders_layout() {
        assert_eq!(size_of::<SplatUniform>(), 112);
    }

    #[test]
    fn the_depth_range_holds_the_box_and_starts_at_the_near_plane_behind_the_camera() {
        // A perspective camera at the origin looking down -z: near 0.1, far 10, wgpu depth.
        let (near, far) = (0.1f32, 10.0f32);
        let a = far / (near - far);
        let b = near * far / (near - far);
        let clip_from_world = [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, a, -1.0],
            [0.0, 0.0, b, 0.0],
        ];
        let ndc_z = |depth: f32| (a * -depth + b) / depth;
        let range = depth_range(&clip_from_world, [[-0.1, -0.1, -2.0], [0.1, 0.1, -1.0]]);
        assert!((range[0] - ndc_z(1.0)).abs() < 1e-6, "{range:?}");
        assert!((range[1] - ndc_z(2.0)).abs() < 1e-6, "{range:?}");
        let behind = depth_range(&clip_from_world, [[-0.1, -0.1, -2.0], [0.1, 0.1, 1.0]]);
        assert_eq!(behind[0], 0.0);
        assert!((behind[1] - ndc_z(2.0)).abs() < 1e-6);
    }
}
