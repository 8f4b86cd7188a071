//! XYZ point clouds: one point per line, `x y z` then optional columns, separated by whitespace or
//! commas; blank lines and lines starting with `#` or `//` are skipped.
//!
//! Columns 4-6 are read as normals only when every row has them and they are unit vectors (within
//! 1 %): the same layout often carries RGB colours instead, which are ignored.

use super::{Format, InputError, Raw, cut_mid_line, parse_error, truncated};
use nalgebra::{Point3, Vector3};
use std::path::Path;

/// The numbers of one row; an error message when a token is not a number.
pub(super) fn parse_row(line: &str) -> Result<Vec<f32>, String> {
    let values: Vec<f32> = line
        .split(|c: char| c.is_whitespace() || c == ',' || c == ';')
        .filter(|t| !t.is_empty())
        .map(|t| {
            t.parse::<f32>()
                .map_err(|_| format!("{t:?} is not a number"))
        })
        .collect::<Result<_, _>>()?;
    if values.len() < 3 {
        return Err(format!(
            "a row needs at least x y z, found {} values",
            values.len()
        ));
    }
    Ok(values)
}

pub(super) fn parse(bytes: &[u8], path: &Path) -> Result<Raw, InputError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        parse_error(path, Format::Xyz, Some(line), "not text (invalid UTF-8)")
    })?;
    let mut points = Vec::new();
    let mut extra = Vec::new();
    let mut all_have_normals = true;
    for (i, raw_line) in text.lines().enumerate() {
        let line = raw_line.trim();
        if line.is_empty() || line.starts_with('#') || line.starts_with("//") {
            continue;
        }
        let row = parse_row(line).map_err(|m| {
            if cut_mid_line(bytes, i + 1) {
                truncated(
                    path,
                    format!("the file ends in the middle of line {}", i + 1),
                )
            } else {
                parse_error(path, Format::Xyz, Some(i + 1), m)
            }
        })?;
        points.push(Point3::new(row[0], row[1], row[2]));
        if all_have_normals && row.len() >= 6 {
            extra.push(Vector3::new(row[3], row[4], row[5]));
        } else {
            all_have_normals = false;
        }
    }
    let normals = (all_have_normals
        && !extra.is_empty()
        && extra.iter().all(|n| (n.norm() - 1.0).abs() < 0.01))
    .then_some(extra);
    Ok(Raw::Cloud { points, normals })
}
