// Headless point-splat renderer (render/src/headless.rs).
//
// Each point is an instance: a screen-aligned quad of four vertices (a triangle strip) whose
// fragments outside the inscribed disc are discarded, so every point is a round splat of radius
// `splat_offset_x.w` metres at the point's own depth (flat, so the depth test keeps the splat
// whose centre is nearest to the camera: the point-id buffer is exact).
//
// Three colour targets: 0 = shaded RGBA8, 1 = point id + 1 (0 = empty), 2 = depth in metres
// (the bits of an f32 in an integer target, which every backend can render to).
// Shading is per splat (flat): a headlight along the view direction plus a fill light from the
// upper left, two-sided (point normals of scans are not always consistently oriented), darkened
// with depth so that overlapping parts separate without texture.

struct ViewUniforms {
    // wgpu clip space (depth 0..1) from the object frame, column-major.
    clip_from_object: mat4x4<f32>,
    // Rigid camera frame from the object frame: camera x right, y up, looking along -z.
    camera_from_object: mat4x4<f32>,
    // Camera x axis in the object frame, times the splat radius (xyz); w = radius (m).
    splat_offset_x: vec4<f32>,
    // Camera y axis in the object frame, times the splat radius (xyz); w unused.
    splat_offset_y: vec4<f32>,
    // x = near (m), y = far (m): the depth range of the depth cue; z = 1 to use point colours;
    // w = 1 to drop splats whose (outward) normal clearly faces away from the camera.
    depth_range: vec4<f32>,
    // Colour of points when the cloud has no colours (linear 0..1, as written to the image).
    base_color: vec4<f32>,
};

@group(0) @binding(0) var<uniform> view: ViewUniforms;

struct SplatIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
};

struct SplatOut {
    @builtin(position) clip: vec4<f32>,
    // Position in the splat's disc, -1..1 on each axis.
    @location(0) disc: vec2<f32>,
    @location(1) @interpolate(flat) color: vec4<f32>,
    @location(2) @interpolate(flat) depth_m: f32,
    @location(3) @interpolate(flat) id_plus_one: u32,
};

const HEADLIGHT: f32 = 0.62;
const FILL: f32 = 0.28;
const AMBIENT: f32 = 0.18;
const DEPTH_CUE: f32 = 0.45;
// Splats facing away by more than this (cosine) are culled when culling is on; nearly edge-on
// splats are kept so that silhouettes stay closed.
const BACK_FACING: f32 = 0.25;

@vertex
fn vs_splat(in: SplatIn, @builtin(vertex_index) vertex: u32, @builtin(instance_index) instance: u32) -> SplatOut {
    // Triangle strip: (-1,-1), (1,-1), (-1,1), (1,1).
    let disc = vec2<f32>(f32(vertex & 1u) * 2.0 - 1.0, f32((vertex >> 1u) & 1u) * 2.0 - 1.0);
    let corner = in.position + disc.x * view.splat_offset_x.xyz + disc.y * view.splat_offset_y.xyz;

    let p_in_camera = view.camera_from_object * vec4<f32>(in.position, 1.0);
    let depth_m = -p_in_camera.z;

    var n = (view.camera_from_object * vec4<f32>(in.normal, 0.0)).xyz;
    let len = length(n);
    if len > 1e-12 {
        n = n / len;
    } else {
        n = vec3<f32>(0.0, 0.0, 1.0);
    }
    var out: SplatOut;
    // Back-face culling (outward normals only): a degenerate quad outside the clip volume.
    if view.depth_range.w > 0.5 && n.z < -BACK_FACING {
        out.clip = vec4<f32>(2.0, 2.0, 2.0, 1.0);
        out.disc = disc;
        out.color = vec4<f32>(0.0);
        out.depth_m = depth_m;
        out.id_plus_one = 0u;
        return out;
    }
    // Two-sided: light the side that faces the camera.
    if n.z < 0.0 {
        n = -n;
    }
    let fill_dir = normalize(vec3<f32>(-0.55, 0.7, 0.45));
    let light = AMBIENT + HEADLIGHT * n.z + FILL * max(dot(n, fill_dir), 0.0);
    let near = view.depth_range.x;
    let far = view.depth_range.y;
    let t = clamp((depth_m - near) / max(far - near, 1e-9), 0.0, 1.0);
    let cue = 1.0 - DEPTH_CUE * t;

    var albedo = view.base_color.rgb;
    if view.depth_range.z > 0.5 {
        albedo = in.color.rgb;
    }

    out.clip = view.clip_from_object * vec4<f32>(corner, 1.0);
    out.disc = disc;
    out.color = vec4<f32>(clamp(albedo * light * cue, vec3<f32>(0.0), vec3<f32>(1.0)), 1.0);
    out.depth_m = depth_m;
    out.id_plus_one = instance + 1u;
    return out;
}

struct SplatTargets {
    @location(0) color: vec4<f32>,
    @location(1) id_plus_one: u32,
    @location(2) depth_m_bits: u32,
};

@fragment
fn fs_splat(in: SplatOut) -> SplatTargets {
    if dot(in.disc, in.disc) > 1.0 {
        discard;
    }
    var out: SplatTargets;
    out.color = in.color;
    out.id_plus_one = in.id_plus_one;
    out.depth_m_bits = bitcast<u32>(in.depth_m);
    return out;
}
