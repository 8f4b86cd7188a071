//! The offline labeler: deterministic, no network. A documented heuristic.
//!
//! - Candidates: the part names of the object's category in the [`super::lexicon`]
//!   (matched on the object name), or the generic parts (`handle`, `head`, `body`, `rim`).
//! - Labels: each segment gets features in [0, 1] from its points in the PCA frame (relative
//!   width and thickness across the main axis, flatness, length along it, size, whether it is at
//!   an end, how much of it lines a finger-sized through-hole of the object) and from the
//!   segmenter's hint (appendage, open end, body). Each candidate part has a
//!   prototype (weights over these features, e.g. a blade is flat, a handle sticks out or is the
//!   narrow long stretch, a rim is an open end). The labels are the assignment that maximises the
//!   total match, under two rules: as many distinct labels as possible are used (one per segment
//!   of at least 3 % of the points; slivers may share a neighbour's), and along the
//!   main axis each label covers one contiguous run of stretches (except a two-ended tool's
//!   three stretches, where both ends may share the label that matches each of them best).

use super::lexicon::{self, Category, Feature};
use super::{LabelError, LabelInput, Labeler, check_text, normalize_label};
use crate::ViewImage;
use crate::segment::{SegmentHint, point_segments};
use nalgebra::Point3;

/// The offline labeler (see the module documentation).
#[derive(Clone, Copy, Debug, Default)]
pub struct OfflineLabeler;

/// Geometric description of one segment.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SegmentFeatures {
    /// Share of the object's points.
    pub size: f32,
    /// Mean position along the first PCA axis (m).
    pub position_m: f32,
    /// Robust extent along the first PCA axis (m).
    pub length_m: f32,
    /// Robust extent along the second PCA axis (m).
    pub width_m: f32,
    /// Robust extent along the third PCA axis (m).
    pub thickness_m: f32,
    /// Points of the segment on the rims of the object's finger-sized through-holes, as a share
    /// of the most any segment has there (0 where the object has none; see [`hole_rims`]).
    pub loops: f32,
    /// Distance of its centre from the object's first PCA axis over half the object's width
    /// (clamped to 1).
    pub off_axis: f32,
    /// How much its cross-section narrows towards its outer end (the end away from the object's
    /// centre along the first axis): 1 minus the ratio of the outer quarter's diameter to the
    /// inner quarter's, clamped to [0, 1] (jaws closing to their tip; 0 for handles spreading
    /// from a pivot).
    pub taper: f32,
    /// The segmenter's hint.
    pub hint: Option<SegmentHint>,
}

/// Features of every segment of `input` (from the points each segment covers).
pub fn segment_features(input: &LabelInput<'_>) -> Vec<SegmentFeatures> {
    let n = input.object.points.len();
    let of_point = point_segments(n, input.views, input.segmentation);
    let pca_from_object = input.frame.object_from_pca.inverse();
    let count = input.segmentation.segments.len();
    let local: Vec<Point3<f32>> = input
        .object
        .points
        .iter()
        .map(|p| pca_from_object * p)
        .collect();
    let mut coords: Vec<[Vec<f32>; 3]> = vec![[Vec::new(), Vec::new(), Vec::new()]; count];
    for (i, s) in of_point.iter().enumerate() {
        if let Some(s) = s {
            for k in 0..3 {
                coords[*s as usize][k].push(local[i][k]);
            }
        }
    }
    let on_rim = hole_rims(&local);
    let mut rim_points = vec![0usize; count];
    for (s, _) in of_point.iter().zip(&on_rim).filter(|(_, rim)| **rim) {
        if let Some(s) = s {
            rim_points[*s as usize] += 1;
        }
    }
    let most_on_rims = rim_points.iter().copied().max().unwrap_or(0).max(1);
    let half_width = {
        let mut ys: Vec<f32> = local.iter().map(|p| p.y).collect();
        ys.sort_by(f32::total_cmp);
        let q = |f: f32| {
            ys.get(((ys.len().saturating_sub(1)) as f32 * f) as usize)
                .copied()
                .unwrap_or(0.0)
        };
        (0.5 * (q(0.95) - q(0.05))).max(1e-6)
    };
    coords
        .iter_mut()
        .zip(&input.segmentation.segments)
        .zip(&rim_points)
        .map(|((c, seg), &rim)| {
            let extent = |v: &mut Vec<f32>| {
                if v.is_empty() {
                    return 0.0;
                }
                v.sort_by(f32::total_cmp);
                let q = |f: f32| v[((v.len() - 1) as f32 * f) as usize];
                q(0.95) - q(0.05)
            };
            let mean = |v: &[f32]| {
                if v.is_empty() {
                    0.0
                } else {
                    v.iter().sum::<f32>() / v.len() as f32
                }
            };
            let position = mean(&c[0]);
            let off_axis = (mean(&c[1]).hypot(mean(&c[2])) / half_width).min(1.0);
            let taper = taper_towards_outer_end(c, position);
            SegmentFeatures {
                size: c[0].len() as f32 / n.max(1) as f32,
                position_m: position,
                length_m: extent(&mut c[0]),
                width_m: extent(&mut c[1]),
                thickness_m: extent(&mut c[2]),
                loops: rim as f32 / most_on_rims as f32,
                off_axis,
                taper,
                hint: seg.hint,
            }
        })
        .collect()
}

/// [`SegmentFeatures::taper`] of a segment from its points' coordinates in the PCA frame (`c`,
/// one list per axis, in the same point order) and its mean position along the first axis.
fn taper_towards_outer_end(c: &[Vec<f32>; 3], position: f32) -> f32 {
    let n = c[0].len();
    if n < 40 {
        return 0.0;
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| c[0][a].total_cmp(&c[0][b]));
    // The outer end lies on the side of the object's centre (the origin) away from it.
    if position < 0.0 {
        order.reverse();
    }
    let quarter = n / 4;
    let diameter = |ids: &[usize]| {
        let extent = |k: usize| {
            let mut v: Vec<f32> = ids.iter().map(|&i| c[k][i]).collect();
            v.sort_by(f32::total_cmp);
            let q = |f: f32| v[((v.len() - 1) as f32 * f) as usize];
            q(0.95) - q(0.05)
        };
        extent(1).hypot(extent(2))
    };
    let inner = diameter(&order[..quarter]);
    let outer = diameter(&order[n - quarter..]);
    (1.0 - outer / inner.max(1e-9)).clamp(0.0, 1.0)
}

/// Smallest through-hole a finger goes in (m^2): about 10 x 10 mm, measured inside the closed
/// outline (a hanging hole is smaller, a finger loop larger).
const FINGER_HOLE_AREA: f32 = 1.0e-4;

/// Which of `points` (in the PCA frame) lie on the rim of a finger-sized through-hole of the
/// object seen along its least-variance axis (the paper's view): the points are rasterised on the
/// first two axes at a cell of a few point spacings, the outline is closed by one cell against
/// sampling gaps, the empty regions the border cannot reach are holes, and the points within
/// two cells of a hole of at least [`FINGER_HOLE_AREA`] are on its rim.
pub fn hole_rims(points: &[Point3<f32>]) -> Vec<bool> {
    let n = points.len();
    let mut on_rim = vec![false; n];
    if n < 100 {
        return on_rim;
    }
    let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
    for p in points {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let extent = [hi[0] - lo[0], hi[1] - lo[1]];
    // A few point spacings (the points cover both faces of a flat object) and at most 256 cells.
    let spacing = (extent[0] * extent[1] / n as f32).sqrt();
    let cell = (2.5 * spacing).max(extent[0].max(extent[1]) / 256.0);
    if !(cell > 0.0 && cell.is_finite()) {
        return on_rim;
    }
    // A free ring of cells around the outline, so that the flood from the border goes all round.
    let size = |e: f32| (e / cell) as usize + 3;
    let (w, h) = (size(extent[0]), size(extent[1]));
    let cell_of = |p: &Point3<f32>| {
        let x = ((p.x - lo[0]) / cell) as usize + 1;
        let y = ((p.y - lo[1]) / cell) as usize + 1;
        y.min(h - 2) * w + x.min(w - 2)
    };
    let mut occupied = vec![false; w * h];
    for p in points {
        occupied[cell_of(p)] = true;
    }
    let near = |c: usize, r: usize, grid: &[bool]| {
        let (x, y) = (c % w, c / w);
        (y.saturating_sub(r)..(y + r + 1).min(h))
            .any(|yy| (x.saturating_sub(r)..(x + r + 1).min(w)).any(|xx| grid[yy * w + xx]))
    };
    let closed: Vec<bool> = (0..w * h).map(|c| near(c, 1, &occupied)).collect();
    // Empty regions, 4-connected: the one that touches the border is outside, the others holes.
    let mut seen = vec![false; w * h];
    let mut hole = vec![false; w * h];
    let mut stack = Vec::new();
    for start in 0..w * h {
        if closed[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        let mut cells = Vec::new();
        let mut touches_border = false;
        while let Some(c) = stack.pop() {
            cells.push(c);
            let (x, y) = (c % w, c / w);
            touches_border |= x == 0 || y == 0 || x + 1 == w || y + 1 == h;
            let neighbours = [
                (x > 0).then(|| c - 1),
                (x + 1 < w).then(|| c + 1),
                (y > 0).then(|| c - w),
                (y + 1 < h).then(|| c + w),
            ];
            for d in neighbours.into_iter().flatten() {
                if !closed[d] && !seen[d] {
                    seen[d] = true;
                    stack.push(d);
                }
            }
        }
        if !touches_border && cells.len() as f32 * cell * cell >= FINGER_HOLE_AREA {
            for c in cells {
                hole[c] = true;
            }
        }
    }
    if hole.iter().any(|&h| h) {
        for (p, rim) in points.iter().zip(&mut on_rim) {
            *rim = near(cell_of(p), 2, &hole);
        }
    }
    on_rim
}

/// The value of `feature` for segment `i` among `all`.
fn feature_value(feature: Feature, i: usize, all: &[SegmentFeatures]) -> f32 {
    let f = &all[i];
    let max = |g: fn(&SegmentFeatures) -> f32| all.iter().map(g).fold(1e-9f32, f32::max);
    let largest = all
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.size.total_cmp(&b.1.size))
        .map(|(k, _)| k);
    match feature {
        Feature::Appendage => f32::from(u8::from(f.hint == Some(SegmentHint::Appendage))),
        Feature::OpenEnd => f32::from(u8::from(f.hint == Some(SegmentHint::OpenEnd))),
        // A round body's body, or the largest stretch along the main axis (a bottle's body
        // below its neck); never an appendage or an open end.
        Feature::Body => match f.hint {
            Some(SegmentHint::Body) => 1.0,
            Some(SegmentHint::Axial { .. }) | None => f32::from(u8::from(largest == Some(i))),
            Some(_) => 0.0,
        },
        // How near an end of the main axis: 1 for the first and last stretch, falling to 0 as
        // the points of the stretches beyond it (towards the nearer end) reach `END_SHARE` (a
        // sliver cut off the end of a part leaves the part at the end).
        Feature::End => match f.hint {
            Some(SegmentHint::Axial { index, .. }) => {
                let beyond = |towards_start: bool| {
                    all.iter()
                        .filter_map(|s| match s.hint {
                            Some(SegmentHint::Axial { index: other, .. })
                                if (other < index) == towards_start && other != index =>
                            {
                                Some(s.size)
                            }
                            _ => None,
                        })
                        .sum::<f32>()
                };
                (1.0 - beyond(true).min(beyond(false)) / END_SHARE).clamp(0.0, 1.0)
            }
            _ => 0.5,
        },
        Feature::Wide => f.width_m / max(|s| s.width_m),
        Feature::Narrow => 1.0 - f.width_m / max(|s| s.width_m),
        Feature::Flat => 1.0 - (f.thickness_m / f.width_m.max(1e-9)).clamp(0.0, 1.0),
        Feature::Thick => f.thickness_m / max(|s| s.thickness_m),
        Feature::Long => f.length_m / max(|s| s.length_m),
        Feature::Short => 1.0 - f.length_m / max(|s| s.length_m),
        Feature::Big => f.size / max(|s| s.size),
        Feature::Loop => f.loops,
        Feature::OffAxis => f.off_axis,
        Feature::OnAxis => 1.0 - f.off_axis,
        Feature::Tapered => f.taper,
    }
}

/// A stretch with at least this share of the points beyond it along the main axis is not at an
/// end.
const END_SHARE: f32 = 0.1;

/// How well segment `i` matches part `label` of an object of `category` (the lexicon's
/// prototype; 0 for unknown words).
pub fn match_score(
    category: Option<&Category>,
    label: &str,
    i: usize,
    all: &[SegmentFeatures],
) -> f32 {
    lexicon::prototype(category, label)
        .map(|prototype| {
            prototype
                .iter()
                .map(|&(f, wt)| wt * feature_value(f, i, all))
                .sum()
        })
        .unwrap_or(0.0)
}

/// Segments with at least this share of the points must each bring a distinct label where
/// there are enough candidates.
const MIN_NAMED_SHARE: f32 = 0.03;

/// The best assignment of `candidates` to the segments of an object of `category` (see the
/// module documentation).
pub fn assign(
    category: Option<&Category>,
    candidates: &[String],
    features: &[SegmentFeatures],
) -> Vec<usize> {
    let (n, k) = (features.len(), candidates.len());
    if n == 0 || k == 0 {
        return Vec::new();
    }
    let score: Vec<Vec<f32>> = (0..n)
        .map(|i| {
            candidates
                .iter()
                .map(|c| match_score(category, c, i, features))
                .collect()
        })
        .collect();
    // Axial stretches in order along the axis, for the contiguity rule.
    let mut axial: Vec<(u16, usize)> = features
        .iter()
        .enumerate()
        .filter_map(|(i, f)| match f.hint {
            Some(SegmentHint::Axial { index, .. }) => Some((index, i)),
            _ => None,
        })
        .collect();
    axial.sort_unstable();
    // As many distinct labels as there are segments of some size: a sliver (a piece cut off
    // the end of a part) may share its neighbour's label rather than take a part name of its own.
    let sizeable = features
        .iter()
        .filter(|f| f.size >= MIN_NAMED_SHARE)
        .count()
        .max(1);
    let want_distinct = sizeable.min(n).min(k);
    let mut best: Option<(f32, Vec<usize>)> = None;
    let mut current = vec![0usize; n];
    let total = (k as u64).saturating_pow(n as u32);
    // Exhaustive for the small problems segmenters make; greedy beyond.
    if total <= 200_000 {
        for code in 0..total {
            let mut c = code;
            for slot in current.iter_mut() {
                *slot = (c % k as u64) as usize;
                c /= k as u64;
            }
            let mut used: Vec<usize> = current.clone();
            used.sort_unstable();
            used.dedup();
            if used.len() < want_distinct
                || !(contiguous(&current, &axial) || two_ended(&current, &axial, &score))
            {
                continue;
            }
            let s: f32 = current.iter().enumerate().map(|(i, &l)| score[i][l]).sum();
            if best.as_ref().is_none_or(|(b, _)| s > *b + 1e-6) {
                best = Some((s, current.clone()));
            }
        }
    }
    best.map(|(_, a)| a)
        .unwrap_or_else(|| (0..n).map(|i| best_label(&score[i]).unwrap_or(0)).collect())
}

/// The candidate a segment's scores favour (the earlier one among equals).
fn best_label(scores: &[f32]) -> Option<usize> {
    (0..scores.len()).max_by(|&a, &b| scores[a].total_cmp(&scores[b]).then(b.cmp(&a)))
}

/// Whether the labels are those of a two-ended tool (a combination spanner's open and ring
/// ends on either side of its bar): three stretches labelled `[a, b, a]`, where `a` is the best
/// match of both ends and `b` that of the middle. The one exception to [`contiguous`].
fn two_ended(labels: &[usize], axial: &[(u16, usize)], score: &[Vec<f32>]) -> bool {
    let [(_, first), (_, middle), (_, last)] = axial else {
        return false;
    };
    let best = |i: usize| best_label(&score[i]);
    let (a, b) = (labels[*first], labels[*middle]);
    a != b
        && labels[*last] == a
        && best(*first) == Some(a)
        && best(*last) == Some(a)
        && best(*middle) == Some(b)
}

/// Whether each label covers one contiguous run of the axial stretches.
fn contiguous(labels: &[usize], axial: &[(u16, usize)]) -> bool {
    let run: Vec<usize> = axial.iter().map(|&(_, i)| labels[i]).collect();
    let mut seen: Vec<usize> = Vec::new();
    for (j, &l) in run.iter().enumerate() {
        if j > 0 && run[j - 1] == l {
            continue;
        }
        if seen.contains(&l) {
            return false;
        }
        seen.push(l);
    }
    true
}

impl Labeler for OfflineLabeler {
    fn name(&self) -> &'static str {
        "offline"
    }

    fn candidate_labels(
        &self,
        object_name: &str,
        _image: &ViewImage,
    ) -> Result<Vec<String>, LabelError> {
        check_text("object name", object_name)?;
        Ok(lexicon::parts_for(object_name))
    }

    fn label_segments(&self, input: &LabelInput<'_>) -> Result<Vec<String>, LabelError> {
        if input.segmentation.segments.is_empty() {
            return Err(LabelError::NoSegments);
        }
        let mut candidates: Vec<String> = Vec::new();
        for c in input.candidates {
            check_text("label", c)?;
            let c = normalize_label(c);
            if !candidates.contains(&c) {
                candidates.push(c);
            }
        }
        if candidates.is_empty() {
            candidates = lexicon::parts_for(input.object_name);
        }
        let features = segment_features(input);
        let category = lexicon::category_of(input.object_name);
        let assignment = assign(category, &candidates, &features);
        tracing::debug!(?features, ?assignment, "offline labels");
        Ok(assignment
            .into_iter()
            .map(|l| candidates[l].clone())
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on both faces of a 100 x 60 mm plate (in the x-y plane), 1 mm apart, less those
    /// within `hole_radius` of the origin.
    fn plate(hole_radius: f32) -> Vec<Point3<f32>> {
        let mut points = Vec::new();
        for i in 0..100 {
            for j in 0..60 {
                let (x, y) = (i as f32 * 0.001 - 0.05, j as f32 * 0.001 - 0.03);
                if x.hypot(y) >= hole_radius {
                    points.push(Point3::new(x, y, 0.0));
                    points.push(Point3::new(x, y, 0.002));
                }
            }
        }
        points
    }

    /// A bottle's segment along its axis: share of the points, extents (m), off-axis offset.
    fn axial(index: u16, size: f32, extents: [f32; 3], off_axis: f32) -> SegmentFeatures {
        SegmentFeatures {
            size,
            position_m: f32::from(index) * 0.1,
            length_m: extents[0],
            width_m: extents[1],
            thickness_m: extents[2],
            loops: 0.0,
            off_axis,
            taper: 0.0,
            hint: Some(SegmentHint::Axial { index, count: 2 }),
        }
    }

    #[test]
    fn a_round_narrow_end_is_a_cap_and_a_lopsided_head_a_sprayer() {
        let bottle = lexicon::category_of("bottle");
        let candidates: Vec<String> = ["cap", "body", "sprayer"].map(String::from).to_vec();
        let body = axial(0, 0.9, [0.15, 0.09, 0.05], 0.0);
        let screw_cap = axial(1, 0.1, [0.03, 0.038, 0.038], 0.0);
        let trigger_head = axial(1, 0.22, [0.06, 0.08, 0.03], 0.12);
        let name = |features: &[SegmentFeatures]| -> Vec<&str> {
            assign(bottle, &candidates, features)
                .into_iter()
                .map(|k| candidates[k].as_str())
                .collect()
        };
        assert_eq!(name(&[body.clone(), screw_cap]), ["body", "cap"]);
        assert_eq!(name(&[body, trigger_head]), ["body", "sprayer"]);
    }

    #[test]
    fn of_a_pivot_tool_the_end_that_closes_to_a_tip_is_the_jaws() {
        // The handles spread (wider, no taper) and are shorter than the narrower jaws: without
        // the taper, the narrow long stretch would be the handle.
        let mut handles = axial(0, 0.51, [0.032, 0.070, 0.016], 0.0);
        let mut jaws = axial(1, 0.49, [0.040, 0.034, 0.019], 0.0);
        handles.taper = 0.0;
        jaws.taper = 0.34;
        let category = lexicon::category_of("clamp");
        let candidates = vec!["handle".to_owned(), "jaws".to_owned()];
        assert_eq!(assign(category, &candidates, &[handles, jaws]), vec![0, 1]);
    }

    #[test]
    fn a_segment_narrowing_to_its_outer_end_tapers() {
        // A wedge along x from near the centre outwards, its far end a fifth as wide as its near
        // end (`closing`) or five times as wide.
        let wedge = |closing: bool| {
            let mut c: [Vec<f32>; 3] = [Vec::new(), Vec::new(), Vec::new()];
            for i in 0..400 {
                let t = i as f32 / 400.0;
                let half = 0.02
                    * if closing {
                        1.0 - 0.8 * t
                    } else {
                        0.2 + 0.8 * t
                    };
                for s in [-1.0, 1.0] {
                    c[0].push(0.01 + 0.1 * t);
                    c[1].push(s * half);
                    c[2].push(0.0);
                }
            }
            taper_towards_outer_end(&c, 0.06)
        };
        let closing = wedge(true);
        assert!((0.6..0.8).contains(&closing), "{closing}");
        assert_eq!(wedge(false), 0.0);
    }

    #[test]
    fn only_finger_sized_holes_have_rims() {
        assert!(!hole_rims(&plate(0.0)).contains(&true), "a solid plate");
        assert!(
            !hole_rims(&plate(0.003)).contains(&true),
            "a 6 mm hanging hole"
        );
        let points = plate(0.011);
        let rims = hole_rims(&points);
        let on_rim: Vec<f32> = points
            .iter()
            .zip(&rims)
            .filter(|(_, r)| **r)
            .map(|(p, _)| p.x.hypot(p.y))
            .collect();
        assert!(on_rim.len() > 100, "{}", on_rim.len());
        // The rim is the ring next to the 22 mm hole, not the plate's outer edge.
        assert!(on_rim.iter().all(|&r| r < 0.011 + 0.008), "{on_rim:?}");
    }
}
