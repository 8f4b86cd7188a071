//! The paper's metrics: weighted IoU, precision and recall of a predicted grasp region, part IoU
//! of a segmentation, and the one-sided exact binomial test of a preference study.

use serde::{Deserialize, Serialize};

/// Weighted IoU, precision and recall of a predicted region against per-point weights.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RegionMetrics {
    /// sum_{p in P} w_p / (|P| + sum_{p not in P} w_p).
    pub iou: f64,
    /// sum_{p in P} w_p / |P|.
    pub precision: f64,
    /// sum_{p in P} w_p / sum_p w_p.
    pub recall: f64,
}

/// The metrics of `gt/README.md` for the predicted points `predicted[p]` and weights `w[p]`
/// (weights outside [0, 1] are clamped; non-finite ones count as 0).
///
/// Edge cases (where a ratio would be 0/0), defined so that agreement scores 1 and a miss 0:
/// - empty prediction and all weights 0: IoU = precision = recall = 1 (both regions are empty);
/// - empty prediction, some weight > 0: IoU = precision = recall = 0;
/// - non-empty prediction, all weights 0: IoU = precision = 0 and recall = 1 (nothing to recall).
///
/// # Panics
/// Never; `predicted` and `weights` of different lengths use the shorter length.
pub fn weighted_region_metrics(weights: &[f32], predicted: &[bool]) -> RegionMetrics {
    let mut inside_w = 0.0f64;
    let mut outside_w = 0.0f64;
    let mut inside_n = 0usize;
    for (&w, &p) in weights.iter().zip(predicted) {
        let w = if w.is_finite() {
            f64::from(w.clamp(0.0, 1.0))
        } else {
            0.0
        };
        if p {
            inside_w += w;
            inside_n += 1;
        } else {
            outside_w += w;
        }
    }
    let total_w = inside_w + outside_w;
    if inside_n == 0 {
        let v = if total_w == 0.0 { 1.0 } else { 0.0 };
        return RegionMetrics {
            iou: v,
            precision: v,
            recall: v,
        };
    }
    let n = inside_n as f64;
    RegionMetrics {
        iou: inside_w / (n + outside_w),
        precision: inside_w / n,
        recall: if total_w == 0.0 {
            1.0
        } else {
            inside_w / total_w
        },
    }
}

/// How well one ground-truth part is matched by the segmentation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PartMatch {
    /// The ground-truth part.
    pub gt_part: String,
    /// The predicted label that overlaps it best (by IoU); `None` if the part has no points.
    pub best_label: Option<String>,
    /// IoU over points of the part and that label (0 if none).
    pub iou: f64,
}

/// Per ground-truth part, the IoU of the predicted label that overlaps it best (ties go to the
/// earlier label). `gt_of_point` and `label_of_point` index `gt_parts` and `labels`.
pub fn part_ious(
    gt_parts: &[String],
    gt_of_point: &[usize],
    labels: &[String],
    label_of_point: &[u32],
) -> Vec<PartMatch> {
    let (g, l) = (gt_parts.len(), labels.len());
    let mut both = vec![0usize; g * l];
    let mut gt_count = vec![0usize; g];
    let mut label_count = vec![0usize; l];
    for (&gi, &li) in gt_of_point.iter().zip(label_of_point) {
        let li = li as usize;
        if gi < g {
            gt_count[gi] += 1;
        }
        if li < l {
            label_count[li] += 1;
        }
        if gi < g && li < l {
            both[gi * l + li] += 1;
        }
    }
    (0..g)
        .map(|gi| {
            if gt_count[gi] == 0 {
                return PartMatch {
                    gt_part: gt_parts[gi].clone(),
                    best_label: None,
                    iou: 0.0,
                };
            }
            let mut best: Option<(usize, f64)> = None;
            for li in 0..l {
                let inter = both[gi * l + li] as f64;
                let union = (gt_count[gi] + label_count[li]) as f64 - inter;
                let iou = if union > 0.0 { inter / union } else { 0.0 };
                if best.is_none_or(|(_, b)| iou > b) {
                    best = Some((li, iou));
                }
            }
            PartMatch {
                gt_part: gt_parts[gi].clone(),
                best_label: best.map(|(li, _)| labels[li].clone()),
                iou: best.map_or(0.0, |(_, v)| v),
            }
        })
        .collect()
}

/// One-sided exact binomial test: P[X >= k] for X ~ Binomial(n, p). Summed in log space, so it
/// is accurate for n in the thousands. `k = 0` gives 1; `k > n` gives 0; `p` is clamped to [0, 1].
pub fn binomial_p_value(k: u64, n: u64, p: f64) -> f64 {
    if k == 0 {
        return 1.0;
    }
    if k > n {
        return 0.0;
    }
    let p = if p.is_nan() { 0.0 } else { p.clamp(0.0, 1.0) };
    if p == 0.0 {
        return 0.0;
    }
    if p == 1.0 {
        return 1.0;
    }
    let (ln_p, ln_q) = (p.ln(), (1.0 - p).ln());
    // ln C(n, i) built up incrementally from ln C(n, k).
    let ln_fact = |m: u64| (1..=m).map(|i| (i as f64).ln()).sum::<f64>();
    let mut ln_choose = ln_fact(n) - ln_fact(k) - ln_fact(n - k);
    let mut terms = Vec::with_capacity((n - k + 1) as usize);
    for i in k..=n {
        terms.push(ln_choose + i as f64 * ln_p + (n - i) as f64 * ln_q);
        if i < n {
            ln_choose += ((n - i) as f64).ln() - ((i + 1) as f64).ln();
        }
    }
    let max = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let sum: f64 = terms.iter().map(|t| (t - max).exp()).sum();
    (max + sum.ln()).exp().min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weighted_metrics_by_hand() {
        // Points: 4 in P with weights 1, 1, 0.5, 0; 2 outside with weights 1, 0.
        let w = [1.0, 1.0, 0.5, 0.0, 1.0, 0.0];
        let p = [true, true, true, true, false, false];
        let m = weighted_region_metrics(&w, &p);
        assert!((m.iou - 2.5 / 5.0).abs() < 1e-12);
        assert!((m.precision - 2.5 / 4.0).abs() < 1e-12);
        assert!((m.recall - 2.5 / 3.5).abs() < 1e-12);
        // A perfect prediction of a binary region.
        let m = weighted_region_metrics(&[1.0, 1.0, 0.0], &[true, true, false]);
        assert_eq!((m.iou, m.precision, m.recall), (1.0, 1.0, 1.0));
    }

    #[test]
    fn weighted_metrics_edge_cases() {
        let m = weighted_region_metrics(&[1.0, 0.5], &[false, false]);
        assert_eq!((m.iou, m.precision, m.recall), (0.0, 0.0, 0.0));
        let m = weighted_region_metrics(&[0.0, 0.0], &[false, false]);
        assert_eq!((m.iou, m.precision, m.recall), (1.0, 1.0, 1.0));
        let m = weighted_region_metrics(&[0.0, 0.0], &[true, false]);
        assert_eq!((m.iou, m.precision, m.recall), (0.0, 0.0, 1.0));
        let m = weighted_region_metrics(&[], &[]);
        assert_eq!(m.iou, 1.0);
        let m = weighted_region_metrics(&[f32::NAN, 2.0], &[true, true]);
        assert!((m.precision - 0.5).abs() < 1e-12);
    }

    #[test]
    fn part_iou_picks_the_best_label() {
        let gt = vec!["blade".to_owned(), "handle".to_owned(), "ghost".to_owned()];
        let labels = vec!["a".to_owned(), "b".to_owned()];
        let gt_of = [0, 0, 0, 1, 1];
        let label_of = [0, 0, 1, 1, 1];
        let m = part_ious(&gt, &gt_of, &labels, &label_of);
        assert_eq!(m[0].best_label.as_deref(), Some("a"));
        assert!((m[0].iou - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(m[1].best_label.as_deref(), Some("b"));
        assert!((m[1].iou - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(m[2].best_label, None);
        assert_eq!(m[2].iou, 0.0);
    }

    /// P[X >= k] for Binomial(n, 1/5) as an exact fraction: sum C(n, i) 4^(n-i) / 5^n.
    fn exact_fifth(k: u32, n: u32) -> f64 {
        let choose =
            |n: u128, i: u128| -> u128 { (0..i).fold(1u128, |c, j| c * (n - j) / (j + 1)) };
        let num: u128 = (k..=n)
            .map(|i| choose(u128::from(n), u128::from(i)) * 4u128.pow(n - i))
            .sum();
        num as f64 / 5u128.pow(n) as f64
    }

    #[test]
    fn binomial_against_exact_values() {
        let v = binomial_p_value(15, 20, 0.2);
        let exact = exact_fifth(15, 20);
        assert!((v - exact).abs() / exact < 1e-9, "{v} vs {exact}");
        assert!((v - 1.802e-7).abs() < 1e-10, "{v}");
        // The paper's study: 88 % of 55 chose g* (48 of 55) with 5 options.
        let v = binomial_p_value(48, 55, 0.2);
        assert!((v - exact_fifth(48, 55)).abs() / v < 1e-9);
        assert!(v < 1e-3);
        assert_eq!(binomial_p_value(0, 10, 0.3), 1.0);
        assert_eq!(binomial_p_value(11, 10, 0.3), 0.0);
        assert!((binomial_p_value(1, 1, 0.3) - 0.3).abs() < 1e-12);
        assert!((binomial_p_value(5, 10, 0.5) - 638.0 / 1024.0).abs() < 1e-12);
        assert_eq!(binomial_p_value(3, 10, 0.0), 0.0);
        assert_eq!(binomial_p_value(3, 10, 1.0), 1.0);
    }
}
