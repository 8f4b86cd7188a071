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
//!
//! Files ([`write_views_dir`], [`read_views_dir`]): `views/<view>.png` (colour),
//! `views/<view>_ids.png` (point ids, [`ID_PNG_ENCODING`]) and `views.json` ([`ViewsFile`],
//! format [`VIEWS_FORMAT`]: image size, the PCA frame, per view its camera, and the adapter).

use crate::object::Object;
use crate::pca::PcaFrame;
use crate::pose::Pose;
use crate::view::{NO_POINT, OrthoCamera, ViewImage};
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use tagrasp_render::{AdapterSummary, HeadlessRenderer, RenderError, SplatCamera, SplatCloud};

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
        // Normals sampled from a mesh are its (outward) face normals; a cloud's may have any sign.
        cull_back_facing: object.mesh.is_some(),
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

/// `format` key of `views.json`.
pub const VIEWS_FORMAT: &str = "tagrasp-views/1";

/// How `<view>_ids.png` stores the point ids (also written into `views.json`).
pub const ID_PNG_ENCODING: &str = "RGBA8 PNG; value = point id + 1 as a 24-bit little-endian \
     integer in R (low byte), G, B; A = 255; value 0 = no point at that pixel";

/// Largest point count the id PNG can hold (ids 0 ..= 2^24 - 2).
pub const MAX_ID_PNG_POINTS: usize = (1 << 24) - 1;

/// The adapter that rendered the views, as recorded in `views.json`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct AdapterRecord {
    /// Adapter name.
    pub name: String,
    /// Backend (`vulkan`, `gl`, ...).
    pub backend: String,
    /// Device type (`cpu`, `discrete_gpu`, ...).
    pub device_type: String,
    /// Driver and version.
    pub driver: String,
}

impl From<&AdapterSummary> for AdapterRecord {
    fn from(a: &AdapterSummary) -> Self {
        Self {
            name: a.name.clone(),
            backend: a.backend.clone(),
            device_type: a.device_type.clone(),
            driver: a.driver.clone(),
        }
    }
}

/// An [`OrthoCamera`] as recorded in `views.json`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraRecord {
    /// Pose of the object frame in the camera frame (camera x right, y up, looking along -z).
    pub camera_from_object: Pose,
    /// Half of the visible width and height (metres).
    pub half_extent_m: [f32; 2],
    /// Near clip distance (metres).
    pub near_m: f32,
    /// Far clip distance (metres).
    pub far_m: f32,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl From<&OrthoCamera> for CameraRecord {
    fn from(c: &OrthoCamera) -> Self {
        Self {
            camera_from_object: Pose::from(&c.camera_from_object),
            half_extent_m: c.half_extent_m,
            near_m: c.near_m,
            far_m: c.far_m,
            width: c.width,
            height: c.height,
        }
    }
}

impl CameraRecord {
    /// The camera; `None` if the pose or extents are not valid.
    pub fn to_camera(&self) -> Option<OrthoCamera> {
        let valid = self.half_extent_m.iter().all(|h| h.is_finite() && *h > 0.0)
            && self.near_m.is_finite()
            && self.far_m.is_finite()
            && self.far_m > self.near_m
            && self.width > 0
            && self.height > 0;
        valid.then_some(())?;
        Some(OrthoCamera {
            camera_from_object: self.camera_from_object.to_isometry()?,
            half_extent_m: self.half_extent_m,
            near_m: self.near_m,
            far_m: self.far_m,
            width: self.width,
            height: self.height,
        })
    }
}

/// One view in `views.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewRecord {
    /// View name ([`ViewKind::name`]).
    pub name: String,
    /// Colour image, relative to the folder of `views.json`.
    pub image: String,
    /// Point-id image ([`ID_PNG_ENCODING`]), relative to the folder of `views.json`.
    pub ids: String,
    /// The camera.
    pub camera: CameraRecord,
}

/// `views.json`: what `tagrasp render` writes beside `views/`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewsFile {
    /// [`VIEWS_FORMAT`].
    pub format: String,
    /// Object name.
    pub object: String,
    /// The file the object came from, if any.
    pub source: Option<String>,
    /// Number of points rendered (point ids index them).
    pub points: usize,
    /// Image width and height in pixels.
    pub image_size: [u32; 2],
    /// Splat radius used (metres).
    pub splat_radius_m: f32,
    /// The PCA frame: pose of the PCA frame in the object frame.
    pub object_from_pca: Pose,
    /// Variances along the PCA axes, largest first (m²).
    pub pca_variances: [f32; 3],
    /// How the id images store point ids ([`ID_PNG_ENCODING`]).
    pub id_encoding: String,
    /// The adapter that rendered the views.
    pub adapter: AdapterRecord,
    /// The views, in render order.
    pub views: Vec<ViewRecord>,
}

/// Errors writing or reading the views folder.
#[derive(Debug, thiserror::Error)]
pub enum ViewsFileError {
    /// File system error on a path.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A file's content is wrong.
    #[error("{path}: {reason}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

/// Packs point ids into RGBA8 ([`ID_PNG_ENCODING`]); `None` if an id is over the 24-bit range.
pub fn encode_ids_rgba(point_id: &[u32]) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(point_id.len() * 4);
    for &id in point_id {
        let value = if id == NO_POINT {
            0
        } else {
            id.checked_add(1)?
        };
        if value >= 1 << 24 {
            return None;
        }
        let [r, g, b, _] = value.to_le_bytes();
        out.extend_from_slice(&[r, g, b, 255]);
    }
    Some(out)
}

/// Unpacks point ids from RGBA8 ([`ID_PNG_ENCODING`]); [`NO_POINT`] where the value is 0.
pub fn decode_ids_rgba(rgba: &[u8]) -> Vec<u32> {
    rgba.chunks_exact(4)
        .map(|p| {
            let value = u32::from_le_bytes([p[0], p[1], p[2], 0]);
            if value == 0 { NO_POINT } else { value - 1 }
        })
        .collect()
}

fn encode_png(rgba: &[u8], width: u32, height: u32) -> Result<Vec<u8>, image::ImageError> {
    use image::ImageEncoder as _;
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new_with_quality(
        &mut bytes,
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::Adaptive,
    )
    .write_image(rgba, width, height, image::ExtendedColorType::Rgba8)?;
    Ok(bytes)
}

/// Writes `dir/views/<view>.png`, `dir/views/<view>_ids.png` and then `dir/views.json`, each
/// atomically (`views.json` last, so a reader that finds it finds complete images). Returns the
/// record written.
pub fn write_views_dir(
    dir: &Path,
    object: &Object,
    frame: &PcaFrame,
    views: &[ViewImage],
    adapter: &AdapterSummary,
) -> Result<ViewsFile, ViewsFileError> {
    let invalid = |path: &Path, reason: String| ViewsFileError::Invalid {
        path: path.to_path_buf(),
        reason,
    };
    if object.points.len() > MAX_ID_PNG_POINTS {
        return Err(invalid(
            &dir.join("views"),
            format!(
                "{} points do not fit the 24-bit id images (at most {MAX_ID_PNG_POINTS})",
                object.points.len()
            ),
        ));
    }
    let mut records = Vec::with_capacity(views.len());
    for view in views {
        let (w, h) = (view.width(), view.height());
        let image = format!("views/{}.png", view.name);
        let ids = format!("views/{}_ids.png", view.name);
        let ids_rgba = encode_ids_rgba(&view.point_id)
            .ok_or_else(|| invalid(&dir.join(&ids), "a point id is over 2^24 - 2".to_owned()))?;
        for (rel, rgba) in [(&image, &view.rgba), (&ids, &ids_rgba)] {
            let path = dir.join(rel);
            let png = encode_png(rgba, w, h).map_err(|e| invalid(&path, e.to_string()))?;
            crate::write_atomic(&path, &png).map_err(|source| ViewsFileError::Io {
                path: path.clone(),
                source,
            })?;
        }
        records.push(ViewRecord {
            name: view.name.clone(),
            image,
            ids,
            camera: CameraRecord::from(&view.camera),
        });
    }
    let first = views
        .first()
        .map(|v| [v.width(), v.height()])
        .unwrap_or([0, 0]);
    let file = ViewsFile {
        format: VIEWS_FORMAT.to_owned(),
        object: object.name.clone(),
        source: object.source.as_ref().map(|p| p.display().to_string()),
        points: object.points.len(),
        image_size: first,
        splat_radius_m: splat_radius_for(&object.points),
        object_from_pca: Pose::from(&frame.object_from_pca),
        pca_variances: frame.variances,
        id_encoding: ID_PNG_ENCODING.to_owned(),
        adapter: AdapterRecord::from(adapter),
        views: records,
    };
    let path = dir.join("views.json");
    let json = serde_json::to_vec_pretty(&file).map_err(|e| invalid(&path, e.to_string()))?;
    crate::write_atomic(&path, &json).map_err(|source| ViewsFileError::Io {
        path: path.clone(),
        source,
    })?;
    Ok(file)
}

/// Reads `dir/views.json` and the images it names back into [`ViewImage`]s (colour and point ids;
/// depth is not stored, so it is `f32::INFINITY` where empty and, where a point is visible, that
/// point's depth when `points` are given, else NaN).
pub fn read_views_dir(
    dir: &Path,
    points: Option<&[Point3<f32>]>,
) -> Result<(ViewsFile, Vec<ViewImage>), ViewsFileError> {
    let path = dir.join("views.json");
    let bytes = std::fs::read(&path).map_err(|source| ViewsFileError::Io {
        path: path.clone(),
        source,
    })?;
    let invalid = |path: &Path, reason: String| ViewsFileError::Invalid {
        path: path.to_path_buf(),
        reason,
    };
    let file: ViewsFile =
        serde_json::from_slice(&bytes).map_err(|e| invalid(&path, e.to_string()))?;
    if file.format != VIEWS_FORMAT {
        return Err(invalid(
            &path,
            format!("format is {:?}, expected {VIEWS_FORMAT:?}", file.format),
        ));
    }
    let mut views = Vec::with_capacity(file.views.len());
    for record in &file.views {
        let camera = record.camera.to_camera().ok_or_else(|| {
            invalid(
                &path,
                format!("view {:?} has an invalid camera", record.name),
            )
        })?;
        let read = |rel: &str| -> Result<Vec<u8>, ViewsFileError> {
            let p = dir.join(rel);
            let img = image::open(&p)
                .map_err(|e| invalid(&p, e.to_string()))?
                .into_rgba8();
            if img.dimensions() != (camera.width, camera.height) {
                return Err(invalid(
                    &p,
                    format!(
                        "image is {}x{}, the camera says {}x{}",
                        img.width(),
                        img.height(),
                        camera.width,
                        camera.height
                    ),
                ));
            }
            Ok(img.into_raw())
        };
        let rgba = read(&record.image)?;
        let point_id = decode_ids_rgba(&read(&record.ids)?);
        if let Some(bad) = point_id
            .iter()
            .find(|&&id| id != NO_POINT && id as usize >= file.points)
        {
            return Err(invalid(
                &dir.join(&record.ids),
                format!(
                    "point id {bad} is out of range (the file has {} points)",
                    file.points
                ),
            ));
        }
        let depth = point_id
            .iter()
            .map(|&id| match (id, points) {
                (NO_POINT, _) => f32::INFINITY,
                (id, Some(pts)) => pts
                    .get(id as usize)
                    .map(|p| camera.project(p).depth_m)
                    .unwrap_or(f32::NAN),
                (_, None) => f32::NAN,
            })
            .collect();
        views.push(ViewImage {
            name: record.name.clone(),
            camera,
            rgba,
            depth,
            point_id,
        });
    }
    Ok((file, views))
}

#[cfg(test)]
mod tests {
    use super::*;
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

    /// The round splats (`SplatMethod::RoundSplats`), whose disc contract `point_ids_are_exact`
    /// checks through this module's cameras (the default method's square splats are checked
    /// against their own reference in `render/tests/headless.rs`).
    fn round_renderer() -> &'static HeadlessRenderer {
        static R: OnceLock<(GpuContext, HeadlessRenderer)> = OnceLock::new();
        &R.get_or_init(|| {
            let context = create_headless_context(AdapterPreference::Cpu).expect("an adapter");
            let renderer =
                HeadlessRenderer::with_method(&context, tagrasp_render::SplatMethod::RoundSplats)
                    .expect("renderer");
            (context, renderer)
        })
        .1
    }

    /// A bundled object as the pipeline loads it (its mesh sampled into `n` points).
    fn bundled(name: &str, n: usize, seed: u64) -> Object {
        let opts = crate::input::LoadOptions {
            num_points: n,
            seed,
            ..Default::default()
        };
        crate::catalogue::resolve_object(name, None, &opts).expect("bundled object")
    }

    fn knife() -> &'static Object {
        static K: OnceLock<Object> = OnceLock::new();
        K.get_or_init(|| bundled("knife", 20_000, 7))
    }

    fn mug() -> &'static Object {
        static M: OnceLock<Object> = OnceLock::new();
        M.get_or_init(|| bundled("mug", 20_000, 7))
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
                let q = v.camera.project(p);
                let (u, w, d) = (q.x_px, q.y_px, q.depth_m);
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
        let (_, views) = render_views(object, &all_views(size), round_renderer()).expect("views");
        let radius_m = splat_radius_for(&object.points);
        let n = size as usize;
        for v in &views {
            let r_px =
                radius_m.max(0.75 * v.camera.metres_per_pixel()) / v.camera.metres_per_pixel();
            let tol = 0.02;
            // CPU reference: nearest depth among splats that surely / possibly cover each pixel.
            let mut min_definite = vec![f32::INFINITY; n * n];
            let mut min_any = vec![f32::INFINITY; n * n];
            let projected: Vec<(f32, f32, f32)> = object
                .points
                .iter()
                .map(|p| v.camera.project(p))
                .map(|q| (q.x_px, q.y_px, q.depth_m))
                .collect();
            // Culling (objects from meshes): splats facing away by a cosine below -0.25 are not
            // drawn; within 1e-3 of the threshold either is allowed.
            let facing: Vec<f32> = object
                .normals
                .iter()
                .map(|nrm| (v.camera.camera_from_object.rotation * nrm).z)
                .collect();
            let culls = object.mesh.is_some();
            for (k, &(u, w, d)) in projected.iter().enumerate() {
                let (sure, maybe) = if culls {
                    (facing[k] >= -0.249, facing[k] >= -0.251)
                } else {
                    (true, true)
                };
                if !maybe {
                    continue;
                }
                let xs =
                    ((u - r_px - 1.0).max(0.0) as usize)..=((u + r_px + 1.0) as usize).min(n - 1);
                for y in
                    ((w - r_px - 1.0).max(0.0) as usize)..=((w + r_px + 1.0) as usize).min(n - 1)
                {
                    for x in xs.clone() {
                        let dist =
                            ((x as f32 + 0.5 - u).powi(2) + (y as f32 + 0.5 - w).powi(2)).sqrt();
                        let i = y * n + x;
                        if sure && dist < r_px - tol {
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

    #[test]
    fn id_encoding_round_trips() {
        let ids = vec![NO_POINT, 0, 1, 255, 256, 65_535, 65_536, (1 << 24) - 2];
        let rgba = encode_ids_rgba(&ids).expect("in range");
        assert_eq!(&rgba[..8], &[0, 0, 0, 255, 1, 0, 0, 255]);
        assert_eq!(&rgba[12..16], &[0, 1, 0, 255], "255 + 1 = 0x100");
        assert_eq!(decode_ids_rgba(&rgba), ids);
        assert!(encode_ids_rgba(&[(1 << 24) - 1]).is_none());
    }

    #[test]
    fn views_folder_round_trips() {
        let object = knife();
        let (frame, views) =
            render_views(object, &ViewOptions::with_size(48), renderer()).expect("views");
        let dir = tempfile::tempdir().expect("temp dir");
        let adapter = AdapterSummary {
            name: "test adapter".to_owned(),
            backend: "vulkan".to_owned(),
            device_type: "cpu".to_owned(),
            driver: "x 1.0".to_owned(),
        };
        let written = write_views_dir(dir.path(), object, &frame, &views, &adapter).expect("write");
        assert!(dir.path().join("views/front.png").is_file());
        assert!(dir.path().join("views/right_ids.png").is_file());
        let json: serde_json::Value = serde_json::from_slice(
            &std::fs::read(dir.path().join("views.json")).expect("views.json"),
        )
        .expect("json");
        assert_eq!(json["format"], VIEWS_FORMAT);
        assert_eq!(json["adapter"]["backend"], "vulkan");
        assert_eq!(
            json["views"][0]["camera"]["camera_from_object"]["orientation"]
                .as_array()
                .map(Vec::len),
            Some(4)
        );
        let (read, back) = read_views_dir(dir.path(), Some(&object.points)).expect("read");
        assert_eq!(read, written);
        assert_eq!(back.len(), views.len());
        for (a, b) in views.iter().zip(&back) {
            assert_eq!(a.name, b.name);
            assert_eq!(a.rgba, b.rgba);
            assert_eq!(a.point_id, b.point_id);
            let pose_error = (a.camera.camera_from_object.inverse() * b.camera.camera_from_object)
                .to_homogeneous()
                - nalgebra::Matrix4::identity();
            assert!(pose_error.norm() < 1e-5);
            for (da, db) in a.depth.iter().zip(&b.depth) {
                assert!(da == db || (da - db).abs() < 1e-5, "{da} vs {db}");
            }
        }
        // Bad files: another format, an id past the point count, a missing image.
        let mut other = written.clone();
        other.format = "something/2".to_owned();
        std::fs::write(
            dir.path().join("views.json"),
            serde_json::to_vec(&other).unwrap(),
        )
        .unwrap();
        let err = read_views_dir(dir.path(), None).unwrap_err().to_string();
        assert!(
            err.contains("views.json") && err.contains("something/2"),
            "{err}"
        );
        let mut fewer = written.clone();
        fewer.points = 3;
        std::fs::write(
            dir.path().join("views.json"),
            serde_json::to_vec(&fewer).unwrap(),
        )
        .unwrap();
        let err = read_views_dir(dir.path(), None).unwrap_err().to_string();
        assert!(
            err.contains("_ids.png") && err.contains("out of range"),
            "{err}"
        );
        std::fs::write(
            dir.path().join("views.json"),
            serde_json::to_vec(&written).unwrap(),
        )
        .unwrap();
        std::fs::remove_file(dir.path().join("views/top.png")).unwrap();
        let err = read_views_dir(dir.path(), None).unwrap_err().to_string();
        assert!(err.contains("top.png"), "{err}");
        let err = read_views_dir(&dir.path().join("nowhere"), None)
            .unwrap_err()
            .to_string();
        assert!(err.contains("views.json"), "{err}");
    }
}
