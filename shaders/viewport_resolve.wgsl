// The line segments and triangles over splatted points (the CPU or the compute splats): this file
// is appended to viewport_lines.wgsl and viewport_triangles.wgsl (group 0: the frame, vs_line,
// vs_triangle) by render/src/viewport/over_points.rs.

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

// A triangle pixel shows unless a point there is nearer; triangles and lines test depth among
// themselves through the pass's depth buffer (the triangles are drawn first).
@fragment
fn fs_triangle_over_points(in: TriangleOut) -> @location(0) vec4<f32> {
    if textureLoad(point_depth, vec2<i32>(in.clip.xy), 0).r < in.clip.z {
        discard;
    }
    return vec4<f32>(in.colour.rgb, 1.0);
}
