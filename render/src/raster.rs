//! Triangle coverage on the CPU, shared by the viewport's CPU method and the pipeline's figures:
//! which pixel centres a screen-space triangle covers and its depth at each, by one rule (a
//! centre on an edge is inside), so that every picture fills a triangle the same way.

use std::ops::Range;

/// A triangle on screen: corners in pixels (x right, y down, pixel centres at half-integers),
/// any winding, and a depth per corner, interpolated linearly across the screen (right for NDC
/// depth under any projection, and for metric depth under an orthographic one).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScreenTriangle {
    corners: [[f32; 2]; 3],
    depth: [f32; 3],
    /// Twice the signed area.
    area: f32,
}

/// Twice the signed area of (a, b, p).
fn edge(a: [f32; 2], b: [f32; 2], p: [f32; 2]) -> f32 {
    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
}

/// The indices of the pixel centres within `lo..=hi`, clamped to `0..len`.
fn centres_within(lo: f32, hi: f32, len: usize) -> Range<usize> {
    let len_f = len as f32;
    let first = (lo - 0.5).ceil().clamp(0.0, len_f) as usize;
    let end = ((hi - 0.5).floor() + 1.0).clamp(0.0, len_f) as usize;
    first..end.max(first)
}

impl ScreenTriangle {
    /// The triangle with these corners and depths; `None` when it has no area or a corner is not
    /// finite.
    pub fn new(corners: [[f32; 2]; 3], depth: [f32; 3]) -> Option<Self> {
        let area = edge(corners[0], corners[1], corners[2]);
        (area.is_finite() && area.abs() >= 1e-9 && depth.iter().all(|d| d.is_finite())).then_some(
            Self {
                corners,
                depth,
                area,
            },
        )
    }

    /// The pixel centres along `axis` (0: columns, 1: rows) of an image `len` pixels long that
    /// the triangle can cover.
    pub fn span(&self, axis: usize, len: usize) -> Range<usize> {
        let values = self.corners.map(|c| c[axis]);
        let lo = values.iter().copied().fold(f32::INFINITY, f32::min);
        let hi = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        centres_within(lo, hi, len)
    }

    /// Calls `cover(x, depth)` for each pixel of row `y` among `columns` whose centre lies in the
    /// triangle (edges included), with the depth interpolated there.
    pub fn cover_row(&self, y: usize, columns: Range<usize>, mut cover: impl FnMut(usize, f32)) {
        let [a, b, c] = self.corners;
        let py = y as f32 + 0.5;
        for x in columns {
            let p = [x as f32 + 0.5, py];
            let w = [edge(b, c, p), edge(c, a, p), edge(a, b, p)].map(|e| e / self.area);
            if w.iter().all(|&wk| wk >= 0.0) {
                cover(
                    x,
                    w[0] * self.depth[0] + w[1] * self.depth[1] + w[2] * self.depth[2],
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn covered(t: &ScreenTriangle, size: usize) -> Vec<(usize, usize, f32)> {
        let mut out = Vec::new();
        for y in t.span(1, size) {
            t.cover_row(y, t.span(0, size), |x, z| out.push((x, y, z)));
        }
        out
    }

    #[test]
    fn a_triangle_covers_the_centres_inside_it_either_winding() {
        // The lower-left half of a 4 x 4 image: centres with x + y + 1 <= 4.
        let corners = [[0.0, 0.0], [4.0, 4.0], [0.0, 4.0]];
        let t = ScreenTriangle::new(corners, [0.0, 1.0, 0.5]).unwrap();
        let pixels: Vec<(usize, usize)> = covered(&t, 4).iter().map(|&(x, y, _)| (x, y)).collect();
        let expected: Vec<(usize, usize)> = (0..4)
            .flat_map(|y| (0..4).map(move |x| (x, y)))
            .filter(|&(x, y)| x <= y)
            .collect();
        assert_eq!(pixels, expected);
        let reversed = ScreenTriangle::new([corners[0], corners[2], corners[1]], [0.0, 0.5, 1.0]);
        assert_eq!(covered(&reversed.unwrap(), 4), covered(&t, 4));
        // The depth is interpolated: the centre (0.5, 3.5) has barycentric weights 1/8, 1/8, 3/4.
        let &(_, _, z) = covered(&t, 4)
            .iter()
            .find(|p| (p.0, p.1) == (0, 3))
            .unwrap();
        let expected_z = 0.125 * 1.0 + 0.75 * 0.5;
        assert!((z - expected_z).abs() < 1e-6, "{z}");
    }

    #[test]
    fn degenerate_and_off_image_triangles_cover_nothing() {
        assert!(ScreenTriangle::new([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]], [0.0; 3]).is_none());
        assert!(ScreenTriangle::new([[0.0, 0.0], [f32::NAN, 1.0], [2.0, 0.0]], [0.0; 3]).is_none());
        let outside = ScreenTriangle::new([[-9.0, -9.0], [-5.0, -9.0], [-9.0, -5.0]], [0.0; 3]);
        assert!(covered(&outside.unwrap(), 8).is_empty());
    }
}
