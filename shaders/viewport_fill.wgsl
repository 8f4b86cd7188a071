// Viewport fill (render/src/viewport.rs): points are drawn as 1-pixel points, then this
// fullscreen pass gives every pixel the nearest point pixel within a disc of the point size
// (min depth over the window, the offscreen depth buffer read as a texture), shaded darker
// towards the disc's rim so that overlapping discs stay readable. Line pixels (alpha 0 in the
// offscreen colour) are not spread: a pixel shows its own line unless a point is nearer.

struct Fill {
    // Radius of the window in pixels (x), points drawn (y, unused here), image size (zw).
    radius_px: vec4<u32>,
    // Background colour (display-encoded).
    background: vec4<f32>,
};

@group(0) @binding(0) var colour: texture_2d<f32>;
@group(0) @binding(1) var depth: texture_depth_2d;
@group(0) @binding(2) var<uniform> fill: Fill;

@vertex
fn vs_fill(@builtin(vertex_index) vertex: u32) -> @builtin(position) vec4<f32> {
    let xy = vec2<f32>(f32((vertex << 1u) & 2u), f32(vertex & 2u));
    return vec4<f32>(xy * 2.0 - 1.0, 0.0, 1.0);
}

@fragment
fn fs_fill(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let size = vec2<i32>(fill.radius_px.zw);
    let here = vec2<i32>(frag.xy);
    let r = i32(fill.radius_px.x);
    let reach = f32(r * r + r);
    let own = textureLoad(colour, here, 0);
    var best_depth = 1.0;
    var best_colour = fill.background.rgb;
    var best_r2 = 0.0;
    let own_depth = textureLoad(depth, here, 0);
    if own_depth < 1.0 && own.a < 0.5 {
        // A line pixel.
        best_depth = own_depth;
        best_colour = own.rgb;
    }
    for (var dy = -r; dy <= r; dy++) {
        for (var dx = -r; dx <= r; dx++) {
            let r2 = f32(dx * dx + dy * dy);
            let at = here + vec2<i32>(dx, dy);
            if r2 > reach || any(at < vec2<i32>(0)) || any(at >= size) {
                continue;
            }
            let d = textureLoad(depth, at, 0);
            if d < best_depth {
                let c = textureLoad(colour, at, 0);
                if c.a > 0.5 {
                    best_depth = d;
                    best_colour = c.rgb;
                    best_r2 = r2;
                }
            }
        }
    }
    let shade = 1.0 - 0.3 * best_r2 / max(reach, 1.0);
    return vec4<f32>(best_colour * shade, 1.0);
}
