//! PCL's PCD point clouds: `DATA ascii`, `binary` and `binary_compressed` (LZF), any field layout
//! with `x y z` and optionally `normal_x normal_y normal_z`.
//!
//! A small parser of its own (rather than `pcd-rs`) so that truncated or malformed files get an error
//! with the line, and never an allocation sized by an untrusted header or a panic. Points with a NaN
//! coordinate are PCL's marker for "no measurement" (organised clouds): they are dropped, with a
//! warning; an infinite coordinate is an error.

use super::{Format, InputError, Raw, cut_mid_line, parse_error, truncated};
use nalgebra::{Point3, Vector3};
use std::path::Path;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Encoding {
    Ascii,
    Binary,
    BinaryCompressed,
}

#[derive(Clone, Debug)]
struct Field {
    name: String,
    size: usize,
    kind: u8,
    count: usize,
}

#[derive(Debug)]
struct Header {
    fields: Vec<Field>,
    points: usize,
    encoding: Encoding,
    /// Byte offset of the data.
    data_start: usize,
    /// 1-based line of the first data line (ascii).
    data_line: usize,
}

impl Header {
    fn record_bytes(&self) -> usize {
        self.fields.iter().map(|f| f.size * f.count).sum()
    }

    /// Byte offset in a record and the field of the first value named `name`.
    fn locate(&self, name: &str) -> Option<(usize, &Field)> {
        let mut offset = 0;
        for f in &self.fields {
            if f.name == name {
                return Some((offset, f));
            }
            offset += f.size * f.count;
        }
        None
    }

    /// Index among the record's values (ascii tokens) of the first value named `name`.
    fn token_index(&self, name: &str) -> Option<usize> {
        let mut index = 0;
        for f in &self.fields {
            if f.name == name {
                return Some(index);
            }
            index += f.count;
        }
        None
    }
}

fn parse_header(bytes: &[u8], path: &Path) -> Result<Header, InputError> {
    let err = |line: usize, message: String| parse_error(path, Format::Pcd, Some(line), message);
    let mut names: Option<Vec<String>> = None;
    let mut sizes: Option<Vec<usize>> = None;
    let mut kinds: Option<Vec<u8>> = None;
    let mut counts: Option<Vec<usize>> = None;
    let mut width: Option<usize> = None;
    let mut height: Option<usize> = None;
    let mut points: Option<usize> = None;
    let mut offset = 0usize;
    let mut line_number = 0usize;
    while offset < bytes.len() {
        line_number += 1;
        let end = bytes[offset..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |p| offset + p + 1);
        let line = String::from_utf8_lossy(&bytes[offset..end]);
        offset = end;
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut tokens = line.split_whitespace();
        let key = tokens.next().unwrap_or_default().to_ascii_uppercase();
        let values: Vec<&str> = tokens.collect();
        let numbers = |what: &str| -> Result<Vec<usize>, InputError> {
            values
                .iter()
                .map(|v| v.parse::<usize>())
                .collect::<Result<Vec<_>, _>>()
                .map_err(|_| {
                    err(
                        line_number,
                        format!("{what} needs non-negative integers: {line:?}"),
                    )
                })
        };
        let single = |what: &str| -> Result<usize, InputError> {
            match numbers(what)?.as_slice() {
                [n] => Ok(*n),
                _ => Err(err(
                    line_number,
                    format!("{what} needs one integer: {line:?}"),
                )),
            }
        };
        match key.as_str() {
            "VERSION" | "VIEWPOINT" => {}
            "FIELDS" | "COLUMNS" => names = Some(values.iter().map(|s| s.to_string()).collect()),
            "SIZE" => sizes = Some(numbers("SIZE")?),
            "TYPE" => {
                let parsed: Option<Vec<u8>> = values
                    .iter()
                    .map(|v| match v.to_ascii_uppercase().as_str() {
                        "F" => Some(b'F'),
                        "I" => Some(b'I'),
                        "U" => Some(b'U'),
                        _ => None,
                    })
                    .collect();
                kinds = Some(parsed.ok_or_else(|| {
                    err(line_number, format!("TYPE must be F, I or U: {line:?}"))
                })?);
            }
            "COUNT" => counts = Some(numbers("COUNT")?),
            "WIDTH" => width = Some(single("WIDTH")?),
            "HEIGHT" => height = Some(single("HEIGHT")?),
            "POINTS" => points = Some(single("POINTS")?),
            "DATA" => {
                let encoding = match values.first().map(|v| v.to_ascii_lowercase()).as_deref() {
                    Some("ascii") => Encoding::Ascii,
                    Some("binary") => Encoding::Binary,
                    Some("binary_compressed") => Encoding::BinaryCompressed,
                    _ => {
                        return Err(err(
                            line_number,
                            format!("DATA must be ascii, binary or binary_compressed: {line:?}"),
                        ));
                    }
                };
                let names =
                    names.ok_or_else(|| err(line_number, "no FIELDS line before DATA".into()))?;
                let n = names.len();
                let sizes = sizes.unwrap_or_else(|| vec![4; n]);
                let kinds = kinds.unwrap_or_else(|| vec![b'F'; n]);
                let counts = counts.unwrap_or_else(|| vec![1; n]);
                if sizes.len() != n || kinds.len() != n || counts.len() != n {
                    return Err(err(
                        line_number,
                        format!(
                            "FIELDS has {n} entries but SIZE {}, TYPE {}, COUNT {}",
                            sizes.len(),
                            kinds.len(),
                            counts.len()
                        ),
                    ));
                }
                let mut fields = Vec::with_capacity(n);
                for (((name, size), kind), count) in
                    names.into_iter().zip(sizes).zip(kinds).zip(counts)
                {
                    let valid = match kind {
                        b'F' => size == 4 || size == 8,
                        _ => matches!(size, 1 | 2 | 4 | 8),
                    };
                    if !valid || count == 0 {
                        return Err(err(
                            line_number,
                            format!(
                                "field {name}: unsupported SIZE {size} / TYPE {} / COUNT {count}",
                                kind as char
                            ),
                        ));
                    }
                    fields.push(Field {
                        name,
                        size,
                        kind,
                        count,
                    });
                }
                let points = match (points, width, height) {
                    (Some(p), _, _) => p,
                    (None, Some(w), Some(h)) => w.saturating_mul(h),
                    (None, Some(w), None) => w,
                    _ => return Err(err(line_number, "no POINTS (or WIDTH) before DATA".into())),
                };
                let header = Header {
                    fields,
                    points,
                    encoding,
                    data_start: offset,
                    data_line: line_number + 1,
                };
                for axis in ["x", "y", "z"] {
                    if header.locate(axis).is_none() {
                        return Err(err(line_number, format!("no \"{axis}\" field")));
                    }
                }
                return Ok(header);
            }
            _ => {
                return Err(err(line_number, format!("unknown header line {line:?}")));
            }
        }
    }
    Err(parse_error(
        path,
        Format::Pcd,
        None,
        "the header has no DATA line",
    ))
}

/// Reads the first value of `field`, at `offset` in a little-endian record.
fn read_value(record: &[u8], offset: usize, field: &Field) -> f64 {
    let b = &record[offset..offset + field.size];
    match (field.kind, field.size) {
        (b'F', 4) => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        (b'F', _) => f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]),
        (b'I', 1) => f64::from(b[0] as i8),
        (b'I', 2) => f64::from(i16::from_le_bytes([b[0], b[1]])),
        (b'I', 4) => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        (b'I', _) => i64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]) as f64,
        (_, 1) => f64::from(b[0]),
        (_, 2) => f64::from(u16::from_le_bytes([b[0], b[1]])),
        (_, 4) => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        (_, _) => u64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]) as f64,
    }
}

/// LZF decompression (Marc Lehmann's format, as PCL writes it), bounds-checked throughout.
fn lzf_decompress(input: &[u8], output_len: usize) -> Result<Vec<u8>, &'static str> {
    // LZF expands at most ~132x; never trust the announced size for the allocation alone.
    let mut out = Vec::with_capacity(output_len.min(input.len().saturating_mul(132)));
    let mut ip = 0usize;
    while ip < input.len() {
        let ctrl = usize::from(input[ip]);
        ip += 1;
        if ctrl < 32 {
            let len = ctrl + 1;
            let literal = input.get(ip..ip + len).ok_or("literal run past the end")?;
            if out.len() + len > output_len {
                return Err("more data than announced");
            }
            out.extend_from_slice(literal);
            ip += len;
        } else {
            let mut len = ctrl >> 5;
            if len == 7 {
                len += usize::from(*input.get(ip).ok_or("back reference past the end")?);
                ip += 1;
            }
            len += 2;
            let low = usize::from(*input.get(ip).ok_or("back reference past the end")?);
            ip += 1;
            let distance = ((ctrl & 0x1f) << 8) + low + 1;
            if distance > out.len() {
                return Err("back reference before the start");
            }
            if out.len() + len > output_len {
                return Err("more data than announced");
            }
            let start = out.len() - distance;
            for k in 0..len {
                let byte = out[start + k];
                out.push(byte);
            }
        }
    }
    if out.len() != output_len {
        return Err("less data than announced");
    }
    Ok(out)
}

pub(super) fn parse(bytes: &[u8], path: &Path) -> Result<Raw, InputError> {
    let header = parse_header(bytes, path)?;
    let has_normals = ["normal_x", "normal_y", "normal_z"]
        .iter()
        .all(|n| header.locate(n).is_some());
    let data = &bytes[header.data_start..];
    let mut values: Vec<[f64; 6]> = Vec::new();
    match header.encoding {
        Encoding::Ascii => {
            let columns: usize = header.fields.iter().map(|f| f.count).sum();
            let index = |name: &str| header.token_index(name);
            let wanted: Vec<Option<usize>> = ["x", "y", "z", "normal_x", "normal_y", "normal_z"]
                .iter()
                .map(|n| index(n))
                .collect();
            let text = String::from_utf8_lossy(data);
            let mut line_number = header.data_line - 1;
            for line in text.lines() {
                line_number += 1;
                let line = line.trim();
                if line.is_empty() {
                    continue;
                }
                if values.len() == header.points {
                    break;
                }
                let tokens: Vec<&str> = line.split_whitespace().collect();
                if tokens.len() != columns && cut_mid_line(bytes, line_number) {
                    return Err(truncated(
                        path,
                        format!("the file ends in the middle of line {line_number}"),
                    ));
                }
                if tokens.len() != columns {
                    return Err(parse_error(
                        path,
                        Format::Pcd,
                        Some(line_number),
                        format!("expected {columns} values, found {}", tokens.len()),
                    ));
                }
                let mut row = [0.0f64; 6];
                for (slot, w) in row.iter_mut().zip(&wanted) {
                    if let Some(w) = *w {
                        *slot = tokens[w].parse::<f64>().map_err(|_| {
                            parse_error(
                                path,
                                Format::Pcd,
                                Some(line_number),
                                format!("{:?} is not a number", tokens[w]),
                            )
                        })?;
                    }
                }
                values.push(row);
            }
            if values.len() < header.points {
                return Err(truncated(
                    path,
                    format!(
                        "POINTS says {} but the data has {} rows",
                        header.points,
                        values.len()
                    ),
                ));
            }
        }
        Encoding::Binary | Encoding::BinaryCompressed => {
            let record = header.record_bytes();
            let needed = record.checked_mul(header.points).ok_or_else(|| {
                parse_error(path, Format::Pcd, None, "POINTS is impossibly large")
            })?;
            let rows: std::borrow::Cow<'_, [u8]> = if header.encoding == Encoding::Binary {
                if data.len() < needed {
                    return Err(truncated(
                        path,
                        format!(
                            "{} points of {record} bytes need {needed} bytes of data, the file has {}",
                            header.points,
                            data.len()
                        ),
                    ));
                }
                std::borrow::Cow::Borrowed(&data[..needed])
            } else {
                let word = |k: usize| {
                    data.get(4 * k..4 * k + 4)
                        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
                };
                let (Some(compressed), Some(uncompressed)) = (word(0), word(1)) else {
                    return Err(truncated(
                        path,
                        "no binary_compressed size words after DATA",
                    ));
                };
                if uncompressed != needed {
                    return Err(parse_error(
                        path,
                        Format::Pcd,
                        None,
                        format!(
                            "compressed data unpacks to {uncompressed} bytes, {needed} expected"
                        ),
                    ));
                }
                let Some(packed) = data.get(8..8 + compressed) else {
                    return Err(truncated(
                        path,
                        format!(
                            "{compressed} compressed bytes announced, {} present",
                            data.len().saturating_sub(8)
                        ),
                    ));
                };
                let columns = lzf_decompress(packed, uncompressed).map_err(|m| {
                    parse_error(path, Format::Pcd, None, format!("bad LZF data: {m}"))
                })?;
                // Field-major (all x, then all y, ...) to record-major.
                let mut rows = vec![0u8; needed];
                let mut column_start = 0;
                let mut field_offset = 0;
                for f in &header.fields {
                    let width = f.size * f.count;
                    for i in 0..header.points {
                        let src = column_start + i * width;
                        let dst = i * record + field_offset;
                        rows[dst..dst + width].copy_from_slice(&columns[src..src + width]);
                    }
                    column_start += width * header.points;
                    field_offset += width;
                }
                std::borrow::Cow::Owned(rows)
            };
            let wanted: Vec<Option<(usize, &Field)>> =
                ["x", "y", "z", "normal_x", "normal_y", "normal_z"]
                    .iter()
                    .map(|n| header.locate(n))
                    .collect();
            values.reserve(header.points);
            for r in rows.chunks_exact(record) {
                let mut row = [0.0f64; 6];
                for (slot, w) in row.iter_mut().zip(&wanted) {
                    if let Some((offset, field)) = w {
                        *slot = read_value(r, *offset, field);
                    }
                }
                values.push(row);
            }
        }
    }
    let mut points = Vec::with_capacity(values.len());
    let mut normals = Vec::with_capacity(values.len());
    let mut dropped = 0usize;
    for row in &values {
        if row[..3].iter().any(|v| v.is_nan()) {
            dropped += 1;
            continue;
        }
        points.push(Point3::new(row[0] as f32, row[1] as f32, row[2] as f32));
        normals.push(Vector3::new(row[3] as f32, row[4] as f32, row[5] as f32));
    }
    if dropped > 0 {
        tracing::warn!(path = %path.display(), dropped, "PCD points with NaN coordinates (no measurement) dropped");
    }
    Ok(Raw::Cloud {
        points,
        normals: has_normals.then_some(normals),
    })
}

#[cfg(test)]
mod tests {
    use super::lzf_decompress;

    #[test]
    fn lzf_literals_and_back_references() {
        // "abcabcabc": literal "abc" (ctrl 2), then a back reference of length 6 at distance 3:
        // ctrl = ((6 - 2) << 5) | ((3 - 1) >> 8), low byte = (3 - 1) & 0xff.
        let packed = [2u8, b'a', b'b', b'c', 4 << 5, 2];
        assert_eq!(lzf_decompress(&packed, 9).unwrap(), b"abcabcabc");
        assert!(lzf_decompress(&packed, 8).is_err());
        assert!(lzf_decompress(&[4 << 5, 200], 9).is_err());
        assert!(lzf_decompress(&[5, b'a'], 6).is_err());
    }
}
