//! Drawing segments on the views: coloured masks with their label (the export's
//! `views/<view>_segments.png`) or their number (what a vision-language labeler is shown).

use super::{ExportError, label_colour};
use crate::segment::{NO_SEGMENT, SegmentMasks};
use crate::view::NO_POINT;
use crate::{ViewImage, Vocabulary, write_atomic};
use ab_glyph::{Font as _, FontRef, PxScale, ScaleFont as _};
use image::RgbaImage;
use std::path::Path;

/// The bundled font (DejaVu Sans, see `assets/fonts/DejaVuSans.LICENSE.txt`).
static FONT_BYTES: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// The bundled font.
pub fn font() -> FontRef<'static> {
    // The bytes are a known-good TTF bundled at compile time; a failure is a build defect.
    FontRef::try_from_slice(FONT_BYTES).expect("bundled DejaVuSans.ttf is a valid font")
}

/// How opaque the mask colours are over the render.
const MASK_ALPHA: f32 = 0.55;

/// The view's render as an image.
fn base_image(view: &ViewImage) -> RgbaImage {
    let (w, h) = (view.width(), view.height());
    RgbaImage::from_raw(w, h, view.rgba.clone()).unwrap_or_else(|| RgbaImage::new(w, h))
}

/// Blends `colour` over pixel `px` of `img`.
fn blend(img: &mut RgbaImage, px: usize, colour: [u8; 3], alpha: f32) {
    let w = img.width() as usize;
    let p = img.get_pixel_mut((px % w) as u32, (px / w) as u32);
    for k in 0..3 {
        p.0[k] = (f32::from(p.0[k]) * (1.0 - alpha) + f32::from(colour[k]) * alpha).round() as u8;
    }
    p.0[3] = 255;
}

/// Draws `text` with its centre at (`cx`, `cy`), white on a dark box, `size_px` high.
pub fn draw_text(img: &mut RgbaImage, text: &str, cx: f32, cy: f32, size_px: f32) {
    let font = font();
    let scaled = font.as_scaled(PxScale::from(size_px));
    let width: f32 = text
        .chars()
        .map(|c| scaled.h_advance(font.glyph_id(c)))
        .sum();
    let height = scaled.ascent() - scaled.descent();
    let x0 = (cx - width / 2.0).clamp(0.0, (img.width() as f32 - width).max(0.0));
    let y0 = (cy - height / 2.0).clamp(0.0, (img.height() as f32 - height).max(0.0));
    let (iw, ih) = (img.width() as i64, img.height() as i64);
    for y in (y0 as i64 - 2)..(y0 + height) as i64 + 2 {
        for x in (x0 as i64 - 3)..(x0 + width) as i64 + 3 {
            if x >= 0 && y >= 0 && x < iw && y < ih {
                let p = img.get_pixel_mut(x as u32, y as u32);
                for k in 0..3 {
                    p.0[k] = (f32::from(p.0[k]) * 0.3) as u8;
                }
                p.0[3] = 255;
            }
        }
    }
    let mut pen = x0;
    for c in text.chars() {
        let id = font.glyph_id(c);
        let glyph = id.with_scale_and_position(
            PxScale::from(size_px),
            ab_glyph::point(pen, y0 + scaled.ascent()),
        );
        pen += scaled.h_advance(id);
        if let Some(outline) = font.outline_glyph(glyph) {
            let b = outline.px_bounds();
            outline.draw(|gx, gy, coverage| {
                let (x, y) = (
                    b.min.x as i64 + i64::from(gx),
                    b.min.y as i64 + i64::from(gy),
                );
                if x >= 0 && y >= 0 && x < iw && y < ih {
                    let p = img.get_pixel_mut(x as u32, y as u32);
                    for k in 0..3 {
                        p.0[k] = (f32::from(p.0[k]) * (1.0 - coverage) + 255.0 * coverage) as u8;
                    }
                }
            });
        }
    }
}

/// The pixel of `region` nearest to the region's centroid (so a label sits on its region).
fn anchor(width: u32, region: impl Iterator<Item = usize> + Clone) -> Option<(f32, f32)> {
    let w = width as usize;
    let (mut sx, mut sy, mut n) = (0.0f64, 0.0f64, 0usize);
    for px in region.clone() {
        sx += (px % w) as f64;
        sy += (px / w) as f64;
        n += 1;
    }
    if n == 0 {
        return None;
    }
    let (cx, cy) = (sx / n as f64, sy / n as f64);
    region
        .min_by(|&a, &b| {
            let d = |p: usize| ((p % w) as f64 - cx).powi(2) + ((p / w) as f64 - cy).powi(2);
            d(a).total_cmp(&d(b)).then(a.cmp(&b))
        })
        .map(|p| ((p % w) as f32 + 0.5, (p / w) as f32 + 0.5))
}

/// Text size for an image: readable at any resolution.
fn text_size(view: &ViewImage) -> f32 {
    (view.width().min(view.height()) as f32 / 22.0).clamp(11.0, 40.0)
}

/// The segments of `masks` drawn on the view, each in its colour with its text (a number for a
/// labeler, or a label).
pub fn draw_masks(view: &ViewImage, masks: &SegmentMasks, texts: &[String]) -> RgbaImage {
    let mut img = base_image(view);
    for (px, &s) in masks.segment.iter().enumerate() {
        if s != NO_SEGMENT {
            blend(&mut img, px, label_colour(s as usize), MASK_ALPHA);
        }
    }
    let size = text_size(view);
    for (s, text) in texts.iter().enumerate() {
        let region = masks
            .segment
            .iter()
            .enumerate()
            .filter(move |&(_, &x)| x as usize == s)
            .map(|(p, _)| p);
        if let Some((x, y)) = anchor(view.width(), region) {
            draw_text(&mut img, text, x, y, size);
        }
    }
    img
}

/// The segments numbered 1, 2, ... on the view: what a vision-language labeler is shown.
pub fn draw_numbered(view: &ViewImage, masks: &SegmentMasks, count: usize) -> RgbaImage {
    let texts: Vec<String> = (1..=count).map(|i| i.to_string()).collect();
    draw_masks(view, masks, &texts)
}

/// A vocabulary drawn on a view through its point ids: each label's points in the label's colour,
/// with the label's name.
pub fn draw_vocabulary(view: &ViewImage, vocabulary: &Vocabulary) -> RgbaImage {
    let segment: Vec<u16> = view
        .point_id
        .iter()
        .map(|&id| {
            if id == NO_POINT {
                NO_SEGMENT
            } else {
                vocabulary
                    .point_label
                    .get(id as usize)
                    .map(|&l| l as u16)
                    .unwrap_or(NO_SEGMENT)
            }
        })
        .collect();
    let masks = SegmentMasks {
        width: view.width(),
        height: view.height(),
        segment,
    };
    draw_masks(view, &masks, &vocabulary.labels)
}

/// PNG bytes of an image.
pub fn png_bytes(img: &RgbaImage) -> Result<Vec<u8>, String> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| e.to_string())?;
    Ok(out.into_inner())
}

/// Writes an image as PNG, atomically.
pub fn write_png(path: &Path, img: &RgbaImage) -> Result<(), ExportError> {
    let bytes = png_bytes(img).map_err(|reason| ExportError::Image {
        path: path.display().to_string(),
        reason,
    })?;
    write_atomic(path, &bytes).map_err(|source| ExportError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// Writes `views/<view>_segments.png` under `dir` for every view; returns the paths written.
pub fn write_view_segments(
    dir: &Path,
    views: &[ViewImage],
    vocabulary: &Vocabulary,
) -> Result<Vec<std::path::PathBuf>, ExportError> {
    let mut written = Vec::new();
    for view in views {
        let path = dir
            .join("views")
            .join(format!("{}_segments.png", view.name));
        write_png(&path, &draw_vocabulary(view, vocabulary))?;
        written.push(path);
    }
    Ok(written)
}
