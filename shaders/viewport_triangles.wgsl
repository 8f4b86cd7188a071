// Viewport triangles (the grasp glyphs' hand models): appended to viewport_lines.wgsl (group 0:
// the frame). Each triangle has one colour, flat-shaded by a headlight: the light comes from the
// camera along the ray through the triangle's first vertex, so that a face turned towards the
// operator is brightest from any view. Every vertex carries that first vertex (`anchor`) and the
// face normal, so all three compute the same shade and no provoking-vertex rule is needed.

struct TriangleOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) colour: vec4<f32>,
};

// The share of a triangle's colour it keeps when lit edge-on.
const AMBIENT: f32 = 0.35;

// The headlight's shade of a face of `normal` seen along the camera ray through `anchor`: the
// ray through NDC (x, y) is the intersection of the planes (row0 - x row3) . p = 0 and
// (row1 - y row3) . p = 0, for a perspective or an orthographic camera alike.
fn headlight(normal: vec3<f32>, anchor: vec3<f32>) -> f32 {
    let m = frame.clip_from_world;
    let c = m * vec4<f32>(anchor, 1.0);
    let ndc = c.xy / max(c.w, 1e-6);
    let row0 = vec3<f32>(m[0][0], m[1][0], m[2][0]);
    let row1 = vec3<f32>(m[0][1], m[1][1], m[2][1]);
    let row3 = vec3<f32>(m[0][3], m[1][3], m[2][3]);
    let ray = cross(row0 - ndc.x * row3, row1 - ndc.y * row3);
    let scale = length(normal) * length(ray);
    let cosine = select(0.0, abs(dot(normal, ray)) / scale, scale > 1e-20);
    return AMBIENT + (1.0 - AMBIENT) * cosine;
}

@vertex
fn vs_triangle(
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) anchor: vec3<f32>,
    @location(3) colour: vec4<f32>,
) -> TriangleOut {
    var out: TriangleOut;
    out.clip = frame.clip_from_world * vec4<f32>(position, 1.0);
    out.colour = vec4<f32>(colour.rgb * headlight(normal, anchor), 1.0);
    return out;
}

@fragment
fn fs_triangle(in: TriangleOut) -> @location(0) vec4<f32> {
    // Alpha 0, as a line pixel: the fill pass does not spread it.
    return vec4<f32>(in.colour.rgb, 0.0);
}
