//! The viewport's orbit camera: a target point, a direction and a distance, perspective.

use nalgebra::{Isometry3, Matrix4, Point3, Vector3};

/// Vertical field of view of the viewport (radians).
const FOV_Y: f32 = 35.0 * std::f32::consts::PI / 180.0;
/// Pitch is kept this far from the poles so that "up" (+z) stays defined.
const MAX_PITCH: f32 = 89.0 * std::f32::consts::PI / 180.0;

/// An orbit camera around `target` in the object's frame, with +z up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitCamera {
    /// The point looked at (object frame, m).
    pub target: Point3<f32>,
    /// Azimuth of the eye around +z, from +x (rad).
    pub yaw: f32,
    /// Elevation of the eye above the xy plane (rad).
    pub pitch: f32,
    /// Distance from the eye to the target (m).
    pub distance: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        Self {
            target: Point3::origin(),
            yaw: -60f32.to_radians(),
            pitch: 25f32.to_radians(),
            distance: 0.5,
        }
    }
}

impl OrbitCamera {
    /// Unit vector from the target towards the eye.
    pub fn eye_direction(&self) -> Vector3<f32> {
        Vector3::new(
            self.pitch.cos() * self.yaw.cos(),
            self.pitch.cos() * self.yaw.sin(),
            self.pitch.sin(),
        )
    }

    /// The eye position.
    pub fn eye(&self) -> Point3<f32> {
        self.target + self.eye_direction() * self.distance
    }

    /// Looks at the target from `direction` (from the target towards the eye).
    pub fn look_from(&mut self, direction: &Vector3<f32>) {
        let d = direction.normalize();
        self.yaw = d.y.atan2(d.x);
        self.pitch = d.z.clamp(-1.0, 1.0).asin().clamp(-MAX_PITCH, MAX_PITCH);
    }

    /// Frames the sphere of `radius` around `centre` so that it fills the view.
    pub fn fit(&mut self, centre: Point3<f32>, radius: f32) {
        self.target = centre;
        self.distance = (radius.max(1e-3) / (FOV_Y * 0.5).sin()) * 1.05;
    }

    /// Rotates by a drag of (dx, dy) logical points.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * 0.01;
        self.pitch = (self.pitch + dy * 0.01).clamp(-MAX_PITCH, MAX_PITCH);
    }

    /// Moves the target in the view plane by a drag of (dx, dy) logical points in a view
    /// `height` points tall.
    pub fn pan(&mut self, dx: f32, dy: f32, height: f32) {
        let metres_per_point = 2.0 * self.distance * (FOV_Y * 0.5).tan() / height.max(1.0);
        let view = self.view_from_world();
        let right = view.inverse_transform_vector(&Vector3::x());
        let up = view.inverse_transform_vector(&Vector3::y());
        self.target += (-right * dx + up * dy) * metres_per_point;
    }

    /// Zooms by `steps` (positive = closer).
    pub fn zoom(&mut self, steps: f32) {
        self.distance = (self.distance * (-steps * 0.1).exp()).clamp(1e-3, 1e3);
    }

    /// The world-to-camera transform (camera looks along -z, y up).
    pub fn view_from_world(&self) -> Isometry3<f32> {
        let up = if self.eye_direction().z.abs() > 0.999 {
            Vector3::y()
        } else {
            Vector3::z()
        };
        Isometry3::look_at_rh(&self.eye(), &self.target, &up)
    }

    /// wgpu clip space (depth in [0, 1]) from world, for a view of `aspect` = width / height.
    pub fn clip_from_world(&self, aspect: f32) -> Matrix4<f32> {
        let near = self.distance * 0.01;
        let far = self.distance * 20.0;
        let f = 1.0 / (FOV_Y * 0.5).tan();
        #[rustfmt::skip]
        let clip_from_view = Matrix4::new(
            f / aspect.max(1e-6), 0.0, 0.0, 0.0,
            0.0, f, 0.0, 0.0,
            0.0, 0.0, far / (near - far), near * far / (near - far),
            0.0, 0.0, -1.0, 0.0,
        );
        clip_from_view * self.view_from_world().to_homogeneous()
    }
}

/// A column-major `[[f32; 4]; 4]` (as the renderer takes it) from a nalgebra matrix.
pub fn column_major(m: &Matrix4<f32>) -> [[f32; 4]; 4] {
    let mut out = [[0.0; 4]; 4];
    for (c, column) in out.iter_mut().enumerate() {
        for (r, v) in column.iter_mut().enumerate() {
            *v = m[(r, c)];
        }
    }
    out
}

/// Projects `p` with `clip_from_world` into a `width` x `height` view: pixel coordinates from the
/// top-left and NDC depth, or `None` behind the camera.
pub fn project(
    clip_from_world: &Matrix4<f32>,
    p: &Point3<f32>,
    width: f32,
    height: f32,
) -> Option<(f32, f32, f32)> {
    let clip = clip_from_world * p.to_homogeneous();
    if clip.w <= 1e-6 {
        return None;
    }
    let ndc = clip.xyz() / clip.w;
    Some((
        (ndc.x * 0.5 + 0.5) * width,
        (0.5 - ndc.y * 0.5) * height,
        ndc.z,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn target_projects_to_the_centre_and_fit_contains_the_sphere() {
        let mut camera = OrbitCamera::default();
        camera.fit(Point3::new(0.1, 0.2, 0.3), 0.05);
        let clip = camera.clip_from_world(1.0);
        let (x, y, z) = project(&clip, &camera.target, 100.0, 100.0).unwrap();
        assert!((x - 50.0).abs() < 1e-3 && (y - 50.0).abs() < 1e-3);
        assert!(z > 0.0 && z < 1.0);
        // A point on the sphere, perpendicular to the view, stays inside the image.
        let right = camera
            .view_from_world()
            .inverse_transform_vector(&Vector3::x());
        let (x, _, _) = project(&clip, &(camera.target + right * 0.05), 100.0, 100.0).unwrap();
        assert!(x > 50.0 && x < 100.0, "{x}");
        // +z is up on screen.
        let (_, y_up, _) =
            project(&clip, &(camera.target + Vector3::z() * 0.01), 100.0, 100.0).unwrap();
        assert!(y_up < 50.0);
    }

    #[test]
    fn look_from_sets_the_eye_direction_and_survives_the_pole() {
        let mut camera = OrbitCamera::default();
        let d = Vector3::new(1.0, -2.0, 0.5).normalize();
        camera.look_from(&d);
        assert!((camera.eye_direction() - d).norm() < 1e-5);
        camera.look_from(&Vector3::z());
        assert!(camera.clip_from_world(1.5).iter().all(|v| v.is_finite()));
    }
}
