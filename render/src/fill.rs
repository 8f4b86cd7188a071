//! [`crate::headless::SplatMethod::PointsThenFill`], on the CPU: a visibility pass and a
//! screen-space fill.
//!
//! The visibility pass projects every point into the pixel it falls in (the pixel whose area holds
//! its projection, as a 1-pixel point primitive would cover) and keeps, per pixel, the point
//! nearest to the camera. Each pixel then takes the nearest of those winners within a square
//! window of half-side `r` pixels around it: a min filter over keys that order by depth first and
//! point id second. That is exactly a render of every point as a
//! flat square splat of half-side `r` centred on its pixel with one depth test, so the contract of
//! the round splats holds: a pixel's id is the point nearest to the camera among the points whose
//! splat covers it, and its depth is that point's. The filter is separable (rows, then columns)
//! and costs O(1) per pixel whatever `r` (van Herk / Gil-Werman: block prefix and suffix minima).
//! Shading is per point (flat), as in `shaders/splat_points.wgsl`.

use crate::headless::{
    BACKGROUND_RGBA, DEFAULT_POINT_RGBA, NO_POINT, RenderedImage, SplatCamera, SplatCloud,
};

/// A pixel with no point.
const EMPTY: u64 = u64::MAX;

/// Lighting constants of `shaders/splat_points.wgsl`.
const HEADLIGHT: f32 = 0.62;
const FILL: f32 = 0.28;
const AMBIENT: f32 = 0.18;
const DEPTH_CUE: f32 = 0.45;

/// Columns processed together by the vertical pass (their block minima stay in cache).
const COLUMN_STRIP: usize = 32;

/// A point's depth and colour in one view.
pub(crate) struct ShadedPoints {
    /// Depth in metres in front of the camera, per point.
    pub depth_m: Vec<f32>,
    /// Shaded RGBA8, per point.
    pub rgba: Vec<[u8; 4]>,
}

/// The half-side in whole pixels of the square splat with the area of a disc of `radius_m`
/// (0: each point covers its own pixel only).
pub(crate) fn square_half_side_px(radius_m: f32, metres_per_pixel: f32) -> usize {
    let radius_px = radius_m / metres_per_pixel;
    let half_side = radius_px * std::f32::consts::PI.sqrt() * 0.5;
    // Finite and at most a few thousand for any valid camera; the cast saturates otherwise.
    half_side.round() as usize
}

/// Depth and flat shading of every point in one view: a headlight along the view direction plus
/// a fill light from the upper left, two-sided, darkened with depth (`shaders/splat_points.wgsl`).
pub(crate) fn shade_points(cloud: &SplatCloud<'_>, camera: &SplatCamera) -> ShadedPoints {
    let m = camera.camera_from_object;
    let fill_dir = {
        let d = [-0.55f32, 0.7, 0.45];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        d.map(|c| c / len)
    };
    let span = (camera.far_m - camera.near_m).max(1e-9);
    let base = DEFAULT_POINT_RGBA;
    let n = cloud.positions.len();
    let mut depth_m = Vec::with_capacity(n);
    let mut rgba = Vec::with_capacity(n);
    for (i, (p, normal)) in cloud.positions.iter().zip(cloud.normals).enumerate() {
        let z = m[0][2] * p[0] + m[1][2] * p[1] + m[2][2] * p[2] + m[3][2];
        let depth = -z;
        depth_m.push(depth);
        let mut c: [f32; 3] = std::array::from_fn(|r| {
            m[0][r] * normal[0] + m[1][r] * normal[1] + m[2][r] * normal[2]
        });
        let len = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
        if len > 1e-12 {
            c = c.map(|v| v / len);
        } else {
            c = [0.0, 0.0, 1.0];
        }
        if c[2] < 0.0 {
            c = c.map(|v| -v);
        }
        let facing = (c[0] * fill_dir[0] + c[1] * fill_dir[1] + c[2] * fill_dir[2]).max(0.0);
        let light = AMBIENT + HEADLIGHT * c[2] + FILL * facing;
        let t = ((depth - camera.near_m) / span).clamp(0.0, 1.0);
        let cue = 1.0 - DEPTH_CUE * t;
        let albedo = cloud.colors.map_or(base, |colors| colors[i]);
        let shade = |a: u8| -> u8 {
            let v = (f32::from(a) / 255.0 * light * cue).clamp(0.0, 1.0);
            (v * 255.0).round() as u8
        };
        rgba.push([shade(albedo[0]), shade(albedo[1]), shade(albedo[2]), 255]);
    }
    ShadedPoints { depth_m, rgba }
}

/// The f32's bits mapped so that unsigned order is numeric order.
fn ordered_bits(value: f32) -> u32 {
    let bits = value.to_bits();
    if bits & 0x8000_0000 != 0 {
        !bits
    } else {
        bits | 0x8000_0000
    }
}

/// The sort key of a point at a pixel: nearest first, then the smaller id.
fn key(depth_m: f32, id: u32) -> u64 {
    (u64::from(ordered_bits(depth_m)) << 32) | u64::from(id)
}

/// Cosine below which a splat with an outward normal faces away (`shaders/splat_points.wgsl`).
const BACK_FACING: f32 = 0.25;

/// The visibility pass: per pixel of a row-major `width` x `height` image, the key of the nearest
/// point that falls in it ([`EMPTY`] where none does). Points outside the clip volume, and with
/// `cull_back_facing` those whose normal clearly faces away, are skipped.
pub(crate) fn visibility_keys(
    cloud: &SplatCloud<'_>,
    camera: &SplatCamera,
    depth_m: &[f32],
    width: usize,
    height: usize,
) -> Vec<u64> {
    let mut keys = vec![EMPTY; width * height];
    let c = camera.clip_from_object;
    let m = camera.camera_from_object;
    let (w_f, h_f) = (width as f32, height as f32);
    for (i, p) in cloud.positions.iter().enumerate() {
        if cloud.cull_back_facing {
            let n = cloud.normals[i];
            let z = m[0][2] * n[0] + m[1][2] * n[1] + m[2][2] * n[2];
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            if len > 1e-12 && z < -BACK_FACING * len {
                continue;
            }
        }
        let clip: [f32; 4] =
            std::array::from_fn(|r| c[0][r] * p[0] + c[1][r] * p[1] + c[2][r] * p[2] + c[3][r]);
        let w = clip[3];
        let in_depth_range = w > 0.0 && (0.0..=w).contains(&clip[2]);
        if !in_depth_range {
            continue;
        }
        let x = (clip[0] / w * 0.5 + 0.5) * w_f;
        let y = (0.5 - clip[1] / w * 0.5) * h_f;
        // Also false for NaN.
        let inside = (0.0..w_f).contains(&x) && (0.0..h_f).contains(&y);
        if !inside {
            continue;
        }
        let pixel = y as usize * width + x as usize;
        let k = key(depth_m[i], i as u32);
        if k < keys[pixel] {
            keys[pixel] = k;
        }
    }
    keys
}

/// One view, as [`crate::HeadlessRenderer::render`] returns it.
pub(crate) fn render_view(
    cloud: &SplatCloud<'_>,
    camera: &SplatCamera,
    width: u32,
    height: u32,
) -> RenderedImage {
    let (w, h) = (width as usize, height as usize);
    let shaded = shade_points(cloud, camera);
    let keys = visibility_keys(cloud, camera, &shaded.depth_m, w, h);
    let half_side = square_half_side_px(cloud.splat_radius_m, camera.metres_per_pixel);
    let keys = min_filter_square(&keys, w, h, half_side);
    let (rgba, depth_m, point_id) = resolve(&keys, &shaded);
    RenderedImage {
        width,
        height,
        rgba,
        depth_m,
        point_id,
    }
}

/// Every camera's view, on up to as many threads as the machine has cores.
pub(crate) fn render_views(
    cloud: &SplatCloud<'_>,
    cameras: &[SplatCamera],
    width: u32,
    height: u32,
) -> Vec<RenderedImage> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(cameras.len());
    if threads <= 1 {
        return cameras
            .iter()
            .map(|c| render_view(cloud, c, width, height))
            .collect();
    }
    let chunk = cameras.len().div_ceil(threads);
    std::thread::scope(|scope| {
        let handles: Vec<_> = cameras
            .chunks(chunk)
            .map(|cams| {
                scope.spawn(move || {
                    cams.iter()
                        .map(|c| render_view(cloud, c, width, height))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| match h.join() {
                Ok(images) => images,
                Err(panic) => std::panic::resume_unwind(panic),
            })
            .collect()
    })
}

/// Minimum over windows of `2 r + 1` of `row` into `out` (the same length), values outside the
/// row counting as empty; `padded`, `prefix` and `suffix` are scratch of `row.len() + 2 r`.
fn min_filter_line(
    row: &[u64],
    r: usize,
    out: &mut [u64],
    padded: &mut [u64],
    prefix: &mut [u64],
    suffix: &mut [u64],
) {
    let n = row.len();
    let w = 2 * r + 1;
    padded[r..r + n].copy_from_slice(row);
    for ((p, s), v) in prefix
        .chunks_mut(w)
        .zip(suffix.chunks_mut(w))
        .zip(padded.chunks(w))
    {
        let mut acc = EMPTY;
        for (p, &v) in p.iter_mut().zip(v) {
            acc = acc.min(v);
            *p = acc;
        }
        let mut acc = EMPTY;
        for (s, &v) in s.iter_mut().zip(v).rev() {
            acc = acc.min(v);
            *s = acc;
        }
    }
    for ((o, &s), &p) in out.iter_mut().zip(&suffix[..n]).zip(&prefix[w - 1..]) {
        *o = s.min(p);
    }
}

/// The square min filter of half-side `r` over a row-major `width` x `height` image of keys.
pub(crate) fn min_filter_square(keys: &[u64], width: usize, height: usize, r: usize) -> Vec<u64> {
    if r == 0 || width == 0 || height == 0 {
        return keys.to_vec();
    }
    // Rows.
    let mut rows = vec![EMPTY; width * height];
    let mut padded = vec![EMPTY; width + 2 * r];
    let mut prefix = padded.clone();
    let mut suffix = padded.clone();
    for (src, dst) in keys.chunks_exact(width).zip(rows.chunks_exact_mut(width)) {
        if src.iter().all(|&k| k == EMPTY) {
            continue;
        }
        min_filter_line(src, r, dst, &mut padded, &mut prefix, &mut suffix);
    }
    // Columns, a strip of adjacent columns at a time: block minima down the padded rows.
    let w = 2 * r + 1;
    let len = height + 2 * r;
    let mut out = vec![EMPTY; width * height];
    let mut prefix = vec![EMPTY; len * COLUMN_STRIP];
    let mut suffix = vec![EMPTY; len * COLUMN_STRIP];
    for x0 in (0..width).step_by(COLUMN_STRIP) {
        let sw = COLUMN_STRIP.min(width - x0);
        let padded_row = |j: usize| -> Option<&[u64]> {
            (j >= r && j < r + height)
                .then(|| &rows[(j - r) * width + x0..(j - r) * width + x0 + sw])
        };
        let mut start = 0;
        while start < len {
            let end = (start + w).min(len);
            for j in start..end {
                let (done, rest) = prefix.split_at_mut(j * COLUMN_STRIP);
                let acc = &mut rest[..sw];
                let previous = (j > start).then(|| &done[(j - 1) * COLUMN_STRIP..][..sw]);
                match (padded_row(j), previous) {
                    (Some(v), Some(p)) => {
                        for k in 0..sw {
                            acc[k] = p[k].min(v[k]);
                        }
                    }
                    (Some(v), None) => acc.copy_from_slice(v),
                    (None, Some(p)) => acc.copy_from_slice(p),
                    (None, None) => acc.fill(EMPTY),
                }
            }
            for j in (start..end).rev() {
                let (head, tail) = suffix.split_at_mut((j + 1) * COLUMN_STRIP);
                let acc = &mut head[j * COLUMN_STRIP..][..sw];
                let next = (j + 1 < end).then(|| &tail[..sw]);
                match (padded_row(j), next) {
                    (Some(v), Some(nx)) => {
                        for k in 0..sw {
                            acc[k] = nx[k].min(v[k]);
                        }
                    }
                    (Some(v), None) => acc.copy_from_slice(v),
                    (None, Some(nx)) => acc.copy_from_slice(nx),
                    (None, None) => acc.fill(EMPTY),
                }
            }
            start = end;
        }
        for y in 0..height {
            let s = &suffix[y * COLUMN_STRIP..][..sw];
            let p = &prefix[(y + w - 1) * COLUMN_STRIP..][..sw];
            let o = &mut out[y * width + x0..][..sw];
            for k in 0..sw {
                o[k] = s[k].min(p[k]);
            }
        }
    }
    out
}

/// The images of one view from its filtered keys.
pub(crate) fn resolve(keys: &[u64], shaded: &ShadedPoints) -> (Vec<u8>, Vec<f32>, Vec<u32>) {
    let mut rgba = Vec::with_capacity(keys.len() * 4);
    let mut depth_m = Vec::with_capacity(keys.len());
    let mut point_id = Vec::with_capacity(keys.len());
    for &k in keys {
        if k == EMPTY {
            rgba.extend_from_slice(&BACKGROUND_RGBA);
            depth_m.push(f32::INFINITY);
            point_id.push(NO_POINT);
        } else {
            let id = k as u32;
            rgba.extend_from_slice(&shaded.rgba[id as usize]);
            depth_m.push(shaded.depth_m[id as usize]);
            point_id.push(id);
        }
    }
    (rgba, depth_m, point_id)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The square min filter by brute force.
    fn brute(keys: &[u64], width: usize, height: usize, r: usize) -> Vec<u64> {
        let mut out = vec![EMPTY; keys.len()];
        for y in 0..height {
            for x in 0..width {
                let mut m = EMPTY;
                for yy in y.saturating_sub(r)..(y + r + 1).min(height) {
                    for xx in x.saturating_sub(r)..(x + r + 1).min(width) {
                        m = m.min(keys[yy * width + xx]);
                    }
                }
                out[y * width + x] = m;
            }
        }
        out
    }

    #[test]
    fn the_square_min_filter_equals_brute_force() {
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            state >> 33
        };
        for (width, height, r, fill) in [
            (37, 23, 3, 10),
            (70, 41, 1, 3),
            (5, 90, 7, 20),
            (64, 64, 12, 50),
            (33, 1, 2, 2),
            (1, 1, 4, 1),
        ] {
            let keys: Vec<u64> = (0..width * height)
                .map(|_| if next() % fill == 0 { next() } else { EMPTY })
                .collect();
            assert_eq!(
                min_filter_square(&keys, width, height, r),
                brute(&keys, width, height, r),
                "{width}x{height} r {r}"
            );
        }
    }

    #[test]
    fn keys_order_by_depth_then_id() {
        assert!(key(0.5, 9) < key(0.6, 1));
        assert!(key(0.5, 1) < key(0.5, 2));
        assert!(key(-0.1, 7) < key(0.0, 0));
        assert!(key(f32::MAX, u32::MAX - 1) < EMPTY);
    }

    #[test]
    fn square_splats_have_the_discs_area() {
        assert_eq!(square_half_side_px(0.0, 1.0), 0);
        assert_eq!(square_half_side_px(0.75, 1.0), 1);
        assert_eq!(square_half_side_px(13.8, 1.0), 12);
        assert_eq!(square_half_side_px(3.0e-3, 1.0e-3), 3);
    }
}
