//! Colours: one per label, a rank gradient for grasps, a weight ramp.

/// A qualitative palette (Tableau 10), one colour per label index, cycling.
const LABEL_COLOURS: [[u8; 3]; 10] = [
    [78, 121, 167],
    [242, 142, 43],
    [89, 161, 79],
    [225, 87, 89],
    [118, 183, 178],
    [237, 201, 72],
    [176, 122, 161],
    [255, 157, 167],
    [156, 117, 95],
    [186, 176, 172],
];

/// The colour of label `index`.
pub fn label_colour(index: usize) -> [u8; 4] {
    let [r, g, b] = LABEL_COLOURS[index % LABEL_COLOURS.len()];
    [r, g, b, 255]
}

/// The colour of the grasp at `rank` among `shown` (0 = best: green, worst: red).
pub fn rank_colour(rank: usize, shown: usize) -> [u8; 4] {
    let t = if shown <= 1 {
        0.0
    } else {
        rank as f32 / (shown - 1) as f32
    };
    let r = (40.0 + t * 200.0) as u8;
    let g = (200.0 - t * 150.0) as u8;
    [r, g, 60, 255]
}

/// g*, the best grasp.
pub const BEST_GRASP: [u8; 4] = [255, 215, 0, 255];
/// The grasp the operator focused in the list.
pub const FOCUSED_GRASP: [u8; 4] = [255, 255, 255, 255];

/// A weight in [0, 1] on a dark-blue to yellow ramp.
pub fn weight_colour(w: f32) -> [u8; 4] {
    let t = w.clamp(0.0, 1.0);
    let lerp = |a: f32, b: f32| (a + (b - a) * t) as u8;
    [lerp(40.0, 250.0), lerp(40.0, 220.0), lerp(110.0, 40.0), 255]
}

/// A unit normal as a colour (each component mapped from [-1, 1] to [0, 255]).
pub fn normal_colour(n: [f32; 3]) -> [u8; 4] {
    let c = |v: f32| ((v.clamp(-1.0, 1.0) * 0.5 + 0.5) * 255.0) as u8;
    [c(n[0]), c(n[1]), c(n[2]), 255]
}

/// `colour` scaled towards black by `factor` in [0, 1] (1 = unchanged).
pub fn dim(colour: [u8; 4], factor: f32) -> [u8; 4] {
    let s = |v: u8| (f32::from(v) * factor) as u8;
    [s(colour[0]), s(colour[1]), s(colour[2]), colour[3]]
}

/// An egui colour from RGBA8.
pub fn to_egui(c: [u8; 4]) -> egui::Color32 {
    egui::Color32::from_rgb(c[0], c[1], c[2])
}
