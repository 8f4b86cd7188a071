// Viewport points: one 1-pixel point per point (point list); the fill pass
// (viewport_fill.wgsl) spreads them to discs of the point size. Colours are display
// (sRGB-encoded) values written unchanged into an Rgba8Unorm target; alpha 1 marks a point pixel.

struct Frame {
    clip_from_world: mat4x4<f32>,
    viewport_px: vec2<f32>,
    point_size_px: f32,
    line_scale: f32,
};

@group(0) @binding(0) var<uniform> frame: Frame;

struct PointOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) colour: vec4<f32>,
};

@vertex
fn vs_point(
    @location(0) position: vec3<f32>,
    @location(1) colour: vec4<f32>,
) -> PointOut {
    var out: PointOut;
    let clip = frame.clip_from_world * vec4<f32>(position, 1.0);
    if clip.w <= 1e-6 {
        // Behind the camera: outside the clip volume.
        out.clip = vec4<f32>(2.0, 2.0, 2.0, 1.0);
    } else {
        out.clip = clip;
    }
    out.colour = colour;
    return out;
}

@fragment
fn fs_point(in: PointOut) -> @location(0) vec4<f32> {
    return vec4<f32>(in.colour.rgb, 1.0);
}
