//! The offline labeler: deterministic, no network. A documented heuristic.
//!
//! - Candidates: the part names of the object's category in the [`super::lexicon`]
//!   (matched on the object name), or the generic parts (`handle`, `head`, `body`, `rim`).
//! - Labels: each segment gets features in [0, 1] from its points in the PCA frame (relative
//!   width and thickness across the main axis, flatness, length along it, size, whether it is at
//!   an end) and from the segmenter's hint (appendage, open end, body). Each candidate part has a
//!   prototype (weights over these features, e.g. a blade is flat, a handle sticks out or is the
//!   narrow long stretch, a rim is an open end). The labels are the assignment that maximises the
//!   total match, under two rules: as many distinct labels as possible are used, and along the
//!   main axis each label covers one contiguous run of stretches.

use super::lexicon::{self, Feature};
use super::{LabelError, LabelInput, Labeler, check_text, normalize_label};
use crate::ViewImage;
use crate::segment::{SegmentHint, point_segments};

/// The offline labeler (see the module documentation).
#[derive(Clone, Copy, Debug, Default)]
pub struct OfflineLabeler;

/// Geometric description of one segment.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SegmentFeatures {
    /// Share of the object's points.
    pub size: f32,
    /// Mean position along the first PCA axis (m).
    pub position: f32,
    /// Robust extent along the first PCA axis (m).
    pub length: f32,
    /// Robust extent along the second PCA axis (m).
    pub width: f32,
    /// Robust extent along the third PCA axis (m).
    pub thickness: f32,
    /// The segmenter's hint.
    pub hint: Option<SegmentHint>,
}

/// Features of every segment of `input` (from the points each segment covers).
pub fn segment_features(input: &LabelInput<'_>) -> Vec<SegmentFeatures> {
    let n = input.object.points.len();
    let of_point = point_segments(n, input.views, input.segmentation);
    let pca_from_object = input.frame.object_from_pca.inverse();
    let count = input.segmentation.segments.len();
    let mut coords: Vec<[Vec<f32>; 3]> = vec![[Vec::new(), Vec::new(), Vec::new()]; count];
    for (i, s) in of_point.iter().enumerate() {
        if let Some(s) = s {
            let p = pca_from_object * input.object.points[i];
            for k in 0..3 {
                coords[*s as usize][k].push(p[k]);
            }
        }
    }
    coords
        .iter_mut()
        .zip(&input.segmentation.segments)
        .map(|(c, seg)| {
            let extent = |v: &mut Vec<f32>| {
                if v.is_empty() {
                    return 0.0;
                }
                v.sort_by(f32::total_cmp);
                let q = |f: f32| v[((v.len() - 1) as f32 * f) as usize];
                q(0.95) - q(0.05)
            };
            let position = if c[0].is_empty() {
                0.0
            } else {
                c[0].iter().sum::<f32>() / c[0].len() as f32
            };
            SegmentFeatures {
                size: c[0].len() as f32 / n.max(1) as f32,
                position,
                length: extent(&mut c[0]),
                width: extent(&mut c[1]),
                thickness: extent(&mut c[2]),
                hint: seg.hint,
            }
        })
        .collect()
}

/// The value of `feature` for segment `i` among `all`.
fn feature_value(feature: Feature, i: usize, all: &[SegmentFeatures]) -> f32 {
    let f = &all[i];
    let max = |g: fn(&SegmentFeatures) -> f32| all.iter().map(g).fold(1e-9f32, f32::max);
    let largest = all
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.size.total_cmp(&b.1.size))
        .map(|(k, _)| k);
    match feature {
        Feature::Appendage => f32::from(u8::from(f.hint == Some(SegmentHint::Appendage))),
        Feature::OpenEnd => f32::from(u8::from(f.hint == Some(SegmentHint::OpenEnd))),
        // A round body's body, or the largest stretch along the main axis (a bottle's body
        // below its neck); never an appendage or an open end.
        Feature::Body => match f.hint {
            Some(SegmentHint::Body) => 1.0,
            Some(SegmentHint::Axial { .. }) | None => f32::from(u8::from(largest == Some(i))),
            Some(_) => 0.0,
        },
        Feature::End => match f.hint {
            Some(SegmentHint::Axial { index, count }) => {
                f32::from(u8::from(index == 0 || index + 1 == count))
            }
            _ => 0.5,
        },
        Feature::Wide => f.width / max(|s| s.width),
        Feature::Narrow => 1.0 - f.width / max(|s| s.width),
        Feature::Flat => 1.0 - (f.thickness / f.width.max(1e-9)).clamp(0.0, 1.0),
        Feature::Thick => f.thickness / max(|s| s.thickness),
        Feature::Long => f.length / max(|s| s.length),
        Feature::Short => 1.0 - f.length / max(|s| s.length),
        Feature::Big => f.size / max(|s| s.size),
    }
}

/// How well segment `i` matches part `label` (its lexicon prototype; 0 for unknown words).
pub fn match_score(label: &str, i: usize, all: &[SegmentFeatures]) -> f32 {
    lexicon::part_word(label)
        .map(|w| {
            w.prototype
                .iter()
                .map(|&(f, wt)| wt * feature_value(f, i, all))
                .sum()
        })
        .unwrap_or(0.0)
}

/// The best assignment of `candidates` to segments (see the module documentation).
pub fn assign(candidates: &[String], features: &[SegmentFeatures]) -> Vec<usize> {
    let (n, k) = (features.len(), candidates.len());
    if n == 0 || k == 0 {
        return Vec::new();
    }
    let score: Vec<Vec<f32>> = (0..n)
        .map(|i| {
            candidates
                .iter()
                .map(|c| match_score(c, i, features))
                .collect()
        })
        .collect();
    // Axial stretches in order along the axis, for the contiguity rule.
    let mut axial: Vec<(u16, usize)> = features
        .iter()
        .enumerate()
        .filter_map(|(i, f)| match f.hint {
            Some(SegmentHint::Axial { index, .. }) => Some((index, i)),
            _ => None,
        })
        .collect();
    axial.sort_unstable();
    let want_distinct = n.min(k);
    let mut best: Option<(f32, Vec<usize>)> = None;
    let mut current = vec![0usize; n];
    let total = (k as u64).saturating_pow(n as u32);
    // Exhaustive for the small problems segmenters make; greedy beyond.
    if total <= 200_000 {
        for code in 0..total {
            let mut c = code;
            for slot in current.iter_mut() {
                *slot = (c % k as u64) as usize;
                c /= k as u64;
            }
            let mut used: Vec<usize> = current.clone();
            used.sort_unstable();
            used.dedup();
            if used.len() < want_distinct || !contiguous(&current, &axial) {
                continue;
            }
            let s: f32 = current.iter().enumerate().map(|(i, &l)| score[i][l]).sum();
            if best.as_ref().is_none_or(|(b, _)| s > *b + 1e-6) {
                best = Some((s, current.clone()));
            }
        }
    }
    best.map(|(_, a)| a).unwrap_or_else(|| {
        (0..n)
            .map(|i| {
                (0..k)
                    .max_by(|&a, &b| score[i][a].total_cmp(&score[i][b]).then(b.cmp(&a)))
                    .unwrap_or(0)
            })
            .collect()
    })
}

/// Whether each label covers one contiguous run of the axial stretches.
fn contiguous(labels: &[usize], axial: &[(u16, usize)]) -> bool {
    let run: Vec<usize> = axial.iter().map(|&(_, i)| labels[i]).collect();
    let mut seen: Vec<usize> = Vec::new();
    for (j, &l) in run.iter().enumerate() {
        if j > 0 && run[j - 1] == l {
            continue;
        }
        if seen.contains(&l) {
            return false;
        }
        seen.push(l);
    }
    true
}

impl Labeler for OfflineLabeler {
    fn name(&self) -> &'static str {
        "offline"
    }

    fn candidate_labels(
        &self,
        object_name: &str,
        _image: &ViewImage,
    ) -> Result<Vec<String>, LabelError> {
        check_text("object name", object_name)?;
        Ok(lexicon::parts_for(object_name))
    }

    fn label_segments(&self, input: &LabelInput<'_>) -> Result<Vec<String>, LabelError> {
        if input.segmentation.segments.is_empty() {
            return Err(LabelError::NoSegments);
        }
        let mut candidates: Vec<String> = Vec::new();
        for c in input.candidates {
            check_text("label", c)?;
            let c = normalize_label(c);
            if !candidates.contains(&c) {
                candidates.push(c);
            }
        }
        if candidates.is_empty() {
            candidates = lexicon::parts_for(input.object_name);
        }
        let features = segment_features(input);
        let assignment = assign(&candidates, &features);
        tracing::debug!(?features, ?assignment, "offline labels");
        Ok(assignment
            .into_iter()
            .map(|l| candidates[l].clone())
            .collect())
    }
}
