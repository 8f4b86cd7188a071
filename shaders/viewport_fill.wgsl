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

struct Best {
    depth: f32,
    colour: vec3<f32>,
    r2: f32,
};

// The nearer of `best` and the point pixel at `at` (clamped to the image), without branches.
fn consider(best: Best, at: vec2<i32>, r2: f32) -> Best {
    let size = vec2<i32>(fill.radius_px.zw);
    let p = clamp(at, vec2<i32>(0), size - vec2<i32>(1));
    let d = textureLoad(depth, p, 0);
    let c = textureLoad(colour, p, 0);
    let take = d < best.depth && c.a > 0.5;
    return Best(select(best.depth, d, take), select(best.colour, c.rgb, take), select(best.r2, r2, take));
}

// The pixel's own line, if any, as the starting candidate.
fn own_line(here: vec2<i32>) -> Best {
    let own = textureLoad(colour, here, 0);
    let own_depth = textureLoad(depth, here, 0);
    let line = own_depth < 1.0 && own.a < 0.5;
    return Best(select(1.0, own_depth, line), select(fill.background.rgb, own.rgb, line), 0.0);
}

fn shaded(best: Best, reach: f32) -> vec4<f32> {
    let shade = 1.0 - 0.3 * best.r2 / max(reach, 1.0);
    return vec4<f32>(best.colour * shade, 1.0);
}

// Radius 1 (a 3 x 3 window, the default point size), unrolled: a software rasteriser runs
// straight-line code far faster than a loop.
@fragment
fn fs_fill_3x3(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let here = vec2<i32>(frag.xy);
    var best = own_line(here);
    best = consider(best, here, 0.0);
    best = consider(best, here + vec2<i32>(-1, 0), 1.0);
    best = consider(best, here + vec2<i32>(1, 0), 1.0);
    best = consider(best, here + vec2<i32>(0, -1), 1.0);
    best = consider(best, here + vec2<i32>(0, 1), 1.0);
    best = consider(best, here + vec2<i32>(-1, -1), 2.0);
    best = consider(best, here + vec2<i32>(1, -1), 2.0);
    best = consider(best, here + vec2<i32>(-1, 1), 2.0);
    best = consider(best, here + vec2<i32>(1, 1), 2.0);
    return shaded(best, 2.0);
}

// Any radius.
@fragment
fn fs_fill(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let here = vec2<i32>(frag.xy);
    let r = i32(fill.radius_px.x);
    let reach = f32(r * r + r);
    var best = own_line(here);
    for (var dy = -r; dy <= r; dy++) {
        for (var dx = -r; dx <= r; dx++) {
            let r2 = f32(dx * dx + dy * dy);
            if r2 <= reach {
                best = consider(best, here + vec2<i32>(dx, dy), r2);
            }
        }
    }
    return shaded(best, reach);
}
