//! STL, binary and ascii, through `stl_io`.
//!
//! Binary or ascii is decided by the size: a binary STL is exactly 84 + 50 × (its triangle count)
//! bytes, whatever its 80-byte header says (many binary files start with "solid" too). The header
//! is cleared before `stl_io` sees the data, so its ascii probe cannot misfire. A triangle whose
//! stored facet normal disagrees with its vertex order is flipped to match the facet normal.

use super::{Format, InputError, Raw, parse_error, truncated};
use crate::object::TriMesh;
use nalgebra::{Point3, Vector3};
use std::io::Cursor;
use std::path::Path;

const HEADER_BYTES: usize = 84;
const TRIANGLE_BYTES: u64 = 50;

fn announced_triangles(bytes: &[u8]) -> Option<u64> {
    let count = bytes.get(80..84)?;
    Some(u64::from(u32::from_le_bytes([
        count[0], count[1], count[2], count[3],
    ])))
}

/// True when the size matches the binary layout exactly.
pub(super) fn is_binary(bytes: &[u8]) -> bool {
    announced_triangles(bytes)
        .is_some_and(|n| n > 0 && HEADER_BYTES as u64 + TRIANGLE_BYTES * n == bytes.len() as u64)
}

/// True when the file starts like an ascii STL ("solid", then text with a facet or the end).
pub(super) fn looks_ascii(bytes: &[u8]) -> bool {
    let head = &bytes[..bytes.len().min(1024)];
    if head.contains(&0) {
        return false;
    }
    let text = String::from_utf8_lossy(head);
    let text = text.trim_start();
    text.starts_with("solid") && (text.contains("facet") || text.contains("endsolid"))
}

pub(super) fn parse(bytes: &[u8], path: &Path) -> Result<Raw, InputError> {
    let binary = if is_binary(bytes) {
        true
    } else if looks_ascii(bytes) {
        false
    } else {
        match announced_triangles(bytes) {
            None => {
                return Err(truncated(
                    path,
                    format!(
                        "{} bytes is shorter than the {HEADER_BYTES}-byte header of a binary STL, and it is not an ascii STL",
                        bytes.len()
                    ),
                ));
            }
            Some(n) => {
                let expected = HEADER_BYTES as u64 + TRIANGLE_BYTES * n;
                let found = bytes.len() as u64;
                if found < expected {
                    return Err(truncated(
                        path,
                        format!(
                            "the binary STL header announces {n} triangles ({expected} bytes) but the file has {found} bytes"
                        ),
                    ));
                }
                if n == 0 {
                    return Err(InputError::DegenerateMesh {
                        path: path.to_path_buf(),
                        triangles: 0,
                    });
                }
                tracing::warn!(
                    path = %path.display(),
                    extra_bytes = found - expected,
                    "binary STL has bytes after its {n} triangles; ignoring them"
                );
                true
            }
        }
    };
    let indexed = if binary {
        let used =
            HEADER_BYTES + (TRIANGLE_BYTES * announced_triangles(bytes).unwrap_or(0)) as usize;
        let mut data = bytes[..used.min(bytes.len())].to_vec();
        data[..80].fill(0);
        stl_io::read_stl(&mut Cursor::new(data))
    } else {
        stl_io::read_stl(&mut Cursor::new(bytes))
    }
    .map_err(|e| {
        if e.kind() == std::io::ErrorKind::UnexpectedEof {
            truncated(path, format!("the STL data ends early ({e})"))
        } else {
            parse_error(path, Format::Stl, None, e.to_string())
        }
    })?;

    let vertices: Vec<Point3<f32>> = indexed
        .vertices
        .iter()
        .map(|v| Point3::new(v.0[0], v.0[1], v.0[2]))
        .collect();
    let mut triangles = Vec::with_capacity(indexed.faces.len());
    for (i, face) in indexed.faces.iter().enumerate() {
        let mut t = [0u32; 3];
        for (slot, &v) in t.iter_mut().zip(&face.vertices) {
            *slot = u32::try_from(v)
                .ok()
                .filter(|&v| (v as usize) < vertices.len())
                .ok_or_else(|| {
                    parse_error(
                        path,
                        Format::Stl,
                        None,
                        format!("facet {i} has a bad vertex index"),
                    )
                })?;
        }
        let stored = Vector3::new(face.normal.0[0], face.normal.0[1], face.normal.0[2]);
        let [a, b, c] = t.map(|k| vertices[k as usize]);
        let winding = (b - a).cross(&(c - a));
        if stored.iter().all(|x| x.is_finite()) && stored.dot(&winding) < 0.0 {
            t.swap(1, 2);
        }
        triangles.push(t);
    }
    if triangles.is_empty() {
        return Err(InputError::DegenerateMesh {
            path: path.to_path_buf(),
            triangles: 0,
        });
    }
    Ok(Raw::Mesh(TriMesh {
        vertices,
        triangles,
    }))
}
