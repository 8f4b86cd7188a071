//! Parts bounded by concave creases (the minima rule), on a neighbour graph of the points.
//!
//! Two neighbouring points lie across a concave crease when their normals face each other
//! across the edge between them: `(n_i - n_j) . (p_i - p_j) < 0` (the convexity criterion of
//! LCCP, Stein et al. 2014), here with a tolerance on the edge's unit direction so that a
//! smoothly curved concave wall (a mug's inside) is not a crease while a fold (where a handle
//! enters a pivot, a jaw leaves it) is. The points touching a concave edge are set aside, the
//! rest fall into components through the graph, and when at least two components are large
//! enough they are the parts: every other point joins the component it is fewest graph steps
//! away from.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Point3, Vector3};
use std::collections::VecDeque;
use std::num::NonZeroUsize;

/// Tuning of the concave-crease split.
#[derive(Clone, Debug, PartialEq)]
pub struct ConcavityOptions {
    /// Whether the hierarchy splits at concave creases. Off by default: with a mesh's exact
    /// normals the folds are sharp and the split finds a hammer's head and a spoon's bowl, but a
    /// scan's estimated normals are smoothed over their neighbourhood, so the same object as a
    /// bare cloud is split elsewhere or not at all (a power drill, scissors), which breaks the
    /// rule that a scan segments as its mesh does.
    pub enabled: bool,
    /// Neighbours of a point in the graph.
    pub neighbours: usize,
    /// An edge is concave when `(n_i - n_j) . (p_i - p_j) / |p_i - p_j|` is below minus this
    /// (about `2 sin(a / 2)` for a crease of angle `a`).
    pub crease: f32,
    /// Smallest component that is a part, as a share of the set split.
    pub min_component_fraction: f32,
    /// Most parts one split may make (more are a texture: grooves, ridges).
    pub max_parts: usize,
    /// Share of the set the parts must hold before the other points join them: creases that
    /// cover much of a surface (ribs, knurls, a ridged grip) are a texture, not part boundaries.
    pub min_covered: f32,
}

impl Default for ConcavityOptions {
    fn default() -> Self {
        Self {
            enabled: false,
            neighbours: 10,
            crease: 0.27,
            min_component_fraction: 0.08,
            max_parts: 4,
            min_covered: 0.6,
        }
    }
}

/// The parts of `ids` (indices into `points` and `normals`) bounded by concave creases, each
/// of at least `min_points` points and the share of the options; `None` when fewer than two
/// (or more than the options' most) such parts are found.
pub fn concave_parts(
    points: &[Point3<f32>],
    normals: &[Vector3<f32>],
    ids: &[u32],
    min_points: usize,
    options: &ConcavityOptions,
) -> Option<Vec<Vec<u32>>> {
    let n = ids.len();
    let least = ((options.min_component_fraction * n as f32) as usize).max(min_points);
    if n < 2 * least || n < 8 {
        return None;
    }
    let coords: Vec<[f32; 3]> = ids
        .iter()
        .map(|&i| {
            let p = points[i as usize];
            [p.x, p.y, p.z]
        })
        .collect();
    let tree: ImmutableKdTree<f32, 3> = ImmutableKdTree::new_from_slice(&coords);
    let k = NonZeroUsize::new((options.neighbours + 1).min(n)).unwrap_or(NonZeroUsize::MIN);
    let neighbourhoods: Vec<Vec<u32>> = (0..n)
        .map(|a| {
            tree.nearest_n::<SquaredEuclidean>(&coords[a], k)
                .iter()
                .map(|f| f.item as u32)
                .filter(|&b| b as usize != a)
                .collect()
        })
        .collect();
    let mut adjacency: Vec<Vec<u32>> = vec![Vec::new(); n];
    let mut crease = vec![false; n];
    for a in 0..n {
        let pa = points[ids[a] as usize];
        let na = normals[ids[a] as usize];
        for &b in &neighbourhoods[a] {
            let b = b as usize;
            let d = pa - points[ids[b] as usize];
            let len = d.norm();
            if len <= 1e-9 {
                continue;
            }
            let convexity = (na - normals[ids[b] as usize]).dot(&d) / len;
            if convexity < -options.crease {
                crease[a] = true;
                crease[b] = true;
            }
            adjacency[a].push(b as u32);
            adjacency[b].push(a as u32);
        }
    }
    for list in &mut adjacency {
        list.sort_unstable();
        list.dedup();
    }
    // Components of the points off the creases.
    const NONE: u32 = u32::MAX;
    let mut component = vec![NONE; n];
    let mut sizes: Vec<usize> = Vec::new();
    for start in 0..n {
        if crease[start] || component[start] != NONE {
            continue;
        }
        let c = sizes.len() as u32;
        let mut size = 0;
        let mut stack = vec![start];
        component[start] = c;
        while let Some(a) = stack.pop() {
            size += 1;
            for &b in &adjacency[a] {
                let b = b as usize;
                if !crease[b] && component[b] == NONE {
                    component[b] = c;
                    stack.push(b);
                }
            }
        }
        sizes.push(size);
    }
    // The large components are the parts (by decreasing size, then first point).
    let mut large: Vec<u32> = (0..sizes.len() as u32)
        .filter(|&c| sizes[c as usize] >= least)
        .collect();
    let covered: usize = large.iter().map(|&c| sizes[c as usize]).sum();
    if large.len() < 2
        || large.len() > options.max_parts
        || (covered as f32) < options.min_covered * n as f32
    {
        return None;
    }
    large.sort_by_key(|&c| std::cmp::Reverse(sizes[c as usize]));
    let mut part = vec![NONE; n];
    let mut queue = VecDeque::new();
    for (p, &c) in large.iter().enumerate() {
        for a in 0..n {
            if component[a] == c {
                part[a] = p as u32;
                queue.push_back(a);
            }
        }
    }
    // Every other point joins the part fewest graph steps away.
    while let Some(a) = queue.pop_front() {
        for &b in &adjacency[a] {
            let b = b as usize;
            if part[b] == NONE {
                part[b] = part[a];
                queue.push_back(b);
            }
        }
    }
    let mut out: Vec<Vec<u32>> = vec![Vec::new(); large.len()];
    for a in 0..n {
        let p = if part[a] == NONE { 0 } else { part[a] as usize };
        out[p].push(ids[a]);
    }
    if out.iter().any(|g| g.len() < min_points) {
        return None;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on the two faces of a fold `z = s |x|` (a valley for `s = 1`, a ridge for
    /// `s = -1`), with the normals on the side `z` grows to.
    fn fold(s: f32) -> (Vec<Point3<f32>>, Vec<Vector3<f32>>) {
        let (mut points, mut normals) = (Vec::new(), Vec::new());
        for i in 0..80 {
            for j in 0..20 {
                let x = -1.0 + (i as f32 + 0.5) / 40.0;
                let y = j as f32 / 20.0;
                points.push(Point3::new(x, y, s * x.abs()));
                normals.push(Vector3::new(-s * x.signum(), 0.0, 1.0).normalize());
            }
        }
        (points, normals)
    }

    #[test]
    fn a_valley_splits_at_its_fold_and_a_ridge_does_not() {
        let options = ConcavityOptions::default();
        let (points, normals) = fold(1.0);
        let ids: Vec<u32> = (0..points.len() as u32).collect();
        let parts = concave_parts(&points, &normals, &ids, 30, &options).expect("a valley");
        assert_eq!(parts.len(), 2);
        for part in &parts {
            let left = part.iter().filter(|&&i| points[i as usize].x < 0.0).count();
            assert!(left == 0 || left == part.len(), "a part crosses the fold");
        }
        let (points, normals) = fold(-1.0);
        assert!(concave_parts(&points, &normals, &ids, 30, &options).is_none());
    }
}
