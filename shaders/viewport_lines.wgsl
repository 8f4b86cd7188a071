// Viewport line segments (table grid, axes, grasp glyphs): each segment is an instanced
// screen-space quad of constant width in pixels, all segments in one draw.

struct Frame {
    clip_from_world: mat4x4<f32>,
    viewport_px: vec2<f32>,
    point_size_px: f32,
    line_scale: f32,
};

@group(0) @binding(0) var<uniform> frame: Frame;

struct LineOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) colour: vec4<f32>,
};

@vertex
fn vs_line(
    @builtin(vertex_index) vertex: u32,
    @location(0) a: vec3<f32>,
    @location(1) b: vec3<f32>,
    @location(2) colour: vec4<f32>,
    @location(3) width_px: f32,
) -> LineOut {
    var out: LineOut;
    out.colour = colour;
    let clip_a = frame.clip_from_world * vec4<f32>(a, 1.0);
    let clip_b = frame.clip_from_world * vec4<f32>(b, 1.0);
    if clip_a.w <= 1e-6 || clip_b.w <= 1e-6 {
        out.clip = vec4<f32>(2.0, 2.0, 2.0, 1.0);
        return out;
    }
    let px_a = clip_a.xy / clip_a.w * frame.viewport_px;
    let px_b = clip_b.xy / clip_b.w * frame.viewport_px;
    var dir = px_b - px_a;
    let len = length(dir);
    if len < 1e-6 {
        dir = vec2<f32>(1.0, 0.0);
    } else {
        dir = dir / len;
    }
    let normal = vec2<f32>(-dir.y, dir.x);
    let at_b = (vertex & 1u) == 1u;
    let side = f32((vertex >> 1u) & 1u) * 2.0 - 1.0;
    let half_width = 0.5 * width_px * frame.line_scale;
    var clip = clip_a;
    if at_b {
        clip = clip_b;
    }
    // The viewport maps NDC [-1, 1] onto viewport_px pixels, so one pixel is 2 / viewport_px;
    // px_* above are in half-pixels, hence the factor 2 below.
    let offset_ndc = normal * half_width * 2.0 / frame.viewport_px;
    out.clip = vec4<f32>(clip.xy + offset_ndc * clip.w * side, clip.z, clip.w);
    return out;
}

@fragment
fn fs_line(in: LineOut) -> @location(0) vec4<f32> {
    // Alpha 0 marks a line pixel, which the fill pass does not spread.
    return vec4<f32>(in.colour.rgb, 0.0);
}
