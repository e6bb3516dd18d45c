//! PLY (ASCII and binary) through the `ply-rs-bw` crate, parsed straight into small
//! structs. The crate caps its preallocation, so a header that promises billions of
//! elements costs only what the file really holds before it ends.

use super::Mesh;
use crate::error::InputError;
use glam::Vec3;
use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    BeginList, ElementDef, Property, PropertyAccess, PropertyAccessResult, PropertyType,
};
use std::io::BufRead;

#[derive(Default)]
struct Vertex([f32; 3]);

impl Vertex {
    fn slot(name: &str) -> Option<usize> {
        match name {
            "x" => Some(0),
            "y" => Some(1),
            "z" => Some(2),
            _ => None,
        }
    }
}

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Self::default()
    }
    fn set_float(&mut self, name: &str, value: f32) -> PropertyAccessResult {
        match Self::slot(name) {
            Some(i) => {
                self.0[i] = value;
                PropertyAccessResult::Set
            }
            None => PropertyAccessResult::Ignored,
        }
    }
    fn set_double(&mut self, name: &str, value: f64) -> PropertyAccessResult {
        self.set_float(name, value as f32)
    }
    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        match Self::slot(name) {
            Some(i) => match property.to_f32_lossy() {
                Some(v) => {
                    self.0[i] = v;
                    PropertyAccessResult::Set
                }
                None => PropertyAccessResult::UnsupportedType,
            },
            None => PropertyAccessResult::Ignored,
        }
    }
}

#[derive(Default)]
struct Face {
    signed: Vec<i32>,
    unsigned: Vec<u32>,
    other: Option<Option<Vec<u32>>>,
}

fn is_index_list(name: &str) -> bool {
    name == "vertex_indices" || name == "vertex_index"
}

impl Face {
    /// The face's indices, or None if one is negative.
    fn indices(&self) -> Option<Vec<u32>> {
        if let Some(o) = &self.other {
            return o.clone();
        }
        if !self.unsigned.is_empty() {
            return Some(self.unsigned.clone());
        }
        self.signed.iter().map(|&i| u32::try_from(i).ok()).collect()
    }
}

impl PropertyAccess for Face {
    fn new() -> Self {
        Self::default()
    }
    fn begin_list_int(&mut self, name: &str, _len: usize) -> BeginList<'_, i32> {
        if is_index_list(name) {
            BeginList::Fill(&mut self.signed)
        } else {
            BeginList::UseSetter
        }
    }
    fn begin_list_uint(&mut self, name: &str, _len: usize) -> BeginList<'_, u32> {
        if is_index_list(name) {
            BeginList::Fill(&mut self.unsigned)
        } else {
            BeginList::UseSetter
        }
    }
    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        if is_index_list(name) {
            self.other = Some(property.to_u32_list());
            PropertyAccessResult::Set
        } else {
            PropertyAccessResult::Ignored
        }
    }
}

/// Elements other than vertices and faces are read and dropped.
struct Ignore;
impl PropertyAccess for Ignore {
    fn new() -> Self {
        Ignore
    }
}

fn has_scalar(e: &ElementDef, name: &str) -> bool {
    e.properties
        .get(name)
        .is_some_and(|p| matches!(p.data_type, PropertyType::Scalar(_)))
}

pub(super) fn parse<R: BufRead>(name: &str, source: R, file_len: u64) -> Result<Mesh, InputError> {
    let mut reader = Reader::new(source);
    let err = |e: ply_rs_bw::parser::ParseError| {
        let msg = e.to_string();
        match e.line() {
            Some(l) => {
                // The crate prefixes "Line N: "; keep the line in our location instead.
                let msg = msg
                    .split_once(": ")
                    .map(|(_, m)| m.to_string())
                    .unwrap_or(msg);
                InputError::line(name, l, msg)
            }
            None => InputError::file(name, msg),
        }
    };
    let header = Parser::<Vertex>::new()
        .read_header(&mut reader)
        .map_err(err)?;

    // Reject counts no file of this size could hold before reading anything: every
    // element takes at least one byte (ASCII: at least a digit or a newline).
    let total: u128 = header.elements.values().map(|e| e.count as u128).sum();
    if total > file_len as u128 {
        let (k, e) = header
            .elements
            .iter()
            .max_by_key(|(_, e)| e.count)
            .expect("total > 0 implies an element");
        return Err(InputError::file(
            name,
            format!(
                "header promises {} '{}' elements but the file has only {} bytes",
                e.count, k, file_len
            ),
        ));
    }

    let mut positions: Vec<Vec3> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut saw_vertex = false;
    for (key, element) in &header.elements {
        match key.as_str() {
            "vertex" => {
                for axis in ["x", "y", "z"] {
                    if !has_scalar(element, axis) {
                        return Err(InputError::file(
                            name,
                            format!("the vertex element has no scalar property '{axis}'"),
                        ));
                    }
                }
                let verts = Parser::<Vertex>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(err)?;
                positions = verts.into_iter().map(|v| Vec3::from_array(v.0)).collect();
                if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
                    return Err(InputError::element(
                        name,
                        "vertex",
                        i,
                        "coordinate is not finite",
                    ));
                }
                saw_vertex = true;
            }
            "face" => {
                if !element.properties.keys().any(|k| is_index_list(k)) {
                    return Err(InputError::file(
                        name,
                        "the face element has no 'vertex_indices' list",
                    ));
                }
                let faces = Parser::<Face>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(err)?;
                for (fi, f) in faces.iter().enumerate() {
                    let idx = f.indices().ok_or_else(|| {
                        InputError::element(name, "face", fi, "negative vertex index")
                    })?;
                    if idx.len() < 3 {
                        return Err(InputError::element(
                            name,
                            "face",
                            fi,
                            format!("face has {} vertices, needs at least 3", idx.len()),
                        ));
                    }
                    if let Some(bad) = idx
                        .iter()
                        .find(|&&v| saw_vertex && v as usize >= positions.len())
                    {
                        return Err(InputError::element(
                            name,
                            "face",
                            fi,
                            format!(
                                "vertex index {bad} out of range: the file has {} vertices",
                                positions.len()
                            ),
                        ));
                    }
                    for i in 1..idx.len() - 1 {
                        triangles.push([idx[0], idx[i], idx[i + 1]]);
                    }
                }
            }
            _ => {
                Parser::<Ignore>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(err)?;
            }
        }
    }
    if !saw_vertex {
        return Err(InputError::file(name, "the file has no vertex element"));
    }
    // Name the face whose index is out of range (the mesh check would name the triangle).
    let n = positions.len();
    if let Some(ti) = triangles
        .iter()
        .position(|t| t.iter().any(|&v| v as usize >= n))
    {
        return Err(InputError::file(
            name,
            format!(
                "triangle {ti}: vertex index out of range: {:?} with {n} vertices",
                triangles[ti]
            ),
        ));
    }
    Ok(Mesh {
        positions,
        triangles,
        name: name.to_string(),
    })
}
