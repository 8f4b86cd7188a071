//! What the viewport shows, as the renderer's plain slices: point colours for the chosen mode,
//! the table plane, axes, the grasps' hand models and the arm.

use super::document::Document;
use super::glyphs::hand_glyph;
use super::palette;
use nalgebra::{Point3, Vector3};
use std::sync::Arc;
use tagrasp_pipeline::plan::ShapeSpec;
use tagrasp_render::viewport::{LineSegment, ShadedTriangle};

/// How points are coloured.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ColourMode {
    /// By the label of each point, with a legend.
    #[default]
    Segment,
    /// By the surface normal.
    Normal,
    /// By the point's weight in the grasp region (1 on L_grasp, 0 elsewhere).
    GraspWeight,
}

/// Display options of the viewport.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneStyle {
    /// Point colouring.
    pub colour_mode: ColourMode,
    /// Dim the points outside L_grasp and L_task.
    pub emphasise_task_parts: bool,
    /// Point diameter in logical points.
    pub point_size_pt: f32,
    /// How many of the best grasps to draw.
    pub top_k: usize,
    /// Draw the table plane.
    pub show_table: bool,
    /// Draw the object-frame axes.
    pub show_axes: bool,
}

impl Default for SceneStyle {
    fn default() -> Self {
        Self {
            colour_mode: ColourMode::Segment,
            emphasise_task_parts: true,
            point_size_pt: 3.0,
            top_k: 3,
            show_table: true,
            show_axes: true,
        }
    }
}

/// Scene data shared with the paint callback; each part carries a version that changes with it,
/// so that the callback uploads only what changed.
#[derive(Clone, Default)]
pub struct SceneData {
    /// Point positions.
    pub positions: Arc<Vec<[f32; 3]>>,
    /// Version of `positions`.
    pub positions_version: u64,
    /// Point colours.
    pub colours: Arc<Vec<[u8; 4]>>,
    /// Version of `colours`.
    pub colours_version: u64,
    /// Line segments.
    pub lines: Arc<Vec<LineSegment>>,
    /// Version of `lines`.
    pub lines_version: u64,
    /// Shaded triangles (the grasps' hand models).
    pub triangles: Arc<Vec<ShadedTriangle>>,
    /// Version of `triangles` (changes with `lines`: both are the glyphs).
    pub triangles_version: u64,
}

/// Per-point weight in the grasp region: 1 on L_grasp, 0 elsewhere (all 0 without task parts).
pub fn grasp_weights(document: &Document) -> Vec<f32> {
    let (Some(v), Some(parts)) = (&document.vocabulary, &document.task_parts) else {
        return document
            .object
            .as_ref()
            .map(|o| vec![0.0; o.points.len()])
            .unwrap_or_default();
    };
    let grasp = v.index_of(&parts.grasp_label);
    v.point_label
        .iter()
        .map(|&l| if Some(l) == grasp { 1.0 } else { 0.0 })
        .collect()
}

/// The colour of every point.
pub fn point_colours(document: &Document, style: &SceneStyle) -> Vec<[u8; 4]> {
    let Some(object) = &document.object else {
        return Vec::new();
    };
    let n = object.points.len();
    let mut colours: Vec<[u8; 4]> = match style.colour_mode {
        ColourMode::Segment => match &document.vocabulary {
            Some(v) if v.point_label.len() == n => v
                .point_label
                .iter()
                .map(|&l| palette::label_colour(l as usize))
                .collect(),
            _ => vec![[180, 180, 180, 255]; n],
        },
        ColourMode::Normal => object
            .normals
            .iter()
            .map(|v| palette::normal_colour([v.x, v.y, v.z]))
            .collect(),
        ColourMode::GraspWeight => grasp_weights(document)
            .into_iter()
            .map(palette::weight_colour)
            .collect(),
    };
    if style.emphasise_task_parts
        && let (Some(v), Some(parts)) = (&document.vocabulary, &document.task_parts)
    {
        {
            let keep = [
                v.index_of(&parts.grasp_label),
                v.index_of(&parts.task_label),
            ];
            if v.point_label.len() == n {
                for (c, l) in colours.iter_mut().zip(&v.point_label) {
                    if !keep.contains(&Some(*l)) {
                        *c = palette::dim(*c, 0.45);
                    }
                }
            }
        }
    }
    colours
}

/// The table plane under the object (a grid at its lowest z) and the object-frame axes.
pub fn table_and_axes(document: &Document, style: &SceneStyle, out: &mut Vec<LineSegment>) {
    let Some((lo, hi)) = document.object.as_ref().and_then(|o| o.bounds()) else {
        return;
    };
    let size = (hi - lo).norm().max(0.01);
    if style.show_table {
        let centre = Point3::new((lo.x + hi.x) * 0.5, (lo.y + hi.y) * 0.5, lo.z);
        let half = size;
        let cells = 10;
        let step = 2.0 * half / cells as f32;
        let colour = [90, 90, 100, 255];
        for i in 0..=cells {
            let t = -half + step * i as f32;
            out.push(LineSegment {
                a: [centre.x + t, centre.y - half, centre.z],
                b: [centre.x + t, centre.y + half, centre.z],
                colour,
                width_px: 1.0,
            });
            out.push(LineSegment {
                a: [centre.x - half, centre.y + t, centre.z],
                b: [centre.x + half, centre.y + t, centre.z],
                colour,
                width_px: 1.0,
            });
        }
    }
    if style.show_axes {
        let length = size * 0.3;
        for (k, colour) in [[230, 60, 60, 255], [60, 200, 60, 255], [70, 110, 240, 255]]
            .into_iter()
            .enumerate()
        {
            let b = Vector3::ith(k, length);
            out.push(LineSegment {
                a: [0.0; 3],
                b: [b.x, b.y, b.z],
                colour,
                width_px: 2.0,
            });
        }
    }
}

/// The corners of g*'s glyph (its hand model and approach stub) in the object frame (none
/// without a ranking), so that framing the object keeps the best grasp in view.
pub fn best_hand_points(document: &Document) -> Vec<Point3<f32>> {
    let (Some(archive), Some(best)) = (&document.archive, document.ranking.first()) else {
        return Vec::new();
    };
    let Some(grasp) = archive.grasps.get(best.archive_index) else {
        return Vec::new();
    };
    let (mut triangles, mut lines) = (Vec::new(), Vec::new());
    hand_glyph(
        &grasp.object_from_hand,
        &archive.hand(),
        grasp.width_m,
        palette::BEST_GRASP,
        1.0,
        &mut triangles,
        &mut lines,
    );
    let corners = triangles.iter().flat_map(|t| t.vertices);
    corners
        .chain(lines.iter().flat_map(|l| [l.a, l.b]))
        .map(Point3::from)
        .collect()
}

/// The hand models of the top-K grasps, each in its rank's colour, g* in its own and the
/// focused grasp (if any) in white, with the archive's TCP offset. Without a ranking, the first
/// K grasps of the archive in archive order.
pub fn grasp_glyphs(
    document: &Document,
    style: &SceneStyle,
    focused: Option<usize>,
    triangles: &mut Vec<ShadedTriangle>,
    lines: &mut Vec<LineSegment>,
) {
    let Some(archive) = &document.archive else {
        return;
    };
    let order: Vec<usize> = if document.ranking.is_empty() {
        (0..archive.grasps.len()).collect()
    } else {
        document.ranking.iter().map(|r| r.archive_index).collect()
    };
    let shown: Vec<usize> = order.into_iter().take(style.top_k).collect();
    let ranked = !document.ranking.is_empty();
    let hand = archive.hand();
    for (rank, &index) in shown.iter().enumerate() {
        let Some(grasp) = archive.grasps.get(index) else {
            continue;
        };
        let (colour, width_px) = if focused == Some(index) {
            (palette::FOCUSED_GRASP, 3.0)
        } else if ranked && rank == 0 {
            (palette::BEST_GRASP, 3.0)
        } else {
            (palette::rank_colour(rank, shown.len()), 1.5)
        };
        hand_glyph(
            &grasp.object_from_hand,
            &hand,
            grasp.width_m,
            colour,
            width_px,
            triangles,
            lines,
        );
    }
}

/// Line glyphs of the arm's collision bodies at the document's playback time: each capsule as its
/// axis and two rings of its radius at the ends, each box as its 12 edges.
pub fn arm_glyphs(document: &Document, out: &mut Vec<LineSegment>) {
    let Some(plan) = &document.plan else {
        return;
    };
    let colour = palette::ARM;
    let mut line = |a: Point3<f32>, b: Point3<f32>| {
        out.push(LineSegment {
            a: [a.x, a.y, a.z],
            b: [b.x, b.y, b.z],
            colour,
            width_px: 1.5,
        });
    };
    for (object_from_link, shape) in super::pipeline_jobs::arm_shapes_at(plan, document.plan_time_s)
    {
        match shape {
            ShapeSpec::Capsule { a, b, radius } => {
                let (a, b) = (Point3::from(a), Point3::from(b));
                line(object_from_link * a, object_from_link * b);
                let axis = (b - a).try_normalize(1e-9).unwrap_or_else(Vector3::z);
                let helper = if axis.x.abs() < 0.9 {
                    Vector3::x()
                } else {
                    Vector3::y()
                };
                let u = axis.cross(&helper).normalize() * radius;
                let v = axis.cross(&u);
                const SEGMENTS: usize = 12;
                for end in [a, b] {
                    let ring = |k: usize| {
                        let angle = k as f32 / SEGMENTS as f32 * std::f32::consts::TAU;
                        object_from_link * (end + u * angle.cos() + v * angle.sin())
                    };
                    for k in 0..SEGMENTS {
                        line(ring(k), ring(k + 1));
                    }
                }
                for k in 0..4 {
                    let angle = k as f32 * std::f32::consts::FRAC_PI_2;
                    let offset = u * angle.cos() + v * angle.sin();
                    line(
                        object_from_link * (a + offset),
                        object_from_link * (b + offset),
                    );
                }
            }
            ShapeSpec::Cuboid {
                center,
                half_extents,
            } => {
                let c = Point3::from(center);
                let h = Vector3::from(half_extents);
                let corner = |i: usize| {
                    let sign = |bit: usize| if i & bit != 0 { 1.0 } else { -1.0 };
                    object_from_link
                        * (c + Vector3::new(sign(1) * h.x, sign(2) * h.y, sign(4) * h.z))
                };
                for i in 0..8 {
                    for bit in [1, 2, 4] {
                        if i & bit == 0 {
                            line(corner(i), corner(i | bit));
                        }
                    }
                }
            }
        }
    }
}
