//! Projection of segments back to 3D: labelled subparts as a [`Vocabulary`].
//!
//! Every segment votes for its label on the points it covers: a group of points votes once per
//! point, a 2D mask votes through the point ids of its view with its score, so that views that
//! disagree are resolved by the sum of votes. Segments with the same label merge. Points that no
//! segment covers (hidden in every view) take the label of their nearest labelled neighbour
//! (kd-tree). The result is a partition: every point has one label and no label is empty. Labels
//! are ordered by decreasing number of points, ties by name.

use crate::segment::{SegmentRegion, Segmentation};
use crate::view::NO_POINT;
use crate::{Object, ViewImage, Vocabulary};
use kiddo::SquaredEuclidean;
use kiddo::immutable::float::kdtree::ImmutableKdTree;
use std::collections::BTreeMap;

/// Why projection failed.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum ProjectError {
    /// The number of labels does not match the number of segments.
    #[error("{labels} labels for {segments} segments")]
    LabelCount {
        /// Labels given.
        labels: usize,
        /// Segments.
        segments: usize,
    },
    /// No segment covers any point of the object.
    #[error("no segment covers any point of object {0:?}")]
    NothingLabelled(String),
    /// The object has no points.
    #[error("object {0:?} has no points")]
    NoPoints(String),
}

/// Projects labelled segments to a vocabulary of `object`'s points.
pub fn project(
    object: &Object,
    views: &[ViewImage],
    segmentation: &Segmentation,
    segment_labels: &[String],
) -> Result<Vocabulary, ProjectError> {
    let n = object.points.len();
    if n == 0 {
        return Err(ProjectError::NoPoints(object.name.clone()));
    }
    if segment_labels.len() != segmentation.segments.len() {
        return Err(ProjectError::LabelCount {
            labels: segment_labels.len(),
            segments: segmentation.segments.len(),
        });
    }
    // Distinct labels, sorted by name for now (final order by size below).
    let names: Vec<String> = {
        let mut v: Vec<String> = segment_labels.to_vec();
        v.sort();
        v.dedup();
        v
    };
    let index_of = |l: &str| names.binary_search_by(|x| x.as_str().cmp(l)).unwrap_or(0);
    // votes[point] = (label index -> weight); sparse, as most points get one label.
    let mut votes: Vec<Vec<(u32, f32)>> = vec![Vec::new(); n];
    let mut add = |p: usize, label: u32, w: f32| {
        if let Some(v) = votes.get_mut(p) {
            match v.iter_mut().find(|(l, _)| *l == label) {
                Some(e) => e.1 += w,
                None => v.push((label, w)),
            }
        }
    };
    for (seg, label) in segmentation.segments.iter().zip(segment_labels) {
        let li = index_of(label) as u32;
        match &seg.region {
            SegmentRegion::Points(ids) => ids.iter().for_each(|&p| add(p as usize, li, 1.0)),
            SegmentRegion::Masks(masks) => {
                for m in masks {
                    let Some(view) = views.get(m.view) else {
                        continue;
                    };
                    let w = m.score.max(1e-3);
                    for (px, &on) in m.pixels.iter().enumerate() {
                        if on
                            && let Some(&id) = view.point_id.get(px)
                            && id != NO_POINT
                        {
                            add(id as usize, li, w);
                        }
                    }
                }
            }
        }
    }
    let mut point_label: Vec<Option<u32>> = votes
        .iter()
        .map(|v| {
            v.iter()
                .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
                .map(|&(l, _)| l)
        })
        .collect();
    let labelled: Vec<usize> = (0..n).filter(|&i| point_label[i].is_some()).collect();
    if labelled.is_empty() {
        return Err(ProjectError::NothingLabelled(object.name.clone()));
    }
    if labelled.len() < n {
        let coords: Vec<[f32; 3]> = labelled
            .iter()
            .map(|&i| {
                let p = object.points[i];
                [p.x, p.y, p.z]
            })
            .collect();
        let tree: ImmutableKdTree<f32, u32, 3, 32> = ImmutableKdTree::new_from_slice(&coords);
        for i in 0..n {
            if point_label[i].is_none() {
                let p = object.points[i];
                let nearest = tree.nearest_one::<SquaredEuclidean>(&[p.x, p.y, p.z]);
                point_label[i] = point_label[labelled[nearest.item as usize]];
            }
        }
    }
    // Drop empty labels; order by decreasing size, ties by name.
    let mut counts = vec![0usize; names.len()];
    for l in point_label.iter().flatten() {
        counts[*l as usize] += 1;
    }
    let mut order: Vec<usize> = (0..names.len()).filter(|&l| counts[l] > 0).collect();
    order.sort_by(|&a, &b| counts[b].cmp(&counts[a]).then(names[a].cmp(&names[b])));
    let mut remap: BTreeMap<usize, u32> = BTreeMap::new();
    for (new, &old) in order.iter().enumerate() {
        remap.insert(old, new as u32);
    }
    let vocabulary = Vocabulary {
        labels: order.iter().map(|&l| names[l].clone()).collect(),
        point_label: point_label
            .into_iter()
            .map(|l| remap[&(l.unwrap_or(0) as usize)])
            .collect(),
    };
    debug_assert!(vocabulary.validate(n).is_ok());
    Ok(vocabulary)
}

/// The outcome of segmenting and labelling an object.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentedObject {
    /// The segments.
    pub segmentation: Segmentation,
    /// The candidate labels the labeler offered.
    pub candidates: Vec<String>,
    /// The label of each segment.
    pub segment_labels: Vec<String>,
    /// The labelled subparts: a partition of the points.
    pub vocabulary: Vocabulary,
}

/// Why the segment stage failed.
#[derive(Debug, thiserror::Error)]
pub enum SegmentStageError {
    /// The segmenter failed.
    #[error("segmentation failed: {0}")]
    Segment(#[from] crate::segment::SegmentError),
    /// The labeler failed.
    #[error("labelling failed: {0}")]
    Label(#[from] crate::label::LabelError),
    /// The projection failed.
    #[error("projection to 3D failed: {0}")]
    Project(#[from] ProjectError),
}

/// The whole segment stage: segment, offer candidates (from the first view), label every segment,
/// project to a vocabulary.
pub fn segment_and_label(
    object: &Object,
    frame: &crate::PcaFrame,
    views: &[ViewImage],
    segmenter: &dyn crate::segment::Segmenter,
    labeler: &dyn crate::label::Labeler,
) -> Result<SegmentedObject, SegmentStageError> {
    let segmentation = segmenter.segment(object, frame, views)?;
    let candidates = match views.first() {
        Some(view) => labeler.candidate_labels(&object.name, view)?,
        None => {
            crate::label::check_text("object name", &object.name)?;
            crate::label::lexicon::parts_for(&object.name)
        }
    };
    let masks = crate::segment::segment_masks(object.points.len(), views, &segmentation);
    let input = crate::label::LabelInput {
        object_name: &object.name,
        candidates: &candidates,
        object,
        frame,
        views,
        segmentation: &segmentation,
        masks: &masks,
    };
    let segment_labels = labeler.label_segments(&input)?;
    let vocabulary = project(object, views, &segmentation, &segment_labels)?;
    tracing::info!(
        segmenter = segmenter.name(),
        labeler = labeler.name(),
        labels = ?vocabulary.labels,
        points = ?vocabulary.points_per_label(),
        "segmented"
    );
    Ok(SegmentedObject {
        segmentation,
        candidates,
        segment_labels,
        vocabulary,
    })
}
