//! Segmenters: split an object into segments, either 2D masks on its views or groups of points.
//!
//! Both kinds can be drawn as masks on the views through the views' point-id buffers
//! ([`segment_masks`]), which is what a vision-language labeler is shown, and both project to
//! 3D the same way ([`crate::project`]).

pub mod amg;
pub mod concavity;
pub mod geometric;
pub mod hierarchy;
#[cfg(feature = "sam")]
pub mod sam;

use crate::{Object, PcaFrame, ViewImage};

pub use geometric::{GeometricOptions, GeometricSegmenter};

/// Marks a pixel of a [`SegmentMasks`] image that belongs to no segment.
pub const NO_SEGMENT: u16 = u16::MAX;

/// What a geometric segmenter knows about a segment's role; a labeler may use it as a hint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SegmentHint {
    /// The main body of a compact object (what is left after appendages and open ends).
    Body,
    /// A part that sticks out sideways from the body's axis of symmetry (e.g. a mug's handle).
    Appendage,
    /// The band around the open end of a hollow body (e.g. a mug's rim).
    OpenEnd,
    /// A stretch of an elongated object along its principal axis; `index` counts from the end
    /// at negative principal-axis coordinates, `count` is the number of stretches.
    Axial {
        /// Position of the stretch, 0 at the negative end.
        index: u16,
        /// Number of stretches.
        count: u16,
    },
}

/// A 2D mask on one view, as a segmenter working in image space (SAM) produces it.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewMask {
    /// Index of the view in the slice given to the segmenter.
    pub view: usize,
    /// One flag per pixel, row-major, `width * height` of that view.
    pub pixels: Vec<bool>,
    /// Confidence in [0, 1] (predicted IoU or stability); higher wins where masks overlap.
    pub score: f32,
}

/// The region a segment covers.
#[derive(Clone, Debug, PartialEq)]
pub enum SegmentRegion {
    /// Indices into `Object::points`, sorted, without repeats.
    Points(Vec<u32>),
    /// Masks on one or more views.
    Masks(Vec<ViewMask>),
}

/// One segment.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    /// What it covers.
    pub region: SegmentRegion,
    /// The segmenter's hint about its role, if it knows one.
    pub hint: Option<SegmentHint>,
}

/// The segments of an object, in a deterministic order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Segmentation {
    /// The segments.
    pub segments: Vec<Segment>,
}

/// Why segmentation failed.
#[derive(Debug, thiserror::Error)]
pub enum SegmentError {
    /// The object has too few points to segment.
    #[error("object {object:?} has {points} points; at least {min} are needed to segment it")]
    TooFewPoints {
        /// The object's name.
        object: String,
        /// Its number of points.
        points: usize,
        /// The minimum.
        min: usize,
    },
    /// A view's buffers do not match its camera.
    #[error("view {view:?}: {reason}")]
    BadView {
        /// The view's name.
        view: String,
        /// What is wrong.
        reason: String,
    },
    /// The segmenter needs views and got none.
    #[error("the {0} segmenter needs at least one view")]
    NoViews(&'static str),
    /// A model backend failed (weights, inference).
    #[error("{0}")]
    Model(String),
}

/// Splits an object into segments.
pub trait Segmenter {
    /// A short name for logs and file metadata, e.g. `"geometric"`.
    fn name(&self) -> &'static str;

    /// Segments `object` (in its PCA `frame`), using its rendered `views` where the method works
    /// in image space.
    fn segment(
        &self,
        object: &Object,
        frame: &PcaFrame,
        views: &[ViewImage],
    ) -> Result<Segmentation, SegmentError>;
}

/// Per view, the segment index of each pixel ([`NO_SEGMENT`] where none): how a segmentation is
/// drawn on the views.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentMasks {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Segment index per pixel, row-major.
    pub segment: Vec<u16>,
}

impl SegmentMasks {
    /// Number of pixels of segment `s`.
    pub fn area_of(&self, s: usize) -> usize {
        self.segment.iter().filter(|&&x| x as usize == s).count()
    }
}

/// Checks that a view's buffers match its camera size.
pub fn check_view(view: &ViewImage) -> Result<(), SegmentError> {
    let n = view.width() as usize * view.height() as usize;
    let bad = |reason: String| SegmentError::BadView {
        view: view.name.clone(),
        reason,
    };
    if view.point_id.len() != n {
        return Err(bad(format!(
            "{} point ids for {n} pixels",
            view.point_id.len()
        )));
    }
    if view.depth.len() != n {
        return Err(bad(format!("{} depths for {n} pixels", view.depth.len())));
    }
    if view.rgba.len() != n * 4 {
        return Err(bad(format!(
            "{} RGBA bytes for {n} pixels",
            view.rgba.len()
        )));
    }
    Ok(())
}

/// The segment of each point (`None` for points no segment covers). Point segments map directly;
/// masks map through each view's point ids, and where segments overlap the higher score wins
/// (points segments score 1, ties go to the lower index).
pub fn point_segments(
    num_points: usize,
    views: &[ViewImage],
    segmentation: &Segmentation,
) -> Vec<Option<u16>> {
    let mut best: Vec<Option<(u16, f32)>> = vec![None; num_points];
    for (s, seg) in segmentation.segments.iter().enumerate() {
        let s = s as u16;
        let mut offer = |p: usize, score: f32| {
            if let Some(slot) = best.get_mut(p)
                && slot.is_none_or(|(_, b)| score > b)
            {
                *slot = Some((s, score));
            }
        };
        match &seg.region {
            SegmentRegion::Points(ids) => ids.iter().for_each(|&p| offer(p as usize, 1.0)),
            SegmentRegion::Masks(masks) => {
                for m in masks {
                    let Some(view) = views.get(m.view) else {
                        continue;
                    };
                    for (px, &on) in m.pixels.iter().enumerate() {
                        if on
                            && let Some(&id) = view.point_id.get(px)
                            && id != crate::view::NO_POINT
                        {
                            offer(id as usize, m.score);
                        }
                    }
                }
            }
        }
    }
    best.into_iter().map(|b| b.map(|(s, _)| s)).collect()
}

/// Draws a segmentation on every view: the segment index of each pixel. Masks are drawn as they
/// are (the higher score on top); point groups are drawn through the view's point ids.
pub fn segment_masks(
    num_points: usize,
    views: &[ViewImage],
    segmentation: &Segmentation,
) -> Vec<SegmentMasks> {
    let of_point = point_segments(num_points, views, segmentation);
    views
        .iter()
        .enumerate()
        .map(|(vi, view)| {
            let n = view.width() as usize * view.height() as usize;
            let mut segment = vec![NO_SEGMENT; n];
            let mut score = vec![f32::NEG_INFINITY; n];
            for (s, seg) in segmentation.segments.iter().enumerate() {
                match &seg.region {
                    SegmentRegion::Points(_) => {
                        for px in 0..n.min(view.point_id.len()) {
                            let id = view.point_id[px];
                            if id != crate::view::NO_POINT
                                && of_point.get(id as usize).copied().flatten() == Some(s as u16)
                                && score[px] < 1.0
                            {
                                segment[px] = s as u16;
                                score[px] = 1.0;
                            }
                        }
                    }
                    SegmentRegion::Masks(masks) => {
                        for m in masks.iter().filter(|m| m.view == vi) {
                            for (px, &on) in m.pixels.iter().enumerate().take(n) {
                                if on && m.score > score[px] {
                                    segment[px] = s as u16;
                                    score[px] = m.score;
                                }
                            }
                        }
                    }
                }
            }
            SegmentMasks {
                width: view.width(),
                height: view.height(),
                segment,
            }
        })
        .collect()
}
