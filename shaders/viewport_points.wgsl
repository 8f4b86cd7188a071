// Viewport points: one screen-space disc per point (instanced triangle strip of 4 vertices).
// Colours are display (sRGB-encoded) values written unchanged into an Rgba8Unorm target.

struct Frame {
    clip_from_world: mat4x4<f32>,
    viewport_px: vec2<f32>,
    point_size_px: f32,
    line_scale: f32,
};

@group(0) @binding(0) var<uniform> frame: Frame;

struct PointOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) colour: vec4<f32>,
    @location(1) offset: vec2<f32>,
};

@vertex
fn vs_point(
    @builtin(vertex_index) vertex: u32,
    @location(0) position: vec3<f32>,
    @location(1) colour: vec4<f32>,
) -> PointOut {
    var out: PointOut;
    let corner = vec2<f32>(f32(vertex & 1u), f32((vertex >> 1u) & 1u)) * 2.0 - 1.0;
    var clip = frame.clip_from_world * vec4<f32>(position, 1.0);
    if clip.w <= 1e-6 {
        // Behind the camera: a degenerate quad outside the clip volume.
        out.clip = vec4<f32>(2.0, 2.0, 2.0, 1.0);
        out.colour = colour;
        out.offset = corner;
        return out;
    }
    let half_size_ndc = vec2<f32>(frame.point_size_px) / frame.viewport_px;
    clip = vec4<f32>(clip.xy + corner * half_size_ndc * clip.w, clip.z, clip.w);
    out.clip = clip;
    out.colour = colour;
    out.offset = corner;
    return out;
}

@fragment
fn fs_point(in: PointOut) -> @location(0) vec4<f32> {
    let r2 = dot(in.offset, in.offset);
    if r2 > 1.0 {
        discard;
    }
    // A little shading towards the rim so that overlapping discs stay readable.
    let shade = 1.0 - 0.3 * r2;
    return vec4<f32>(in.colour.rgb * shade, 1.0);
}
