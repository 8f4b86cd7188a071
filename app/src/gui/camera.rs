//! The viewport's orbit camera: a target point, a direction, a roll and a distance,
//! perspective; framing a set of points from the current direction, and the paper's
//! principal-axis views.

use nalgebra::{Isometry3, Matrix4, Point3, Rotation3, Vector3};
use tagrasp_pipeline::PcaFrame;
use tagrasp_pipeline::views::ViewKind;

/// Vertical field of view of the viewport (radians).
const FOV_Y: f32 = 35.0 * std::f32::consts::PI / 180.0;
/// Pitch is kept this far from the poles so that "up" (+z) stays defined.
const MAX_PITCH: f32 = 89.0 * std::f32::consts::PI / 180.0;

/// Share of the view's half-size that [`OrbitCamera::frame_points`] fills: a 10 % margin.
pub const FRAME_FILL: f32 = 0.9;

/// An orbit camera around `target` in the object's frame, with +z up unless rolled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitCamera {
    /// The point looked at (object frame, m).
    pub target: Point3<f32>,
    /// Azimuth of the eye around +z, from +x (rad).
    pub yaw_rad: f32,
    /// Elevation of the eye above the xy plane (rad).
    pub pitch_rad: f32,
    /// Rotation of the image about the line of sight (rad, counter-clockwise; 0 = +z up).
    pub roll_rad: f32,
    /// Distance from the eye to the target (m).
    pub distance_m: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        Self {
            target: Point3::origin(),
            yaw_rad: -60f32.to_radians(),
            pitch_rad: 25f32.to_radians(),
            roll_rad: 0.0,
            distance_m: 0.5,
        }
    }
}

impl OrbitCamera {
    /// Unit vector from the target towards the eye.
    pub fn eye_direction(&self) -> Vector3<f32> {
        Vector3::new(
            self.pitch_rad.cos() * self.yaw_rad.cos(),
            self.pitch_rad.cos() * self.yaw_rad.sin(),
            self.pitch_rad.sin(),
        )
    }

    /// The eye position.
    pub fn eye(&self) -> Point3<f32> {
        self.target + self.eye_direction() * self.distance_m
    }

    /// Looks at the target from `direction` (from the target towards the eye).
    pub fn look_from(&mut self, direction: &Vector3<f32>) {
        let d = direction.normalize();
        self.yaw_rad = d.y.atan2(d.x);
        self.pitch_rad = d.z.clamp(-1.0, 1.0).asin().clamp(-MAX_PITCH, MAX_PITCH);
    }

    /// Frames the sphere of `radius` around `centre` so that it fills the view.
    pub fn fit(&mut self, centre: Point3<f32>, radius: f32) {
        self.target = centre;
        self.distance_m = (radius.max(1e-3) / (FOV_Y * 0.5).sin()) * 1.05;
    }

    /// Rotates by a drag of (dx, dy) logical points (on screen, whatever the roll).
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        let (s, c) = self.roll_rad.sin_cos();
        let (dx, dy) = (dx * c - dy * s, dx * s + dy * c);
        self.yaw_rad -= dx * 0.01;
        self.pitch_rad = (self.pitch_rad + dy * 0.01).clamp(-MAX_PITCH, MAX_PITCH);
    }

    /// Moves the target in the view plane by a drag of (dx, dy) logical points in a view
    /// `height` points tall.
    pub fn pan(&mut self, dx: f32, dy: f32, height: f32) {
        let metres_per_point = 2.0 * self.distance_m * (FOV_Y * 0.5).tan() / height.max(1.0);
        let view = self.view_from_world();
        let right = view.inverse_transform_vector(&Vector3::x());
        let up = view.inverse_transform_vector(&Vector3::y());
        self.target += (-right * dx + up * dy) * metres_per_point;
    }

    /// Zooms by `steps` (positive = closer).
    pub fn zoom(&mut self, steps: f32) {
        self.distance_m = (self.distance_m * (-steps * 0.1).exp()).clamp(1e-3, 1e3);
    }

    /// The world-to-camera transform (camera looks along -z, y up).
    pub fn view_from_world(&self) -> Isometry3<f32> {
        let roll = Rotation3::from_axis_angle(&Vector3::z_axis(), self.roll_rad);
        nalgebra::UnitQuaternion::from(roll) * self.unrolled_view_from_world()
    }

    fn unrolled_view_from_world(&self) -> Isometry3<f32> {
        let up = if self.eye_direction().z.abs() > 0.999 {
            Vector3::y()
        } else {
            Vector3::z()
        };
        Isometry3::look_at_rh(&self.eye(), &self.target, &up)
    }

    /// The image's right and up directions and the eye direction, in the object frame.
    pub fn axes(&self) -> [Vector3<f32>; 3] {
        let world_from_view = self.view_from_world().inverse();
        [
            world_from_view * Vector3::x(),
            world_from_view * Vector3::y(),
            world_from_view * Vector3::z(),
        ]
    }

    /// Rolls the image about the line of sight so that `up` (object frame) points up on screen
    /// (as far as it is across the line of sight).
    pub fn roll_to_up(&mut self, up: &Vector3<f32>) {
        let base = self.unrolled_view_from_world();
        let u = base * up;
        if u.x.hypot(u.y) > 1e-6 {
            self.roll_rad = u.x.atan2(u.y);
        }
    }

    /// Keeps the direction, roll and aspect, and sets the target and distance so that every
    /// point lies inside [`FRAME_FILL`] of a view `aspect` = width / height wide; centred on the
    /// points' extent across the line of sight. Nothing changes without points.
    pub fn frame_points<'a>(
        &mut self,
        points: impl IntoIterator<Item = &'a Point3<f32>>,
        aspect: f32,
    ) {
        let [right, up, back] = self.axes();
        let mut lo = Vector3::repeat(f32::INFINITY);
        let mut hi = Vector3::repeat(f32::NEG_INFINITY);
        let coords: Vec<Vector3<f32>> = points
            .into_iter()
            .map(|p| Vector3::new(p.coords.dot(&right), p.coords.dot(&up), p.coords.dot(&back)))
            .filter(|c| c.iter().all(|v| v.is_finite()))
            .collect();
        if coords.is_empty() {
            return;
        }
        for c in &coords {
            lo = lo.inf(c);
            hi = hi.sup(c);
        }
        let centre = (lo + hi) * 0.5;
        let tan_v = (FOV_Y * 0.5).tan() * FRAME_FILL;
        let tan_h = tan_v * aspect.clamp(0.05, 20.0);
        let extent = (hi - lo).norm().max(1e-3);
        let mut distance = extent * 0.05;
        for c in &coords {
            let d = c - centre;
            distance = distance
                .max(d.z + d.x.abs() / tan_h)
                .max(d.z + d.y.abs() / tan_v)
                .max(d.z * 1.05 + extent * 0.02);
        }
        self.target = Point3::from(right * centre.x + up * centre.y + back * centre.z);
        self.distance_m = distance.clamp(1e-3, 1e3);
    }

    /// Looks at the object as the paper's principal-axis view `kind` does (the pipeline's
    /// `views` table: the same line of sight and image up), then frames `points`.
    pub fn principal_view<'a>(
        &mut self,
        kind: ViewKind,
        pca: &PcaFrame,
        points: impl IntoIterator<Item = &'a Point3<f32>>,
        aspect: f32,
    ) {
        let in_world = |v: &Vector3<f32>| pca.axis(0) * v.x + pca.axis(1) * v.y + pca.axis(2) * v.z;
        let [_, up, back] = kind.camera_axes_in_pca();
        self.look_from(&in_world(&back));
        self.roll_rad = 0.0;
        self.roll_to_up(&in_world(&up));
        self.frame_points(points, aspect);
    }

    /// wgpu clip space (depth in [0, 1]) from world, for a view of `aspect` = width / height.
    pub fn clip_from_world(&self, aspect: f32) -> Matrix4<f32> {
        let near = self.distance_m * 0.01;
        let far = self.distance_m * 20.0;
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

    /// Whether every point projects inside the view with a margin.
    fn inside(camera: &OrbitCamera, points: &[Point3<f32>], aspect: f32) -> bool {
        let clip = camera.clip_from_world(aspect);
        let (w, h) = (100.0 * aspect, 100.0);
        points.iter().all(|p| {
            project(&clip, p, w, h).is_some_and(|(x, y, z)| {
                x > 0.02 * w && x < 0.98 * w && y > 2.0 && y < 98.0 && z > 0.0 && z < 1.0
            })
        })
    }

    #[test]
    fn a_long_object_is_framed_from_every_principal_view_in_a_tall_view() {
        // A 217 mm knife-like box, tilted in the world.
        let rotation = Rotation3::from_euler_angles(0.3, -0.5, 0.9);
        let points: Vec<Point3<f32>> = (0..8)
            .map(|i| {
                let sign = |bit: usize| if i & bit != 0 { 1.0 } else { -1.0 };
                Point3::from(
                    rotation * Vector3::new(sign(1) * 0.1085, sign(2) * 0.012, sign(4) * 0.004),
                ) + Vector3::new(0.02, -0.01, 0.05)
            })
            .collect();
        let pca = PcaFrame::from_points(&points).unwrap();
        for aspect in [0.6, 1.0, 1.8] {
            for kind in ViewKind::ALL {
                let mut camera = OrbitCamera::default();
                camera.principal_view(kind, &pca, &points, aspect);
                assert!(
                    inside(&camera, &points, aspect),
                    "{kind} at aspect {aspect}"
                );
                // The line of sight and image up are the pipeline's.
                let [_, up, back] = kind.camera_axes_in_pca();
                let world =
                    |v: Vector3<f32>| pca.axis(0) * v.x + pca.axis(1) * v.y + pca.axis(2) * v.z;
                let [_, cam_up, cam_back] = camera.axes();
                assert!(cam_back.dot(&world(back)) > 0.999, "{kind}");
                assert!(
                    cam_up.dot(&world(up)) > 0.98,
                    "{kind}: {}",
                    cam_up.dot(&world(up))
                );
            }
        }
        // A sphere fit (the old Fit) leaves the long box cut in a tall view from the front.
        let mut sphere = OrbitCamera::default();
        sphere.principal_view(ViewKind::Front, &pca, &points, 0.6);
        let (lo, hi) = points.iter().fold(
            (Vector3::repeat(f32::MAX), Vector3::repeat(f32::MIN)),
            |(lo, hi), p| (lo.inf(&p.coords), hi.sup(&p.coords)),
        );
        sphere.fit(Point3::from((lo + hi) * 0.5), (hi - lo).norm() * 0.5);
        assert!(!inside(&sphere, &points, 0.6));
    }

    #[test]
    fn orbit_follows_the_drag_on_screen_whatever_the_roll() {
        let mut camera = OrbitCamera {
            roll_rad: std::f32::consts::FRAC_PI_2,
            ..Default::default()
        };
        let before = camera.eye_direction();
        camera.orbit(0.0, 10.0);
        // A vertical drag with the image turned a quarter changes the yaw, not the pitch.
        assert!((camera.eye_direction().z - before.z).abs() < 1e-4);
        assert!((camera.eye_direction() - before).norm() > 0.05);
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
