//! Wavefront OBJ through `tobj`: every object and group of the file in one mesh, polygons
//! triangulated, materials ignored. On a parse error the offending line is located for the message.

use super::{Format, InputError, Raw, parse_error};
use crate::object::TriMesh;
use nalgebra::Point3;
use std::io::Cursor;
use std::path::Path;

pub(super) fn parse(bytes: &[u8], path: &Path) -> Result<Raw, InputError> {
    // The struct update keeps this compiling when a crate in the build enables tobj's optional
    // `merging`/`reordering` fields.
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let (models, _) = tobj::load_obj_buf(&mut Cursor::new(bytes), &options, |_| {
        // Materials do not matter for grasping; do not open other files.
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| {
        let (line, message) = locate_error(bytes);
        parse_error(
            path,
            Format::Obj,
            line,
            message.unwrap_or_else(|| e.to_string()),
        )
    })?;
    let mut mesh = TriMesh::default();
    for model in &models {
        let m = &model.mesh;
        let offset = mesh.vertices.len();
        let count = m.positions.len() / 3;
        mesh.vertices.extend(
            m.positions
                .chunks_exact(3)
                .map(|c| Point3::new(c[0], c[1], c[2])),
        );
        for (i, t) in m.indices.chunks_exact(3).enumerate() {
            if let Some(&bad) = t.iter().find(|&&v| v as usize >= count) {
                return Err(parse_error(
                    path,
                    Format::Obj,
                    None,
                    format!(
                        "model {:?}: triangle {i} uses vertex {bad}, but it has {count} vertices",
                        model.name
                    ),
                ));
            }
            let to_global = |v: u32| u32::try_from(offset + v as usize);
            match (to_global(t[0]), to_global(t[1]), to_global(t[2])) {
                (Ok(a), Ok(b), Ok(c)) => mesh.triangles.push([a, b, c]),
                _ => {
                    return Err(parse_error(path, Format::Obj, None, "too many vertices"));
                }
            }
        }
    }
    if mesh.triangles.is_empty() {
        return Err(InputError::DegenerateMesh {
            path: path.to_path_buf(),
            triangles: 0,
        });
    }
    Ok(Raw::Mesh(mesh))
}

/// Finds the first `v` or `f` line that cannot be right: a position without three numbers, or a face
/// whose index is zero, unparseable or beyond the vertices seen so far.
fn locate_error(bytes: &[u8]) -> (Option<usize>, Option<String>) {
    let text = String::from_utf8_lossy(bytes);
    let mut vertices_seen: i64 = 0;
    for (i, raw_line) in text.lines().enumerate() {
        let line = raw_line.trim();
        let mut tokens = line.split_whitespace();
        match tokens.next() {
            Some("v") => {
                let coords: Vec<&str> = tokens.collect();
                if coords.len() < 3 || coords[..3].iter().any(|c| c.parse::<f32>().is_err()) {
                    return (
                        Some(i + 1),
                        Some(format!("vertex position {line:?} needs three numbers")),
                    );
                }
                vertices_seen += 1;
            }
            Some("f") => {
                let corners: Vec<&str> = tokens.collect();
                if corners.len() < 3 {
                    return (
                        Some(i + 1),
                        Some(format!("face {line:?} needs at least three vertices")),
                    );
                }
                for corner in corners {
                    let index = corner.split('/').next().unwrap_or("");
                    let ok = index.parse::<i64>().is_ok_and(|k| {
                        (k > 0 && k <= vertices_seen) || (k < 0 && -k <= vertices_seen)
                    });
                    if !ok {
                        return (
                            Some(i + 1),
                            Some(format!(
                                "face {line:?} refers to vertex {index:?}, but {vertices_seen} vertices are defined before it"
                            )),
                        );
                    }
                }
            }
            _ => {}
        }
    }
    (None, None)
}
