// The line segments over the compute splats (viewport_splat.wgsl): this file is appended to
// viewport_lines.wgsl (group 0: the frame, vs_line) by render/src/viewport/splat.rs.

// NDC depth of the point that won each pixel (2.0 where none did).
@group(1) @binding(0) var point_depth: texture_2d<f32>;

// A line pixel shows unless a point there is nearer; lines test depth among themselves through
// the pass's depth buffer.
@fragment
fn fs_line_over_points(in: LineOut) -> @location(0) vec4<f32> {
    if textureLoad(point_depth, vec2<i32>(in.clip.xy), 0).r < in.clip.z {
        discard;
    }
    return vec4<f32>(in.colour.rgb, 1.0);
}
