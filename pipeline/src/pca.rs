//! Principal-axis frame of a point set: the frame the paper renders its view in.

use nalgebra::{
    Isometry3, Matrix3, Point3, RealField, Rotation3, Translation3, UnitQuaternion, Vector3,
};

/// Two unit vectors `(u, v)` that span the plane across the unit `axis`, with `(u, v, axis)`
/// right-handed and `u` a deterministic function of `axis` (from whichever of x or y is the
/// less parallel to it).
pub fn plane_basis<T: RealField + Copy>(axis: &Vector3<T>) -> (Vector3<T>, Vector3<T>) {
    let helper = if axis.x.abs() < nalgebra::convert(0.9) {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = axis.cross(&helper).normalize();
    let v = axis.cross(&u);
    (u, v)
}

/// The PCA frame of a point cloud: origin at the centroid, x along the largest-variance axis,
/// z along the least-variance axis (the paper's camera direction), right-handed.
///
/// Sign convention (deterministic): each of x and y points towards the side where the points
/// reach further from the centroid (positive third moment; ties go to +), and z = x × y.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PcaFrame {
    /// Maps a point in the PCA frame to the object's input frame.
    pub object_from_pca: Isometry3<f32>,
    /// Variances along the PCA axes x, y, z, largest first (m²).
    pub variances: [f32; 3],
}

impl PcaFrame {
    /// Computes the frame of `points`; `None` for fewer than 3 points or non-finite input.
    pub fn from_points(points: &[Point3<f32>]) -> Option<Self> {
        if points.len() < 3 {
            return None;
        }
        let n = points.len() as f64;
        let centroid = points.iter().fold(Vector3::<f64>::zeros(), |acc, p| {
            acc + p.coords.cast::<f64>()
        }) / n;
        let mut cov = Matrix3::<f64>::zeros();
        for p in points {
            let d = p.coords.cast::<f64>() - centroid;
            cov += d * d.transpose();
        }
        cov /= n;
        if !cov.iter().all(|v| v.is_finite()) {
            return None;
        }
        let eig = cov.symmetric_eigen();
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let axis = |k: usize| -> Vector3<f64> { eig.eigenvectors.column(order[k]).into_owned() };
        let third_moment = |a: &Vector3<f64>| -> f64 {
            points
                .iter()
                .map(|p| (p.coords.cast::<f64>() - centroid).dot(a).powi(3))
                .sum()
        };
        let mut x = axis(0).normalize();
        if third_moment(&x) < 0.0 {
            x = -x;
        }
        let mut y = axis(1);
        y = (y - x * x.dot(&y)).normalize();
        if third_moment(&y) < 0.0 {
            y = -y;
        }
        let z = x.cross(&y);
        let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
        let rotation = UnitQuaternion::from_rotation_matrix(&rot).cast::<f32>();
        let variances = [0, 1, 2].map(|k| eig.eigenvalues[order[k]].max(0.0) as f32);
        Some(Self {
            object_from_pca: Isometry3::from_parts(
                Translation3::from(centroid.cast::<f32>()),
                rotation,
            ),
            variances,
        })
    }

    /// The centroid in the input frame.
    pub fn centroid(&self) -> Point3<f32> {
        Point3::from(self.object_from_pca.translation.vector)
    }

    /// Unit axis `k` (0 = largest variance) in the input frame.
    pub fn axis(&self, k: usize) -> Vector3<f32> {
        self.object_from_pca.rotation * Vector3::ith(k, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng as _, SeedableRng as _};

    #[test]
    fn box_axes_are_sorted_by_variance() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        // A 3 x 2 x 1 box, rotated and shifted.
        let object_from_box =
            Isometry3::new(Vector3::new(0.3, -0.2, 0.1), Vector3::new(0.4, 0.2, -0.7));
        let pts: Vec<_> = (0..5000)
            .map(|_| {
                let p = Point3::new(
                    rng.random_range(-1.5..1.5f32),
                    rng.random_range(-1.0..1.0f32),
                    rng.random_range(-0.5..0.5f32),
                );
                object_from_box * p
            })
            .collect();
        let frame = PcaFrame::from_points(&pts).unwrap();
        for k in 0..3 {
            let expected = object_from_box.rotation * Vector3::ith(k, 1.0);
            assert!(frame.axis(k).dot(&expected).abs() > 0.99, "axis {k}");
        }
        assert!(frame.variances[0] > frame.variances[1] && frame.variances[1] > frame.variances[2]);
        assert!((frame.centroid() - Point3::new(0.3, -0.2, 0.1)).norm() < 0.05);
        let det = frame
            .object_from_pca
            .rotation
            .to_rotation_matrix()
            .matrix()
            .determinant();
        assert!((det - 1.0).abs() < 1e-4, "right-handed");
    }

    #[test]
    fn cylinder_long_axis_first_and_sign_is_deterministic() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        // A cylinder of length 4 along z, radius 0.5, with a cluster of extra points at +z: the
        // centroid moves towards +z, so the cloud reaches further towards -z (negative skew).
        let mut pts: Vec<_> = (0..4000)
            .map(|_| {
                let a = rng.random_range(0.0..std::f32::consts::TAU);
                Point3::new(0.5 * a.cos(), 0.5 * a.sin(), rng.random_range(-2.0..2.0f32))
            })
            .collect();
        pts.extend((0..400).map(|i| Point3::new(0.0, 0.0, 1.9 + i as f32 * 1e-4)));
        let frame = PcaFrame::from_points(&pts).unwrap();
        assert!(
            frame.axis(0).z < -0.99,
            "x points to the far-reaching end: {:?}",
            frame.axis(0)
        );
        let mut reversed = pts.clone();
        reversed.reverse();
        let again = PcaFrame::from_points(&reversed).unwrap();
        assert!((again.axis(0) - frame.axis(0)).norm() < 1e-4);
        assert!(PcaFrame::from_points(&pts[..2]).is_none());
    }
}
