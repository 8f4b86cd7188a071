//! Flat-shaded triangles in the viewport (the grasp glyphs' hand models): the public
//! [`ShadedTriangle`], the vertices the GPU methods draw it from
//! (`shaders/viewport_triangles.wgsl`), and the headlight shade the CPU method computes the same
//! way.

use bytemuck::{Pod, Zeroable};

pub(crate) const TRIANGLES_WGSL: &str = include_str!("../../../shaders/viewport_triangles.wgsl");

/// The share of a triangle's colour it keeps when lit edge-on (`AMBIENT` of the shader).
pub(crate) const AMBIENT: f32 = crate::raster::HEADLIGHT_AMBIENT;

/// A triangle in world coordinates with one colour, drawn flat-shaded by a headlight (brightest
/// where the face looks at the camera, [`AMBIENT`] of its colour edge-on) and depth tested
/// against the points, the lines and the other triangles. Its corners run counter-clockwise
/// seen from its front, as the outward faces of a closed mesh do; its back is not drawn (for a
/// closed mesh, half the pixels to fill).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct ShadedTriangle {
    /// The corners.
    pub vertices: [[f32; 3]; 3],
    /// RGBA8 colour (display-encoded) when lit head-on.
    pub colour: [u8; 4],
}

impl ShadedTriangle {
    /// The face normal (not normalised; zero for a degenerate triangle).
    pub fn normal(&self) -> [f32; 3] {
        let [a, b, c] = self.vertices;
        cross(sub(b, a), sub(c, a))
    }
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The headlight's shade of a face of `normal` seen along the camera ray through `anchor`
/// (`headlight` of the shader): the ray through NDC (x, y) is the intersection of the planes
/// `(row0 - x row3) . p = 0` and `(row1 - y row3) . p = 0` of `clip_from_world` (column-major),
/// for a perspective or an orthographic camera alike.
pub(crate) fn headlight_shade(m: &[[f32; 4]; 4], normal: [f32; 3], anchor: [f32; 3]) -> f32 {
    let clip = |r: usize| m[0][r] * anchor[0] + m[1][r] * anchor[1] + m[2][r] * anchor[2] + m[3][r];
    let w = clip(3).max(1e-6);
    let (x, y) = (clip(0) / w, clip(1) / w);
    let row = |r: usize| [m[0][r], m[1][r], m[2][r]];
    let (row0, row1, row3) = (row(0), row(1), row(3));
    let ray = cross(
        [0, 1, 2].map(|i| row0[i] - x * row3[i]),
        [0, 1, 2].map(|i| row1[i] - y * row3[i]),
    );
    let scale = dot(normal, normal).sqrt() * dot(ray, ray).sqrt();
    let cosine = if scale > 1e-20 {
        dot(normal, ray).abs() / scale
    } else {
        0.0
    };
    AMBIENT + (1.0 - AMBIENT) * cosine
}

/// A vertex of `vs_triangle`: its position, its face's normal and first vertex, the colour.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub(crate) struct TriangleVertex {
    position: [f32; 3],
    normal: [f32; 3],
    anchor: [f32; 3],
    colour: [u8; 4],
}

/// The three vertices of each triangle, in order.
pub(crate) fn triangle_vertices(triangles: &[ShadedTriangle]) -> Vec<TriangleVertex> {
    triangles
        .iter()
        .flat_map(|t| {
            let normal = t.normal();
            t.vertices.map(|position| TriangleVertex {
                position,
                normal,
                anchor: t.vertices[0],
                colour: t.colour,
            })
        })
        .collect()
}

const TRIANGLE_ATTRIBUTES: [wgpu::VertexAttribute; 4] = wgpu::vertex_attr_array![
    0 => Float32x3, 1 => Float32x3, 2 => Float32x3, 3 => Unorm8x4
];

const TRIANGLE_BUFFERS: [Option<wgpu::VertexBufferLayout<'static>>; 1] =
    [Some(wgpu::VertexBufferLayout {
        array_stride: size_of::<TriangleVertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &TRIANGLE_ATTRIBUTES,
    })];

/// The vertex stage of a triangle pipeline: `vs_triangle` of `module` over [`TriangleVertex`].
pub(crate) fn triangle_vertex_state(module: &wgpu::ShaderModule) -> wgpu::VertexState<'_> {
    wgpu::VertexState {
        module,
        entry_point: Some("vs_triangle"),
        compilation_options: Default::default(),
        buffers: &TRIANGLE_BUFFERS,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An orthographic camera looking down -z (NDC x = x, y = y, z = 0.5 - 0.1 z).
    const ORTHO: [[f32; 4]; 4] = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, -0.1, 0.0],
        [0.0, 0.0, 0.5, 1.0],
    ];

    #[test]
    fn a_face_towards_the_camera_is_lit_and_one_edge_on_keeps_the_ambient_share() {
        let facing = headlight_shade(&ORTHO, [0.0, 0.0, 2.0], [0.3, 0.2, 0.0]);
        assert!((facing - 1.0).abs() < 1e-6, "{facing}");
        let away = headlight_shade(&ORTHO, [0.0, 0.0, -1.0], [0.3, 0.2, 0.0]);
        assert!((away - 1.0).abs() < 1e-6, "either winding: {away}");
        let edge_on = headlight_shade(&ORTHO, [1.0, 0.0, 0.0], [0.0; 3]);
        assert!((edge_on - AMBIENT).abs() < 1e-6, "{edge_on}");
        let tilted = headlight_shade(&ORTHO, [1.0, 0.0, 1.0], [0.0; 3]);
        let expected = AMBIENT + (1.0 - AMBIENT) * std::f32::consts::FRAC_1_SQRT_2;
        assert!((tilted - expected).abs() < 1e-6, "{tilted}");
    }

    #[test]
    fn a_perspective_camera_lights_along_the_ray_through_the_triangle() {
        // A camera at the origin looking down -z (90 degrees): the ray through (1, 0, -1) is
        // (1, 0, -1), so a face with that normal is lit head-on.
        let (near, far) = (0.1f32, 10.0f32);
        let perspective = [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, far / (near - far), -1.0],
            [0.0, 0.0, near * far / (near - far), 0.0],
        ];
        let shade = headlight_shade(&perspective, [1.0, 0.0, -1.0], [1.0, 0.0, -1.0]);
        assert!((shade - 1.0).abs() < 1e-5, "{shade}");
        let frontal = headlight_shade(&perspective, [0.0, 0.0, 1.0], [1.0, 0.0, -1.0]);
        let expected = AMBIENT + (1.0 - AMBIENT) * std::f32::consts::FRAC_1_SQRT_2;
        assert!((frontal - expected).abs() < 1e-5, "{frontal}");
    }

    #[test]
    fn every_vertex_carries_its_faces_normal_and_first_vertex() {
        let t = ShadedTriangle {
            vertices: [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            colour: [1, 2, 3, 4],
        };
        let vertices = triangle_vertices(&[t, t]);
        assert_eq!(vertices.len(), 6);
        assert!(vertices.iter().all(|v| v.normal == [0.0, 0.0, 1.0]
            && v.anchor == [0.0; 3]
            && v.colour == [1, 2, 3, 4]));
        assert_eq!(vertices[4].position, [1.0, 0.0, 0.0]);
        assert_eq!(size_of::<TriangleVertex>(), 40);
        assert_eq!(size_of::<ShadedTriangle>(), 40);
    }
}
