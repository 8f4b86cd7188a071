//! Colours of the GUI, as RGBA8: every one comes from the pipeline's palette
//! (`tagrasp_pipeline::export::palette`), which the exported pictures use too, so a part, g* or a
//! rank has the same colour in the window and in `views/<view>_grasps.png`.

use tagrasp_pipeline::export::palette as shared;

fn opaque(c: [u8; 3]) -> [u8; 4] {
    [c[0], c[1], c[2], 255]
}

/// The colour of label `index`.
pub fn label_colour(index: usize) -> [u8; 4] {
    opaque(shared::label_colour(index))
}

/// The colour of the grasp at `rank` among `shown` (0 = g*; the others along the rank scale).
pub fn rank_colour(rank: usize, shown: usize) -> [u8; 4] {
    opaque(shared::rank_colour(rank, shown))
}

/// g*, the best grasp.
pub const BEST_GRASP: [u8; 4] = [
    shared::BEST_GRASP[0],
    shared::BEST_GRASP[1],
    shared::BEST_GRASP[2],
    255,
];
/// The grasp the operator focused in the list.
pub const FOCUSED_GRASP: [u8; 4] = [
    shared::FOCUSED_GRASP[0],
    shared::FOCUSED_GRASP[1],
    shared::FOCUSED_GRASP[2],
    255,
];

/// A weight in [0, 1] on the weight ramp (dark blue to yellow).
pub fn weight_colour(w: f32) -> [u8; 4] {
    opaque(shared::weight_colour(w))
}

/// A unit normal as a colour (each component mapped from [-1, 1] to [0, 255]).
pub fn normal_colour(n: [f32; 3]) -> [u8; 4] {
    opaque(shared::normal_colour(n))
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

/// The arm's bodies during plan playback.
pub const ARM: [u8; 4] = [shared::ARM[0], shared::ARM[1], shared::ARM[2], 255];
