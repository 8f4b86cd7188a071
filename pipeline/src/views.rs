//! The render stage: PCA views of an object through the wgpu renderer.
//!
//! The object's points are put in their [`PcaFrame`] (x = largest variance, z = least) and
//! rendered orthographically along the frame's axes. The views, named for the side the camera
//! stands on (camera frame: x right, y up, looking along -z):
//!
//! | name     | camera looks along | image right | image up | note                          |
//! |----------|--------------------|-------------|----------|-------------------------------|
//! | `front`  | -z_pca             | +x_pca      | +y_pca   | the paper's view              |
//! | `back`   | +z_pca             | -x_pca      | +y_pca   | the opposite side             |
//! | `top`    | -y_pca             | +x_pca      | -z_pca   | along the middle axis         |
//! | `bottom` | +y_pca             | +x_pca      | +z_pca   | opposite of `top`             |
//! | `right`  | -x_pca             | -z_pca      | +y_pca   | along the long axis (end on)  |
//! | `left`   | +x_pca             | +z_pca      | +y_pca   | opposite of `right`           |
//!
//! The default set ([`ViewKind::DEFAULT`]) is `front`, `back`, `top`, `right`: the paper's view, its
//! opposite, and one view along each of the two other axes.
//!
//! Framing: square images; each view is centred on the middle of the object's extent in its
//! image plane, with half extent = 1.05 x the larger of the two in-plane half extents, so the
//! object fills the frame along its longer image axis with a 5 % margin on each side. Near and
//! far enclose the object's depth range with a small pad. Points are splats of radius
//! [`splat_radius_for`] (3 x the mean nearest-neighbour spacing), so a sampled surface is
//! closed; the point-id image says which point is nearest to the camera at each pixel.

use crate::object::Object;
use crate::pca::PcaFrame;
use crate::view::{OrthoCamera, ViewImage};
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use tagrasp_render::{HeadlessRenderer, RenderError, SplatCamera, SplatCloud};

/// Margin factor of the framing: half extent = 1.05 x the object's larger in-plane half extent.
pub const FRAME_MARGIN: f32 = 1.05;

/// Which side of the object a view looks from; see the module docs for the axes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ViewKind {
    /// The paper's view: along -z_pca (least variance), image x = x_pca, image y = y_pca.
    Front,
    /// Along +z_pca, the opposite of [`ViewKind::Front`].
    Back,
    /// Along -y_pca (the middle axis).
    Top,
    /// Along +y_pca.
    Bottom,
    /// Along -x_pca (the long axis: the object seen end on).
    Right,
    /// Along +x_pca.
    Left,
}

impl ViewKind {
    /// Every view, in the order of the module table.
    pub const ALL: [ViewKind; 6] = [
        ViewKind::Front,
        ViewKind::Back,
        ViewKind::Top,
        ViewKind::Bottom,
        ViewKind::Right,
        ViewKind::Left,
    ];

    /// The default views: the paper's, its opposite, and one along each of the other two axes.
    pub const DEFAULT: [ViewKind; 4] = [
        ViewKind::Front,
        ViewKind::Back,
        ViewKind::Top,
        ViewKind::Right,
    ];

    /// The view's name, used in file names (`views/front.png`).
    pub fn name(self) -> &'static str {
        match self {
            ViewKind::Front => "front",
            ViewKind::Back => "back",
            ViewKind::Top => "top",
            ViewKind::Bottom => "bottom",
            ViewKind::Right => "right",
            ViewKind::Left => "left",
        }
    }

    /// The view of a name (as [`ViewKind::name`] writes it, case-insensitive).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL
            .into_iter()
            .find(|k| k.name().eq_ignore_ascii_case(name.trim()))
    }

    /// The camera's axes in the PCA frame: image right, image up, and the camera's +z (pointing
    /// from the object towards the camera; the camera looks along its negative).
    pub fn camera_axes_in_pca(self) -> [Vector3<f32>; 3] {
        let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
        match self {
            ViewKind::Front => [x, y, z],
            ViewKind::Back => [-x, y, -z],
            ViewKind::Top => [x, -z, y],
            ViewKind::Bottom => [x, z, -y],
            ViewKind::Right => [-z, y, x],
            ViewKind::Left => [z, y, -x],
        }
    }
}

impl std::fmt::Display for ViewKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ViewKind {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::from_name(s).ok_or_else(|| {
            let names: Vec<&str> = Self::ALL.iter().map(|k| k.name()).collect();
            format!("unknown view {s:?} (expected one of {})", names.join(", "))
        })
    }
}

/// What to render.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ViewOptions {
    /// Side of the square images in pixels.
    pub size: u32,
    /// The views, in the order they are returned.
    pub views: Vec<ViewKind>,
}

impl ViewOptions {
    /// The default views at `size` x `size` pixels.
    pub fn with_size(size: u32) -> Self {
        Self {
            size,
            ..Self::default()
        }
    }
}

impl Default for ViewOptions {
    fn default() -> Self {
        Self {
            size: 1024,
            views: ViewKind::DEFAULT.to_vec(),
        }
    }
}

/// Errors of the render stage.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The object cannot be framed (too few points, non-finite values, all points in one spot).
    #[error("cannot render the views of {object:?}: {reason}")]
    BadObject {
        /// The object's name.
        object: String,
        /// What is wrong.
        reason: String,
    },
    /// The options ask for nothing or for an impossible size.
    #[error("invalid view options: {0}")]
    BadOptions(String),
    /// The renderer failed.
    #[error("rendering the views failed: {0}")]
    Render(#[from] RenderError),
}

/// The splat radius (metres) that closes the surface of a sampled point cloud: 3 x the mean
/// nearest-neighbour spacing (see [`tagrasp_render::splat_radius_for`]).
pub fn splat_radius_for(points: &[Point3<f32>]) -> f32 {
    let positions: Vec<[f32; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
    tagrasp_render::splat_radius_for(&positions)
}

/// The cameras of the requested views of `points` in `frame`, framed as the module docs say.
/// `pad_m` is added around the object in depth (use at least the splat radius).
pub fn view_cameras(
    points: &[Point3<f32>],
    frame: &PcaFrame,
    views: &[ViewKind],
    size: u32,
    pad_m: f32,
) -> Vec<(ViewKind, OrthoCamera)> {
    let pca_from_object = frame.object_from_pca.inverse();
    let in_pca: Vec<Point3<f32>> = points.iter().map(|p| pca_from_object * p).collect();
    views
        .iter()
        .map(|&kind| {
            let [right, up, back] = kind.camera_axes_in_pca();
            let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_rows(&[
                right.transpose(),
                up.transpose(),
                back.transpose(),
            ]));
            let mut lo = Vector3::repeat(f32::INFINITY);
            let mut hi = Vector3::repeat(f32::NEG_INFINITY);
            for p in &in_pca {
                let c = rotation * p.coords;
                lo = lo.inf(&c);
                hi = hi.sup(&c);
            }
            let centre = (lo + hi) * 0.5;
            let half = ((hi.x - lo.x).max(hi.y - lo.y) * 0.5 * FRAME_MARGIN).max(f32::MIN_POSITIVE);
            let depth_extent = hi.z - lo.z;
            let pad = pad_m.max(0.0) + 0.02 * depth_extent + 1e-4;
            // Camera origin in front of the nearest point by `2 pad`, centred on the extent.
            let eye_z = hi.z + 2.0 * pad;
            let camera_from_pca = Isometry3::from_parts(
                Translation3::new(-centre.x, -centre.y, -eye_z),
                UnitQuaternion::from_rotation_matrix(&rotation),
            );
            let camera = OrthoCamera {
                camera_from_object: camera_from_pca * pca_from_object,
                half_extent_m: [half, half],
                near_m: pad,
                far_m: 3.0 * pad + depth_extent,
                width: size,
                height: size,
            };
            (kind, camera)
        })
        .collect()
}

/// The renderer's plain-data camera of an [`OrthoCamera`].
pub fn splat_camera(camera: &OrthoCamera) -> SplatCamera {
    SplatCamera {
        clip_from_object: camera.clip_from_object().into(),
        camera_from_object: camera.camera_from_object.to_homogeneous().into(),
        metres_per_pixel: camera.metres_per_pixel(),
        near_m: camera.near_m,
        far_m: camera.far_m,
    }
}

/// Renders the requested views of `object` (its PCA frame, then one [`ViewImage`] per view, in the
/// order of `opts.views`), all in one submission to the GPU.
pub fn render_views(
    object: &Object,
    opts: &ViewOptions,
    renderer: &HeadlessRenderer,
) -> Result<(PcaFrame, Vec<ViewImage>), ViewError> {
    if opts.views.is_empty() {
        return Err(ViewError::BadOptions("no views requested".to_owned()));
    }
    if opts.size == 0 || opts.size > renderer.max_size() {
        return Err(ViewError::BadOptions(format!(
            "image size {} is outside 1..={} on this GPU",
            opts.size,
            renderer.max_size()
        )));
    }
    let bad = |reason: String| ViewError::BadObject {
        object: object.name.clone(),
        reason,
    };
    if object.normals.len() != object.points.len() {
        return Err(bad(format!(
            "{} points but {} normals",
            object.points.len(),
            object.normals.len()
        )));
    }
    if let Some(i) = object
        .points
        .iter()
        .zip(&object.normals)
        .position(|(p, n)| {
            !(p.coords.iter().all(|c| c.is_finite()) && n.iter().all(|c| c.is_finite()))
        })
    {
        return Err(bad(format!("point {i} or its normal is not finite")));
    }
    let frame = PcaFrame::from_points(&object.points).ok_or_else(|| {
        bad(format!(
            "{} points are too few for a principal-axis frame (need 3)",
            object.points.len()
        ))
    })?;
    if object.diagonal() <= 0.0 {
        return Err(bad("all points are at the same position".to_owned()));
    }
    let positions: Vec<[f32; 3]> = object.points.iter().map(|p| [p.x, p.y, p.z]).collect();
    let normals: Vec<[f32; 3]> = object.normals.iter().map(|n| [n.x, n.y, n.z]).collect();
    let splat_radius_m = tagrasp_render::splat_radius_for(&positions);
    let cameras = view_cameras(
        &object.points,
        &frame,
        &opts.views,
        opts.size,
        splat_radius_m,
    );
    let splat_cameras: Vec<SplatCamera> = cameras.iter().map(|(_, c)| splat_camera(c)).collect();
    let cloud = SplatCloud {
        positions: &positions,
        normals: &normals,
        colors: None,
        splat_radius_m,
    };
    let images = renderer.render_many(&cloud, &splat_cameras, opts.size, opts.size)?;
    tracing::debug!(
        object = %object.name,
        points = positions.len(),
        splat_radius_m,
        views = images.len(),
        size = opts.size,
        "rendered views"
    );
    let views = cameras
        .into_iter()
        .zip(images)
        .map(|((kind, camera), image)| ViewImage {
            name: kind.name().to_owned(),
            camera,
            rgba: image.rgba,
            depth: image.depth_m,
            point_id: image.point_id,
        })
        .collect();
    Ok((frame, views))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::view::NO_POINT;
    use rand::{Rng as _, SeedableRng as _};
    use std::sync::OnceLock;
    use tagrasp_render::{AdapterPreference, GpuContext, create_headless_context};

    fn renderer() -> &'static HeadlessRenderer {
        static R: OnceLock<(GpuContext, HeadlessRenderer)> = OnceLock::new();
        &R.get_or_init(|| {
            let context = create_headless_context(AdapterPreference::Cpu).expect("an adapter");
            let renderer = HeadlessRenderer::new(&context).expect("renderer");
            (context, renderer)
        })
        .1
    }

    /// A bundled YCB mesh sampled area-weighted into `n` points with face normals (test helper:
    /// the pipeline's own reader and sampler live in `input` and `sampling`).
    fn ycb_object(file: &str, n: usize, seed: u64) -> Object {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../assets/ycb")
            .join(file);
        let mut f = std::fs::File::open(&path).expect("bundled mesh");
        let mesh = stl_io::read_stl(&mut f).expect("valid STL");
        let v = |i: usize| Point3::from(Vector3::from(mesh.vertices[i].0));
        let tris: Vec<[Point3<f32>; 3]> = mesh.faces.iter().map(|t| t.vertices.map(v)).collect();
        let areas: Vec<f64> = tris
            .iter()
            .map(|[a, b, c]| f64::from((b - a).cross(&(c - a)).norm() * 0.5))
            .collect();
        let total: f64 = areas.iter().sum();
        let mut cumulative = Vec::with_capacity(areas.len());
        let mut acc = 0.0;
        for a in &areas {
            acc += a / total;
            cumulative.push(acc);
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (mut points, mut normals) = (Vec::new(), Vec::new());
        while points.len() < n {
            let r: f64 = rng.random();
            let t = cumulative.partition_point(|&c| c < r).min(tris.len() - 1);
            let [a, b, c] = tris[t];
            let normal = (b - a).cross(&(c - a));
            if normal.norm() <= 0.0 {
                continue;
            }
            let (mut s, mut u): (f32, f32) = (rng.random(), rng.random());
            if s + u > 1.0 {
                (s, u) = (1.0 - s, 1.0 - u);
            }
            points.push(a + (b - a) * s + (c - a) * u);
            normals.push(normal.normalize());
        }
        Object {
            name: file.to_owned(),
            points,
            normals,
            ..Default::default()
        }
    }

    fn knife() -> &'static Object {
        static K: OnceLock<Object> = OnceLock::new();
        K.get_or_init(|| ycb_object("032_knife.stl", 20_000, 7))
    }

    fn mug() -> &'static Object {
        static M: OnceLock<Object> = OnceLock::new();
        M.get_or_init(|| ycb_object("025_mug.stl", 20_000, 7))
    }

    fn all_views(size: u32) -> ViewOptions {
        ViewOptions {
            size,
            views: ViewKind::ALL.to_vec(),
        }
    }

    #[test]
    fn camera_axes_are_right_handed_and_distinct() {
        let mut looks: Vec<[i32; 3]> = Vec::new();
        for kind in ViewKind::ALL {
            let [r, u, b] = kind.camera_axes_in_pca();
            assert!((r.cross(&u) - b).norm() < 1e-6, "{kind}: right x up = back");
            looks.push((-b).map(|c| c.round() as i32).into());
            assert_eq!(ViewKind::from_name(kind.name()), Some(kind));
        }
        looks.sort();
        looks.dedup();
        assert_eq!(looks.len(), 6, "six different directions");
        assert_eq!("FRONT".parse::<ViewKind>(), Ok(ViewKind::Front));
        assert!(
            "sideways"
                .parse::<ViewKind>()
                .unwrap_err()
                .contains("front, back")
        );
    }

    #[test]
    fn front_view_looks_along_the_least_variance_axis() {
        let object = knife();
        let (frame, views) = render_views(object, &all_views(64), renderer()).expect("views");
        let names: Vec<&str> = views.iter().map(|v| v.name.as_str()).collect();
        assert_eq!(names, ["front", "back", "top", "bottom", "right", "left"]);
        let look = |v: &ViewImage| v.camera.camera_from_object.inverse() * -Vector3::z();
        let right = |v: &ViewImage| v.camera.camera_from_object.inverse() * Vector3::x();
        assert!(
            (look(&views[0]) + frame.axis(2)).norm() < 1e-5,
            "front looks along -z_pca"
        );
        assert!(
            (right(&views[0]) - frame.axis(0)).norm() < 1e-5,
            "front: image x = x_pca"
        );
        assert!(
            (look(&views[1]) - frame.axis(2)).norm() < 1e-5,
            "back looks along +z_pca"
        );
        assert!(
            (look(&views[2]) + frame.axis(1)).norm() < 1e-5,
            "top looks along -y_pca"
        );
        assert!(
            (look(&views[4]) + frame.axis(0)).norm() < 1e-5,
            "right looks along -x_pca"
        );
        // Every point is in front of the camera, between near and far, and inside the image.
        for v in &views {
            for p in &object.points {
                let (u, w, d) = v.camera.project(p);
                assert!(
                    d > v.camera.near_m && d < v.camera.far_m,
                    "{}: depth {d}",
                    v.name
                );
                assert!(
                    u > 0.0 && w > 0.0 && u < 64.0 && w < 64.0,
                    "{}: ({u}, {w})",
                    v.name
                );
            }
        }
    }

    #[test]
    fn the_knife_fills_the_frame_along_its_long_axis() {
        let (_, views) =
            render_views(knife(), &ViewOptions::with_size(256), renderer()).expect("views");
        let front = &views[0];
        let (w, h) = (front.width(), front.height());
        let occupied_columns: Vec<u32> = (0..w)
            .filter(|&x| (0..h).any(|y| front.point_at(x, y).is_some()))
            .collect();
        let span = occupied_columns.last().unwrap() - occupied_columns.first().unwrap() + 1;
        assert!(
            span as f32 > 0.9 * w as f32,
            "silhouette spans {span} of {w} columns"
        );
        let occupied_rows = (0..h)
            .filter(|&y| (0..w).any(|x| front.point_at(x, y).is_some()))
            .count();
        assert!(
            occupied_rows < h as usize / 3,
            "a knife is thin: {occupied_rows} rows"
        );
    }

    /// Background pixels in small enclosed pockets (pinholes between splats), per object pixel.
    fn pinhole_share(view: &ViewImage) -> f64 {
        let (w, h) = (view.width() as usize, view.height() as usize);
        let empty = |i: usize| view.point_id[i] == NO_POINT;
        let mut seen = vec![false; w * h];
        let mut pinholes = 0usize;
        for start in 0..w * h {
            if seen[start] || !empty(start) {
                continue;
            }
            let mut stack = vec![start];
            seen[start] = true;
            let (mut size, mut touches_border) = (0usize, false);
            while let Some(i) = stack.pop() {
                size += 1;
                let (x, y) = (i % w, i / w);
                touches_border |= x == 0 || y == 0 || x == w - 1 || y == h - 1;
                let mut push = |j: usize| {
                    if !seen[j] && empty(j) {
                        seen[j] = true;
                        stack.push(j);
                    }
                };
                if x > 0 {
                    push(i - 1);
                }
                if x + 1 < w {
                    push(i + 1);
                }
                if y > 0 {
                    push(i - w);
                }
                if y + 1 < h {
                    push(i + w);
                }
            }
            if !touches_border && size < 16 {
                pinholes += size;
            }
        }
        let object_pixels = (0..w * h).filter(|&i| !empty(i)).count();
        pinholes as f64 / object_pixels.max(1) as f64
    }

    #[test]
    fn the_surface_is_closed() {
        for object in [knife(), mug()] {
            let (_, views) = render_views(object, &all_views(512), renderer()).expect("views");
            for v in &views {
                let share = pinhole_share(v);
                assert!(
                    share < 0.002,
                    "{} {}: {:.4} % pinholes",
                    object.name,
                    v.name,
                    share * 100.0
                );
            }
        }
    }

    #[test]
    fn point_ids_are_exact() {
        let object = mug();
        let size = 200;
        let (_, views) = render_views(object, &all_views(size), renderer()).expect("views");
        let radius_m = splat_radius_for(&object.points);
        let n = size as usize;
        for v in &views {
            let r_px =
                radius_m.max(0.75 * v.camera.metres_per_pixel()) / v.camera.metres_per_pixel();
            let tol = 0.02;
            // CPU reference: nearest depth among splats that surely / possibly cover each pixel.
            let mut min_definite = vec![f32::INFINITY; n * n];
            let mut min_any = vec![f32::INFINITY; n * n];
            let projected: Vec<(f32, f32, f32)> =
                object.points.iter().map(|p| v.camera.project(p)).collect();
            for &(u, w, d) in &projected {
                let xs =
                    ((u - r_px - 1.0).max(0.0) as usize)..=((u + r_px + 1.0) as usize).min(n - 1);
                for y in
                    ((w - r_px - 1.0).max(0.0) as usize)..=((w + r_px + 1.0) as usize).min(n - 1)
                {
                    for x in xs.clone() {
                        let dist =
                            ((x as f32 + 0.5 - u).powi(2) + (y as f32 + 0.5 - w).powi(2)).sqrt();
                        let i = y * n + x;
                        if dist < r_px - tol {
                            min_definite[i] = min_definite[i].min(d);
                        }
                        if dist <= r_px + tol {
                            min_any[i] = min_any[i].min(d);
                        }
                    }
                }
            }
            for y in 0..n {
                for x in 0..n {
                    let i = y * n + x;
                    let Some(id) = v.point_at(x as u32, y as u32) else {
                        assert!(min_definite[i].is_infinite(), "{} ({x}, {y}) empty", v.name);
                        continue;
                    };
                    let (u, w, d) = projected[id as usize];
                    let dist = ((x as f32 + 0.5 - u).powi(2) + (y as f32 + 0.5 - w).powi(2)).sqrt();
                    assert!(
                        dist <= r_px + tol,
                        "{} ({x}, {y}): point {id} {dist} px away",
                        v.name
                    );
                    assert!(
                        d <= min_definite[i] + 1e-5 && d >= min_any[i] - 1e-5,
                        "{} ({x}, {y}): point {id} at {d}, nearest {}",
                        v.name,
                        min_definite[i]
                    );
                    assert!((v.depth[i] - d).abs() < 1e-4);
                    // Back-projection: the pixel centre at the stored depth is within the splat
                    // radius of the point.
                    let back = v
                        .camera
                        .unproject(x as f32 + 0.5, y as f32 + 0.5, v.depth[i]);
                    assert!(
                        (back - object.points[id as usize]).norm()
                            <= radius_m.max(0.75 * v.camera.metres_per_pixel()) * 1.01 + 1e-5
                    );
                }
            }
        }
    }

    #[test]
    fn bad_objects_and_options_are_errors() {
        let r = renderer();
        let few = Object {
            name: "dot".to_owned(),
            points: vec![Point3::origin(); 2],
            normals: vec![Vector3::z(); 2],
            ..Default::default()
        };
        let err = render_views(&few, &ViewOptions::default(), r).unwrap_err();
        assert!(
            err.to_string().contains("\"dot\"") && err.to_string().contains("too few"),
            "{err}"
        );
        let same = Object {
            points: vec![Point3::new(1.0, 2.0, 3.0); 10],
            normals: vec![Vector3::z(); 10],
            ..few.clone()
        };
        assert!(render_views(&same, &ViewOptions::default(), r).is_err());
        let mut nan = knife().clone();
        nan.points[5].x = f32::NAN;
        let err = render_views(&nan, &ViewOptions::default(), r).unwrap_err();
        assert!(err.to_string().contains("point 5"), "{err}");
        let mut short = knife().clone();
        short.normals.pop();
        assert!(render_views(&short, &ViewOptions::default(), r).is_err());
        let none = ViewOptions {
            size: 64,
            views: Vec::new(),
        };
        assert!(matches!(
            render_views(knife(), &none, r),
            Err(ViewError::BadOptions(_))
        ));
        let huge = ViewOptions::with_size(r.max_size() + 1);
        assert!(matches!(
            render_views(knife(), &huge, r),
            Err(ViewError::BadOptions(_))
        ));
    }
}
