//! The one palette of tagrasp: the GUI's viewport and legend and the exported pictures
//! (`views/<view>_segments.png`, `views/<view>_grasps.png`, `summary.png`, `segmentation.ply`)
//! take their colours from here, so a part, g* or a rank has the same colour everywhere.

/// A part's colour (RGB) by label index: twelve well-separated colours, then golden-angle hues.
pub fn label_colour(index: usize) -> [u8; 3] {
    const PALETTE: [[u8; 3]; 12] = [
        [230, 25, 75],
        [60, 180, 75],
        [0, 130, 200],
        [245, 130, 48],
        [145, 30, 180],
        [70, 240, 240],
        [240, 50, 230],
        [210, 245, 60],
        [250, 190, 212],
        [0, 128, 128],
        [170, 110, 40],
        [128, 0, 0],
    ];
    if let Some(c) = PALETTE.get(index) {
        return *c;
    }
    let hue = (index as f32 * 137.508).rem_euclid(360.0) / 60.0;
    let x = 1.0 - (hue.rem_euclid(2.0) - 1.0).abs();
    let (r, g, b) = match hue as u32 {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    [(r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8]
}

/// g*, the best grasp: amber, drawn thicker than the others and outlined.
pub const BEST_GRASP: [u8; 3] = [255, 196, 0];

/// The rank scale's two ends: the second-best grasp (light blue) and the last one shown (dark
/// violet), never white (the GUI's focused grasp) nor amber (g*).
pub const RANK_SCALE: [[u8; 3]; 2] = [[140, 215, 255], [70, 60, 170]];

/// The colour of the grasp at `rank` (0 = g*) among the `shown` best: g* is [`BEST_GRASP`], the
/// others run along [`RANK_SCALE`] from rank 2 (light) to the last shown (dark).
pub fn rank_colour(rank: usize, shown: usize) -> [u8; 3] {
    if rank == 0 {
        return BEST_GRASP;
    }
    let t = if shown > 2 {
        (rank - 1) as f32 / (shown - 2) as f32
    } else {
        0.0
    };
    lerp(RANK_SCALE[0], RANK_SCALE[1], t.clamp(0.0, 1.0))
}

/// The grasp the operator focused in the list (GUI only): white.
pub const FOCUSED_GRASP: [u8; 3] = [255, 255, 255];

/// The weight ramp's two ends (weight 0 and 1): dark blue to yellow.
pub const WEIGHT_SCALE: [[u8; 3]; 2] = [[40, 40, 110], [250, 220, 40]];

/// A weight in [0, 1] on [`WEIGHT_SCALE`].
pub fn weight_colour(w: f32) -> [u8; 3] {
    lerp(WEIGHT_SCALE[0], WEIGHT_SCALE[1], w.clamp(0.0, 1.0))
}

/// A unit normal as a colour (each component mapped from [-1, 1] to [0, 255]).
pub fn normal_colour(n: [f32; 3]) -> [u8; 3] {
    let c = |v: f32| ((v.clamp(-1.0, 1.0) * 0.5 + 0.5) * 255.0) as u8;
    [c(n[0]), c(n[1]), c(n[2])]
}

/// The arm's bodies during plan playback.
pub const ARM: [u8; 3] = [170, 200, 255];

/// The points of an object outside any part (no vocabulary yet).
pub const UNLABELLED: [u8; 3] = [180, 180, 180];

/// `a` to `b` at `t` in [0, 1].
pub fn lerp(a: [u8; 3], b: [u8; 3], t: f32) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0);
    let l = |x: u8, y: u8| (f32::from(x) + (f32::from(y) - f32::from(x)) * t).round() as u8;
    [l(a[0], b[0]), l(a[1], b[1]), l(a[2], b[2])]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn distance(a: [u8; 3], b: [u8; 3]) -> f32 {
        a.iter()
            .zip(&b)
            .map(|(&x, &y)| (f32::from(x) - f32::from(y)).powi(2))
            .sum::<f32>()
            .sqrt()
    }

    #[test]
    fn g_star_stands_apart_from_the_ranks_and_the_first_parts() {
        for rank in 1..10 {
            assert!(
                distance(rank_colour(rank, 10), BEST_GRASP) > 100.0,
                "rank {rank}"
            );
        }
        assert_eq!(rank_colour(1, 10), RANK_SCALE[0]);
        assert_eq!(rank_colour(9, 10), RANK_SCALE[1]);
        for i in 0..6 {
            assert!(distance(label_colour(i), BEST_GRASP) > 60.0, "label {i}");
        }
    }
}
