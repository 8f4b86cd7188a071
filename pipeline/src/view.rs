//! A rendered view of an object: colour, depth and which point won each pixel, plus its camera.

use nalgebra::{Isometry3, Matrix4, Point3};

/// Point id of a pixel that shows no point.
pub const NO_POINT: u32 = u32::MAX;

/// An orthographic camera looking at an object.
///
/// Camera frame: x to the right of the image, y up, the camera looks along -z (OpenGL style).
/// Pixel (0, 0) is the top-left corner; pixel centres are at half-integers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrthoCamera {
    /// Maps a point in the object's input frame to the camera frame.
    pub camera_from_object: Isometry3<f32>,
    /// Half of the visible width and height in metres.
    pub half_extent_m: [f32; 2],
    /// Near and far clip distances along the view direction (metres, positive).
    pub near_m: f32,
    /// Far clip distance (metres).
    pub far_m: f32,
    /// Image size in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

/// A point as a view sees it: continuous pixel coordinates (x right, y down, pixel centres at
/// half-integers) and the depth in front of the camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImagePoint {
    /// Column, in pixels from the image's left edge.
    pub x_px: f32,
    /// Row, in pixels from the image's top edge.
    pub y_px: f32,
    /// Distance in front of the camera (m).
    pub depth_m: f32,
}

impl OrthoCamera {
    /// Projects a point of the object frame into the image.
    pub fn project(&self, p_in_object: &Point3<f32>) -> ImagePoint {
        let p = self.camera_from_object * p_in_object;
        ImagePoint {
            x_px: (p.x / self.half_extent_m[0] * 0.5 + 0.5) * self.width as f32,
            y_px: (0.5 - p.y / self.half_extent_m[1] * 0.5) * self.height as f32,
            depth_m: -p.z,
        }
    }

    /// The pixel a point falls into, if inside the image.
    pub fn pixel_of(&self, p_in_object: &Point3<f32>) -> Option<(u32, u32)> {
        let ImagePoint {
            x_px: u, y_px: v, ..
        } = self.project(p_in_object);
        (u >= 0.0 && v >= 0.0 && u < self.width as f32 && v < self.height as f32)
            .then_some((u as u32, v as u32))
    }

    /// The object-frame point at pixel centre (`px`, `py`) and the given depth.
    pub fn unproject(&self, px: f32, py: f32, depth_m: f32) -> Point3<f32> {
        let x = ((px / self.width as f32) - 0.5) * 2.0 * self.half_extent_m[0];
        let y = (0.5 - (py / self.height as f32)) * 2.0 * self.half_extent_m[1];
        self.camera_from_object.inverse() * Point3::new(x, y, -depth_m)
    }

    /// Metres per pixel along x.
    pub fn metres_per_pixel(&self) -> f32 {
        2.0 * self.half_extent_m[0] / self.width as f32
    }

    /// The wgpu clip-space matrix (depth in [0, 1]) of this camera, `clip_from_object`.
    pub fn clip_from_object(&self) -> Matrix4<f32> {
        let [hw, hh] = self.half_extent_m;
        let (n, f) = (self.near_m, self.far_m);
        #[rustfmt::skip]
        let clip_from_camera = Matrix4::new(
            1.0 / hw, 0.0, 0.0, 0.0,
            0.0, 1.0 / hh, 0.0, 0.0,
            0.0, 0.0, -1.0 / (f - n), -n / (f - n),
            0.0, 0.0, 0.0, 1.0,
        );
        clip_from_camera * self.camera_from_object.to_homogeneous()
    }
}

/// One rendered view: RGBA8 colour, depth and point ids, row-major from the top-left pixel.
#[derive(Clone, Debug)]
pub struct ViewImage {
    /// Name of the view, e.g. `"front"` (the paper's view), used in file names.
    pub name: String,
    /// The camera that made it.
    pub camera: OrthoCamera,
    /// RGBA8, `width * height * 4` bytes.
    pub rgba: Vec<u8>,
    /// Depth in metres in front of the camera; `f32::INFINITY` where no point is visible.
    pub depth: Vec<f32>,
    /// Index into `Object::points` of the point visible at each pixel; [`NO_POINT`] where empty.
    pub point_id: Vec<u32>,
}

impl ViewImage {
    /// Image width in pixels.
    pub fn width(&self) -> u32 {
        self.camera.width
    }

    /// Image height in pixels.
    pub fn height(&self) -> u32 {
        self.camera.height
    }

    /// The point id at pixel (x, y), if a point is visible there.
    pub fn point_at(&self, x: u32, y: u32) -> Option<u32> {
        let id = *self.point_id.get((y * self.camera.width + x) as usize)?;
        (id != NO_POINT).then_some(id)
    }
}
