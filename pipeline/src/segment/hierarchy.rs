//! Hierarchical splitting of a point set into parts, without a main-axis assumption.
//!
//! A set of points (in any frame) is split, recursively, where the geometry says so:
//!
//! 1. **Separate pieces.** Points that are not connected through a grid of a few point spacings
//!    are different parts (a sprayer's separate shell, a cap with a gap).
//! 2. **Concave creases** (at the first level, off by default): where the surface folds inwards
//!    and leaves large components between the folds ([`super::concavity`]).
//! 3. **Changes of thickness along any of the set's own principal axes.** The cross-section of
//!    the set is measured in bins along each of its three axes as two channels, its size (log of
//!    width times thickness, robust extents) and its aspect (log of width over thickness); the
//!    set is cut where one profile steps (the least-squares change point of a piecewise-constant
//!    fit). A cut must explain a share of the profile's variance, step by a factor, and fit
//!    clearly better than a straight line through the profile, so that a taper (a blade running
//!    to its point, a tapered handle) is not cut where a step (a handle meeting a shaft, a shaft
//!    meeting its tip, a body meeting its cap) is.
//!
//! Each side of a cut is split again in its own principal frame, so a part of about 1 % of the
//! points (a 10 mm tip at the end of a shaft) is found once its neighbour has been cut off, and
//! the number of parts comes from the shape. A branching shape is cut at its junction: where two
//! branches converging towards a one-branch stretch meet (handles spreading from the pivot of
//! pliers, found by running their centres' separation to zero), or in the middle of a hub, a
//! short one-branch stretch between two stretches of several branches (the pivot of a clamp
//! between its jaws' loop and its handles). Below the first level a branch that ends before
//! its neighbour is not cut off. A free end of a piece that narrows bin by bin off a uniform
//! stretch (a tip running to its point) is cut where the narrowing starts, fitted as a flat
//! stretch and a straight ramp of the width, when that fits better than a step.
//! The first level along the first axis is what the earlier single-profile segmenter did; the
//! hierarchy makes it one case of a general rule.

use super::concavity::{ConcavityOptions, concave_parts};
use super::geometric::percentile;
use nalgebra::{Matrix3, Point3, Vector3};
use std::collections::HashMap;

/// Tuning of the hierarchical splitter (scale-free proportions).
#[derive(Clone, Debug, PartialEq)]
pub struct SplitOptions {
    /// Bins of a profile.
    pub bins: usize,
    /// Smallest part, as a share of the whole object's points.
    pub min_part_fraction: f32,
    /// Smallest part in points, whatever the share.
    pub min_part_points: usize,
    /// Deepest level of the hierarchy.
    pub max_depth: usize,
    /// Smallest step of a profile (summed over its channels, natural log) to cut at.
    pub min_step_log: f32,
    /// Share of a profile's variance a cut must explain.
    pub min_explained: f32,
    /// A cut's residual must be at most this share of a straight line's.
    pub max_residual_vs_line: f32,
    /// Smallest piece of a profile, as a share of its length.
    pub min_piece_fraction: f32,
    /// Gap (in point spacings) that separates pieces.
    pub gap_spacings: f32,
    /// The split at concave creases.
    pub concavity: ConcavityOptions,
}

impl Default for SplitOptions {
    fn default() -> Self {
        Self {
            bins: 48,
            min_part_fraction: 0.006,
            min_part_points: 30,
            max_depth: 4,
            min_step_log: 0.5,
            min_explained: 0.4,
            max_residual_vs_line: 0.75,
            min_piece_fraction: 0.04,
            gap_spacings: 3.0,
            concavity: ConcavityOptions::default(),
        }
    }
}

/// A cut of a point set: the plane `dot(p, axis) = offset`.
#[derive(Clone, Copy, Debug)]
struct Cut {
    axis: Vector3<f32>,
    offset: f32,
    /// Share of the profile's variance explained.
    explained: f32,
}

/// The parts of `ids` (indices into `points` and their unit `normals`): groups covering every id exactly once, each
/// sorted, in order of their smallest id.
pub fn split_parts(
    points: &[Point3<f32>],
    normals: &[Vector3<f32>],
    ids: Vec<u32>,
    options: &SplitOptions,
) -> Vec<Vec<u32>> {
    split_from(points, normals, ids, 0, options)
}

/// The end parts of `ids` (a head, a cap on a body): as [`split_parts`] below its first level,
/// where only end parts are cut off along each piece's own length.
pub fn split_end_parts(
    points: &[Point3<f32>],
    normals: &[Vector3<f32>],
    ids: Vec<u32>,
    options: &SplitOptions,
) -> Vec<Vec<u32>> {
    split_from(points, normals, ids, 1, options)
}

/// The parts of `ids` split from level `depth` of the hierarchy, each sorted, in order of their
/// smallest id.
fn split_from(
    points: &[Point3<f32>],
    normals: &[Vector3<f32>],
    ids: Vec<u32>,
    depth: usize,
    options: &SplitOptions,
) -> Vec<Vec<u32>> {
    let spacing = point_spacing(points, &ids);
    let min_points =
        ((options.min_part_fraction * ids.len() as f32) as usize).max(options.min_part_points);
    let mut out = Vec::new();
    split(
        points,
        normals,
        ids,
        &[],
        depth,
        options,
        spacing,
        min_points,
        &mut out,
    );
    for g in &mut out {
        g.sort_unstable();
    }
    out.retain(|g| !g.is_empty());
    out.sort_by_key(|g| g[0]);
    out
}

fn split(
    points: &[Point3<f32>],
    normals: &[Vector3<f32>],
    ids: Vec<u32>,
    faces: &[Cut],
    depth: usize,
    options: &SplitOptions,
    spacing: f32,
    min_points: usize,
    out: &mut Vec<Vec<u32>>,
) {
    if depth >= options.max_depth || ids.len() < 2 * min_points {
        out.push(ids);
        return;
    }
    let pieces = pieces_of(points, &ids, options.gap_spacings * spacing, min_points);
    // Disconnected pieces first; then, at the first level when enabled, concave creases that
    // separate large components (a hammer's head from its handle, a spoon's bowl from its neck).
    let parts = if pieces.len() > 1 {
        Some(pieces)
    } else if depth == 0 && options.concavity.enabled {
        concave_parts(points, normals, &ids, min_points, &options.concavity)
    } else {
        None
    };
    if let Some(parts) = parts {
        tracing::trace!(
            depth,
            parts = parts.len(),
            "split into pieces or at concave creases"
        );
        for p in parts {
            split(
                points,
                normals,
                p,
                faces,
                depth + 1,
                options,
                spacing,
                min_points,
                out,
            );
        }
        return;
    }
    let Some(cut) = best_cut(
        points,
        &ids,
        faces,
        depth,
        options,
        min_points,
        options.gap_spacings * spacing,
    ) else {
        out.push(ids);
        return;
    };
    let (left, right): (Vec<u32>, Vec<u32>) = ids
        .iter()
        .partition(|&&i| points[i as usize].coords.dot(&cut.axis) < cut.offset);
    tracing::trace!(
        depth,
        explained = cut.explained,
        left = left.len(),
        right = right.len(),
        "cut"
    );
    if left.len() < min_points || right.len() < min_points {
        out.push(ids);
        return;
    }
    let faces: Vec<Cut> = faces.iter().copied().chain([cut]).collect();
    split(
        points,
        normals,
        left,
        &faces,
        depth + 1,
        options,
        spacing,
        min_points,
        out,
    );
    split(
        points,
        normals,
        right,
        &faces,
        depth + 1,
        options,
        spacing,
        min_points,
        out,
    );
}

/// The connected pieces of `ids` (through a voxel grid of cell `gap`); pieces smaller than
/// `min_points` join the piece nearest to them. One piece when the set is connected.
fn pieces_of(points: &[Point3<f32>], ids: &[u32], gap: f32, min_points: usize) -> Vec<Vec<u32>> {
    let groups = connected_groups(points, ids, gap);
    if groups.len() < 2 {
        return vec![ids.to_vec()];
    }
    let (mut big, small): (Vec<Vec<u32>>, Vec<Vec<u32>>) =
        groups.into_iter().partition(|g| g.len() >= min_points);
    if big.len() < 2 {
        return vec![ids.to_vec()];
    }
    // Each small piece joins the big piece with the nearest point (centroid to points).
    for g in small {
        let c = centroid(points, &g);
        let nearest = (0..big.len())
            .min_by(|&a, &b| {
                let d = |k: usize| {
                    big[k]
                        .iter()
                        .map(|&i| (points[i as usize] - c).norm_squared())
                        .fold(f32::MAX, f32::min)
                };
                d(a).total_cmp(&d(b))
            })
            .unwrap_or(0);
        big[nearest].extend(g);
    }
    big
}

/// The best cut of `ids` across one of its principal axes, if one is significant.
fn best_cut(
    points: &[Point3<f32>],
    ids: &[u32],
    faces: &[Cut],
    depth: usize,
    options: &SplitOptions,
    min_points: usize,
    gap: f32,
) -> Option<Cut> {
    let axes = principal_axes(points, ids)?;
    let mut best: Option<Cut> = None;
    // Below the first level only end parts are cut off, along the part's own length.
    let axes_tried = if depth == 0 { 3 } else { 1 };
    for k in 0..axes_tried {
        let axis = axes[k];
        let (u, v) = (axes[(k + 1) % 3], axes[(k + 2) % 3]);
        if let Some(cut) = profile_cut(
            points,
            ids,
            faces,
            &axis,
            &u,
            &v,
            options,
            min_points,
            gap,
            k > 0,
            depth > 0,
        ) && best.is_none_or(|b| cut.explained > b.explained)
        {
            best = Some(cut);
        }
    }
    best
}

/// The cut of `ids` across `axis` where its cross-section profile (across `u` and `v`) steps.
fn profile_cut(
    points: &[Point3<f32>],
    ids: &[u32],
    faces: &[Cut],
    axis: &Vector3<f32>,
    u: &Vector3<f32>,
    v: &Vector3<f32>,
    options: &SplitOptions,
    min_points: usize,
    gap: f32,
    minor: bool,
    end_only: bool,
) -> Option<Cut> {
    let bins = options.bins.max(8);
    let h: Vec<f32> = ids
        .iter()
        .map(|&i| points[i as usize].coords.dot(axis))
        .collect();
    let (lo, hi) = (percentile(&h, 0.002), percentile(&h, 0.998));
    let length = hi - lo;
    if length.is_nan() || length <= 0.0 {
        return None;
    }
    let bin_of =
        |x: f32| (((x - lo) / length * bins as f32) as isize).clamp(0, bins as isize - 1) as usize;
    let mut across: Vec<(Vec<f32>, Vec<f32>)> = vec![(Vec::new(), Vec::new()); bins];
    for (&i, &hv) in ids.iter().zip(&h) {
        let p = points[i as usize].coords;
        let b = bin_of(hv);
        across[b].0.push(p.dot(u));
        across[b].1.push(p.dot(v));
    }
    let floor = 2e-3 * length.max(1e-6);
    let extent = |x: &[f32]| (percentile(x, 0.95) - percentile(x, 0.05)).max(floor).ln();
    let branches: Vec<Option<Branches>> = across
        .iter()
        .map(|(a, b)| (a.len() >= 4).then(|| slice_branches(a, b, gap, min_points / 8)))
        .collect();
    // Junctions are where parts meet on the first level; below it, a branch that ends before
    // its neighbour (one arm of a pair longer than the other) is no end part.
    let branch_counts: Vec<Option<usize>> = branches
        .iter()
        .map(|b| b.map(|b| if end_only { 1 } else { b.count }))
        .collect();
    let measured: Vec<Option<[f32; 3]>> = across
        .iter()
        .zip(&branch_counts)
        .map(|((a, b), count)| {
            count.map(|branches| {
                let (w, t) = (extent(a), extent(b));
                let (w, t) = if w >= t { (w, t) } else { (t, w) };
                [w + t, w - t, BRANCH_STEP * branches.min(3) as f32]
            })
        })
        .collect();
    if measured.iter().filter(|m| m.is_some()).count() < bins / 3 {
        return None;
    }
    let profile = fill_from_nearest(&measured, [0.0; 3]);
    // Pieces at least this many bins long and holding at least `min_points`.
    let min_bins = ((options.min_piece_fraction * bins as f32).ceil() as usize).max(2);
    let mut count_prefix = vec![0usize; bins + 1];
    {
        let mut counts = vec![0usize; bins];
        for &hv in &h {
            counts[bin_of(hv)] += 1;
        }
        for b in 0..bins {
            count_prefix[b + 1] = count_prefix[b] + counts[b];
        }
    }
    let end_part = (MAX_END_PART * ids.len() as f32) as usize;
    if !minor && !end_only {
        let enough = |k: usize| {
            let (a, b) = (count_prefix[k], ids.len() - count_prefix[k]);
            a >= min_points && b >= min_points
        };
        if let Some(k) = hub_cut(&branch_counts, min_bins, enough) {
            return Some(Cut {
                axis: *axis,
                offset: lo + length * k as f32 / bins as f32,
                explained: 1.0,
            });
        }
    }
    let allowed = |k: usize| {
        let (a, b) = (count_prefix[k], ids.len() - count_prefix[k]);
        a >= min_points && b >= min_points && (!end_only || a.min(b) <= end_part)
    };
    // A tip running to its point off a uniform shaft: cut where the taper starts.
    // Each end of the profile, low and high, is free unless an earlier cut made it.
    let free_ends = if end_only {
        let bin_length = length / bins as f32;
        let end_centre = |bin: usize| {
            let (sum, count) = ids
                .iter()
                .zip(&h)
                .filter(|&(_, &hv)| bin_of(hv) == bin)
                .fold((Vector3::zeros(), 0usize), |(s, c), (&i, _)| {
                    (s + points[i as usize].coords, c + 1)
                });
            sum / count.max(1) as f32
        };
        let free = |bin: usize| {
            let c = end_centre(bin);
            faces
                .iter()
                .all(|f| (c.dot(&f.axis) - f.offset).abs() > CUT_FACE_BINS * bin_length)
        };
        [free(0), free(bins - 1)]
    } else {
        [false, false]
    };
    if end_only
        && let Some(taper) = taper_cut(&profile, min_bins, length / bins as f32, free_ends, allowed)
    {
        return Some(Cut {
            axis: *axis,
            offset: lo + length * taper.0 as f32 / bins as f32,
            explained: taper.1,
        });
    }
    let mut k = step_cut(&profile, min_bins, options, minor || end_only, allowed)?;
    // Where the slices go from two branches to one once along the whole profile, the parts meet
    // where the two branches do, wherever the size profile steps most.
    let from = single_step(&branch_counts).unwrap_or(k.0);
    if let Some(junction) = meeting_bin(&branches, from).filter(|&j| allowed(j)) {
        k.0 = junction;
    }
    if (minor || end_only) && !protrudes(&profile, k.0, &count_prefix, length / bins as f32, minor)
    {
        return None;
    }
    Some(Cut {
        axis: *axis,
        offset: lo + length * k.0 as f32 / bins as f32,
        explained: k.1,
    })
}

/// The change point of the best two-piece constant fit of `profile`, when it is significant:
/// it explains `min_explained` of the variance, steps by `min_step_log` (summed over channels),
/// and leaves at most `max_residual_vs_line` of a straight line's residual. Returns the bin of
/// the cut and the share explained.
fn step_cut<const C: usize>(
    profile: &[[f32; C]],
    min_bins: usize,
    options: &SplitOptions,
    minor: bool,
    allowed: impl Fn(usize) -> bool,
) -> Option<(usize, f32)> {
    let n = profile.len();
    if n < 2 * min_bins {
        return None;
    }
    let mut s1 = vec![[0.0f64; C]; n + 1];
    let mut s2 = vec![[0.0f64; C]; n + 1];
    for (i, v) in profile.iter().enumerate() {
        for c in 0..C {
            let x = f64::from(v[c]);
            s1[i + 1][c] = s1[i][c] + x;
            s2[i + 1][c] = s2[i][c] + x * x;
        }
    }
    let sse = |a: usize, b: usize| {
        let len = (b - a) as f64;
        (0..C)
            .map(|c| {
                let sum = s1[b][c] - s1[a][c];
                (s2[b][c] - s2[a][c]) - sum * sum / len
            })
            .sum::<f64>()
    };
    let mean = |a: usize, b: usize, c: usize| (s1[b][c] - s1[a][c]) / (b - a) as f64;
    let total = sse(0, n);
    if total <= 1e-9 {
        return None;
    }
    // Residual of a straight line per channel.
    let line: f64 = (0..C)
        .map(|c| {
            let (mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0);
            for (i, v) in profile.iter().enumerate() {
                let (x, y) = (i as f64, f64::from(v[c]));
                sx += x;
                sy += y;
                sxx += x * x;
                sxy += x * y;
            }
            let m = n as f64;
            let slope = (m * sxy - sx * sy) / (m * sxx - sx * sx);
            let icpt = (sy - slope * sx) / m;
            profile
                .iter()
                .enumerate()
                .map(|(i, v)| {
                    let r = f64::from(v[c]) - (icpt + slope * i as f64);
                    r * r
                })
                .sum::<f64>()
        })
        .sum();
    let (k, e) = (min_bins..=n - min_bins)
        .filter(|&k| allowed(k))
        .map(|k| (k, sse(0, k) + sse(k, n)))
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let explained = 1.0 - e / total;
    let step: f64 = (0..C).map(|c| (mean(0, k, c) - mean(k, n, c)).abs()).sum();
    // A step in the number of branches (the last channel of a three-channel profile) is a
    // junction even where the size channel runs like a ramp (handles spreading from a pivot).
    let junction = C == 3 && (mean(0, k, 2) - mean(k, n, 2)).abs() >= 0.8 * f64::from(BRANCH_STEP);
    // A large step needs to explain less (a tapering handle before a wide bowl).
    let needed = if !minor && step >= 3.0 * f64::from(options.min_step_log) {
        0.75 * f64::from(options.min_explained)
    } else {
        f64::from(options.min_explained)
    };
    (explained >= needed
        && step >= f64::from(options.min_step_log)
        && (!minor || e <= f64::from(options.max_residual_vs_line) * line || junction))
        .then_some((k, explained as f32))
}

/// The bin where a tapered free end of `profile` starts (a tip running to its point off a uniform
/// shaft; `free_ends` says which of the low and high ends are not an earlier cut's face), with the share of the flat model's residual that the taper explains. A two-piece
/// constant fit cuts such a ramp in its middle; here each end is fitted as a flat stretch at the
/// shaft's median cross-section followed by a straight ramp of the width (the square root of
/// the size channel's cross-section) that starts at the flat level, and the best start wins when
/// the ramp is short, falls well below the flat level and the stretch before it is uniform.
fn taper_cut(
    profile: &[[f32; 3]],
    min_bins: usize,
    bin_length: f32,
    free_ends: [bool; 2],
    allowed: impl Fn(usize) -> bool,
) -> Option<(usize, f32)> {
    let n = profile.len();
    let longest = ((MAX_TAPER_FRACTION * n as f32) as usize).max(min_bins);
    if n < 4 * longest {
        return None;
    }
    let mut found: Option<(usize, f32, f32)> = None;
    for from_high in [false, true] {
        if !free_ends[usize::from(from_high)] {
            continue;
        }
        if let Some(taper) =
            taper_at_end(profile, min_bins, bin_length, longest, from_high, &allowed)
            && found.is_none_or(|f| taper.2 < f.2)
        {
            found = Some(taper);
        }
    }
    found.map(|(cut, gain, _)| (cut, gain))
}

/// The taper at one end of `profile` (the high end when `from_high`): the cut, the share of the
/// ramp's residual as a flat stretch that it explains, and the whole fit's residual.
fn taper_at_end(
    profile: &[[f32; 3]],
    min_bins: usize,
    bin_length: f32,
    longest: usize,
    from_high: bool,
    allowed: impl Fn(usize) -> bool,
) -> Option<(usize, f32, f32)> {
    let n = profile.len();
    // The profile read from the end inwards: bin 0 is the end bin.
    let sizes: Vec<f32> = if from_high {
        profile.iter().rev().map(|c| c[0]).collect()
    } else {
        profile.iter().map(|c| c[0]).collect()
    };
    let mut flat: Vec<f32> = sizes[longest..].to_vec();
    flat.sort_by(f32::total_cmp);
    let level = flat[flat.len() / 2];
    let width: Vec<f32> = sizes.iter().map(|s| (0.5 * (s - level)).exp()).collect();
    // The shaft's widest extent (the size and aspect channels' sum is twice its log).
    let mut widest: Vec<f32> = profile
        .iter()
        .map(|c| (0.5 * (c[0] + c[1])).exp())
        .collect();
    widest.sort_by(f32::total_cmp);
    let shaft_width = widest[widest.len() / 2];
    let flat_sse = |from: usize| width[from..].iter().map(|w| (w - 1.0).powi(2)).sum::<f32>();
    let spread = (flat_sse(longest) / (n - longest) as f32).sqrt();
    if spread > MAX_SHAFT_SPREAD {
        return None;
    }
    let cut_of = |ramp: usize| if from_high { n - ramp } else { ramp };
    // The best hinge: a flat stretch at the level, then a straight ramp from it to the end
    // (x from the hinge, the ramp's slope by least squares). Three bins at least: two cannot
    // tell a ramp from a step.
    let fit = |ramp: usize| {
        let x = |b: usize| (ramp - b) as f32 - 0.5;
        let (sxy, sxx) = width[..ramp]
            .iter()
            .enumerate()
            .fold((0.0f32, 0.0f32), |(sxy, sxx), (b, w)| {
                (sxy + x(b) * (w - 1.0), sxx + x(b) * x(b))
            });
        let slope = sxy / sxx;
        let ramp_sse = width[..ramp]
            .iter()
            .enumerate()
            .map(|(b, w)| (w - 1.0 - slope * x(b)).powi(2))
            .sum::<f32>();
        (ramp, slope, ramp_sse, flat_sse(ramp) + ramp_sse)
    };
    let (ramp, slope, ramp_sse, sse) = (min_bins.max(3)..=longest)
        .filter(|&ramp| allowed(cut_of(ramp)))
        .map(fit)
        .min_by(|a, b| a.3.total_cmp(&b.3))?;
    let end_width = 1.0 + slope * (ramp as f32 - 0.5);
    // The share of the ramp's residual, as a flat stretch, that the ramp explains.
    let gain = 1.0 - ramp_sse / (flat_sse(0) - flat_sse(ramp)).max(1e-9);
    // A taper narrows bin by bin and fits better than the best step, a narrower constant
    // stretch at the end (a cap on a body).
    let step_sse = (1..=longest)
        .map(|stretch| {
            let mean = width[..stretch].iter().sum::<f32>() / stretch as f32;
            flat_sse(stretch)
                + width[..stretch]
                    .iter()
                    .map(|w| (w - mean).powi(2))
                    .sum::<f32>()
        })
        .fold(f32::MAX, f32::min);
    // The stretch just before the taper is at the shaft's level (not a slope's middle).
    let before_level = width[ramp..2 * ramp].iter().sum::<f32>() / ramp as f32;
    // What the shaft's own spread leaves in any fit.
    let noise = spread * spread * n as f32;
    // A ramp as long as allowed is a slope along the piece, not a tip.
    (ramp < longest
        && ramp as f32 * bin_length >= MIN_TIP_ASPECT * shaft_width
        && end_width <= MAX_TIP_WIDTH
        && 1.0 - end_width >= TIP_DROP_SPREADS * spread
        && gain >= MIN_TAPER_GAIN
        && sse - noise <= MAX_RAMP_VS_STEP * (step_sse - noise)
        && (before_level - 1.0).abs() <= MAX_SHAFT_SPREAD)
        .then_some((cut_of(ramp), gain, sse))
}

/// An end of a profile within this many bins of an earlier cut's plane is that cut's face, not
/// a free end a tip could run to.
const CUT_FACE_BINS: f32 = 2.0;

/// A tip is at least this long for the shaft's width (a rounded end, a dome, is shorter).
const MIN_TIP_ASPECT: f32 = 0.8;

/// A tapered end is at most this share of its piece's length.
const MAX_TAPER_FRACTION: f32 = 0.2;

/// The width at a tip's end is at most this share of the shaft's.
const MAX_TIP_WIDTH: f32 = 0.6;

/// The stretch before a taper is uniform: the spread of its width at most this share.
const MAX_SHAFT_SPREAD: f32 = 0.08;

/// A taper's residual, beyond the shaft's noise, is at most this share of the best step's at
/// the same end.
const MAX_RAMP_VS_STEP: f32 = 0.5;

/// A tip's end falls this many times the shaft's spread below it.
const TIP_DROP_SPREADS: f32 = 4.0;

/// Share of the flat model's residual over the ramp that a taper must explain.
const MIN_TAPER_GAIN: f32 = 0.6;

/// `values` with each missing entry taken from the nearest present one (the earlier among
/// equals); `default` everywhere when none is present. Bins of a profile without points.
pub(super) fn fill_from_nearest<T: Copy>(values: &[Option<T>], default: T) -> Vec<T> {
    (0..values.len())
        .map(|b| {
            (0..values.len())
                .filter_map(|c| values[c].map(|m| (b.abs_diff(c), m)))
                .min_by_key(|&(d, _)| d)
                .map_or(default, |(_, m)| m)
        })
        .collect()
}

/// The bin at the middle of a hub: a short stretch where the slices cross one branch, between
/// two longer stretches where they cross several (the pivot of a clamp, pliers or scissors
/// between its jaws and its handles; a loop on one side counts as two branches). The rule of a
/// curve skeleton's junction, read off the profile: the parts meet at the hub, so the cut is
/// its middle. `allowed` says whether a cut at a bin leaves enough points on both sides.
fn hub_cut(
    branch_counts: &[Option<usize>],
    min_bins: usize,
    allowed: impl Fn(usize) -> bool,
) -> Option<usize> {
    let n = branch_counts.len();
    // Bins without points take their nearest measured neighbour's count; then a median of three
    // removes one-bin flickers of the count.
    let filled = fill_from_nearest(branch_counts, 1);
    let multi: Vec<bool> = (0..n)
        .map(|b| {
            let mut w = [
                filled[b.saturating_sub(1)],
                filled[b],
                filled[(b + 1).min(n - 1)],
            ];
            w.sort_unstable();
            w[1] >= 2
        })
        .collect();
    // Runs of equal `multi`: (start, end, multi).
    let mut runs: Vec<(usize, usize, bool)> = Vec::new();
    for (b, &m) in multi.iter().enumerate() {
        match runs.last_mut() {
            Some(run) if run.2 == m => run.1 = b + 1,
            _ => runs.push((b, b + 1, m)),
        }
    }
    runs.windows(3)
        .filter(|w| w[0].2 && !w[1].2 && w[2].2)
        .filter_map(|w| {
            let hub = w[1].1 - w[1].0;
            let flank = (w[0].1 - w[0].0).min(w[2].1 - w[2].0);
            let k = (w[1].0 + w[1].1) / 2;
            (hub as f32 <= MAX_HUB_FRACTION * n as f32 && flank >= min_bins.max(hub) && allowed(k))
                .then_some((k, flank))
        })
        .max_by_key(|&(_, flank)| flank)
        .map(|(k, _)| k)
}

/// Where a step in the number of branches at bin `cut` really is, when two branches on one side
/// converge towards it (handles spreading from a pivot, seen as one branch where they come
/// closer than the slices' grid resolves): their centres' separation, fitted as a straight
/// line over the bins nearest the cut, runs to zero at the junction, which lies on the
/// one-branch side, at most half of that side's stretch of single slices away. `None` where
/// the branches keep their distance (jaws side by side, a fork's tines) or the step is no
/// junction.
fn meeting_bin(branches: &[Option<Branches>], cut: usize) -> Option<usize> {
    let n = branches.len();
    let count = |b: usize| branches[b].map_or(0, |s| s.count);
    let single = |b: usize| count(b) == 1;
    let multi_before = (cut.saturating_sub(3)..cut)
        .filter(|&b| count(b) >= 2)
        .count()
        >= 2;
    let multi_after = (cut..(cut + 3).min(n)).filter(|&b| count(b) >= 2).count() >= 2;
    if multi_before == multi_after {
        return None;
    }
    // The multi-branch side's bins nearest the cut, and the single side's stretch.
    let (near, single_run): (Vec<usize>, usize) = if multi_before {
        (
            (0..cut).rev().take(MEETING_FIT_BINS).collect(),
            (cut..n).take_while(|&b| single(b)).count(),
        )
    } else {
        (
            (cut..n).take(MEETING_FIT_BINS).collect(),
            (0..cut).rev().take_while(|&b| single(b)).count(),
        )
    };
    let fit: Vec<(f32, f32)> = near
        .into_iter()
        .filter_map(|b| {
            branches[b]
                .and_then(|s| s.separation)
                .map(|d| (b as f32 + 0.5, d))
        })
        .collect();
    if fit.len() < 4 {
        return None;
    }
    let m = fit.len() as f32;
    let (mx, my) = fit
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p.0 / m, y + p.1 / m));
    let (sxx, sxy) = fit.iter().fold((0.0, 0.0), |(sxx, sxy), p| {
        (sxx + (p.0 - mx).powi(2), sxy + (p.0 - mx) * (p.1 - my))
    });
    let slope = sxy / sxx.max(1e-9);
    let span = fit.iter().map(|p| p.0).fold(f32::MIN, f32::max)
        - fit.iter().map(|p| p.0).fold(f32::MAX, f32::min);
    // Converging: the separation falls towards the cut by a clear share across the fit.
    let towards_cut = if multi_before { -slope } else { slope };
    if my <= 0.0 || towards_cut * span < MIN_CONVERGENCE * my {
        return None;
    }
    let meets = mx - my / slope;
    let reach = 0.5 * single_run as f32;
    let (lo, hi) = if multi_before {
        (cut as f32, cut as f32 + reach)
    } else {
        (cut as f32 - reach, cut as f32)
    };
    Some(meets.clamp(lo, hi).round() as usize)
}

/// The bin where the slices go from several branches to one (or back), when the profile has
/// exactly one such change (one-bin flickers of the count ignored).
fn single_step(branch_counts: &[Option<usize>]) -> Option<usize> {
    let n = branch_counts.len();
    let measured: Vec<(usize, bool)> = branch_counts
        .iter()
        .enumerate()
        .filter_map(|(b, c)| c.map(|c| (b, c >= 2)))
        .collect();
    let multi: Vec<(usize, bool)> = (0..measured.len())
        .map(|i| {
            let around = [
                measured[i.saturating_sub(1)].1,
                measured[i].1,
                measured[(i + 1).min(measured.len() - 1)].1,
            ];
            (measured[i].0, around.iter().filter(|&&m| m).count() >= 2)
        })
        .collect();
    let changes: Vec<usize> = multi
        .windows(2)
        .filter(|w| w[0].1 != w[1].1)
        .map(|w| w[1].0)
        .collect();
    (changes.len() == 1 && n > 0).then(|| changes[0])
}

/// Bins of the branching side, nearest a junction, over which the branches' separation is
/// fitted.
const MEETING_FIT_BINS: usize = 10;

/// Branches converge when their separation falls by at least this share of its mean across the
/// fitted bins.
const MIN_CONVERGENCE: f32 = 0.15;

/// A hub is at most this share of the profile's length.
const MAX_HUB_FRACTION: f32 = 0.3;

/// Below the first level, the part cut off is at most this share of its set (a tip off a
/// shaft, a cap off a neck).
const MAX_END_PART: f32 = 0.3;

/// A change of one in the number of branches a slice crosses weighs as a step of this much in
/// the log of the cross-section (a junction: handles meeting at a pivot, a loop).
const BRANCH_STEP: f32 = 0.6;

/// The branches a slice crosses.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Branches {
    /// How many (at least one).
    count: usize,
    /// The distance between the centres of the two branches, when there are exactly two.
    separation: Option<f32>,
}

/// The separate branches a slice crosses: connected groups of its points (plane coordinates
/// `a`, `b`) on a grid of cell `gap`, counting those of at least `min_points`.
fn slice_branches(a: &[f32], b: &[f32], gap: f32, min_points: usize) -> Branches {
    let cell = gap.max(1e-6);
    // Per occupied cell: point count and coordinate sums.
    let mut cells: HashMap<(i32, i32), (usize, f32, f32)> = HashMap::new();
    for (&x, &y) in a.iter().zip(b) {
        let c = cells
            .entry(((x / cell).floor() as i32, (y / cell).floor() as i32))
            .or_default();
        *c = (c.0 + 1, c.1 + x, c.2 + y);
    }
    let mut keys: Vec<(i32, i32)> = cells.keys().copied().collect();
    keys.sort_unstable();
    let mut seen: std::collections::HashSet<(i32, i32)> = std::collections::HashSet::new();
    let mut centres: Vec<(f32, f32)> = Vec::new();
    for start in keys {
        if !seen.insert(start) {
            continue;
        }
        let mut stack = vec![start];
        let (mut size, mut sx, mut sy) = (0usize, 0.0f32, 0.0f32);
        while let Some((x, y)) = stack.pop() {
            let c = cells[&(x, y)];
            (size, sx, sy) = (size + c.0, sx + c.1, sy + c.2);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    let k = (x + dx, y + dy);
                    if cells.contains_key(&k) && seen.insert(k) {
                        stack.push(k);
                    }
                }
            }
        }
        if size >= min_points.max(3) {
            centres.push((sx / size as f32, sy / size as f32));
        }
    }
    Branches {
        count: centres.len().max(1),
        separation: (centres.len() == 2)
            .then(|| (centres[0].0 - centres[1].0).hypot(centres[0].1 - centres[1].1)),
    }
}

/// Whether the smaller side of a cut at bin `k` of `profile` is a protrusion: at least as long
/// along the axis as a quarter of its own width (the rim slice of a disc is not), and, when `blunt`,
/// its cross-section not shrinking towards its far end (a dome's or a curved sheet's end slice).
/// Cuts across a set's minor axes must cut off a blunt protrusion (a knob on a lid), not the end
/// of a curve (the bottom of a spoon's bowl); end parts below the first level must protrude (a
/// tip off a shaft may taper).
fn protrudes(
    profile: &[[f32; 3]],
    k: usize,
    count_prefix: &[usize],
    bin_length: f32,
    blunt: bool,
) -> bool {
    let n = profile.len();
    let total = count_prefix[n];
    let (lo, hi, far) = if count_prefix[k] <= total - count_prefix[k] {
        (0, k, 0)
    } else {
        (k, n, n - 1)
    };
    let length = (hi - lo) as f32 * bin_length;
    // The widest extent of the small side, from the size and aspect channels' sum (2 ln w).
    let width = profile[lo..hi]
        .iter()
        .map(|c| (0.5 * (c[0] + c[1])).exp())
        .fold(0.0f32, f32::max);
    let near_bin = |skipped: usize| {
        if far == 0 {
            hi.saturating_sub(1 + skipped).max(lo)
        } else {
            (lo + skipped).min(hi - 1)
        }
    };
    // A part much slimmer than what it stands on protrudes even when short for its width (a bar
    // handle across a flat lid).
    let mean_size = |r: std::ops::Range<usize>| {
        let len = r.len().max(1) as f32;
        profile[r].iter().map(|c| c[0]).sum::<f32>() / len
    };
    let (small, large) = if far == 0 {
        (mean_size(0..k), mean_size(k..n))
    } else {
        (mean_size(k..n), mean_size(0..k))
    };
    // The large side's far end must be as large (a disc the knob stands on, not a plate that a
    // thicker part crosses, seen from its side).
    let eighth = (n / 8).max(1);
    let large_end = if far == 0 {
        mean_size(n - eighth..n)
    } else {
        mean_size(0..eighth)
    };
    let slim = large - small >= SLIM_STEP_LOG
        && large_end - small >= SLIM_STEP_LOG
        && (hi - lo) * 8 >= n
        && length >= 0.1 * width;
    // A slim part is compared a little way in from the cut, where a noisy neighbour's points
    // no longer spill over.
    let near = near_bin(if slim { NEAR_BINS_SKIPPED } else { 0 });
    (length >= 0.25 * width || slim) && (!blunt || profile[far][0] >= profile[near][0] - 0.5)
}

/// Bins of a slim small side next to a cut that the blunt test skips.
const NEAR_BINS_SKIPPED: usize = 2;

/// A part at least an eighth of the profile long and a tenth of its width, whose cross-section
/// is at most an eighth of its neighbour's (natural log), is slim.
const SLIM_STEP_LOG: f32 = 2.08;

/// The principal axes of `ids` (by decreasing variance).
fn principal_axes(points: &[Point3<f32>], ids: &[u32]) -> Option<[Vector3<f32>; 3]> {
    if ids.len() < 4 {
        return None;
    }
    let c = centroid(points, ids);
    let mut m = Matrix3::<f32>::zeros();
    for &i in ids {
        let d = points[i as usize] - c;
        m += d * d.transpose();
    }
    let eig = m.symmetric_eigen();
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let axis = |k: usize| eig.eigenvectors.column(order[k]).into_owned().normalize();
    let (a0, a1) = (axis(0), axis(1));
    Some([a0, a1, a0.cross(&a1)])
}

/// The centroid of `ids`.
fn centroid(points: &[Point3<f32>], ids: &[u32]) -> Point3<f32> {
    let sum = ids
        .iter()
        .fold(Vector3::zeros(), |acc, &i| acc + points[i as usize].coords);
    Point3::from(sum / ids.len().max(1) as f32)
}

/// A typical distance between neighbouring points of `ids`: the square root of the area per
/// point of the set's surface, estimated from a grid's occupied cells.
pub fn point_spacing(points: &[Point3<f32>], ids: &[u32]) -> f32 {
    let Some((lo, hi)) =
        crate::object::bounds_of(&ids.iter().map(|&i| points[i as usize]).collect::<Vec<_>>())
    else {
        return 0.0;
    };
    let diag = (hi - lo).norm().max(1e-6);
    // Occupied cells of a coarse grid approximate the surface area.
    let cell = diag / 64.0;
    let mut cells = std::collections::HashSet::new();
    for &i in ids {
        let p = points[i as usize];
        cells.insert([
            ((p.x - lo.x) / cell) as i32,
            ((p.y - lo.y) / cell) as i32,
            ((p.z - lo.z) / cell) as i32,
        ]);
    }
    let area = cells.len() as f32 * cell * cell;
    (area / ids.len().max(1) as f32).sqrt()
}

/// Groups of `ids` connected through a voxel grid of cell size `cell` (26-neighbourhood),
/// each sorted, in order of their smallest id.
pub fn connected_groups(points: &[Point3<f32>], ids: &[u32], cell: f32) -> Vec<Vec<u32>> {
    let cell = cell.max(1e-6);
    let key = |p: &Point3<f32>| {
        [
            (p.x / cell).floor() as i64,
            (p.y / cell).floor() as i64,
            (p.z / cell).floor() as i64,
        ]
    };
    let mut voxels: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    for &i in ids {
        voxels.entry(key(&points[i as usize])).or_default().push(i);
    }
    let mut keys: Vec<[i64; 3]> = voxels.keys().copied().collect();
    keys.sort_unstable();
    let mut group_of: HashMap<[i64; 3], usize> = HashMap::new();
    let mut groups: Vec<Vec<u32>> = Vec::new();
    for start in keys {
        if group_of.contains_key(&start) {
            continue;
        }
        let g = groups.len();
        groups.push(Vec::new());
        group_of.insert(start, g);
        let mut stack = vec![start];
        while let Some(k) = stack.pop() {
            groups[g].extend_from_slice(&voxels[&k]);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let nk = [k[0] + dx, k[1] + dy, k[2] + dz];
                        if voxels.contains_key(&nk) && !group_of.contains_key(&nk) {
                            group_of.insert(nk, g);
                            stack.push(nk);
                        }
                    }
                }
            }
        }
    }
    for g in &mut groups {
        g.sort_unstable();
    }
    groups.sort_by_key(|g| g[0]);
    groups
}

#[cfg(test)]
mod tests {
    use super::*;

    fn counts(runs: &[(usize, usize)]) -> Vec<Option<usize>> {
        runs.iter()
            .flat_map(|&(branches, bins)| std::iter::repeat_n(Some(branches), bins))
            .collect()
    }

    /// A profile of 48 bins: a uniform shaft of width 1 with `end` widths at its high end (the
    /// size channel is twice the log of the width), a little alternating noise.
    fn shaft_with_end(end: &[f32]) -> Vec<[f32; 3]> {
        (0..48)
            .map(|b| {
                let k = b + end.len();
                let width = if k >= 48 { end[k - 48] } else { 1.0 };
                let noise = if b % 2 == 0 { 0.01 } else { -0.01 };
                [2.0 * (width + noise).ln(), 0.0, 0.0]
            })
            .collect()
    }

    #[test]
    fn a_tip_running_to_its_point_is_cut_where_its_taper_starts() {
        let tip = shaft_with_end(&[0.925, 0.775, 0.625, 0.475, 0.325]);
        assert_eq!(
            taper_cut(&tip, 2, 1.0, [true, true], |_| true).map(|c| c.0),
            Some(43)
        );
        // Not at an end an earlier cut made, nor where the cut would leave too few points.
        assert_eq!(taper_cut(&tip, 2, 1.0, [true, false], |_| true), None);
        assert_eq!(taper_cut(&tip, 2, 1.0, [true, true], |k| k < 40), None);
        // A rounded end as short for its width as a dome.
        assert_eq!(taper_cut(&tip, 2, 0.1, [true, true], |_| true), None);
    }

    #[test]
    fn a_cap_or_a_slope_along_the_piece_is_no_taper() {
        // A cap: a narrower constant stretch.
        let cap = shaft_with_end(&[0.4, 0.4, 0.4, 0.4, 0.4]);
        assert_eq!(taper_cut(&cap, 2, 1.0, [true, true], |_| true), None);
        // A long slope: the ramp would be as long as a taper may be.
        let slope: Vec<f32> = (0..14).map(|i| 1.0 - 0.055 * (i + 1) as f32).collect();
        let long = shaft_with_end(&slope);
        assert_eq!(taper_cut(&long, 2, 1.0, [true, true], |_| true), None);
        // A shaft that is not uniform before its end.
        let mut wavy = shaft_with_end(&[0.925, 0.775, 0.625, 0.475, 0.325]);
        for (b, c) in wavy.iter_mut().enumerate().take(40) {
            c[0] += if (b / 4) % 2 == 0 { 0.4 } else { -0.4 };
        }
        assert_eq!(taper_cut(&wavy, 2, 1.0, [true, true], |_| true), None);
    }

    #[test]
    fn a_short_hub_between_branching_stretches_is_cut_in_its_middle() {
        // A jaw loop (two walls), the pivot, two handles: 14 + 7 + 27 bins.
        let profile = counts(&[(2, 14), (1, 7), (2, 27)]);
        assert_eq!(hub_cut(&profile, 2, |_| true), Some(17));
        // A one-bin flicker of the count inside the hub changes nothing.
        let mut flicker = profile.clone();
        flicker[16] = Some(2);
        assert_eq!(hub_cut(&flicker, 2, |_| true), Some(17));
        // Not where the cut would leave too few points.
        assert_eq!(hub_cut(&profile, 2, |k| k != 17), None);
    }

    #[test]
    fn a_long_single_branch_or_a_plain_step_is_no_hub() {
        // A wrench: open jaws, a long handle, a hanging hole.
        assert_eq!(
            hub_cut(&counts(&[(2, 8), (1, 32), (2, 8)]), 2, |_| true),
            None
        );
        // Handles spreading from a pivot with closed jaws: a step, not a hub.
        assert_eq!(hub_cut(&counts(&[(1, 20), (2, 28)]), 2, |_| true), None);
        // Flanks shorter than the hub.
        assert_eq!(
            hub_cut(&counts(&[(2, 5), (1, 12), (2, 31)]), 2, |_| true),
            None
        );
    }
}
