//! Stanford PLY through `ply-rs-bw`: ascii, binary little and big endian; a mesh when it has a
//! non-empty `face` element (polygons fan-triangulated), else a point cloud with the `nx ny nz`
//! (or `normal_x normal_y normal_z`) normals when present.

use super::{Format, InputError, Raw, cut_mid_line, parse_error, truncated};
use crate::object::TriMesh;
use nalgebra::{Point3, Vector3};
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{DefaultElement, Property};
use std::path::Path;

fn scalar(element: &DefaultElement, names: &[&str]) -> Option<f32> {
    names
        .iter()
        .find_map(|n| element.get(*n))
        .and_then(Property::to_f32_lossy)
}

pub(super) fn parse(bytes: &[u8], path: &Path) -> Result<Raw, InputError> {
    if !bytes.starts_with(b"ply") {
        return Err(parse_error(
            path,
            Format::Ply,
            Some(1),
            "does not start with the magic line \"ply\"",
        ));
    }
    let mut reader = bytes;
    let ply = Parser::<DefaultElement>::new()
        .read_ply(&mut reader)
        .map_err(|e| {
            let text = e.to_string();
            let message = match e.line() {
                Some(l) => text
                    .strip_prefix(&format!("Line {l}: "))
                    .unwrap_or(&text)
                    .to_owned(),
                None => text.clone(),
            };
            if e.kind() == std::io::ErrorKind::UnexpectedEof {
                truncated(path, message)
            } else {
                match e.line() {
                    Some(l) if cut_mid_line(bytes, l) => {
                        truncated(path, format!("the file ends in the middle of line {l}"))
                    }
                    line => parse_error(path, Format::Ply, line, message),
                }
            }
        })?;
    let Some(vertex_elements) = ply.payload.get("vertex") else {
        return Err(parse_error(
            path,
            Format::Ply,
            None,
            "no \"vertex\" element",
        ));
    };
    let mut points = Vec::with_capacity(vertex_elements.len());
    let mut normals = Vec::with_capacity(vertex_elements.len());
    let mut has_normals = true;
    for (i, v) in vertex_elements.iter().enumerate() {
        let (Some(x), Some(y), Some(z)) = (scalar(v, &["x"]), scalar(v, &["y"]), scalar(v, &["z"]))
        else {
            return Err(parse_error(
                path,
                Format::Ply,
                None,
                format!("vertex {i} lacks a scalar x, y or z property"),
            ));
        };
        points.push(Point3::new(x, y, z));
        if has_normals {
            match (
                scalar(v, &["nx", "normal_x"]),
                scalar(v, &["ny", "normal_y"]),
                scalar(v, &["nz", "normal_z"]),
            ) {
                (Some(nx), Some(ny), Some(nz)) => normals.push(Vector3::new(nx, ny, nz)),
                _ => has_normals = false,
            }
        }
    }

    let faces = ply.payload.get("face").filter(|f| !f.is_empty());
    let Some(faces) = faces else {
        return Ok(Raw::Cloud {
            points,
            normals: has_normals.then_some(normals),
        });
    };
    let vertex_count = points.len();
    let mut triangles = Vec::with_capacity(faces.len());
    let mut skipped = 0usize;
    for (i, face) in faces.iter().enumerate() {
        let Some(list) = ["vertex_indices", "vertex_index"]
            .iter()
            .find_map(|n| face.get(*n))
        else {
            return Err(parse_error(
                path,
                Format::Ply,
                None,
                format!("face {i} has no vertex_indices list"),
            ));
        };
        let Some(indices) = list.to_u32_list() else {
            return Err(parse_error(
                path,
                Format::Ply,
                None,
                format!("face {i}: vertex_indices is not a list of non-negative integers"),
            ));
        };
        if let Some(&bad) = indices.iter().find(|&&k| k as usize >= vertex_count) {
            return Err(parse_error(
                path,
                Format::Ply,
                None,
                format!("face {i} uses vertex {bad}, but there are {vertex_count} vertices"),
            ));
        }
        if indices.len() < 3 {
            skipped += 1;
            continue;
        }
        for k in 1..indices.len() - 1 {
            triangles.push([indices[0], indices[k], indices[k + 1]]);
        }
    }
    if skipped > 0 {
        tracing::warn!(path = %path.display(), skipped, "PLY faces with fewer than 3 vertices ignored");
    }
    if triangles.is_empty() {
        return Err(InputError::DegenerateMesh {
            path: path.to_path_buf(),
            triangles: 0,
        });
    }
    Ok(Raw::Mesh(TriMesh {
        vertices: points,
        triangles,
    }))
}
