// Viewport points as compute splats (render/src/viewport/splat.rs), two passes over the drawn
// points, no primitive rasterised per point:
//
// 1. cs_splat writes each point's disc of the point size into a per-pixel key buffer with
//    atomicMax. A key orders by depth first and the point's slot second, inverted so that the
//    nearest point has the largest key and an empty pixel (the cleared buffer) is 0:
//        key = ~((depth_q << index_bits) | slot)
//    with depth_q the point's NDC depth quantised over the scene's depth range to
//    32 - index_bits bits.
// 2. cs_shade walks the same discs again; where a pixel's key is the point's own, the point won
//    it and writes its colour, darker towards the disc's rim so that overlapping discs stay
//    readable, and its exact NDC depth (for the lines drawn after).
//
// Pixels no point wins keep the colour and depth they were cleared to. On a software GPU this
// keeps the work per point (a point primitive's setup costs far more than these few atomics, and
// so do storage reads per pixel in a fragment shader); on a hardware GPU it is the usual fast
// path for point clouds.

struct Splat {
    clip_from_world: mat4x4<f32>,
    background: vec4<f32>,
    size_px: vec2<u32>,
    radius_px: u32,
    index_bits: u32,
    drawn: u32,
    depth_min: f32,
    depth_scale: f32,
    depth_max_q: u32,
};

@group(0) @binding(0) var<uniform> splat: Splat;
@group(0) @binding(1) var<storage, read> positions: array<f32>;
@group(0) @binding(2) var<storage, read_write> keys: array<atomic<u32>>;
@group(0) @binding(3) var<storage, read> colours: array<u32>;
@group(0) @binding(4) var colour_out: texture_storage_2d<rgba8unorm, write>;
@group(0) @binding(5) var depth_out: texture_storage_2d<r32float, write>;

const WORKGROUP: u32 = 256u;

struct Projected {
    // Whether any of the point's disc can be in the image.
    visible: bool,
    // The pixel whose area holds the projection (what a 1-pixel point primitive covers).
    pixel: vec2<i32>,
    ndc_z: f32,
    key: u32,
};

fn project(slot: u32) -> Projected {
    var out: Projected;
    out.visible = false;
    let p = vec3<f32>(positions[3u * slot], positions[3u * slot + 1u], positions[3u * slot + 2u]);
    let clip = splat.clip_from_world * vec4<f32>(p, 1.0);
    if clip.w <= 1e-6 {
        return out;
    }
    let ndc = clip.xyz / clip.w;
    // How far outside NDC [-1, 1] a disc can still reach into the image.
    let margin = vec2<f32>(2.0 * f32(splat.radius_px + 1u)) / vec2<f32>(splat.size_px);
    if ndc.z < 0.0 || ndc.z > 1.0 || any(abs(ndc.xy) > vec2<f32>(1.0) + margin) {
        return out;
    }
    out.visible = true;
    out.pixel = vec2<i32>(floor(vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5) * vec2<f32>(splat.size_px)));
    out.ndc_z = ndc.z;
    let depth_q = u32(clamp((ndc.z - splat.depth_min) * splat.depth_scale, 0.0, f32(splat.depth_max_q)));
    out.key = ~((min(depth_q, splat.depth_max_q) << splat.index_bits) | slot);
    return out;
}

// The index of pixel `q` in the key buffer, or -1 outside the image.
fn pixel_index(q: vec2<i32>) -> i32 {
    let size = vec2<i32>(splat.size_px);
    if any(q < vec2<i32>(0)) || any(q >= size) {
        return -1;
    }
    return q.y * size.x + q.x;
}

@compute @workgroup_size(256)
fn cs_splat(
    @builtin(global_invocation_id) id: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    let r = i32(splat.radius_px);
    let reach = r * r + r;
    for (var slot = id.x; slot < splat.drawn; slot += groups.x * WORKGROUP) {
        let point = project(slot);
        if !point.visible {
            continue;
        }
        for (var dy = -r; dy <= r; dy++) {
            for (var dx = -r; dx <= r; dx++) {
                let index = pixel_index(point.pixel + vec2<i32>(dx, dy));
                if dx * dx + dy * dy <= reach && index >= 0 {
                    atomicMax(&keys[index], point.key);
                }
            }
        }
    }
}

@compute @workgroup_size(256)
fn cs_shade(
    @builtin(global_invocation_id) id: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    let r = i32(splat.radius_px);
    let reach = r * r + r;
    for (var slot = id.x; slot < splat.drawn; slot += groups.x * WORKGROUP) {
        let point = project(slot);
        if !point.visible {
            continue;
        }
        let colour = unpack4x8unorm(colours[slot]).rgb;
        for (var dy = -r; dy <= r; dy++) {
            for (var dx = -r; dx <= r; dx++) {
                let q = point.pixel + vec2<i32>(dx, dy);
                let index = pixel_index(q);
                let r2 = dx * dx + dy * dy;
                if r2 <= reach && index >= 0 && atomicLoad(&keys[index]) == point.key {
                    let shade = 1.0 - 0.3 * f32(r2) / max(f32(reach), 1.0);
                    textureStore(colour_out, q, vec4<f32>(colour * shade, 1.0));
                    textureStore(depth_out, q, vec4<f32>(point.ndc_z, 0.0, 0.0, 0.0));
                }
            }
        }
    }
}
