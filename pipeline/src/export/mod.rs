//! Export of a run: segmentation.ply, vocabulary.json, task.json, grasps.json, view PNGs.

pub mod draw;
pub mod run;
pub mod segmentation;

/// Why an export failed.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// A file could not be written or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A file read back is not in the expected format.
    #[error("{path}: {reason}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
    /// The data to export is inconsistent.
    #[error("cannot export: {0}")]
    Invalid(String),
    /// An image could not be encoded.
    #[error("{path}: cannot encode PNG: {reason}")]
    Image {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
}

/// A deterministic, well-separated colour (RGB) for label index `index`.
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
    // Beyond the palette: golden-angle hues at full saturation.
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
