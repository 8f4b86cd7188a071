//! [`super::PointMethod::CpuSplats`]: the viewport's points splatted on the CPU, for software
//! GPUs (lavapipe, llvmpipe), where the GPU is the same CPU running a rasteriser: there a point
//! primitive, or a compute invocation per point, costs far more than this loop.
//!
//! The same picture as `shaders/viewport_splat.wgsl` draws, by the same steps: each drawn point
//! is projected into the pixel that holds it, its disc of the point size keeps, per pixel, the
//! nearest point (a key of depth, then slot), and the winner's colour is written darker towards
//! its disc's rim. The depth is the exact NDC depth (no quantisation). The colour and point-depth
//! images are uploaded and the lines are drawn over them on the GPU ([`LinesOverPoints`]).
//!
//! Invariant: the work is per point plus one pass over the pixels; the image buffers are reused
//! between frames of one size.

use super::ViewportFrame;
use super::lines::{LinesOverPoints, NO_POINT_DEPTH, PointDepth};
use super::splat::{SplatScene, SplatTarget};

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
}

/// The splatted image: RGBA8 and NDC depth ([`NO_POINT_DEPTH`] where no point won), row-major
/// from the top-left pixel.
#[derive(Default)]
pub(crate) struct CpuImage {
    pub rgba: Vec<[u8; 4]>,
    pub depth: Vec<f32>,
    keys: Vec<u64>,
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
        for (index, &key) in self.keys.iter().enumerate() {
            if key == EMPTY {
                self.rgba[index] = frame.background;
                self.depth[index] = NO_POINT_DEPTH;
                continue;
            }
            let slot = (key & u64::from(u32::MAX)) as usize;
            let Some([cx, cy]) = self.centres[slot] else {
                continue;
            };
            let (dx, dy) = ((index % width) as i32 - cx, (index / width) as i32 - cy);
            let shade = 1.0 - 0.3 * (dx * dx + dy * dy) as f32 / reach;
            let [cr, cg, cb, _] = colours[slot];
            let shaded = |c: u8| (f32::from(c) * shade).round() as u8;
            self.rgba[index] = [shaded(cr), shaded(cg), shaded(cb), 255];
            self.depth[index] = f32::from_bits((key >> 32) as u32);
        }
    }
}

/// The CPU-splat path: the points in their stored order and the images of the last size.
#[derive(Default)]
pub(crate) struct CpuSplats {
    positions: Vec<[f32; 3]>,
    colours: Vec<[u8; 4]>,
    image: CpuImage,
    point_depth: Option<PointDepth>,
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

    /// Splats the drawn points, uploads the images into `target.colour_texture` and the
    /// point-depth image, and records the lines over them.
    pub(crate) fn record(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        frame: &ViewportFrame,
        scene: &SplatScene<'_>,
        target: &SplatTarget<'_>,
        lines: &LinesOverPoints,
    ) {
        let size = target.size;
        let drawn = (scene.drawn as usize).min(self.positions.len());
        let cpu_frame = CpuFrame {
            clip_from_world: frame.clip_from_world,
            size,
            radius_px: super::disc_radius_px(frame),
            background: frame
                .background
                .map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8),
        };
        self.image
            .draw(&self.positions[..drawn], &self.colours[..drawn], &cpu_frame);
        if self.point_depth.as_ref().map(|d| d.size) != Some(size) {
            self.point_depth = Some(lines.point_depth(device, size, wgpu::TextureUsages::COPY_DST));
        }
        let Some(point_depth) = &self.point_depth else {
            return;
        };
        let extent = wgpu::Extent3d {
            width: size[0],
            height: size[1],
            depth_or_array_layers: 1,
        };
        let layout = wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(size[0] * 4),
            rows_per_image: None,
        };
        queue.write_texture(
            target.colour_texture.as_image_copy(),
            bytemuck::cast_slice(&self.image.rgba),
            layout,
            extent,
        );
        queue.write_texture(
            point_depth.texture.as_image_copy(),
            bytemuck::cast_slice(&self.image.depth),
            layout,
            extent,
        );
        if let Some(segments) = scene.lines {
            lines.draw(
                encoder,
                scene.frame_bind_group,
                point_depth,
                target.colour,
                target.depth,
                segments,
            );
        }
    }
}

#[cfg(test)]
mod tests {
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
    fn the_disc_has_the_shaders_offsets() {
        assert_eq!(disc(0), vec![[0, 0]]);
        assert_eq!(disc(1).len(), 9);
        // r = 2: dx^2 + dy^2 <= 6 leaves out the four corners.
        assert_eq!(disc(2).len(), 21);
    }
}
