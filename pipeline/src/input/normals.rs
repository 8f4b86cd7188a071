//! Normals of a point cloud from its neighbourhoods: a robust plane through each point's k nearest
//! neighbours, oriented towards the views from which the point is seen.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Matrix3, Point3, Vector3};
use rayon::prelude::*;
use std::num::NonZeroUsize;

/// Neighbours used per point by [`estimate_normals`] (the point itself included).
pub const NORMAL_NEIGHBOURS: usize = 16;

/// Estimates a unit normal for every point of `cloud` from its `k` nearest neighbours, oriented
/// outwards. Deterministic. See [`estimate_normals_at`] for the method.
pub fn estimate_normals(cloud: &[Point3<f32>], k: usize) -> Vec<Vector3<f32>> {
    let all: Vec<usize> = (0..cloud.len()).collect();
    estimate_normals_at(cloud, &all, k)
}

/// Viewing directions of the visibility vote (a Fibonacci sphere).
const VIEW_DIRECTIONS: usize = 48;

/// A point seen this clearly (its votes' sum of cosines) seeds the orientation flood; one view
/// alone (a cosine below 1) may be a glimpse through a gap of the front surface.
const SEED_VOTE: f64 = 1.0;

/// A plane is fitted to neighbours reaching at least this many times the cloud's noise.
const NOISE_REACH: f64 = 10.0;

/// Iterations of the robust (reweighted) plane fit.
const PLANE_ITERATIONS: usize = 3;

/// A point's nearest neighbours (cloud indices), their plain PCA plane (normal, variance along
/// it) and the distance to the farthest of them (m).
type Neighbourhood = (Vec<usize>, Option<(Vector3<f64>, f64)>, f64);

/// A point's local plane, fitted robustly to its neighbours.
struct LocalPlane {
    /// Unit normal, unoriented (the sign the eigen-solver gave).
    normal: Vector3<f64>,
    /// The weighted mean of the neighbours it was fitted to: a point of the plane.
    origin: Vector3<f64>,
    /// Weighted spread of the neighbours about the plane (m).
    spread: f64,
}

/// [`estimate_normals`] for the points `cloud[queries[i]]` only, with neighbours from the whole
/// cloud.
///
/// 1. **Direction**: the least-variance axis of the `k` nearest neighbours (PCA; more of them in a
///    noisy cloud, so that they reach ten times the noise), refined by a reweighted fit that
///    starts from the plane through the point itself, so that neighbours from the other side of a
///    thin wall (a mug's inner and outer surface are a few millimetres apart) weigh little.
/// 2. **Orientation**: the side from which the point is seen. The cloud is depth-buffered along
///    48 directions; where a point is in front (within a tolerance that grows with the slope of
///    its plane) it votes for the normal that faces that view. This orients a mug's or a bowl's
///    inner wall inwards, where "away from the centroid" gets half of it wrong. The clearly seen
///    points then seed a flood along the strongest links between neighbours on the same sheet
///    ([`flood_orientation`]), which orients the points no view sees clearly (deep inside a mug);
///    a point the flood does not reach keeps its own votes' side, or else faces away from the
///    centroid.
///
/// Where a neighbourhood has no defined plane (all points equal), the direction from the centroid
/// is used, and +z when that is zero too.
pub(crate) fn estimate_normals_at(
    cloud: &[Point3<f32>],
    queries: &[usize],
    k: usize,
) -> Vec<Vector3<f32>> {
    if cloud.is_empty() {
        return vec![Vector3::z(); queries.len()];
    }
    let centroid = cloud.iter().fold(Vector3::<f64>::zeros(), |acc, p| {
        acc + p.coords.cast::<f64>()
    }) / cloud.len() as f64;
    let coords: Vec<[f32; 3]> = cloud.iter().map(|p| [p.x, p.y, p.z]).collect();
    let tree: ImmutableKdTree<f32, 3> = ImmutableKdTree::new_from_slice(&coords);
    let k = NonZeroUsize::new(k.clamp(3, cloud.len().max(3))).unwrap_or(NonZeroUsize::MIN);
    let point = |i: usize| cloud[i].coords.cast::<f64>();

    // Pass 1: plain PCA planes, for the cloud's spacing and noise.
    let neighbourhoods = |k: NonZeroUsize| -> Vec<Neighbourhood> {
        queries
            .par_iter()
            .map(|&q| {
                let found = tree.nearest_n::<SquaredEuclidean>(&coords[q], k);
                let reach = found
                    .iter()
                    .map(|n| n.distance)
                    .fold(0.0f32, f32::max)
                    .sqrt() as f64;
                let neighbours: Vec<usize> = found.iter().map(|n| n.item as usize).collect();
                let weights = vec![1.0; neighbours.len()];
                let plane = weighted_plane(&neighbours, &weights, &point);
                (neighbours, plane, reach)
            })
            .collect()
    };
    let mut first = neighbourhoods(k);
    // Spacing: a disc of the k-th neighbour's radius holds k points.
    let mut spacings: Vec<f64> = first
        .iter()
        .map(|(n, _, reach)| reach * (std::f64::consts::PI / n.len().max(1) as f64).sqrt())
        .collect();
    let spacing = quantile(&mut spacings, 0.5).max(1e-9);
    // A first noise figure: a low quantile of the planes' spread, since a neighbourhood that
    // reaches across a thin wall spreads by the wall's thickness, not by the noise.
    let mut spreads: Vec<f64> = first
        .iter()
        .filter_map(|(_, plane, _)| plane.map(|(_, var)| var.sqrt()))
        .collect();
    let rough_noise = quantile(&mut spreads, 0.2);
    // A noisy cloud needs wider neighbourhoods for accurate planes: one reaching NOISE_REACH
    // times the noise (the count grows with the square of the reach), at most 4k.
    let mut reaches: Vec<f64> = first.iter().map(|(_, _, reach)| *reach).collect();
    let reach = quantile(&mut reaches, 0.5);
    let wanted = NOISE_REACH * rough_noise;
    if reach > 0.0 && wanted > reach {
        let wide = (k.get() as f64 * (wanted / reach).powi(2)).ceil() as usize;
        let wide = wide.min(4 * k.get()).min(cloud.len());
        if let Some(wide) = NonZeroUsize::new(wide).filter(|w| *w > k) {
            first = neighbourhoods(wide);
        }
    }
    // Residual scale of the reweighted fit: the noise, but never finer than a fraction of the
    // spacing (a curved surface is not flat over a neighbourhood).
    let scale = (2.0 * rough_noise).max(0.25 * spacing);

    // Pass 2: reweighted planes, starting from the plane through the point.
    let planes: Vec<Option<LocalPlane>> = first
        .into_par_iter()
        .zip(queries.par_iter())
        .map(|((neighbours, plane, _), &q)| {
            let (mut normal, _) = plane?;
            let mut origin = point(q);
            let mut weights = vec![1.0; neighbours.len()];
            for _ in 0..PLANE_ITERATIONS {
                for (w, &j) in weights.iter_mut().zip(&neighbours) {
                    let r = (point(j) - origin).dot(&normal) / scale;
                    *w = (-r * r).exp();
                }
                let Some((n, _)) = weighted_plane(&neighbours, &weights, &point) else {
                    break;
                };
                normal = n;
                let total: f64 = weights.iter().sum();
                origin = neighbours
                    .iter()
                    .zip(&weights)
                    .fold(Vector3::zeros(), |acc, (&j, &w)| acc + point(j) * w)
                    / total.max(1e-300);
            }
            let total: f64 = weights.iter().sum();
            let spread = (neighbours
                .iter()
                .zip(&weights)
                .map(|(&j, &w)| w * (point(j) - origin).dot(&normal).powi(2))
                .sum::<f64>()
                / total.max(1e-300))
            .sqrt();
            Some(LocalPlane {
                normal,
                origin,
                spread,
            })
        })
        .collect();
    // The noise: the typical spread of the points about their robust planes.
    let mut spreads: Vec<f64> = planes.iter().flatten().map(|p| p.spread).collect();
    let noise = quantile(&mut spreads, 0.5);

    // Orientation: visibility votes, a flood from the clearly seen points, then away from the
    // centroid.
    let cell = 1.5 * spacing;
    let tolerance = 0.3 * spacing + 2.0 * noise;
    let votes = visibility_votes(cloud, queries, &planes, cell, tolerance);
    // Links for the flood: each query point's k nearest other query points (the queries may be a
    // subsample of the cloud), weighted by how close they lie to its robust plane (near 0 across
    // a thin wall), times how parallel their normal lines are.
    let query_coords: Vec<[f32; 3]> = queries.iter().map(|&q| coords[q]).collect();
    let query_tree: ImmutableKdTree<f32, 3> = ImmutableKdTree::new_from_slice(&query_coords);
    let links: Vec<Vec<(usize, f64)>> = planes
        .par_iter()
        .enumerate()
        .map(|(i, plane)| {
            let Some(plane) = plane else {
                return Vec::new();
            };
            query_tree
                .nearest_n::<SquaredEuclidean>(&query_coords[i], k)
                .into_iter()
                .map(|n| n.item as usize)
                .filter(|&m| m != i)
                .filter_map(|m| {
                    let other = planes[m].as_ref()?;
                    let r = (point(queries[m]) - plane.origin).dot(&plane.normal) / scale;
                    let coupling = (-r * r).exp() * other.normal.dot(&plane.normal);
                    (coupling.abs() > 1e-3).then_some((m, coupling))
                })
                .collect()
        })
        .collect();
    let sign = flood_orientation(&votes, &links);
    queries
        .iter()
        .enumerate()
        .map(|(i, &q)| {
            let outward = point(q) - centroid;
            let normal = match &planes[i] {
                Some(plane) if sign[i] != 0.0 => plane.normal * sign[i],
                Some(plane) if plane.normal.dot(&outward) < 0.0 => -plane.normal,
                Some(plane) => plane.normal,
                None => outward,
            };
            normal
                .try_normalize(1e-300)
                .map(|n| n.cast::<f32>())
                .and_then(|n| n.try_normalize(0.0))
                .unwrap_or_else(Vector3::z)
        })
        .collect()
}

/// The least-variance axis of the weighted points `neighbours` and its variance; `None` when
/// they define no plane (all equal, or no weight).
fn weighted_plane(
    neighbours: &[usize],
    weights: &[f64],
    point: &impl Fn(usize) -> Vector3<f64>,
) -> Option<(Vector3<f64>, f64)> {
    let total: f64 = weights.iter().sum();
    if total.is_nan() || total <= 0.0 {
        return None;
    }
    let mean = neighbours
        .iter()
        .zip(weights)
        .fold(Vector3::zeros(), |acc, (&j, &w)| acc + point(j) * w)
        / total;
    let mut cov = Matrix3::<f64>::zeros();
    for (&j, &w) in neighbours.iter().zip(weights) {
        let d = point(j) - mean;
        cov += d * d.transpose() * w;
    }
    cov /= total;
    let eig = cov.symmetric_eigen();
    let (min_index, min_value) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let largest = eig.eigenvalues.iter().fold(0.0f64, |m, v| m.max(*v));
    (largest > 0.0 && largest.is_finite()).then(|| {
        (
            eig.eigenvectors.column(min_index).into_owned(),
            min_value.max(0.0),
        )
    })
}

/// For each query point, the sum over the views that see it of its normal's cosine with the
/// view direction (positive: the normal as fitted faces its viewers); 0 where no view sees it.
fn visibility_votes(
    cloud: &[Point3<f32>],
    queries: &[usize],
    planes: &[Option<LocalPlane>],
    cell: f64,
    tolerance: f64,
) -> Vec<f64> {
    let mut splat_normals: Vec<Option<Vector3<f64>>> = vec![None; cloud.len()];
    for (&q, plane) in queries.iter().zip(planes) {
        splat_normals[q] = plane.as_ref().map(|p| p.normal);
    }
    let per_view: Vec<Vec<f64>> = fibonacci_directions(VIEW_DIRECTIONS)
        .par_iter()
        .map(|d| {
            let (u, v) = crate::pca::plane_basis(d);
            // Every point across the view (a, b) and its depth towards the viewer, once.
            let projected: Vec<(f64, f64, f64)> = cloud
                .iter()
                .map(|p| {
                    let p = p.coords.cast::<f64>();
                    (p.dot(&u), p.dot(&v), p.dot(d))
                })
                .collect();
            let (mut lo_a, mut lo_b, mut hi_a, mut hi_b) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
            for &(a, b, _) in &projected {
                lo_a = lo_a.min(a);
                lo_b = lo_b.min(b);
                hi_a = hi_a.max(a);
                hi_b = hi_b.max(b);
            }
            let width = (((hi_a - lo_a) / cell) as usize + 1).min(4096);
            let height = (((hi_b - lo_b) / cell) as usize + 1).min(4096);
            // The front surface: every point splats its tangent plane over the 3 x 3 cells
            // around it (where its plane faces the view enough to have a depth there), so that a
            // surface seen head-on has no gaps for the points behind it to show through.
            let cell_xy = |a: f64, b: f64| {
                (
                    (((a - lo_a) / cell) as usize).min(width - 1),
                    (((b - lo_b) / cell) as usize).min(height - 1),
                )
            };
            let mut front = vec![f64::MIN; width * height];
            for (i, &(a, b, depth)) in projected.iter().enumerate() {
                let (x, y) = cell_xy(a, b);
                let c = y * width + x;
                front[c] = front[c].max(depth);
                let Some(normal) = splat_normals[i] else {
                    continue;
                };
                let nd = normal.dot(d);
                if nd.abs() < 0.5 {
                    continue;
                }
                let (ga, gb) = (-normal.dot(&u) / nd, -normal.dot(&v) / nd);
                for ny in y.saturating_sub(1)..(y + 2).min(height) {
                    for nx in x.saturating_sub(1)..(x + 2).min(width) {
                        let ca = lo_a + (nx as f64 + 0.5) * cell;
                        let cb = lo_b + (ny as f64 + 0.5) * cell;
                        let z = depth + ga * (ca - a) + gb * (cb - b);
                        let c = ny * width + nx;
                        front[c] = front[c].max(z);
                    }
                }
            }
            queries
                .iter()
                .zip(planes)
                .map(|(&q, plane)| {
                    let Some(plane) = plane else { return 0.0 };
                    let cos = plane.normal.dot(d);
                    if cos.abs() < 0.5 {
                        return 0.0;
                    }
                    let (a, b, depth) = projected[q];
                    let (x, y) = cell_xy(a, b);
                    let slope = (1.0 - cos * cos).sqrt() / cos.abs();
                    let seen = depth >= front[y * width + x] - (tolerance + 0.5 * cell * slope);
                    if seen { cos } else { 0.0 }
                })
                .collect()
        })
        .collect();
    (0..queries.len())
        .map(|i| per_view.iter().map(|v| v[i]).sum())
        .collect()
}

/// `n` unit vectors spread evenly over the sphere (a Fibonacci spiral from +z to -z).
fn fibonacci_directions(n: usize) -> Vec<Vector3<f64>> {
    let golden = std::f64::consts::PI * (3.0 - 5.0f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            Vector3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

/// Orientation signs (1: the plane's normal as fitted, -1: reversed, 0: unknown) by a flood from
/// the clearly seen points: the strongest link to an oriented point first (a neighbour on the
/// same sheet with a parallel normal line), as in Hoppe et al.'s spanning-tree orientation, so
/// that regions seeded from different views meet across their weakest links (sharp edges). Points
/// the flood does not reach keep the sign of their own (weak) votes.
fn flood_orientation(votes: &[f64], links: &[Vec<(usize, f64)>]) -> Vec<f64> {
    use std::cmp::Ordering;
    use std::collections::BinaryHeap;
    /// A link to follow: strength, then the indices, for a total, deterministic order.
    struct Edge {
        strength: f64,
        to: usize,
        sign: f64,
    }
    impl PartialEq for Edge {
        fn eq(&self, other: &Self) -> bool {
            self.cmp(other) == Ordering::Equal
        }
    }
    impl Eq for Edge {}
    impl PartialOrd for Edge {
        fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
            Some(self.cmp(other))
        }
    }
    impl Ord for Edge {
        fn cmp(&self, other: &Self) -> Ordering {
            self.strength
                .total_cmp(&other.strength)
                .then(other.to.cmp(&self.to))
        }
    }
    let mut sign: Vec<f64> = votes
        .iter()
        .map(|&v| {
            if v.abs() >= SEED_VOTE {
                sign_of(v)
            } else {
                0.0
            }
        })
        .collect();
    let mut heap = BinaryHeap::new();
    let push_links = |heap: &mut BinaryHeap<Edge>, from: usize, from_sign: f64| {
        for &(to, coupling) in &links[from] {
            heap.push(Edge {
                strength: coupling.abs(),
                to,
                sign: from_sign * sign_of(coupling),
            });
        }
    };
    for (i, &s) in sign.iter().enumerate() {
        if s != 0.0 {
            push_links(&mut heap, i, s);
        }
    }
    while let Some(edge) = heap.pop() {
        if sign[edge.to] != 0.0 {
            continue;
        }
        sign[edge.to] = edge.sign;
        push_links(&mut heap, edge.to, edge.sign);
    }
    for (s, &v) in sign.iter_mut().zip(votes) {
        if *s == 0.0 {
            *s = sign_of(v);
        }
    }
    sign
}

/// 1, -1 or 0 by the sign of `v`.
fn sign_of(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The `q` quantile of `values` (reordered); 0 when empty.
fn quantile(values: &mut [f64], q: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let at = ((values.len() - 1) as f64 * q.clamp(0.0, 1.0)) as usize;
    *values.select_nth_unstable_by(at, f64::total_cmp).1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_normals_point_outwards_radially() {
        // A Fibonacci sphere of radius 0.1 m centred at (1, 2, 3).
        let centre = Vector3::new(1.0f32, 2.0, 3.0);
        let cloud: Vec<Point3<f32>> = fibonacci_directions(2000)
            .iter()
            .map(|d| Point3::from(centre + d.cast::<f32>() * 0.1))
            .collect();
        let normals = estimate_normals(&cloud, NORMAL_NEIGHBOURS);
        for (p, nrm) in cloud.iter().zip(&normals) {
            let radial = (p.coords - centre).normalize();
            assert!((nrm.norm() - 1.0).abs() < 1e-5);
            assert!(
                nrm.dot(&radial) > 0.99,
                "normal {nrm:?} vs radial {radial:?}"
            );
        }
    }

    /// A thin-walled cup with a ring handle, sampled with its exact normals: outer radius 40 mm,
    /// wall 3 mm, 90 mm tall, a 5 mm floor, open at the top; the handle a torus (major radius
    /// 25 mm, tube 6 mm) on its side, outside the wall only.
    fn cup_cloud(n: usize, noise: f32, seed: u64) -> (Vec<Point3<f32>>, Vec<Vector3<f32>>) {
        use rand::{Rng as _, SeedableRng as _};
        use rand_distr::{Distribution as _, Normal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (ro, ri, h, floor) = (0.04f32, 0.037f32, 0.09f32, 0.005f32);
        let (big, tube, cx, cz) = (0.025f32, 0.006f32, 0.045f32, 0.045f32);
        let tau = std::f32::consts::TAU;
        let areas = [
            tau * ro * h,
            tau * ri * (h - floor),
            std::f32::consts::PI * ro * ro,
            std::f32::consts::PI * ri * ri,
            std::f32::consts::PI * (ro * ro - ri * ri),
            tau * tau * big * tube * 0.6,
        ];
        let total: f32 = areas.iter().sum();
        let jitter = Normal::new(0.0, noise.max(1e-12)).expect("finite");
        let mut points = Vec::with_capacity(n);
        let mut normals = Vec::with_capacity(n);
        while points.len() < n {
            let mut pick = rng.random::<f32>() * total;
            let part = areas
                .iter()
                .position(|a| {
                    pick -= a;
                    pick < 0.0
                })
                .unwrap_or(5);
            let a = rng.random::<f32>() * tau;
            let disc = |r: f32, rng: &mut rand_chacha::ChaCha8Rng| r * rng.random::<f32>().sqrt();
            let (p, nrm) = match part {
                0 => (
                    Vector3::new(ro * a.cos(), ro * a.sin(), rng.random::<f32>() * h),
                    Vector3::new(a.cos(), a.sin(), 0.0),
                ),
                1 => (
                    Vector3::new(
                        ri * a.cos(),
                        ri * a.sin(),
                        floor + rng.random::<f32>() * (h - floor),
                    ),
                    Vector3::new(-a.cos(), -a.sin(), 0.0),
                ),
                2 => {
                    let r = disc(ro, &mut rng);
                    (Vector3::new(r * a.cos(), r * a.sin(), 0.0), -Vector3::z())
                }
                3 => {
                    let r = disc(ri, &mut rng);
                    (Vector3::new(r * a.cos(), r * a.sin(), floor), Vector3::z())
                }
                4 => {
                    let r = (ri * ri + rng.random::<f32>() * (ro * ro - ri * ri)).sqrt();
                    (Vector3::new(r * a.cos(), r * a.sin(), h), Vector3::z())
                }
                _ => {
                    // Torus in the xz plane about (cx, 0, cz); area element (big + tube cos φ).
                    let phi = rng.random::<f32>() * tau;
                    if rng.random::<f32>() * (big + tube) > big + tube * phi.cos() {
                        continue;
                    }
                    let ring = Vector3::new(a.cos(), 0.0, a.sin());
                    let nrm = ring * phi.cos() + Vector3::y() * phi.sin();
                    let p = Vector3::new(cx, 0.0, cz) + ring * big + nrm * tube;
                    if p.x.hypot(p.y) < ro + 0.001 {
                        continue;
                    }
                    (p, nrm)
                }
            };
            let p = p + Vector3::from_fn(|_, _| jitter.sample(&mut rng));
            points.push(Point3::from(p));
            normals.push(nrm);
        }
        (points, normals)
    }

    /// Median angle between the estimated and true normal lines (degrees), and the share of
    /// estimated normals that point the wrong way.
    fn normal_errors(estimated: &[Vector3<f32>], truth: &[Vector3<f32>]) -> (f32, f32) {
        let mut angles: Vec<f32> = estimated
            .iter()
            .zip(truth)
            .map(|(e, t)| e.dot(t).abs().min(1.0).acos().to_degrees())
            .collect();
        angles.sort_by(f32::total_cmp);
        let flipped = estimated
            .iter()
            .zip(truth)
            .filter(|(e, t)| e.dot(t) < 0.0)
            .count();
        (
            angles[angles.len() / 2],
            flipped as f32 / truth.len() as f32,
        )
    }

    #[test]
    fn a_thin_walled_cup_gets_its_inner_wall_facing_inwards() {
        // Measured: 0.6 deg and 3 % flipped without noise, 4.9 deg and 2.3 % with 0.5 mm; PCA
        // oriented away from the centroid got 11 deg and 45 % (the whole inner wall) without noise.
        for (noise, max_angle, max_flipped) in [(0.0, 2.0, 0.06), (0.0005, 8.0, 0.06)] {
            let (cloud, truth) = cup_cloud(20_000, noise, 1);
            let estimated = estimate_normals(&cloud, NORMAL_NEIGHBOURS);
            let (angle, flipped) = normal_errors(&estimated, &truth);
            assert!(angle < max_angle, "noise {noise}: median {angle} deg");
            assert!(flipped < max_flipped, "noise {noise}: {flipped} flipped");
        }
    }

    #[test]
    fn a_subsample_of_a_denser_cloud_is_oriented_as_well() {
        // A cloud kept at a quarter of its points (as the loader keeps `num_points` of a larger
        // scan): planes from the whole cloud, orientation links among the kept points only.
        // Measured: 0.3 deg, 0.1 % flipped.
        let (cloud, truth) = cup_cloud(40_000, 0.0, 2);
        let queries: Vec<usize> = (0..cloud.len()).step_by(4).collect();
        let estimated = estimate_normals_at(&cloud, &queries, NORMAL_NEIGHBOURS);
        let kept_truth: Vec<Vector3<f32>> = queries.iter().map(|&q| truth[q]).collect();
        let (angle, flipped) = normal_errors(&estimated, &kept_truth);
        assert!(angle < 2.0, "median {angle} deg");
        assert!(flipped < 0.06, "{flipped} flipped");
    }

    #[test]
    fn coincident_points_give_unit_normals() {
        let cloud = vec![Point3::new(0.5f32, 0.5, 0.5); 50];
        let normals = estimate_normals(&cloud, 8);
        assert!(normals.iter().all(|n| (n.norm() - 1.0).abs() < 1e-6));
    }
}
