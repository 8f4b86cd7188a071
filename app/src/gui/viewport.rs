//! The 3D viewport widget: camera controls, hover and pick, brush and lasso, and the
//! paint callback that draws the scene.

use super::callback::ViewportCallback;
use super::camera::{OrbitCamera, column_major, project};
use super::document::Document;
use super::scene::{self, SceneData, SceneStyle};
use egui::{Color32, Pos2, Sense, Stroke, Vec2};
use nalgebra::{Point3, Vector3};
use std::collections::BTreeSet;
use std::sync::Arc;

/// What a primary drag in the viewport does.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Tool {
    /// Orbit (primary), pan (secondary or middle), zoom (wheel).
    #[default]
    Navigate,
    /// Paint the points under a circular brush.
    Brush,
    /// Select the points inside a drawn polygon.
    Lasso,
}

/// A standard view: looking at the object from along a PCA axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StandardView {
    /// From +z of the PCA frame (the paper's camera direction).
    Front,
    /// From -z of the PCA frame.
    Back,
    /// From +y of the PCA frame.
    Top,
    /// From -y of the PCA frame.
    Bottom,
    /// From +x of the PCA frame.
    Right,
    /// From -x of the PCA frame.
    Left,
}

impl StandardView {
    /// All views, in toolbar order.
    pub const ALL: [Self; 6] = [
        Self::Front,
        Self::Back,
        Self::Top,
        Self::Bottom,
        Self::Right,
        Self::Left,
    ];

    /// The toolbar name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Front => "front",
            Self::Back => "back",
            Self::Top => "top",
            Self::Bottom => "bottom",
            Self::Right => "right",
            Self::Left => "left",
        }
    }

    fn pca_direction(self) -> (usize, f32) {
        match self {
            Self::Front => (2, 1.0),
            Self::Back => (2, -1.0),
            Self::Top => (1, 1.0),
            Self::Bottom => (1, -1.0),
            Self::Right => (0, 1.0),
            Self::Left => (0, -1.0),
        }
    }
}

/// A finished brush stroke or lasso: the points it selected.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Selection {
    /// Point indices, ascending.
    pub points: Vec<u32>,
}

/// The viewport's state between frames.
pub struct ViewportState {
    /// The camera.
    pub camera: OrbitCamera,
    /// Display options.
    pub style: SceneStyle,
    /// The active tool.
    pub tool: Tool,
    /// Brush radius in logical points.
    pub brush_radius_pt: f32,
    /// The lasso and brush select only points that face the camera.
    pub front_only: bool,
    /// The point under the cursor.
    pub hovered: Option<usize>,
    /// The grasp focused from the list (archive index).
    pub focused_grasp: Option<usize>,
    /// Scene data for the renderer.
    pub scene: SceneData,
    stroke: BTreeSet<u32>,
    lasso: Vec<Pos2>,
    colours_dirty: bool,
    lines_dirty: bool,
    next_version: u64,
    /// When the first frame coloured by segment of the current object was drawn.
    pub first_coloured_frame: Option<std::time::Instant>,
    /// Where the viewport was drawn last frame (logical points).
    pub rect: egui::Rect,
    /// The camera of the last frame, to tell a moving camera.
    last_clip_from_world: Option<nalgebra::Matrix4<f32>>,
    /// When the last frame was shown.
    last_frame: Option<std::time::Instant>,
    /// The time between the last two frames while the camera moved.
    frame_time: Option<std::time::Duration>,
}

/// Points drawn while the camera moves (a seeded uniform subsample; all of them once it stops).
pub const MOVING_POINT_BUDGET: u32 = 250_000;

/// After a frame with a moving camera, the next frame comes at most this late, so that the full
/// detail is drawn once the camera stops (and then nothing more is drawn until something changes).
const REFINE_AFTER: std::time::Duration = std::time::Duration::from_millis(120);

impl Default for ViewportState {
    fn default() -> Self {
        Self {
            camera: OrbitCamera::default(),
            style: SceneStyle::default(),
            tool: Tool::Navigate,
            brush_radius_pt: 12.0,
            front_only: true,
            hovered: None,
            focused_grasp: None,
            scene: SceneData::default(),
            stroke: BTreeSet::new(),
            lasso: Vec::new(),
            colours_dirty: true,
            lines_dirty: true,
            next_version: 1,
            first_coloured_frame: None,
            rect: egui::Rect::NOTHING,
            last_clip_from_world: None,
            last_frame: None,
            frame_time: None,
        }
    }
}

impl ViewportState {
    fn version(&mut self) -> u64 {
        self.next_version += 1;
        self.next_version
    }

    /// A new object: uploads its points and frames it.
    pub fn set_object(&mut self, document: &Document) {
        let positions = document
            .object
            .as_ref()
            .map(|o| o.points.iter().map(|p| [p.x, p.y, p.z]).collect())
            .unwrap_or_default();
        self.scene.positions = Arc::new(positions);
        self.scene.positions_version = self.version();
        self.hovered = None;
        self.focused_grasp = None;
        self.first_coloured_frame = None;
        self.invalidate();
        self.fit(document);
        if document.pca.is_some() {
            self.camera.look_from(&Vector3::new(-1.0, -1.4, 0.9));
        }
    }

    /// The time between the last two frames drawn while the camera moves, in milliseconds (what
    /// the operator feels while orbiting); `None` while it stands still.
    pub fn frame_time_ms(&self) -> Option<f64> {
        self.frame_time.map(|t| t.as_secs_f64() * 1e3)
    }

    /// Marks colours and lines for recomputation (after any change of the document or style).
    pub fn invalidate(&mut self) {
        self.colours_dirty = true;
        self.lines_dirty = true;
    }

    /// Frames the whole object.
    pub fn fit(&mut self, document: &Document) {
        if let Some((lo, hi)) = document.object.as_ref().and_then(|o| o.bounds()) {
            self.camera
                .fit(nalgebra::center(&lo, &hi), (hi - lo).norm() * 0.5);
        }
    }

    /// Looks along a PCA axis.
    pub fn standard_view(&mut self, document: &Document, view: StandardView) {
        if let Some(pca) = &document.pca {
            let (axis, sign) = view.pca_direction();
            self.camera.look_from(&(pca.axis(axis) * sign));
            self.fit(document);
        }
    }

    /// Centres the camera on a grasp's contact point and highlights it.
    pub fn focus_grasp(&mut self, document: &Document, archive_index: usize) {
        if let Some(g) = document
            .archive
            .as_ref()
            .and_then(|a| a.grasps.get(archive_index))
        {
            self.camera.target = g.contact;
            self.camera.distance_m = self.camera.distance_m.min(0.35);
            self.focused_grasp = Some(archive_index);
            self.lines_dirty = true;
        }
    }

    fn refresh(&mut self, document: &Document) {
        if self.colours_dirty {
            self.scene.colours = Arc::new(scene::point_colours(document, &self.style));
            self.scene.colours_version = self.version();
            self.colours_dirty = false;
        }
        if self.lines_dirty {
            let (mut lines, mut triangles) = (Vec::new(), Vec::new());
            scene::table_and_axes(document, &self.style, &mut lines);
            scene::grasp_glyphs(
                document,
                &self.style,
                self.focused_grasp,
                &mut triangles,
                &mut lines,
            );
            scene::arm_glyphs(document, &mut lines);
            self.scene.lines = Arc::new(lines);
            self.scene.lines_version = self.version();
            self.scene.triangles = Arc::new(triangles);
            self.scene.triangles_version = self.scene.lines_version;
            self.lines_dirty = false;
        }
    }

    /// Shows the viewport filling `ui`; returns a finished brush stroke or lasso, if any.
    pub fn show(&mut self, ui: &mut egui::Ui, document: &Document) -> Option<Selection> {
        self.refresh(document);
        let size = ui.available_size().max(Vec2::splat(32.0));
        let (rect, response) = ui.allocate_exact_size(size, Sense::click_and_drag());
        self.rect = rect;
        let aspect = rect.width() / rect.height();
        let clip_from_world = self.camera.clip_from_world(aspect);
        let mut finished = None;

        // Camera and tools.
        let primary_drag = response.dragged_by(egui::PointerButton::Primary);
        let delta = response.drag_delta();
        match self.tool {
            Tool::Navigate if primary_drag => self.camera.orbit(delta.x, delta.y),
            Tool::Brush | Tool::Lasso if response.dragged_by(egui::PointerButton::Secondary) => {
                self.camera.orbit(delta.x, delta.y)
            }
            _ => {}
        }
        if response.dragged_by(egui::PointerButton::Middle)
            || (self.tool == Tool::Navigate && response.dragged_by(egui::PointerButton::Secondary))
        {
            self.camera.pan(delta.x, delta.y, rect.height());
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.camera.zoom(scroll / 50.0);
            }
        }
        let pointer = response.hover_pos();
        let positions = self.scene.positions.clone();
        let to_local = |p: Pos2| p - rect.min;
        if let Some(p) = pointer {
            let local = to_local(p);
            self.hovered = pick(
                &clip_from_world,
                &positions,
                rect.size(),
                Pos2::new(local.x, local.y),
                self.style.point_size_pt * 0.5 + 4.0,
            );
        } else {
            self.hovered = None;
        }
        match self.tool {
            Tool::Brush => {
                if primary_drag && let (Some(p), Some(object)) = (pointer, &document.object) {
                    {
                        let local = to_local(p);
                        let eye = self.camera.eye();
                        for (i, q) in positions.iter().enumerate() {
                            let q = Point3::from(*q);
                            let Some((x, y, _)) =
                                project(&clip_from_world, &q, rect.width(), rect.height())
                            else {
                                continue;
                            };
                            if (x - local.x).hypot(y - local.y) <= self.brush_radius_pt
                                && (!self.front_only || object.normals[i].dot(&(eye - q)) > 0.0)
                            {
                                self.stroke.insert(i as u32);
                            }
                        }
                    }
                }
                if response.drag_stopped_by(egui::PointerButton::Primary) && !self.stroke.is_empty()
                {
                    finished = Some(Selection {
                        points: std::mem::take(&mut self.stroke).into_iter().collect(),
                    });
                }
            }
            Tool::Lasso => {
                if primary_drag && let Some(p) = pointer {
                    self.lasso.push(p);
                }
                if response.drag_stopped_by(egui::PointerButton::Primary) {
                    let polygon: Vec<Pos2> = std::mem::take(&mut self.lasso)
                        .into_iter()
                        .map(|p| {
                            let l = to_local(p);
                            Pos2::new(l.x, l.y)
                        })
                        .collect();
                    if let (true, Some(object)) = (polygon.len() >= 3, &document.object) {
                        let eye = self.camera.eye();
                        let points: Vec<u32> = positions
                            .iter()
                            .enumerate()
                            .filter(|(i, q)| {
                                let q = Point3::from(**q);
                                project(&clip_from_world, &q, rect.width(), rect.height())
                                    .is_some_and(|(x, y, _)| inside(&polygon, Pos2::new(x, y)))
                                    && (!self.front_only
                                        || object.normals[*i].dot(&(eye - q)) > 0.0)
                            })
                            .map(|(i, _)| i as u32)
                            .collect();
                        if !points.is_empty() {
                            finished = Some(Selection { points });
                        }
                    }
                }
            }
            Tool::Navigate => {}
        }

        // The scene: a subsample while the camera moves, all points once it stops.
        let clip_now = self.camera.clip_from_world(aspect);
        let moving = self
            .last_clip_from_world
            .is_some_and(|previous| previous != clip_now);
        let now = std::time::Instant::now();
        if moving
            && let Some(last) = self.last_frame
            && now - last < std::time::Duration::from_secs(1)
        {
            self.frame_time = Some(now - last);
        } else if !moving && self.frame_time.take().is_some() {
            // The status bar shows the frame time while the camera moves; one more frame clears it.
            ui.ctx().request_repaint();
        }
        self.last_frame = Some(now);
        self.last_clip_from_world = Some(clip_now);
        if moving {
            ui.ctx().request_repaint_after(REFINE_AFTER);
        }
        let bg = [0.12, 0.12, 0.14, 1.0];
        ui.painter().add(egui_wgpu::Callback::new_paint_callback(
            rect,
            ViewportCallback {
                scene: self.scene.clone(),
                clip_from_world: column_major(&clip_now),
                size_points: [rect.width(), rect.height()],
                point_size_pt: self.style.point_size_pt,
                background: bg,
                point_budget: moving.then_some(MOVING_POINT_BUDGET),
            },
        ));
        if !self.scene.positions.is_empty()
            && document.vocabulary.is_some()
            && self.first_coloured_frame.is_none()
        {
            self.first_coloured_frame = Some(std::time::Instant::now());
        }

        // Overlays: stroke, lasso, brush, hover label (the legend is the app's, panels/legend.rs).
        let painter = ui.painter_at(rect);
        for &i in &self.stroke {
            if let Some((x, y, _)) = project(
                &clip_from_world,
                &Point3::from(positions[i as usize]),
                rect.width(),
                rect.height(),
            ) {
                painter.circle_filled(rect.min + Vec2::new(x, y), 1.5, Color32::WHITE);
            }
        }
        if self.lasso.len() >= 2 {
            painter.add(egui::Shape::closed_line(
                self.lasso.clone(),
                Stroke::new(1.5, Color32::WHITE),
            ));
        }
        if let (Tool::Brush, Some(p)) = (self.tool, pointer) {
            painter.circle_stroke(p, self.brush_radius_pt, Stroke::new(1.0, Color32::WHITE));
        }
        if let (Some(i), Some(p)) = (self.hovered, pointer)
            && let Some(label) = document.label_of_point(i)
        {
            {
                let text = format!("{label} (point {i})");
                let galley =
                    painter.layout_no_wrap(text, egui::FontId::proportional(13.0), Color32::WHITE);
                let at = p + Vec2::new(12.0, 12.0);
                painter.rect_filled(
                    egui::Rect::from_min_size(at, galley.size()).expand(3.0),
                    3.0,
                    Color32::from_black_alpha(200),
                );
                painter.galley(at, galley, Color32::WHITE);
            }
        }
        finished
    }
}

/// The front-most point within `radius` (logical points) of `cursor` (relative to the view's
/// top-left), if any.
pub fn pick(
    clip_from_world: &nalgebra::Matrix4<f32>,
    positions: &[[f32; 3]],
    size: Vec2,
    cursor: Pos2,
    radius: f32,
) -> Option<usize> {
    let mut best: Option<(usize, f32)> = None;
    for (i, p) in positions.iter().enumerate() {
        let Some((x, y, z)) = project(clip_from_world, &Point3::from(*p), size.x, size.y) else {
            continue;
        };
        if (x - cursor.x).hypot(y - cursor.y) <= radius && best.is_none_or(|(_, bz)| z < bz) {
            best = Some((i, z));
        }
    }
    best.map(|(i, _)| i)
}

/// Whether `p` is inside `polygon` (even-odd rule).
pub fn inside(polygon: &[Pos2], p: Pos2) -> bool {
    let mut inside = false;
    let mut j = polygon.len() - 1;
    for i in 0..polygon.len() {
        let (a, b) = (polygon[i], polygon[j]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            inside = !inside;
        }
        j = i;
    }
    inside
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lasso_inside_test() {
        let square = [
            Pos2::new(0.0, 0.0),
            Pos2::new(10.0, 0.0),
            Pos2::new(10.0, 10.0),
            Pos2::new(0.0, 10.0),
        ];
        assert!(inside(&square, Pos2::new(5.0, 5.0)));
        assert!(!inside(&square, Pos2::new(15.0, 5.0)));
    }

    #[test]
    fn pick_takes_the_front_most_point_under_the_cursor() {
        let mut camera = OrbitCamera::default();
        camera.fit(Point3::origin(), 0.1);
        camera.look_from(&Vector3::x());
        let clip = camera.clip_from_world(1.0);
        // Two points on the line of sight through the centre, one nearer the eye at +x.
        let positions = [[-0.05, 0.0, 0.0], [0.05, 0.0, 0.0], [0.0, 0.08, 0.0]];
        let size = Vec2::splat(200.0);
        assert_eq!(
            pick(&clip, &positions, size, Pos2::new(100.0, 100.0), 3.0),
            Some(1)
        );
        assert_eq!(
            pick(&clip, &positions, size, Pos2::new(5.0, 5.0), 3.0),
            None
        );
    }
}
