//! A strict Wavefront OBJ reader for positions and faces.
//!
//! Written by hand rather than with tobj: tobj groups faces by object and material, which
//! can reorder triangles relative to the file, and its errors carry no line numbers. Here
//! every triangle keeps its file order (the numbering of docs/formats.md) and every
//! error names its line.

use super::Mesh;
use crate::error::InputError;
use glam::Vec3;

pub(super) fn parse(name: &str, bytes: &[u8]) -> Result<Mesh, InputError> {
    let mut positions: Vec<Vec3> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    // Positive indices may point forward in some exporters' files; they are checked once
    // the whole file is read, against the line of the largest one.
    let mut max_index: (usize, usize) = (0, 0);
    let mut face: Vec<u32> = Vec::new();

    for (line_no, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line_no = line_no + 1;
        let line = std::str::from_utf8(raw)
            .map_err(|_| InputError::line(name, line_no, "line is not valid UTF-8"))?;
        let line = line.split('#').next().unwrap_or("").trim();
        let mut words = line.split_ascii_whitespace();
        let Some(keyword) = words.next() else {
            continue;
        };
        match keyword {
            "v" => {
                let mut xyz = [0f32; 3];
                for (k, c) in xyz.iter_mut().enumerate() {
                    let w = words.next().ok_or_else(|| {
                        InputError::line(
                            name,
                            line_no,
                            format!("vertex has {k} coordinates, needs 3"),
                        )
                    })?;
                    *c = w.parse::<f32>().map_err(|_| {
                        InputError::line(name, line_no, format!("bad vertex coordinate '{w}'"))
                    })?;
                    if !c.is_finite() {
                        return Err(InputError::line(
                            name,
                            line_no,
                            format!("vertex coordinate '{w}' is not finite"),
                        ));
                    }
                }
                positions.push(Vec3::from_array(xyz));
            }
            "f" => {
                face.clear();
                for w in words {
                    let first = w.split('/').next().unwrap_or("");
                    let idx: i64 = first.parse().map_err(|_| {
                        InputError::line(name, line_no, format!("bad face vertex '{w}'"))
                    })?;
                    let resolved = if idx > 0 {
                        let i = (idx - 1) as usize;
                        if i >= u32::MAX as usize {
                            return Err(InputError::line(
                                name,
                                line_no,
                                format!("face index {idx} is too large"),
                            ));
                        }
                        if i >= max_index.0 {
                            max_index = (i + 1, line_no);
                        }
                        i
                    } else if idx < 0 {
                        let back = idx.unsigned_abs() as usize;
                        if back > positions.len() {
                            return Err(InputError::line(
                                name,
                                line_no,
                                format!(
                                    "face index {idx} points before the first vertex ({} read so far)",
                                    positions.len()
                                ),
                            ));
                        }
                        positions.len() - back
                    } else {
                        return Err(InputError::line(
                            name,
                            line_no,
                            "face index 0 (OBJ counts from 1)",
                        ));
                    };
                    face.push(resolved as u32);
                }
                if face.len() < 3 {
                    return Err(InputError::line(
                        name,
                        line_no,
                        format!("face has {} vertices, needs at least 3", face.len()),
                    ));
                }
                for i in 1..face.len() - 1 {
                    triangles.push([face[0], face[i], face[i + 1]]);
                }
            }
            // Everything else (normals, texture coordinates, groups, materials, smoothing,
            // lines, points, free-form geometry) carries no triangles and is skipped.
            _ => {}
        }
    }
    if max_index.0 > positions.len() {
        return Err(InputError::line(
            name,
            max_index.1,
            format!(
                "face index {} is out of range: the file has {} vertices",
                max_index.0,
                positions.len()
            ),
        ));
    }
    Ok(Mesh {
        positions,
        triangles,
        name: name.to_string(),
    })
}
