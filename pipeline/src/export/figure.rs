//! The pictures that explain a ranking: `views/<view>_grasps.png` (the parts coloured, the best
//! grasps drawn and labelled, a legend naming L_grasp, L_task, g* and the rank scale) and
//! `summary.png` (the object, its parts and g* for the task side by side).
//!
//! Every colour comes from [`super::palette`], the palette the GUI uses. A grasp is drawn as the
//! Franka hand's meshes ([`crate::hand::PandaHand::collision_meshes`]) to scale at its pose,
//! flat-shaded by the view's direction, outlined, and hidden where the object is nearer (the
//! view's depth image), as the GUI draws it. A picture is a canvas around the view's render,
//! grown to hold every hand with a margin, so nothing touches the border; a view that shows less
//! than [`MIN_VIEW_SHARE`] of the largest view's projected area (a knife seen end on) is not
//! drawn.

use super::draw::font;
use super::palette::{self, BEST_GRASP};
use crate::hand::PandaHand;
use crate::score::Ranking;
use crate::view::NO_POINT;
use crate::{Archive, TaskParts, ViewImage, Vocabulary};
use ab_glyph::{Font as _, PxScale, ScaleFont as _};
use image::{Rgba, RgbaImage};
use nalgebra::{Point3, Vector3};
use std::path::{Path, PathBuf};
use tagrasp_render::raster::{HEADLIGHT_AMBIENT, ScreenTriangle};

/// A view is drawn when its projected area is at least this share of the largest view's.
pub const MIN_VIEW_SHARE: f32 = 0.25;

/// How many of the best grasps carry their rank as text ("g*", "2", "3", ...).
pub const LABELLED_RANKS: usize = 3;

/// How opaque the part colours are over the render.
const PART_ALPHA: f32 = 0.65;

/// Text colour.
const INK: [u8; 3] = [20, 20, 24];

/// A piece of text drawn on a picture, with its box (pixels: x, y, width, height).
#[derive(Clone, Debug, PartialEq)]
pub struct DrawnText {
    /// The text.
    pub text: String,
    /// Its box.
    pub rect: [f32; 4],
}

/// A drawn picture and the texts on it (for checks).
#[derive(Clone, Debug)]
pub struct Figure {
    /// The picture.
    pub image: RgbaImage,
    /// Every text drawn, in drawing order.
    pub texts: Vec<DrawnText>,
    /// The background colour: the render's own.
    pub background: [u8; 3],
}

impl Figure {
    /// The box of the first text equal to `text`.
    pub fn text_rect(&self, text: &str) -> Option<[f32; 4]> {
        self.texts.iter().find(|t| t.text == text).map(|t| t.rect)
    }
}

/// The projected area of the object in a view (m²): its pixels times a pixel's area.
pub fn projected_area(view: &ViewImage) -> f32 {
    let [hw, hh] = view.camera.half_extent_m;
    let pixel = (2.0 * hw / view.width() as f32) * (2.0 * hh / view.height() as f32);
    view.point_id.iter().filter(|&&id| id != NO_POINT).count() as f32 * pixel
}

/// The views worth a picture: those whose projected area is at least [`MIN_VIEW_SHARE`] of the
/// largest view's, in their order (every view when none shows the object).
pub fn views_worth_drawing(views: &[ViewImage]) -> Vec<&ViewImage> {
    let areas: Vec<f32> = views.iter().map(projected_area).collect();
    let largest = areas.iter().copied().fold(0.0f32, f32::max);
    views
        .iter()
        .zip(&areas)
        .filter(|&(_, &a)| largest <= 0.0 || a >= MIN_VIEW_SHARE * largest)
        .map(|(v, _)| v)
        .collect()
}

/// How far behind the housing a grasp's label stands on its approach axis (m).
const LABEL_BEHIND_M: f32 = 0.04;

/// A grasp's hand as a view sees it: each triangle's corners (pixels and depth in metres) with
/// its shade, the back of the housing, and the point on the approach axis behind it where the
/// label goes.
struct HandPicture {
    triangles: Vec<([[f32; 3]; 3], f32)>,
    back: (f32, f32),
    label_at: (f32, f32),
}

impl HandPicture {
    /// The hand `hand` at the pose and opening of `grasp`, projected by `view`'s camera.
    fn new(view: &ViewImage, hand: &PandaHand, grasp: &crate::archive::Grasp) -> Self {
        let camera = &view.camera;
        let meshes = hand.collision_meshes(grasp.width_m);
        let back = meshes[0]
            .vertices
            .iter()
            .map(|p| p.z)
            .fold(0.0f32, f32::min);
        let project = |p: &Point3<f32>| {
            let q = camera.project(&(grasp.object_from_hand * p));
            [q.x_px, q.y_px, q.depth_m]
        };
        let mut triangles = Vec::new();
        for mesh in &meshes {
            let corners: Vec<[f32; 3]> = mesh.vertices.iter().map(project).collect();
            for t in &mesh.triangles {
                let [a, b, c] = t.map(|k| mesh.vertices[k as usize]);
                let normal: Vector3<f32> =
                    camera.camera_from_object * (grasp.object_from_hand * (b - a).cross(&(c - a)));
                let cosine = normal.z.abs() / normal.norm().max(1e-12);
                triangles.push((
                    t.map(|k| corners[k as usize]),
                    HEADLIGHT_AMBIENT + (1.0 - HEADLIGHT_AMBIENT) * cosine,
                ));
            }
        }
        let [bx, by, _] = project(&Point3::new(0.0, 0.0, back));
        let [x, y, _] = project(&Point3::new(0.0, 0.0, back - LABEL_BEHIND_M));
        Self {
            triangles,
            back: (bx, by),
            label_at: (x, y),
        }
    }

    /// The smallest and largest pixel coordinates of its corners.
    fn extent(&self) -> ((f32, f32), (f32, f32)) {
        self.triangles.iter().flat_map(|(t, _)| t.iter()).fold(
            ((f32::MAX, f32::MAX), (f32::MIN, f32::MIN)),
            |(lo, hi), p| {
                (
                    (lo.0.min(p[0]), lo.1.min(p[1])),
                    (hi.0.max(p[0]), hi.1.max(p[1])),
                )
            },
        )
    }
}

/// Draws `hands` (best first) into `img` with their colours, depth tested against each other and
/// against `depth` (metres per canvas pixel, infinite where nothing is), each outlined in a darker
/// shade; the picture is offset by `shift` pixels from the view's.
fn draw_hands(
    img: &mut RgbaImage,
    depth: &mut [f32],
    hands: &[(HandPicture, [u8; 3])],
    shift: (f32, f32),
) {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let mut owner: Vec<Option<usize>> = vec![None; w * h];
    for (k, (hand, colour)) in hands.iter().enumerate() {
        for (corners, shade) in &hand.triangles {
            let Some(screen) = ScreenTriangle::new(
                corners.map(|c| [c[0] + shift.0, c[1] + shift.1]),
                corners.map(|c| c[2]),
            )
            .filter(ScreenTriangle::is_front_facing) else {
                continue;
            };
            let shaded = colour.map(|c| (f32::from(c) * shade).round() as u8);
            for y in screen.span(1, h) {
                screen.cover_row(y, screen.span(0, w), |x, z| {
                    let i = y * w + x;
                    if z < depth[i] {
                        depth[i] = z;
                        owner[i] = Some(k);
                        img.put_pixel(x as u32, y as u32, rgba(shaded));
                    }
                });
            }
        }
    }
    let edges: Vec<(usize, usize)> = (0..w * h)
        .filter_map(|i| {
            let k = owner[i]?;
            let (x, y) = (i % w, i / w);
            let differs = |j: usize| owner[j] != Some(k);
            let edge = x == 0
                || y == 0
                || x + 1 == w
                || y + 1 == h
                || differs(i - 1)
                || differs(i + 1)
                || differs(i - w)
                || differs(i + w);
            edge.then_some((i, k))
        })
        .collect();
    for (i, k) in edges {
        let dark = hands[k].1.map(|c| (f32::from(c) * 0.3) as u8);
        img.put_pixel((i % w) as u32, (i / w) as u32, rgba(dark));
    }
}

fn rgba(c: [u8; 3]) -> Rgba<u8> {
    Rgba([c[0], c[1], c[2], 255])
}

fn blend(img: &mut RgbaImage, x: i64, y: i64, c: [u8; 3], alpha: f32) {
    if x < 0 || y < 0 || x >= i64::from(img.width()) || y >= i64::from(img.height()) {
        return;
    }
    let p = img.get_pixel_mut(x as u32, y as u32);
    for k in 0..3 {
        p.0[k] = (f32::from(c[k]) * alpha + f32::from(p.0[k]) * (1.0 - alpha)).round() as u8;
    }
    p.0[3] = 255;
}

fn fill_rect(img: &mut RgbaImage, x: f32, y: f32, w: f32, h: f32, c: [u8; 3], alpha: f32) {
    for py in y.floor() as i64..(y + h).ceil() as i64 {
        for px in x.floor() as i64..(x + w).ceil() as i64 {
            blend(img, px, py, c, alpha);
        }
    }
}

fn disc(img: &mut RgbaImage, cx: f32, cy: f32, radius: f32, c: [u8; 3]) {
    let r = radius.max(0.5);
    for y in (cy - r).floor() as i64..=(cy + r).ceil() as i64 {
        for x in (cx - r).floor() as i64..=(cx + r).ceil() as i64 {
            let (dx, dy) = (x as f32 + 0.5 - cx, y as f32 + 0.5 - cy);
            if dx * dx + dy * dy <= r * r {
                blend(img, x, y, c, 1.0);
            }
        }
    }
}

fn line(img: &mut RgbaImage, a: (f32, f32), b: (f32, f32), radius: f32, c: [u8; 3]) {
    let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
    if !len.is_finite() || len > 1e5 {
        return;
    }
    let steps = (len / 0.5).ceil().max(1.0) as usize;
    for i in 0..=steps {
        let t = i as f32 / steps as f32;
        disc(img, a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t, radius, c);
    }
}

/// The width and height of `text` at `size_px`.
fn text_size(text: &str, size_px: f32) -> (f32, f32) {
    let font = font();
    let scaled = font.as_scaled(PxScale::from(size_px));
    let width = text
        .chars()
        .map(|c| scaled.h_advance(font.glyph_id(c)))
        .sum();
    (width, scaled.ascent() - scaled.descent())
}

/// Draws `text` with its top-left at (`x`, `y`) in `colour`; returns its box.
fn text(img: &mut RgbaImage, s: &str, x: f32, y: f32, size_px: f32, colour: [u8; 3]) -> DrawnText {
    let font = font();
    let scale = PxScale::from(size_px);
    let scaled = font.as_scaled(scale);
    let mut pen = x;
    for c in s.chars() {
        let id = font.glyph_id(c);
        let glyph = id.with_scale_and_position(scale, ab_glyph::point(pen, y + scaled.ascent()));
        pen += scaled.h_advance(id);
        if let Some(outline) = font.outline_glyph(glyph) {
            let b = outline.px_bounds();
            outline.draw(|gx, gy, coverage| {
                blend(
                    img,
                    b.min.x as i64 + i64::from(gx),
                    b.min.y as i64 + i64::from(gy),
                    colour,
                    coverage,
                );
            });
        }
    }
    let (w, h) = text_size(s, size_px);
    DrawnText {
        text: s.to_owned(),
        rect: [x, y, w, h],
    }
}

/// A tag: `s` on a filled box of `fill`, its top-left at (`x`, `y`).
fn tag(
    img: &mut RgbaImage,
    s: &str,
    x: f32,
    y: f32,
    size_px: f32,
    fill: [u8; 3],
    ink: [u8; 3],
) -> DrawnText {
    let (w, h) = text_size(s, size_px);
    let pad = size_px * 0.25;
    fill_rect(img, x, y, w + 2.0 * pad, h + 2.0 * pad, [0, 0, 0], 1.0);
    fill_rect(
        img,
        x + 1.0,
        y + 1.0,
        w + 2.0 * pad - 2.0,
        h + 2.0 * pad - 2.0,
        fill,
        1.0,
    );
    let mut drawn = text(img, s, x + pad, y + pad, size_px, ink);
    drawn.rect = [x, y, w + 2.0 * pad, h + 2.0 * pad];
    drawn
}

/// The background colour of a view: its top-left pixel (the render's clear colour).
fn background(view: &ViewImage) -> [u8; 3] {
    match view.rgba.get(..3) {
        Some(&[r, g, b]) => [r, g, b],
        _ => [255, 255, 255],
    }
}

/// A view's render with each visible point coloured by its part.
fn parts_image(view: &ViewImage, vocabulary: &Vocabulary) -> RgbaImage {
    let (w, h) = (view.width(), view.height());
    let mut img = RgbaImage::from_raw(w, h, view.rgba.clone())
        .unwrap_or_else(|| RgbaImage::from_pixel(w, h, rgba(background(view))));
    for (px, &id) in view.point_id.iter().enumerate() {
        if let Some(&label) = vocabulary.point_label.get(id as usize) {
            let (x, y) = ((px % w as usize) as i64, (px / w as usize) as i64);
            blend(
                &mut img,
                x,
                y,
                palette::label_colour(label as usize),
                PART_ALPHA,
            );
        }
    }
    img
}

/// What a grasp picture shows.
pub struct GraspScene<'a> {
    /// The parts.
    pub vocabulary: &'a Vocabulary,
    /// L_grasp and L_task, and the task.
    pub parts: &'a TaskParts,
    /// The archive the ranking indexes.
    pub archive: &'a Archive,
    /// The ranking, best first.
    pub ranking: &'a Ranking,
    /// How many of the best grasps to draw.
    pub top_n: usize,
}

impl GraspScene<'_> {
    /// The grasps drawn: the best `top_n` that score above 0 (on L_grasp), best first.
    fn shown(&self) -> Vec<usize> {
        self.ranking
            .entries
            .iter()
            .take(self.top_n)
            .filter(|e| e.score > 0.0 && e.archive_index < self.archive.grasps.len())
            .map(|e| e.archive_index)
            .collect()
    }
}

/// The view with its parts coloured and the grasps drawn and labelled, on a canvas grown to hold
/// every glyph with a margin (no legend).
fn grasp_canvas(view: &ViewImage, scene: &GraspScene<'_>, scale: f32) -> Figure {
    let bg = background(view);
    let base = parts_image(view, scene.vocabulary);
    let shown = scene.shown();
    let hand = scene.archive.hand();
    let pictures: Vec<(HandPicture, [u8; 3])> = shown
        .iter()
        .enumerate()
        .map(|(rank, &i)| {
            (
                HandPicture::new(view, &hand, &scene.archive.grasps[i]),
                palette::rank_colour(rank, shown.len()),
            )
        })
        .collect();
    let size = 13.0 * scale;
    let (tag_w, tag_h) = text_size("10", size);
    let (mut lo, mut hi) = (
        (0.0f32, 0.0f32),
        (view.width() as f32, view.height() as f32),
    );
    for (picture, _) in &pictures {
        let (p_lo, p_hi) = picture.extent();
        let at = picture.label_at;
        lo = (
            lo.0.min(p_lo.0).min(at.0 - tag_w),
            lo.1.min(p_lo.1).min(at.1 - tag_h),
        );
        hi = (
            hi.0.max(p_hi.0).max(at.0 + 2.0 * tag_w),
            hi.1.max(p_hi.1).max(at.1 + 2.0 * tag_h),
        );
    }
    let margin = 12.0 * scale;
    let (ox, oy) = ((margin - lo.0).round(), (margin - lo.1).round());
    let (cw, ch) = (
        (hi.0 - lo.0 + 2.0 * margin).ceil() as u32,
        (hi.1 - lo.1 + 2.0 * margin).ceil() as u32,
    );
    let mut img = RgbaImage::from_pixel(cw, ch, rgba(bg));
    image::imageops::overlay(&mut img, &base, ox as i64, oy as i64);
    let mut depth = vec![f32::INFINITY; (cw * ch) as usize];
    for y in 0..view.height() {
        for x in 0..view.width() {
            let (cx, cy) = (i64::from(x) + ox as i64, i64::from(y) + oy as i64);
            if cx >= 0 && cy >= 0 && cx < i64::from(cw) && cy < i64::from(ch) {
                depth[(cy as u32 * cw + cx as u32) as usize] =
                    view.depth[(y * view.width() + x) as usize];
            }
        }
    }
    draw_hands(&mut img, &mut depth, &pictures, (ox, oy));
    let shift = |p: (f32, f32)| (p.0 + ox, p.1 + oy);
    let mut texts = Vec::new();
    for (rank, &index) in shown.iter().enumerate().rev() {
        let colour = palette::rank_colour(rank, shown.len());
        let radius = if rank == 0 { 2.2 * scale } else { 1.0 * scale };
        let g = &scene.archive.grasps[index];
        let q = view.camera.project(&g.contact);
        let (cx, cy) = shift((q.x_px, q.y_px));
        disc(&mut img, cx, cy, radius + 2.0 * scale, [0, 0, 0]);
        disc(&mut img, cx, cy, radius + 1.0 * scale, colour);
    }
    for (picture, colour) in pictures.iter().take(LABELLED_RANKS).rev() {
        let (a, b) = (shift(picture.back), shift(picture.label_at));
        line(&mut img, a, b, 1.6 * scale, [0, 0, 0]);
        line(&mut img, a, b, 0.8 * scale, *colour);
    }
    for (rank, (picture, _)) in pictures.iter().enumerate().take(LABELLED_RANKS) {
        let name = if rank == 0 {
            "g*".to_owned()
        } else {
            (rank + 1).to_string()
        };
        let (fx, fy) = shift(picture.label_at);
        let colour = palette::rank_colour(rank, shown.len());
        texts.push(tag(&mut img, &name, fx + 2.0, fy + 2.0, size, colour, INK));
    }
    Figure {
        image: img,
        texts,
        background: bg,
    }
}

/// The legend's lines: each part (L_grasp and L_task named), g*, the rank scale.
fn legend(
    img: &mut RgbaImage,
    x: f32,
    y: f32,
    scene: &GraspScene<'_>,
    title: &str,
    scale: f32,
) -> Vec<DrawnText> {
    let size = 13.0 * scale;
    let line_h = size * 1.6;
    let swatch = size;
    let mut texts = vec![text(img, title, x, y, size * 1.1, INK)];
    let mut y = y + line_h * 1.3;
    for (i, label) in scene.vocabulary.labels.iter().enumerate() {
        fill_rect(img, x, y, swatch, swatch, [0, 0, 0], 1.0);
        fill_rect(
            img,
            x + 1.0,
            y + 1.0,
            swatch - 2.0,
            swatch - 2.0,
            palette::label_colour(i),
            1.0,
        );
        let mut name = label.clone();
        if *label == scene.parts.grasp_label {
            name.push_str("  = L_grasp (held)");
        }
        if *label == scene.parts.task_label {
            name.push_str("  = L_task (does the task)");
        }
        texts.push(text(
            img,
            &name,
            x + swatch * 1.6,
            y - size * 0.1,
            size,
            INK,
        ));
        y += line_h;
    }
    y += line_h * 0.4;
    let shown = scene.shown().len();
    fill_rect(
        img,
        x,
        y + swatch * 0.3,
        swatch * 2.0,
        swatch * 0.4,
        [0, 0, 0],
        1.0,
    );
    fill_rect(
        img,
        x + 1.0,
        y + swatch * 0.3 + 1.0,
        swatch * 2.0 - 2.0,
        swatch * 0.4 - 2.0,
        BEST_GRASP,
        1.0,
    );
    let best = if shown > 0 {
        "g*, the best grasp".to_owned()
    } else {
        "no grasp on L_grasp".to_owned()
    };
    texts.push(text(
        img,
        &best,
        x + swatch * 2.6,
        y - size * 0.1,
        size,
        INK,
    ));
    y += line_h;
    if shown > 1 {
        let bar_w = swatch * 6.0;
        for k in 0..bar_w.ceil() as usize {
            let t = k as f32 / bar_w;
            let c = palette::lerp(palette::RANK_SCALE[0], palette::RANK_SCALE[1], t);
            fill_rect(img, x + k as f32, y, 1.0, swatch, c, 1.0);
        }
        let ends = format!("ranks 2 .. {shown}");
        texts.push(text(
            img,
            &ends,
            x + bar_w + swatch * 0.6,
            y - size * 0.1,
            size,
            INK,
        ));
    }
    texts
}

/// The height and width of the legend of `scene` at `scale`.
fn legend_size(scene: &GraspScene<'_>, title: &str, scale: f32) -> (f32, f32) {
    let size = 13.0 * scale;
    let line_h = size * 1.6;
    let widest = scene
        .vocabulary
        .labels
        .iter()
        .map(|l| text_size(&format!("{l}  = L_task (does the task)"), size).0 + size * 1.6)
        .chain([
            text_size(title, size * 1.1).0,
            size * 2.6 + text_size("no grasp on L_grasp", size).0,
            size * 6.6 + text_size("ranks 2 .. 100", size).0,
        ])
        .fold(0.0, f32::max);
    let lines = scene.vocabulary.labels.len() as f32 + 2.0;
    (widest, line_h * (lines + 1.7))
}

/// `views/<view>_grasps.png` of one view: the parts coloured, the grasps drawn and labelled, and
/// the legend on the right.
pub fn draw_grasp_view(view: &ViewImage, scene: &GraspScene<'_>) -> Figure {
    let scale = (view.width().min(view.height()) as f32 / 512.0).max(1.0);
    let canvas = grasp_canvas(view, scene, scale);
    let title = format!("{}: {}", view.name, scene.parts.task);
    let (lw, lh) = legend_size(scene, &title, scale);
    let margin = 12.0 * scale;
    let width = canvas.image.width() + (lw + margin).ceil() as u32;
    let height = canvas.image.height().max((lh + 2.0 * margin).ceil() as u32);
    let mut img = RgbaImage::from_pixel(width, height, rgba(canvas.background));
    image::imageops::overlay(&mut img, &canvas.image, 0, 0);
    let mut texts = canvas.texts;
    texts.extend(legend(
        &mut img,
        canvas.image.width() as f32,
        margin,
        scene,
        &title,
        scale,
    ));
    Figure {
        image: img,
        texts,
        background: canvas.background,
    }
}

fn write_png(path: &Path, img: &RgbaImage) -> Result<(), super::ExportError> {
    super::draw::write_png(path, img)
}

/// Writes `views/<view>_grasps.png` for every view worth drawing ([`views_worth_drawing`]);
/// returns the paths written.
pub fn write_grasp_views(
    dir: &Path,
    views: &[ViewImage],
    scene: &GraspScene<'_>,
) -> Result<Vec<PathBuf>, super::ExportError> {
    let mut written = Vec::new();
    for view in views_worth_drawing(views) {
        let path = dir.join("views").join(format!("{}_grasps.png", view.name));
        write_png(&path, &draw_grasp_view(view, scene).image)?;
        written.push(path);
    }
    Ok(written)
}

/// `image` cut to what differs from `bg`, with `margin` pixels around it (unchanged when it is
/// all `bg`).
fn crop_to_content(image: &RgbaImage, bg: [u8; 3], margin: u32) -> RgbaImage {
    let (mut lo, mut hi) = ((u32::MAX, u32::MAX), (0u32, 0u32));
    for (x, y, p) in image.enumerate_pixels() {
        if p.0[..3] != bg {
            lo = (lo.0.min(x), lo.1.min(y));
            hi = (hi.0.max(x), hi.1.max(y));
        }
    }
    if lo.0 > hi.0 {
        return image.clone();
    }
    let (x0, y0) = (lo.0.saturating_sub(margin), lo.1.saturating_sub(margin));
    let x1 = (hi.0 + 1 + margin).min(image.width());
    let y1 = (hi.1 + 1 + margin).min(image.height());
    image::imageops::crop_imm(image, x0, y0, x1 - x0, y1 - y0).to_image()
}

/// `image` scaled to fit a `width` x `height` tile (aspect kept), centred on `bg`.
fn tile(image: &RgbaImage, width: u32, height: u32, bg: [u8; 3]) -> RgbaImage {
    let s = (width as f32 / image.width() as f32)
        .min(height as f32 / image.height() as f32)
        .min(1.0);
    let (w, h) = (
        ((image.width() as f32 * s).round() as u32).clamp(1, width),
        ((image.height() as f32 * s).round() as u32).clamp(1, height),
    );
    let scaled = image::imageops::resize(image, w, h, image::imageops::FilterType::Triangle);
    let mut out = RgbaImage::from_pixel(width, height, rgba(bg));
    image::imageops::overlay(
        &mut out,
        &scaled,
        i64::from((width - w) / 2),
        i64::from((height - h) / 2),
    );
    out
}

/// `summary.png`: the object as rendered, its parts, and g* for the task, side by side, with the
/// legend below. Drawn from the view with the largest projected area (`None` without views).
pub fn draw_summary(views: &[ViewImage], scene: &GraspScene<'_>, object: &str) -> Option<Figure> {
    let view = views
        .iter()
        .max_by(|a, b| projected_area(a).total_cmp(&projected_area(b)))?;
    let bg = background(view);
    let side = view.width().max(view.height()).max(256);
    let scale = (side as f32 / 512.0).max(1.0);
    let size = 15.0 * scale;
    let margin = (12.0 * scale).round() as u32;
    let render = RgbaImage::from_raw(view.width(), view.height(), view.rgba.clone())
        .unwrap_or_else(|| RgbaImage::from_pixel(view.width(), view.height(), rgba(bg)));
    let mut parts = parts_image(view, scene.vocabulary);
    let grasps = grasp_canvas(view, scene, scale);
    let mut texts = Vec::new();
    // The parts' names on the parts tile, each at the visible point nearest its centroid.
    let w = view.width() as usize;
    for (l, name) in scene.vocabulary.labels.iter().enumerate() {
        let pixels: Vec<usize> = view
            .point_id
            .iter()
            .enumerate()
            .filter(|&(_, &id)| {
                scene.vocabulary.point_label.get(id as usize).copied() == Some(l as u32)
            })
            .map(|(p, _)| p)
            .collect();
        if pixels.is_empty() {
            continue;
        }
        let n = pixels.len() as f32;
        let cx = pixels.iter().map(|p| (p % w) as f32).sum::<f32>() / n;
        let cy = pixels.iter().map(|p| (p / w) as f32).sum::<f32>() / n;
        let (tw, th) = text_size(name, size * 0.9);
        let x = (cx - tw / 2.0).clamp(2.0, (view.width() as f32 - tw - 8.0).max(2.0));
        let y = (cy - th / 2.0).clamp(2.0, (view.height() as f32 - th - 8.0).max(2.0));
        tag(
            &mut parts,
            name,
            x,
            y,
            size * 0.9,
            palette::label_colour(l),
            INK,
        );
    }
    // Each picture cut to its content, the three scaled to one width and the tallest's height.
    let sources = [
        (object.to_owned(), crop_to_content(&render, bg, margin)),
        ("parts".to_owned(), crop_to_content(&parts, bg, margin)),
        (
            format!("g* to {}", scene.parts.task),
            crop_to_content(&grasps.image, bg, margin),
        ),
    ];
    let tile_h = sources
        .iter()
        .map(|(_, i)| (side as f32 * i.height() as f32 / i.width().max(1) as f32).ceil() as u32)
        .max()
        .unwrap_or(side)
        .clamp(side / 8, side);
    let tiles = sources.map(|(title, i)| (title, tile(&i, side, tile_h, bg)));
    let title_h = (size * 2.0).ceil() as u32;
    let legend_title = format!(
        "hold {} (L_grasp), keep {} (L_task) free",
        scene.parts.grasp_label, scene.parts.task_label
    );
    let (lw, lh) = legend_size(scene, &legend_title, scale);
    let width = (3 * side + 4 * margin).max(lw.ceil() as u32 + 2 * margin);
    let height = title_h + tile_h + 2 * margin + lh.ceil() as u32 + margin;
    let mut img = RgbaImage::from_pixel(width, height, rgba(bg));
    for (k, (title, t)) in tiles.iter().enumerate() {
        let x = margin + k as u32 * (side + margin);
        texts.push(text(&mut img, title, x as f32, margin as f32, size, INK));
        image::imageops::overlay(&mut img, t, i64::from(x), i64::from(margin + title_h));
    }
    texts.extend(legend(
        &mut img,
        margin as f32,
        (margin * 2 + title_h + tile_h) as f32,
        scene,
        &legend_title,
        scale,
    ));
    Some(Figure {
        image: img,
        texts,
        background: bg,
    })
}

/// Writes `summary.png` into `dir` (nothing without views); returns the path written.
pub fn write_summary(
    dir: &Path,
    views: &[ViewImage],
    scene: &GraspScene<'_>,
    object: &str,
) -> Result<Option<PathBuf>, super::ExportError> {
    let Some(figure) = draw_summary(views, scene, object) else {
        return Ok(None);
    };
    let path = dir.join("summary.png");
    write_png(&path, &figure.image)?;
    Ok(Some(path))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::score::{ScoreConfig, score_archive};
    use crate::{Object, OrthoCamera};
    use nalgebra::{Isometry3, Vector3};

    /// A rod along x (handle x < 0.1, head beyond), three grasps, and a front view whose point
    /// ids cover the rod.
    fn setup() -> (Object, Vocabulary, Archive, ViewImage) {
        // The hands approach along -y, so their wrists reach past the top of the view.
        let down = nalgebra::UnitQuaternion::from_axis_angle(
            &Vector3::x_axis(),
            std::f32::consts::FRAC_PI_2,
        );
        let (object, vocabulary, archive) = crate::export::run::tests::rod(down);
        let camera = OrthoCamera {
            camera_from_object: Isometry3::translation(-0.1, 0.0, -1.0),
            half_extent_m: [0.105, 0.105],
            near_m: 0.1,
            far_m: 2.0,
            width: 128,
            height: 128,
        };
        let mut point_id = vec![NO_POINT; 128 * 128];
        for (i, p) in object.points.iter().enumerate() {
            let (u, v) = camera.pixel_of(p).unwrap();
            for dy in 0..3 {
                point_id[((v + dy - 1) * 128 + u) as usize] = i as u32;
            }
        }
        let view = ViewImage {
            name: "front".into(),
            camera,
            rgba: vec![255; 128 * 128 * 4],
            depth: vec![f32::INFINITY; 128 * 128],
            point_id,
        };
        (object, vocabulary, archive, view)
    }

    fn parts() -> TaskParts {
        TaskParts {
            task: "hammer".into(),
            grasp_label: "handle".into(),
            task_label: "head".into(),
            rationale: "r".into(),
            reasoner: "offline".into(),
        }
    }

    fn has_colour(img: &RgbaImage, c: [u8; 3], within: f32) -> bool {
        img.pixels().any(|p| {
            (0..3)
                .map(|k| (f32::from(p.0[k]) - f32::from(c[k])).powi(2))
                .sum::<f32>()
                .sqrt()
                <= within
        })
    }

    /// The shades (in 1/50 steps) of `colour` lit by the headlight, pixel by pixel.
    fn shades_of(img: &RgbaImage, colour: [u8; 3]) -> Vec<u32> {
        img.pixels()
            .filter_map(|p| {
                let s = f32::from(p.0[0]) / f32::from(colour[0].max(1));
                let near =
                    (0..3).all(|k| (f32::from(p.0[k]) - f32::from(colour[k]) * s).abs() <= 2.0);
                (near && (HEADLIGHT_AMBIENT - 0.01..=1.0).contains(&s))
                    .then(|| (s * 50.0).round() as u32)
            })
            .collect()
    }

    fn border_is_background(figure: &Figure, band: u32) -> bool {
        let img = &figure.image;
        let (w, h) = img.dimensions();
        img.enumerate_pixels()
            .filter(|(x, y, _)| *x < band || *y < band || *x >= w - band || *y >= h - band)
            .all(|(_, _, p)| p.0[..3] == figure.background)
    }

    #[test]
    fn a_grasp_view_shows_parts_labels_and_legend_inside_its_border() {
        let (object, vocabulary, archive, view) = setup();
        let ranking = score_archive(
            &object,
            &vocabulary,
            &archive,
            "handle",
            "head",
            &ScoreConfig::default(),
        )
        .unwrap();
        let parts = parts();
        let scene = GraspScene {
            vocabulary: &vocabulary,
            parts: &parts,
            archive: &archive,
            ranking: &ranking,
            top_n: 10,
        };
        let figure = draw_grasp_view(&view, &scene);
        // The parts' colours are on the render (blended over white).
        for l in 0..2 {
            let c = palette::lerp([255; 3], palette::label_colour(l), PART_ALPHA);
            assert!(has_colour(&figure.image, c, 3.0), "part {l}");
        }
        // g* is drawn in its colour and labelled; the second grasp on the handle is labelled 2.
        assert!(has_colour(&figure.image, BEST_GRASP, 0.0));
        // g* is the shaded Franka hand: many pixels, several shades, a dark outline.
        let mut shades = shades_of(&figure.image, BEST_GRASP);
        let drawn = shades.len();
        assert!(drawn > 400, "{drawn} pixels of g*");
        shades.sort_unstable();
        shades.dedup();
        assert!(shades.len() >= 3, "{shades:?}");
        assert!(has_colour(
            &figure.image,
            BEST_GRASP.map(|c| (f32::from(c) * 0.3) as u8),
            0.0
        ));
        // Where the rod is nearer than the hand, it hides the hand.
        let mut near_rod = view.clone();
        for (d, id) in near_rod.depth.iter_mut().zip(&near_rod.point_id) {
            if *id != NO_POINT {
                *d = 0.5;
            }
        }
        let hidden = shades_of(&draw_grasp_view(&near_rod, &scene).image, BEST_GRASP).len();
        assert!(
            hidden < drawn,
            "{hidden} of {drawn} pixels of g* with the rod in front"
        );
        let g = figure.text_rect("g*").expect("g* is labelled");
        let (w, h) = figure.image.dimensions();
        assert!(g[0] >= 0.0 && g[1] >= 0.0 && g[0] + g[2] <= w as f32 && g[1] + g[3] <= h as f32);
        assert!(figure.text_rect("2").is_some());
        // The grasp on the head scores 0: not drawn, so no third label.
        assert!(figure.text_rect("3").is_none());
        // The legend names L_grasp and L_task.
        assert!(figure.text_rect("handle  = L_grasp (held)").is_some());
        assert!(figure.text_rect("head  = L_task (does the task)").is_some());
        // The wrists and their labels reach past the render's top: the canvas grows beyond the
        // render and its margins, and nothing touches its border.
        assert!(h > view.height() + 24, "{h}");
        assert!(border_is_background(&figure, 4));
    }

    #[test]
    fn views_with_little_of_the_object_are_skipped_and_the_summary_has_three_tiles() {
        let (object, vocabulary, archive, view) = setup();
        let mut end_on = view.clone();
        end_on.name = "right".into();
        end_on.point_id = vec![NO_POINT; 128 * 128];
        end_on.point_id[64 * 128 + 64] = 0;
        let views = [view.clone(), end_on];
        let kept: Vec<&str> = views_worth_drawing(&views)
            .iter()
            .map(|v| v.name.as_str())
            .collect();
        assert_eq!(kept, ["front"]);
        let ranking = score_archive(
            &object,
            &vocabulary,
            &archive,
            "handle",
            "head",
            &ScoreConfig::default(),
        )
        .unwrap();
        let parts = parts();
        let scene = GraspScene {
            vocabulary: &vocabulary,
            parts: &parts,
            archive: &archive,
            ranking: &ranking,
            top_n: 10,
        };
        let dir = tempfile::tempdir().unwrap();
        let files = write_grasp_views(dir.path(), &views, &scene).unwrap();
        assert_eq!(files.len(), 1);
        assert!(files[0].ends_with("views/front_grasps.png"));
        let summary = draw_summary(&views, &scene, "rod").unwrap();
        for t in ["rod", "parts", "g* to hammer"] {
            assert!(summary.text_rect(t).is_some(), "{t}");
        }
        assert!(has_colour(&summary.image, BEST_GRASP, 0.0));
        assert!(border_is_background(&summary, 4));
        let path = write_summary(dir.path(), &views, &scene, "rod")
            .unwrap()
            .unwrap();
        assert_eq!(image::open(path).unwrap().to_rgba8(), summary.image);
    }
}
