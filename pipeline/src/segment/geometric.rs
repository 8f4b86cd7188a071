//! The default segmenter: a general geometric method that needs no weights and no network.
//!
//! It works on the object's points and normals in its PCA frame, in two stages:
//!
//! 1. **Body of revolution.** For each principal axis (refined from the normals of the
//!    cylinder-like points), the axis of symmetry is fitted as the line that the normal lines of
//!    the surface meet (every normal line of a surface of revolution crosses its axis). If most
//!    normals agree (the body is round), the radial profile `R(h)` of the outward-facing wall is
//!    measured along the axis, and
//!    - points well outside `R(h)` that form a connected group of some size are **appendages**
//!      (a mug's or a pitcher's handle, a pan's handle),
//!    - if the body is hollow (inward-facing walls inside `R(h)`), an end of the axis with no cap
//!      (no points near the axis there) is an **open end**: a band of points along that end (a
//!      rim).
//! 2. **Hierarchy.** Otherwise the object is split by [`super::hierarchy`]: separate pieces,
//!    then cuts where the cross-section profile along one of the piece's own principal axes
//!    steps, each side split again in its own frame, so the number of parts comes from the
//!    shape and a small end part (a tip, a cap) is found once its neighbour is cut off. Its
//!    first level, along the object's first axis, is the single main-axis profile of earlier
//!    versions (handle vs blade, head, bowl, shaft; a spatula's thin wide blade on its thick
//!    narrow handle shows in the profile's aspect channel).
//!
//! The parts are hinted as stretches along the object's first axis, in the order of their mean
//! position, which the labeler's contiguity rule reads. The output is groups of points with a
//! [`SegmentHint`] each, covering every point once.

use super::hierarchy::{
    SplitOptions, connected_groups, fill_from_nearest, split_end_parts, split_parts,
};
use super::{Segment, SegmentError, SegmentHint, SegmentRegion, Segmentation, Segmenter};
use crate::{Object, PcaFrame, ViewImage};
use nalgebra::{Matrix2, Matrix3, Point3, Vector2, Vector3};

/// Tuning of the geometric segmenter. The defaults are scale-free proportions, not per-object.
#[derive(Clone, Debug, PartialEq)]
pub struct GeometricOptions {
    /// The hierarchical splitter of shapes that are not a body of revolution with appendages or
    /// open ends.
    pub split: SplitOptions,
    /// Elongation (ratio of the first two PCA standard deviations) of a body of revolution about
    /// its main axis above which it is split by the hierarchy rather than as a round body.
    pub min_elongation: f32,
    /// Share of the normal lines that must meet a fitted axis for the body to count as round.
    pub min_roundness: f32,
    /// Points farther than `R(h) * (1 + appendage_margin)` from the axis are appendage candidates.
    pub appendage_margin: f32,
    /// Smallest appendage as a fraction of the points.
    pub min_appendage_fraction: f32,
    /// Depth of an open-end band (a rim) as a fraction of the body's length along its axis.
    pub open_end_band: f32,
}

impl Default for GeometricOptions {
    fn default() -> Self {
        Self {
            split: SplitOptions::default(),
            min_elongation: 1.5,
            min_roundness: 0.7,
            appendage_margin: 0.08,
            min_appendage_fraction: 0.02,
            open_end_band: 0.12,
        }
    }
}

/// The default segmenter (see the module documentation).
#[derive(Clone, Debug, Default)]
pub struct GeometricSegmenter {
    /// Its tuning.
    pub options: GeometricOptions,
}

/// Fewest points the segmenter accepts.
const MIN_POINTS: usize = 50;

impl Segmenter for GeometricSegmenter {
    fn name(&self) -> &'static str {
        "geometric"
    }

    fn segment(
        &self,
        object: &Object,
        frame: &PcaFrame,
        _views: &[ViewImage],
    ) -> Result<Segmentation, SegmentError> {
        let n = object.points.len();
        if n < MIN_POINTS || object.normals.len() != n {
            return Err(SegmentError::TooFewPoints {
                object: object.name.clone(),
                points: n.min(object.normals.len()),
                min: MIN_POINTS,
            });
        }
        let pca_from_object = frame.object_from_pca.inverse();
        let points: Vec<Point3<f32>> = object.points.iter().map(|p| pca_from_object * p).collect();
        let normals: Vec<Vector3<f32>> = object
            .normals
            .iter()
            .map(|v| {
                (pca_from_object.rotation * v)
                    .try_normalize(1e-9)
                    .unwrap_or_else(Vector3::z)
            })
            .collect();
        let groups = self.groups(&points, &normals, frame);
        let segments = groups
            .into_iter()
            .map(|(hint, ids)| Segment {
                region: SegmentRegion::Points(ids),
                hint: Some(hint),
            })
            .collect();
        Ok(Segmentation { segments })
    }
}

/// A fitted axis of symmetry (in the PCA frame).
#[derive(Clone, Copy, Debug)]
struct RoundAxis {
    axis: Vector3<f32>,
    /// A point of the axis line.
    centre: Point3<f32>,
    /// Share of the normal lines that meet the axis.
    roundness: f32,
}

impl GeometricSegmenter {
    /// Point groups with hints, in a deterministic order, covering all points.
    fn groups(
        &self,
        points: &[Point3<f32>],
        normals: &[Vector3<f32>],
        frame: &PcaFrame,
    ) -> Vec<(SegmentHint, Vec<u32>)> {
        let o = &self.options;
        let diag = diagonal(points);
        let mut best: Option<RoundAxis> = None;
        // Starts: the principal axes, and the direction the normals are most across (the
        // axis of a body of revolution whose height and width are alike, so that its
        // principal axes are any two directions of a plane).
        let mut starts: Vec<Vector3<f32>> = (0..3).map(|k| Vector3::ith(k, 1.0)).collect();
        starts.extend(least_normal_direction(normals));
        for start in starts {
            if let Some(r) = fit_round_axis(points, normals, start, diag)
                && best.is_none_or(|b| r.roundness > b.roundness)
            {
                best = Some(r);
            }
        }
        let elongation = (frame.variances[0] / frame.variances[1].max(1e-12)).sqrt();
        if let Some(round) = best {
            tracing::debug!(roundness = round.roundness, axis = ?round.axis, "best axis of symmetry");
            // A long body of revolution about its main axis (a screwdriver, a marker) is split by
            // its profile; appendages and open ends are for bodies whose axis is not the long one
            // or that are not long.
            let long_about_main_axis =
                elongation >= 2.0 * o.min_elongation && round.axis.x.abs() > 0.8;
            if round.roundness >= o.min_roundness
                && !long_about_main_axis
                && let Some(groups) = self.compact_parts(points, normals, &round, diag)
            {
                return groups;
            }
        }
        let parts = split_parts(
            points,
            normals,
            (0..points.len() as u32).collect(),
            &o.split,
        );
        if parts.len() < 2 {
            return vec![(SegmentHint::Body, (0..points.len() as u32).collect())];
        }
        along_main_axis(points, parts)
    }

    /// Body, appendages and open ends of a round body; `None` when it has neither.
    fn compact_parts(
        &self,
        points: &[Point3<f32>],
        normals: &[Vector3<f32>],
        round: &RoundAxis,
        diag: f32,
    ) -> Option<Vec<(SegmentHint, Vec<u32>)>> {
        let o = &self.options;
        let n = points.len();
        let a = round.axis;
        let h: Vec<f32> = points.iter().map(|p| (p - round.centre).dot(&a)).collect();
        let radial: Vec<Vector3<f32>> = points
            .iter()
            .map(|p| {
                let v = p - round.centre;
                v - a * v.dot(&a)
            })
            .collect();
        let r: Vec<f32> = radial.iter().map(|v| v.norm()).collect();
        let (h_lo, h_hi) = (percentile(&h, 0.005), percentile(&h, 0.995));
        let length = (h_hi - h_lo).max(1e-6);
        const BINS: usize = 20;
        let bin_of = |hv: f32| {
            (((hv - h_lo) / length * BINS as f32) as isize).clamp(0, BINS as isize - 1) as usize
        };
        // Outward-facing wall radius per bin (median), filled from the nearest measured bin.
        let mut wall: Vec<Vec<f32>> = vec![Vec::new(); BINS];
        let mut facing = vec![0.0f32; n];
        for i in 0..n {
            if r[i] > 1e-6 {
                facing[i] = normals[i].dot(&(radial[i] / r[i]));
            }
            if facing[i] > 0.5 {
                wall[bin_of(h[i])].push(r[i]);
            }
        }
        let measured: Vec<Option<f32>> = wall
            .iter_mut()
            .map(|w| (w.len() >= 5).then(|| median(w)))
            .collect();
        if measured.iter().all(Option::is_none) {
            return None;
        }
        let radius = fill_from_nearest(&measured, 0.0);
        // The wall radius a point is compared with: the largest of its bin and the two next to it,
        // so that the steps of the profile do not count as sticking out.
        let radius: Vec<f32> = (0..BINS)
            .map(|b| {
                radius[b.saturating_sub(1)..(b + 2).min(BINS)]
                    .iter()
                    .copied()
                    .fold(0.0, f32::max)
            })
            .collect();
        // Appendages: connected groups well outside the wall.
        let outside: Vec<u32> = (0..n)
            .filter(|&i| r[i] > radius[bin_of(h[i])] * (1.0 + o.appendage_margin))
            .map(|i| i as u32)
            .collect();
        let min_size = (o.min_appendage_fraction * n as f32).ceil() as usize;
        let mut appendages: Vec<Vec<u32>> = connected_groups(points, &outside, 0.03 * diag)
            .into_iter()
            .filter(|g| {
                g.len() >= min_size
                    && sideways(g, &radial, &r) >= 0.5
                    && reach(g, &r, |i| radius[bin_of(h[i])]) >= 1.0 + 3.0 * o.appendage_margin
            })
            .collect();
        let appendage_total: usize = appendages.iter().map(Vec::len).sum();
        if appendage_total as f32 > 0.45 * n as f32 {
            return None;
        }
        let mut in_appendage = vec![false; n];
        for g in &appendages {
            for &i in g {
                in_appendage[i as usize] = true;
            }
        }
        // Hollow: inward-facing walls inside the outer wall.
        let inner = (0..n)
            .filter(|&i| !in_appendage[i] && facing[i] < -0.5 && r[i] < 0.97 * radius[bin_of(h[i])])
            .count();
        let walls = (0..n)
            .filter(|&i| !in_appendage[i] && facing[i].abs() > 0.5)
            .count();
        let hollow = walls > 0 && inner as f32 >= 0.15 * walls as f32;
        // Open ends: the end slab has no points near the axis (no cap).
        let slab = 0.04 * length;
        let end_is_open = |top: bool| {
            let end_r = if top { radius[BINS - 1] } else { radius[0] };
            let in_slab: Vec<usize> = (0..n)
                .filter(|&i| {
                    !in_appendage[i]
                        && if top {
                            h[i] >= h_hi - slab
                        } else {
                            h[i] <= h_lo + slab
                        }
                })
                .collect();
            let near_axis = in_slab.iter().filter(|&&i| r[i] < 0.5 * end_r).count();
            !in_slab.is_empty() && (near_axis as f32) < 0.05 * in_slab.len() as f32
        };
        let mut open_ends = Vec::new();
        if hollow {
            for top in [false, true] {
                if end_is_open(top) {
                    open_ends.push(top);
                }
            }
        }
        tracing::debug!(
            appendages = appendages.len(),
            hollow,
            ?open_ends,
            "round body"
        );
        if appendages.is_empty() && open_ends.is_empty() {
            return None;
        }
        let band = o.open_end_band * length;
        let mut open_end: Vec<Vec<u32>> = vec![Vec::new(); open_ends.len()];
        let mut body = Vec::new();
        for i in 0..n {
            if in_appendage[i] {
                continue;
            }
            let end = open_ends.iter().position(|&top| {
                if top {
                    h[i] >= h_hi - band
                } else {
                    h[i] <= h_lo + band
                }
            });
            match end {
                Some(e) => open_end[e].push(i as u32),
                None => body.push(i as u32),
            }
        }
        // A closed body may end in a part of its own (a sprayer's head on a bottle, beside the
        // nozzle that sticks out): its end parts, as stretches along the axis.
        let mut groups = if open_ends.is_empty() {
            let parts = split_end_parts(points, normals, body, &o.split);
            if parts.len() > 1 {
                along_main_axis(points, parts)
            } else {
                vec![(SegmentHint::Body, parts.into_iter().flatten().collect())]
            }
        } else {
            vec![(SegmentHint::Body, body)]
        };
        groups.extend(open_end.into_iter().map(|g| (SegmentHint::OpenEnd, g)));
        appendages.sort_by(|a, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
        groups.extend(appendages.into_iter().map(|g| (SegmentHint::Appendage, g)));
        groups.retain(|(_, g)| !g.is_empty());
        for (_, g) in &mut groups {
            g.sort_unstable();
        }
        Some(groups)
    }
}

/// Fits an axis of symmetry starting from direction `start`: refines the direction from the
/// normals of the cylinder-like points, then finds the line the normal lines meet (robust
/// least squares) and the share of normal lines that meet it.
fn fit_round_axis(
    points: &[Point3<f32>],
    normals: &[Vector3<f32>],
    start: Vector3<f32>,
    diag: f32,
) -> Option<RoundAxis> {
    let n = points.len();
    let mut axis = start;
    for _ in 0..4 {
        let mut m = Matrix3::<f32>::zeros();
        let mut count = 0usize;
        for nv in normals {
            if nv.dot(&axis).abs() < 0.2 {
                m += nv * nv.transpose();
                count += 1;
            }
        }
        if count < n / 4 {
            break;
        }
        let eig = m.symmetric_eigen();
        let k = eig.eigenvalues.imin();
        let mut next: Vector3<f32> = eig.eigenvectors.column(k).into_owned().normalize();
        if next.dot(&axis) < 0.0 {
            next = -next;
        }
        let change = 1.0 - next.dot(&axis);
        axis = next;
        if change < 1e-6 {
            break;
        }
    }
    let (u, v) = crate::pca::plane_basis(&axis);
    // For each usable point: its position across the axis and the direction across its normal line.
    let lines: Vec<(Vector2<f32>, Vector2<f32>)> = points
        .iter()
        .zip(normals)
        .filter_map(|(p, nv)| {
            let m = nv.cross(&axis);
            let len = m.norm();
            (len > 0.3).then(|| {
                let m = m / len;
                (
                    Vector2::new(p.coords.dot(&u), p.coords.dot(&v)),
                    Vector2::new(m.dot(&u), m.dot(&v)),
                )
            })
        })
        .collect();
    if lines.len() < n / 5 {
        return None;
    }
    let mut centre = Vector2::zeros();
    let mut inliers = vec![true; lines.len()];
    for _ in 0..4 {
        let mut a = Matrix2::<f32>::zeros();
        let mut b = Vector2::<f32>::zeros();
        for ((q, e), _) in lines.iter().zip(&inliers).filter(|(_, ok)| **ok) {
            let ee = e * e.transpose();
            a += ee;
            b += ee * q;
        }
        centre = a.try_inverse()? * b;
        let tolerance = |q: &Vector2<f32>| (0.15 * (q - centre).norm()).max(0.002 * diag);
        for (ok, (q, e)) in inliers.iter_mut().zip(&lines) {
            *ok = (q - centre).dot(e).abs() < tolerance(q);
        }
    }
    let roundness = inliers.iter().filter(|&&ok| ok).count() as f32 / lines.len() as f32;
    Some(RoundAxis {
        axis,
        centre: Point3::from(u * centre.x + v * centre.y),
        roundness,
    })
}

/// The unit direction the normals are most nearly perpendicular to (the least eigenvector of
/// their scatter); `None` without normals.
fn least_normal_direction(normals: &[Vector3<f32>]) -> Option<Vector3<f32>> {
    if normals.is_empty() {
        return None;
    }
    let m = normals
        .iter()
        .fold(Matrix3::<f32>::zeros(), |acc, nv| acc + nv * nv.transpose());
    let eig = m.symmetric_eigen();
    let k = eig.eigenvalues.imin();
    let v: Vector3<f32> = eig.eigenvectors.column(k).into_owned();
    let v = v.try_normalize(1e-9)?;
    // A deterministic sign: the largest component positive.
    let i = v.iamax();
    Some(if v[i] < 0.0 { -v } else { v })
}

/// How much a group sticks out to one side of the axis: the length of the mean of its points'
/// radial directions (1 = all on one side, 0 = a ring all around).
fn sideways(group: &[u32], radial: &[Vector3<f32>], r: &[f32]) -> f32 {
    let sum = group.iter().fold(Vector3::zeros(), |acc, &i| {
        let i = i as usize;
        if r[i] > 1e-9 {
            acc + radial[i] / r[i]
        } else {
            acc
        }
    });
    sum.norm() / group.len().max(1) as f32
}

/// How far a group reaches out: the 95th percentile of its points' distance to the axis over the
/// wall radius at their height.
fn reach(group: &[u32], r: &[f32], wall: impl Fn(usize) -> f32) -> f32 {
    let ratios: Vec<f32> = group
        .iter()
        .map(|&i| r[i as usize] / wall(i as usize).max(1e-9))
        .collect();
    percentile(&ratios, 0.95)
}

/// Parts ordered by their mean position along the first PCA axis, each hinted as a stretch
/// along it (the order the labeler's contiguity rule reads).
fn along_main_axis(points: &[Point3<f32>], parts: Vec<Vec<u32>>) -> Vec<(SegmentHint, Vec<u32>)> {
    let mean_x =
        |g: &[u32]| g.iter().map(|&i| points[i as usize].x).sum::<f32>() / g.len().max(1) as f32;
    let mut parts: Vec<(f32, Vec<u32>)> = parts.into_iter().map(|g| (mean_x(&g), g)).collect();
    parts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1[0].cmp(&b.1[0])));
    let count = parts.len() as u16;
    parts
        .into_iter()
        .enumerate()
        .map(|(index, (_, g))| {
            (
                SegmentHint::Axial {
                    index: index as u16,
                    count,
                },
                g,
            )
        })
        .collect()
}

/// Bounding-box diagonal of points.
fn diagonal(points: &[Point3<f32>]) -> f32 {
    crate::object::bounds_of(points)
        .map(|(lo, hi)| (hi - lo).norm())
        .unwrap_or(0.0)
}

/// The `q` quantile (0..1) of `values` (nearest rank); 0 for an empty slice.
pub(super) fn percentile(values: &[f32], q: f32) -> f32 {
    if values.is_empty() {
        return 0.0;
    }
    let mut v = values.to_vec();
    let k = ((v.len() - 1) as f32 * q.clamp(0.0, 1.0)).round() as usize;
    let (_, x, _) = v.select_nth_unstable_by(k, f32::total_cmp);
    *x
}

/// The median of `values` (reorders them); 0 for an empty slice.
fn median(values: &mut [f32]) -> f32 {
    percentile(values, 0.5)
}
