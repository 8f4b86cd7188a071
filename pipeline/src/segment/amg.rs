//! Automatic mask generation helpers (model-independent): the grid of point prompts, the
//! stability score of a mask's logits, and non-maximum suppression of masks by their IoU.
//! Used by the SAM backend (`segment::sam`, feature `sam`).

/// A mask proposal on one view.
#[derive(Clone, Debug, PartialEq)]
pub struct MaskProposal {
    /// One flag per pixel, row-major.
    pub pixels: Vec<bool>,
    /// Its score in [0, 1] (higher is better).
    pub score: f32,
}

impl MaskProposal {
    /// Number of pixels in the mask.
    pub fn area(&self) -> usize {
        self.pixels.iter().filter(|&&p| p).count()
    }
}

/// A regular grid of `n` x `n` point prompts at cell centres, in [0, 1] image coordinates (x, y).
pub fn prompt_grid(n: usize) -> Vec<(f64, f64)> {
    let n = n.max(1);
    (0..n)
        .flat_map(|j| {
            (0..n).map(move |i| ((i as f64 + 0.5) / n as f64, (j as f64 + 0.5) / n as f64))
        })
        .collect()
}

/// SAM's stability score: the IoU of the masks thresholded at `+offset` and `-offset` of the
/// logits (1 when the mask does not depend on the threshold). 0 for an empty mask.
pub fn stability_score(logits: &[f32], offset: f32) -> f32 {
    let high = logits.iter().filter(|&&v| v > offset).count();
    let low = logits.iter().filter(|&&v| v > -offset).count();
    if low == 0 {
        0.0
    } else {
        high as f32 / low as f32
    }
}

/// IoU of two masks of the same size.
pub fn mask_iou(a: &[bool], b: &[bool]) -> f32 {
    let (mut inter, mut union) = (0usize, 0usize);
    for (&x, &y) in a.iter().zip(b) {
        inter += usize::from(x && y);
        union += usize::from(x || y);
    }
    if union == 0 {
        0.0
    } else {
        inter as f32 / union as f32
    }
}

/// Non-maximum suppression: proposals by decreasing score (ties: the earlier first), each kept
/// unless its IoU with a kept one exceeds `iou_threshold`.
pub fn mask_nms(mut proposals: Vec<MaskProposal>, iou_threshold: f32) -> Vec<MaskProposal> {
    let mut order: Vec<usize> = (0..proposals.len()).collect();
    order.sort_by(|&a, &b| {
        proposals[b]
            .score
            .total_cmp(&proposals[a].score)
            .then(a.cmp(&b))
    });
    let mut kept: Vec<usize> = Vec::new();
    for i in order {
        if kept
            .iter()
            .all(|&k| mask_iou(&proposals[i].pixels, &proposals[k].pixels) <= iou_threshold)
        {
            kept.push(i);
        }
    }
    let mut out = Vec::with_capacity(kept.len());
    for k in kept {
        out.push(std::mem::take(&mut proposals[k]));
    }
    out
}

impl Default for MaskProposal {
    fn default() -> Self {
        Self {
            pixels: Vec::new(),
            score: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(w: usize, x0: usize, y0: usize, s: usize, score: f32) -> MaskProposal {
        let pixels = (0..w * w)
            .map(|p| (x0..x0 + s).contains(&(p % w)) && (y0..y0 + s).contains(&(p / w)))
            .collect();
        MaskProposal { pixels, score }
    }

    #[test]
    fn grid_stability_and_nms() {
        let g = prompt_grid(4);
        assert_eq!(g.len(), 16);
        assert_eq!(g[0], (0.125, 0.125));
        assert_eq!(g[15], (0.875, 0.875));
        assert_eq!(stability_score(&[2.0, 2.0, 0.5, -3.0], 1.0), 2.0 / 3.0);
        assert_eq!(stability_score(&[-5.0], 1.0), 0.0);
        let kept = mask_nms(
            vec![
                square(10, 0, 0, 5, 0.5),
                square(10, 0, 0, 5, 0.9),
                square(10, 5, 5, 5, 0.7),
                square(10, 0, 1, 5, 0.8),
            ],
            0.7,
        );
        // The duplicate (IoU 1) and the shifted copy (IoU 0.67 < 0.7 kept) of the best square.
        let scores: Vec<f32> = kept.iter().map(|m| m.score).collect();
        assert_eq!(scores, [0.9, 0.8, 0.7]);
        let kept = mask_nms(
            vec![square(10, 0, 0, 5, 0.5), square(10, 0, 1, 5, 0.8)],
            0.5,
        );
        assert_eq!(kept.len(), 1);
        assert_eq!(kept[0].score, 0.8);
    }
}
