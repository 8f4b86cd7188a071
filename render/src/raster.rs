//! Triangle coverage on the CPU, shared by the viewport's CPU method and the pipeline's figures:
//! which pixel centres a screen-space triangle covers and its depth at each, by one rule (a
//! centre on an edge is inside), so that every picture fills a triangle the same way.

use std::ops::Range;

/// The share of a face's colour it keeps when seen edge-on under the headlight that the
/// viewport and the figures shade triangles by (`AMBIENT` of `shaders/viewport_triangles.wgsl`).
pub const HEADLIGHT_AMBIENT: f32 = 0.35;

/// A triangle on screen: corners in pixels (x right, y down, pixel centres at half-integers),
/// any winding, and a depth per corner, interpolated linearly across the screen (right for NDC
/// depth under any projection, and for metric depth under an orthographic one).
///
/// Each row is filled as one span found from the three edge lines, not by testing every pixel
/// of the bounding box: the cost is per covered pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScreenTriangle {
    corners: [[f32; 2]; 3],
    /// The barycentric weight of each corner as `a x + b y + c` (inside: all three >= 0).
    weights: [[f32; 3]; 3],
    /// The depth as `a x + b y + c`.
    depth_plane: [f32; 3],
    /// Counter-clockwise as seen with y up (clockwise in pixel coordinates).
    front_facing: bool,
}

/// How far (pixels) a centre may lie outside an edge and still count as on it: adjacent
/// triangles then leave no unfilled pixel between them whatever the rounding.
const EDGE_TOLERANCE_PX: f32 = 1e-4;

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
        let [a, b, c] = corners;
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if !area.is_finite() || area.abs() < 1e-9 || !depth.iter().all(|d| d.is_finite()) {
            return None;
        }
        // The weight of a corner is the signed area of the opposite edge and p, over the area.
        let weight = |from: [f32; 2], to: [f32; 2]| {
            let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
            [-dy / area, dx / area, (dy * from[0] - dx * from[1]) / area]
        };
        let weights = [weight(b, c), weight(c, a), weight(a, b)];
        let depth_plane = [0, 1, 2].map(|i| (0..3).map(|k| weights[k][i] * depth[k]).sum::<f32>());
        Some(Self {
            corners,
            weights,
            depth_plane,
            front_facing: area < 0.0,
        })
    }

    /// Whether the corners run counter-clockwise as seen with y up (clockwise in pixel
    /// coordinates): the front of a face wound counter-clockwise seen from outside, as the faces
    /// of a closed mesh are, under a camera that keeps handedness.
    pub fn is_front_facing(&self) -> bool {
        self.front_facing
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
        let py = y as f32 + 0.5;
        let (mut lo, mut hi) = (f32::NEG_INFINITY, f32::INFINITY);
        for [a, b, c] in self.weights {
            // a x + (b py + c) >= 0 along the row, with the tolerance in pixels.
            let at_row = b * py + c + EDGE_TOLERANCE_PX * (a * a + b * b).sqrt();
            if a > 0.0 {
                lo = lo.max(-at_row / a);
            } else if a < 0.0 {
                hi = hi.min(-at_row / a);
            } else if at_row < 0.0 {
                return;
            }
        }
        let span = centres_within(lo, hi, columns.end);
        let (first, end) = (span.start.max(columns.start), span.end);
        if first >= end {
            return;
        }
        let [da, db, dc] = self.depth_plane;
        let at_row = db * py + dc;
        for x in first..end {
            cover(x, da * (x as f32 + 0.5) + at_row);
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
        let reversed =
            ScreenTriangle::new([corners[0], corners[2], corners[1]], [0.0, 0.5, 1.0]).unwrap();
        assert_eq!(covered(&reversed, 4), covered(&t, 4));
        // (0, 0), (4, 4), (0, 4) turns counter-clockwise on screen (y down): clockwise with y up.
        assert!(!t.is_front_facing());
        assert!(reversed.is_front_facing());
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
