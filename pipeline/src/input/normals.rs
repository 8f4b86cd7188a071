//! Normals of a point cloud from its neighbourhoods: the least-variance axis of the k nearest
//! neighbours (PCA), oriented away from the cloud's centroid.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Matrix3, Point3, Vector3};
use rayon::prelude::*;
use std::num::NonZeroUsize;

/// Neighbours used per point by [`estimate_normals`] (the point itself included).
pub const NORMAL_NEIGHBOURS: usize = 16;

/// Estimates a unit normal for every point of `cloud` from its `k` nearest neighbours (PCA:
/// the eigenvector of the smallest eigenvalue of their covariance), oriented so that it points away
/// from the centroid of the cloud. Where a neighbourhood has no defined plane (all points equal), the
/// direction from the centroid is used, and +z when that is zero too. Deterministic.
pub fn estimate_normals(cloud: &[Point3<f32>], k: usize) -> Vec<Vector3<f32>> {
    let all: Vec<usize> = (0..cloud.len()).collect();
    estimate_normals_at(cloud, &all, k)
}

/// [`estimate_normals`] for the points `cloud[queries[i]]` only, with neighbours from the whole cloud.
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
    queries
        .par_iter()
        .map(|&q| {
            let p = cloud[q].coords.cast::<f64>();
            let outward = p - centroid;
            let neighbours = tree.nearest_n::<SquaredEuclidean>(&coords[q], k);
            let mean = neighbours.iter().fold(Vector3::<f64>::zeros(), |acc, n| {
                acc + cloud[n.item as usize].coords.cast::<f64>()
            }) / neighbours.len().max(1) as f64;
            let mut cov = Matrix3::<f64>::zeros();
            for n in &neighbours {
                let d = cloud[n.item as usize].coords.cast::<f64>() - mean;
                cov += d * d.transpose();
            }
            let eig = cov.symmetric_eigen();
            let (min_index, _) = eig
                .eigenvalues
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(b.1))
                .unwrap_or((0, &0.0));
            let largest = eig.eigenvalues.iter().fold(0.0f64, |m, v| m.max(*v));
            let normal = if largest > 0.0 && largest.is_finite() {
                eig.eigenvectors.column(min_index).into_owned()
            } else {
                outward
            };
            let normal = if normal.dot(&outward) < 0.0 {
                -normal
            } else {
                normal
            };
            normal
                .try_normalize(1e-300)
                .map(|n| n.cast::<f32>())
                .and_then(|n| n.try_normalize(0.0))
                .unwrap_or_else(Vector3::z)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_normals_point_outwards_radially() {
        // A Fibonacci sphere of radius 0.1 m centred at (1, 2, 3).
        let n = 2000;
        let centre = Vector3::new(1.0f32, 2.0, 3.0);
        let golden = std::f32::consts::PI * (3.0 - 5.0f32.sqrt());
        let cloud: Vec<Point3<f32>> = (0..n)
            .map(|i| {
                let y = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
                let r = (1.0 - y * y).sqrt();
                let theta = golden * i as f32;
                Point3::from(centre + Vector3::new(r * theta.cos(), y, r * theta.sin()) * 0.1)
            })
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

    #[test]
    fn coincident_points_give_unit_normals() {
        let cloud = vec![Point3::new(0.5f32, 0.5, 0.5); 50];
        let normals = estimate_normals(&cloud, 8);
        assert!(normals.iter().all(|n| (n.norm() - 1.0).abs() < 1e-6));
    }
}
