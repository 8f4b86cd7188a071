//! [`super::PointMethod::CpuSplats`]: the viewport drawn on the CPU, for software GPUs
//! (lavapipe, llvmpipe), where the GPU is the same CPU running a rasteriser: there a point
//! primitive, a compute invocation per point, or a long thin line quad costs far more than these
//! loops.
//!
//! The same picture as the GPU methods draw, by the same rules: each drawn point is projected
//! into the pixel that holds it, its disc of the point size keeps, per pixel, the nearest point
//! (a key of depth, then slot), and the winner's colour is written darker towards its disc's
//! rim; each triangle is filled where a pixel centre lies inside it (edges included), at the
//! depth interpolated over it, in its colour times the headlight shade of
//! `shaders/viewport_triangles.wgsl`, unless a point or an earlier triangle is nearer; each line
//! segment is the screen-space quad of `shaders/viewport_lines.wgsl` (the segment widened by
//! half its width, no caps), filled where a pixel centre lies inside it, at the depth
//! interpolated along it, unless a point, a triangle or an earlier line is nearer. Depths are
//! exact NDC depths. The finished image is uploaded into the offscreen colour image.
//!
//! Invariant: the work is per point, per triangle or line pixel and one pass over the image; the
//! buffers are reused between frames of one size.

use super::over_points::NO_POINT_DEPTH;
use super::triangles::headlight_shade;
use super::{LineSegment, ShadedTriangle, ViewportFrame};
use crate::raster::ScreenTriangle;
use rayon::prelude::*;

/// A pixel no point covers.
const EMPTY: u64 = u64::MAX;

/// What one frame of CPU splats needs besides the points.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CpuFrame {
    /// World to wgpu clip space, column-major.
    pub clip_from_world: [[f32; 4]; 4],
    /// Image size in pixels.
    pub size: [u32; 2],
    /// Disc radius in pixels (offsets with dx^2 + dy^2 <= r^2 + r).
    pub radius_px: u32,
    /// Background RGBA8.
    pub background: [u8; 4],
    /// Line widths are scaled by this (physical pixels per logical point).
    pub line_scale: f32,
}

/// The splatted image: RGBA8 and NDC depth of the nearest point or triangle ([`NO_POINT_DEPTH`]
/// where there is none), row-major from the top-left pixel.
#[derive(Default)]
pub(crate) struct CpuImage {
    pub rgba: Vec<[u8; 4]>,
    pub depth: Vec<f32>,
    keys: Vec<u64>,
    /// Depth of the nearest line per pixel (1: none), as the GPU's line depth buffer.
    line_depth: Vec<f32>,
    /// The pixel of each drawn slot (`None`: not in view).
    centres: Vec<Option<[i32; 2]>>,
}

/// The pixel that holds `p`'s projection and its NDC depth, as `cs_splat` computes them; `None`
/// when no disc of `radius_px` around it can reach the image.
fn project(
    m: &[[f32; 4]; 4],
    p: [f32; 3],
    size: [u32; 2],
    radius_px: u32,
) -> Option<([i32; 2], f32)> {
    let row = |r: usize| m[0][r] * p[0] + m[1][r] * p[1] + m[2][r] * p[2] + m[3][r];
    let w = row(3);
    if w <= 1e-6 {
        return None;
    }
    let ndc = [row(0) / w, row(1) / w, row(2) / w];
    let size_f = [size[0] as f32, size[1] as f32];
    let margin = [0, 1].map(|i| 2.0 * (radius_px + 1) as f32 / size_f[i]);
    if !(0.0..=1.0).contains(&ndc[2])
        || ndc[0].abs() > 1.0 + margin[0]
        || ndc[1].abs() > 1.0 + margin[1]
    {
        return None;
    }
    let x = ((ndc[0] * 0.5 + 0.5) * size_f[0]).floor() as i32;
    let y = ((0.5 - ndc[1] * 0.5) * size_f[1]).floor() as i32;
    Some(([x, y], ndc[2]))
}

/// The offsets of a disc of radius `r` pixels.
fn disc(r: u32) -> Vec<[i32; 2]> {
    let r = r as i32;
    let reach = r * r + r;
    (-r..=r)
        .flat_map(|dy| (-r..=r).map(move |dx| [dx, dy]))
        .filter(|[dx, dy]| dx * dx + dy * dy <= reach)
        .collect()
}

impl CpuImage {
    /// Splats `positions` (with `colours`, by slot) into this image for `frame`.
    pub(crate) fn draw(&mut self, positions: &[[f32; 3]], colours: &[[u8; 4]], frame: &CpuFrame) {
        let [width, height] = frame.size.map(|s| s as usize);
        let pixels = width * height;
        self.keys.clear();
        self.keys.resize(pixels, EMPTY);
        self.centres.clear();
        let offsets = disc(frame.radius_px);
        for (slot, &p) in positions.iter().enumerate() {
            let projected = project(&frame.clip_from_world, p, frame.size, frame.radius_px);
            self.centres.push(projected.map(|(pixel, _)| pixel));
            let Some(([x, y], z)) = projected else {
                continue;
            };
            let key = (u64::from(z.to_bits()) << 32) | slot as u64;
            for [dx, dy] in &offsets {
                let (qx, qy) = (x + dx, y + dy);
                if qx >= 0 && qy >= 0 && (qx as usize) < width && (qy as usize) < height {
                    let k = &mut self.keys[qy as usize * width + qx as usize];
                    *k = (*k).min(key);
                }
            }
        }
        let r = frame.radius_px as f32;
        let reach = (r * r + r).max(1.0);
        self.rgba.resize(pixels, frame.background);
        self.depth.resize(pixels, NO_POINT_DEPTH);
        let rows = band_rows(height);
        let centres = &self.centres;
        self.rgba
            .par_chunks_mut(rows * width)
            .zip(self.depth.par_chunks_mut(rows * width))
            .zip(self.keys.par_chunks(rows * width))
            .enumerate()
            .for_each(|(band, ((rgba, depth), keys))| {
                let first = band * rows * width;
                for (i, &key) in keys.iter().enumerate() {
                    if key == EMPTY {
                        rgba[i] = frame.background;
                        depth[i] = NO_POINT_DEPTH;
                        continue;
                    }
                    let slot = (key & u64::from(u32::MAX)) as usize;
                    let Some([cx, cy]) = centres[slot] else {
                        continue;
                    };
                    let index = first + i;
                    let (dx, dy) = ((index % width) as i32 - cx, (index / width) as i32 - cy);
                    let shade = 1.0 - 0.3 * (dx * dx + dy * dy) as f32 / reach;
                    let [cr, cg, cb, _] = colours[slot];
                    let shaded = |c: u8| (f32::from(c) * shade).round() as u8;
                    rgba[i] = [shaded(cr), shaded(cg), shaded(cb), 255];
                    depth[i] = f32::from_bits((key >> 32) as u32);
                }
            });
    }
}

/// A triangle on screen (pixels, NDC depths) with its shaded colour and the image rows and
/// columns it can cover.
struct ShadedScreenTriangle {
    screen: ScreenTriangle,
    colour: [u8; 4],
    rows: std::ops::Range<usize>,
    columns: std::ops::Range<usize>,
}

impl ShadedScreenTriangle {
    /// `triangle` on screen for `frame`; `None` when a corner is behind the camera, it has no
    /// area, or it shows its back.
    fn new(triangle: &ShadedTriangle, frame: &CpuFrame) -> Option<Self> {
        let m = &frame.clip_from_world;
        let size = [frame.size[0] as f32, frame.size[1] as f32];
        let mut corners = [[0.0; 2]; 3];
        let mut depth = [0.0; 3];
        for (k, p) in triangle.vertices.iter().enumerate() {
            let clip =
                [0, 1, 2, 3].map(|r| m[0][r] * p[0] + m[1][r] * p[1] + m[2][r] * p[2] + m[3][r]);
            if clip[3] <= 1e-6 {
                return None;
            }
            corners[k] = [
                (clip[0] / clip[3] * 0.5 + 0.5) * size[0],
                (0.5 - clip[1] / clip[3] * 0.5) * size[1],
            ];
            depth[k] = clip[2] / clip[3];
        }
        let screen = ScreenTriangle::new(corners, depth).filter(ScreenTriangle::is_front_facing)?;
        let shade = headlight_shade(m, triangle.normal(), triangle.vertices[0]);
        let [r, g, b, _] = triangle.colour;
        let shaded = |c: u8| (f32::from(c) * shade).round().clamp(0.0, 255.0) as u8;
        Some(Self {
            screen,
            colour: [shaded(r), shaded(g), shaded(b), 255],
            rows: screen.span(1, frame.size[1] as usize),
            columns: screen.span(0, frame.size[0] as usize),
        })
    }

    /// Fills its pixels in `rows` of `band` where it is nearer than what the band's depth holds
    /// (points and earlier triangles), and records its depth there.
    fn fill(&self, band: &mut TriangleBand<'_>, rows: std::ops::Range<usize>) {
        for y in rows {
            let row = (y - band.first_row) * band.width;
            self.screen.cover_row(y, self.columns.clone(), |x, z| {
                let index = row + x;
                if (0.0..=1.0).contains(&z) && z <= band.depth[index] {
                    band.depth[index] = z;
                    band.rgba[index] = self.colour;
                }
            });
        }
    }
}

/// Consecutive rows of the image, drawn by one thread: the triangles' view of it.
struct TriangleBand<'a> {
    first_row: usize,
    width: usize,
    rgba: &'a mut [[u8; 4]],
    depth: &'a mut [f32],
}

/// A line segment on screen: its ends in pixels (y down) and NDC depths.
struct ScreenSegment {
    a: [f32; 2],
    b: [f32; 2],
    depth: [f32; 2],
}

/// `segment` on screen as `vs_line` places it; `None` when an end is behind the camera.
fn screen_segment(
    m: &[[f32; 4]; 4],
    segment: &LineSegment,
    size: [u32; 2],
) -> Option<ScreenSegment> {
    let clip = |p: [f32; 3]| {
        [0, 1, 2, 3].map(|r| m[0][r] * p[0] + m[1][r] * p[1] + m[2][r] * p[2] + m[3][r])
    };
    let (ca, cb) = (clip(segment.a), clip(segment.b));
    if ca[3] <= 1e-6 || cb[3] <= 1e-6 {
        return None;
    }
    let pixel = |c: [f32; 4]| {
        [
            (c[0] / c[3] * 0.5 + 0.5) * size[0] as f32,
            (0.5 - c[1] / c[3] * 0.5) * size[1] as f32,
        ]
    };
    Some(ScreenSegment {
        a: pixel(ca),
        b: pixel(cb),
        depth: [ca[2] / ca[3], cb[2] / cb[3]],
    })
}

/// A line segment's quad on screen, as `vs_line` draws it: the pixel centres `p` with
/// `0 <= (p - a) . dir <= length` and `|(p - a) . normal| <= half_width`.
struct Quad {
    a: [f32; 2],
    dir: [f32; 2],
    normal: [f32; 2],
    length: f32,
    half_width: f32,
    depth: [f32; 2],
    colour: [u8; 4],
    /// The image rows it can cover.
    rows: std::ops::Range<usize>,
}

impl Quad {
    fn new(segment: &LineSegment, frame: &CpuFrame) -> Option<Self> {
        let screen = screen_segment(&frame.clip_from_world, segment, frame.size)?;
        let along = [screen.b[0] - screen.a[0], screen.b[1] - screen.a[1]];
        let length = (along[0] * along[0] + along[1] * along[1]).sqrt();
        if length < 1e-6 {
            return None;
        }
        let dir = [along[0] / length, along[1] / length];
        let normal = [-dir[1], dir[0]];
        let half_width = 0.5 * segment.width_px * frame.line_scale;
        let reach_y = normal[1].abs() * half_width;
        let y_min = screen.a[1].min(screen.b[1]) - reach_y;
        let y_max = screen.a[1].max(screen.b[1]) + reach_y;
        let height = frame.size[1] as f32;
        let first_row = (y_min - 0.5).ceil().clamp(0.0, height) as usize;
        let end_row = ((y_max - 0.5).floor() + 1.0).clamp(0.0, height) as usize;
        let [r, g, b, _] = segment.colour;
        Some(Self {
            a: screen.a,
            dir,
            normal,
            length,
            half_width,
            depth: screen.depth,
            colour: [r, g, b, 255],
            rows: first_row..end_row,
        })
    }

    /// Fills the quad's pixels in `rows` of a band of the image that starts at row `first_row`
    /// (`rgba`, `point_depth` and `line_depth` are the band's rows), unless a point, a triangle
    /// or an earlier line is nearer.
    fn fill(&self, band: &mut Band<'_>, rows: std::ops::Range<usize>) {
        let width = band.width;
        for y in rows {
            let cy = y as f32 + 0.5 - self.a[1];
            // Each bound is k * cx + c within [lo, hi], with cx = x + 0.5 - a.x.
            let mut x_range = (f32::NEG_INFINITY, f32::INFINITY);
            for (k, c, lo, hi) in [
                (self.dir[0], self.dir[1] * cy, 0.0, self.length),
                (
                    self.normal[0],
                    self.normal[1] * cy,
                    -self.half_width,
                    self.half_width,
                ),
            ] {
                if k.abs() < 1e-9 {
                    if c < lo || c > hi {
                        x_range = (1.0, 0.0);
                    }
                    continue;
                }
                let (x0, x1) = ((lo - c) / k, (hi - c) / k);
                x_range = (x_range.0.max(x0.min(x1)), x_range.1.min(x0.max(x1)));
            }
            let first = (x_range.0 + self.a[0] - 0.5).ceil().max(0.0);
            let last = (x_range.1 + self.a[0] - 0.5)
                .floor()
                .min(width as f32 - 1.0);
            // NaN-safe: an empty or undefined span draws nothing.
            if first.partial_cmp(&last).is_none_or(|o| o.is_gt()) {
                continue;
            }
            let row = (y - band.first_row) * width;
            for x in first as usize..=last as usize {
                let t =
                    ((x as f32 + 0.5 - self.a[0]) * self.dir[0] + cy * self.dir[1]) / self.length;
                let z = self.depth[0] + t.clamp(0.0, 1.0) * (self.depth[1] - self.depth[0]);
                let index = row + x;
                if !(0.0..=1.0).contains(&z)
                    || z > band.line_depth[index]
                    || band.point_depth[index] < z
                {
                    continue;
                }
                band.line_depth[index] = z;
                band.rgba[index] = self.colour;
            }
        }
    }
}

/// Consecutive rows of the image, drawn by one thread.
struct Band<'a> {
    first_row: usize,
    width: usize,
    rgba: &'a mut [[u8; 4]],
    point_depth: &'a [f32],
    line_depth: &'a mut [f32],
}

/// Rows per band of the image for `height` rows: a few bands per thread.
fn band_rows(height: usize) -> usize {
    height.div_ceil(4 * rayon::current_num_threads()).max(1)
}

impl CpuImage {
    /// Draws `triangles` over the splatted points (after [`Self::draw`] for the same frame), the
    /// image's bands in parallel, each band's triangles in their order.
    pub(crate) fn draw_triangles(&mut self, triangles: &[ShadedTriangle], frame: &CpuFrame) {
        let [width, height] = frame.size.map(|s| s as usize);
        let screen: Vec<ShadedScreenTriangle> = triangles
            .iter()
            .filter_map(|t| ShadedScreenTriangle::new(t, frame))
            .filter(|t| !t.rows.is_empty() && !t.columns.is_empty())
            .collect();
        if screen.is_empty() || width == 0 {
            return;
        }
        let rows = band_rows(height);
        self.rgba
            .par_chunks_mut(rows * width)
            .zip(self.depth.par_chunks_mut(rows * width))
            .enumerate()
            .for_each(|(index, (rgba, depth))| {
                let first_row = index * rows;
                let end_row = first_row + rgba.len() / width;
                let mut band = TriangleBand {
                    first_row,
                    width,
                    rgba,
                    depth,
                };
                for triangle in &screen {
                    let rows = triangle.rows.start.max(first_row)..triangle.rows.end.min(end_row);
                    if !rows.is_empty() {
                        triangle.fill(&mut band, rows);
                    }
                }
            });
    }

    /// Draws `lines` over the splatted points and the triangles (after [`Self::draw`] and
    /// [`Self::draw_triangles`] for the same frame), the image's bands in parallel, each band's
    /// segments in their order.
    pub(crate) fn draw_lines(&mut self, lines: &[LineSegment], frame: &CpuFrame) {
        let [width, height] = frame.size.map(|s| s as usize);
        self.line_depth.clear();
        self.line_depth.resize(width * height, 1.0);
        let quads: Vec<Quad> = lines.iter().filter_map(|l| Quad::new(l, frame)).collect();
        if quads.is_empty() {
            return;
        }
        let rows = band_rows(height);
        self.rgba
            .par_chunks_mut(rows * width)
            .zip(self.line_depth.par_chunks_mut(rows * width))
            .zip(self.depth.par_chunks(rows * width))
            .enumerate()
            .for_each(|(index, ((rgba, line_depth), point_depth))| {
                let first_row = index * rows;
                let end_row = first_row + rgba.len() / width;
                let mut band = Band {
                    first_row,
                    width,
                    rgba,
                    point_depth,
                    line_depth,
                };
                for quad in &quads {
                    let rows = quad.rows.start.max(first_row)..quad.rows.end.min(end_row);
                    if !rows.is_empty() {
                        quad.fill(&mut band, rows);
                    }
                }
            });
    }
}

/// The CPU path: the points in their stored order, the triangles, the lines, and the image of
/// the last size.
#[derive(Default)]
pub(crate) struct CpuSplats {
    positions: Vec<[f32; 3]>,
    colours: Vec<[u8; 4]>,
    triangles: Vec<ShadedTriangle>,
    lines: Vec<LineSegment>,
    image: CpuImage,
}

impl CpuSplats {
    /// Keeps the points (stored order) for the next frames.
    pub(crate) fn set_points(&mut self, positions: Vec<[f32; 3]>, colours: Vec<[u8; 4]>) {
        self.positions = positions;
        self.colours = colours;
    }

    /// Replaces the points' colours (stored order, same count).
    pub(crate) fn set_colours(&mut self, colours: Vec<[u8; 4]>) {
        self.colours = colours;
    }

    /// Replaces the triangles.
    pub(crate) fn set_triangles(&mut self, triangles: &[ShadedTriangle]) {
        self.triangles = triangles.to_vec();
    }

    /// Replaces the line segments.
    pub(crate) fn set_lines(&mut self, lines: &[LineSegment]) {
        self.lines = lines.to_vec();
    }

    /// Draws the frame's first `drawn` points, the triangles and the lines and uploads the image into
    /// `colour`, the offscreen colour image of `frame.size_px`.
    pub(crate) fn record(
        &mut self,
        queue: &wgpu::Queue,
        frame: &ViewportFrame,
        drawn: u32,
        colour: &wgpu::Texture,
    ) {
        let size = [colour.width(), colour.height()];
        let drawn = (drawn as usize).min(self.positions.len());
        let cpu_frame = CpuFrame {
            clip_from_world: frame.clip_from_world,
            size,
            radius_px: super::disc_radius_px(frame),
            background: frame
                .background
                .map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8),
            line_scale: frame.pixels_per_point,
        };
        self.image
            .draw(&self.positions[..drawn], &self.colours[..drawn], &cpu_frame);
        self.image.draw_triangles(&self.triangles, &cpu_frame);
        self.image.draw_lines(&self.lines, &cpu_frame);
        queue.write_texture(
            colour.as_image_copy(),
            bytemuck::cast_slice(&self.image.rgba),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(size[0] * 4),
                rows_per_image: None,
            },
            wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: 1,
            },
        );
    }
}

#[cfg(test)]
mod tests {
    use super::super::triangles::AMBIENT;
    use super::*;

    const IDENTITY: [[f32; 4]; 4] = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ];

    fn frame(radius_px: u32) -> CpuFrame {
        CpuFrame {
            clip_from_world: IDENTITY,
            size: [8, 8],
            radius_px,
            background: [10, 20, 30, 255],
            line_scale: 1.0,
        }
    }

    #[test]
    fn the_nearest_point_wins_its_disc_and_is_shaded_towards_the_rim() {
        // Pixel (4, 3) holds NDC (0.1, 0.1); two points there at depths 0.5 and 0.25.
        let positions = [[0.1, 0.1, 0.5], [0.1, 0.1, 0.25], [-0.9, -0.9, 0.1]];
        let colours = [[200, 0, 0, 255], [0, 200, 0, 255], [0, 0, 200, 255]];
        let mut image = CpuImage::default();
        image.draw(&positions, &colours, &frame(1));
        let at = |x: usize, y: usize| (image.rgba[y * 8 + x], image.depth[y * 8 + x]);
        assert_eq!(at(4, 3), ([0, 200, 0, 255], 0.25));
        // A neighbour of the centre: shade 1 - 0.3 * 1 / 2.
        assert_eq!(at(5, 3), ([0, 170, 0, 255], 0.25));
        // A diagonal neighbour: shade 1 - 0.3 * 2 / 2.
        assert_eq!(at(5, 4), ([0, 140, 0, 255], 0.25));
        assert_eq!(at(6, 3), ([10, 20, 30, 255], NO_POINT_DEPTH));
        // The corner point's disc is clipped at the image border.
        assert_eq!(at(0, 7).1, 0.1);
        assert_eq!(at(1, 7).1, 0.1);
        let covered = image.depth.iter().filter(|&&d| d != NO_POINT_DEPTH).count();
        assert_eq!(covered, 9 + 4);
    }

    #[test]
    fn points_outside_the_clip_volume_are_not_drawn() {
        let positions = [[0.0, 0.0, -0.5], [0.0, 0.0, 1.5], [5.0, 0.0, 0.5]];
        let colours = [[255; 4]; 3];
        let mut image = CpuImage::default();
        image.draw(&positions, &colours, &frame(2));
        assert!(image.depth.iter().all(|&d| d == NO_POINT_DEPTH));
        assert!(image.rgba.iter().all(|&c| c == [10, 20, 30, 255]));
    }

    #[test]
    fn a_line_fills_its_quad_unless_a_point_or_a_line_is_nearer() {
        // From pixel (1, 4) to (7, 4) at depth 0.5, 2 px wide: the pixel centres of rows 3 and 4,
        // columns 1 to 6.
        let line = |depth: f32, colour| LineSegment {
            a: [-0.75, 0.0, depth],
            b: [0.75, 0.0, depth],
            colour,
            width_px: 2.0,
        };
        let mut image = CpuImage::default();
        // A point nearer than the line at pixel (3, 4), one farther at (5, 3).
        image.draw(
            &[[-0.1, -0.1, 0.25], [0.4, 0.1, 0.75]],
            &[[200, 0, 0, 255], [0, 0, 200, 255]],
            &frame(0),
        );
        image.draw_lines(
            &[line(0.5, [0, 255, 0, 255]), line(0.6, [255, 255, 0, 255])],
            &frame(0),
        );
        let green: Vec<(usize, usize)> = (0..64)
            .filter(|i| image.rgba[*i] == [0, 255, 0, 255])
            .map(|i| (i % 8, i / 8))
            .collect();
        let expected: Vec<(usize, usize)> = [3, 4]
            .into_iter()
            .flat_map(|y| (1..=6).map(move |x| (x, y)))
            .filter(|&p| p != (3, 4))
            .collect();
        assert_eq!(green, expected);
        assert_eq!(image.rgba[4 * 8 + 3], [200, 0, 0, 255]);
    }

    #[test]
    fn a_triangle_covers_the_pixel_centres_inside_it_unless_a_point_is_nearer() {
        // Facing the (orthographic, identity) camera: lit head-on, so its colour is unshaded.
        // Corners at pixels (0, 0), (8, 0) and (0, 8): the centres with x + y + 1 <= 8.
        let triangle = |depth: f32, colour| ShadedTriangle {
            vertices: [[-1.0, 1.0, depth], [-1.0, -1.0, depth], [1.0, 1.0, depth]],
            colour,
        };
        let mut image = CpuImage::default();
        image.draw(&[[0.1, 0.6, 0.25]], &[[200, 0, 0, 255]], &frame(0));
        image.draw_triangles(
            &[
                triangle(0.5, [0, 250, 0, 255]),
                triangle(0.75, [0, 0, 250, 255]),
            ],
            &frame(0),
        );
        let green: Vec<(usize, usize)> = (0..64)
            .filter(|i| image.rgba[*i] == [0, 250, 0, 255])
            .map(|i| (i % 8, i / 8))
            .collect();
        let expected: Vec<(usize, usize)> = (0..8)
            .flat_map(|y| (0..8).map(move |x| (x, y)))
            .filter(|&(x, y)| x + y < 8 && (x, y) != (4, 1))
            .collect();
        assert_eq!(green, expected);
        // The nearer point at (4, 1) stays; the farther triangle shows nowhere.
        assert_eq!(image.rgba[8 + 4], [200, 0, 0, 255]);
        assert!(image.rgba.iter().all(|&c| c != [0, 0, 250, 255]));
        assert_eq!(image.depth[7 * 8], 0.5);
        // Its back is not drawn: the same triangle wound the other way, nearest of all.
        let mut back = triangle(0.1, [250, 250, 250, 255]);
        back.vertices.swap(1, 2);
        let before = image.rgba.clone();
        image.draw_triangles(&[back], &frame(0));
        assert_eq!(image.rgba, before);
        // A line behind the triangle is hidden by it, one beside it is not.
        image.draw_lines(
            &[LineSegment {
                a: [-1.0, -0.75, 0.6],
                b: [1.0, -0.75, 0.6],
                colour: [255, 255, 0, 255],
                width_px: 1.0,
            }],
            &frame(0),
        );
        let yellow: Vec<usize> = (0..8)
            .filter(|x| image.rgba[7 * 8 + x] == [255, 255, 0, 255])
            .collect();
        assert_eq!(yellow, (1..8).collect::<Vec<_>>());
    }

    #[test]
    fn a_tilted_triangle_is_shaded_by_the_cosine_to_the_camera_ray() {
        // Its normal (0, 1.5, -2) makes cos = 0.8 with the identity camera's ray (0, 0, 1).
        let triangle = ShadedTriangle {
            vertices: [[-1.0, 0.5, 0.9], [-1.0, -0.5, 0.15], [1.0, 0.5, 0.9]],
            colour: [200, 100, 0, 255],
        };
        let mut image = CpuImage::default();
        image.draw(&[], &[], &frame(0));
        image.draw_triangles(&[triangle], &frame(0));
        let shade = AMBIENT + (1.0 - AMBIENT) * 0.8;
        let lit = image.rgba[3 * 8];
        assert_eq!(
            lit,
            [
                (200.0 * shade).round() as u8,
                (100.0 * shade).round() as u8,
                0,
                255
            ]
        );
        assert_eq!(image.rgba[0], [10, 20, 30, 255], "row 0 is outside it");
    }

    #[test]
    fn the_disc_has_the_shaders_offsets() {
        assert_eq!(disc(0), vec![[0, 0]]);
        assert_eq!(disc(1).len(), 9);
        // r = 2: dx^2 + dy^2 <= 6 leaves out the four corners.
        assert_eq!(disc(2).len(), 21);
    }
}
