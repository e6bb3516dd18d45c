//! Files: `.oabvh` hierarchies and ray files.
//!
//! An `.oabvh` file (docs/formats.md) holds a hierarchy with its triangles, little
//! endian. Layout: magic `OABVH\0`, version u16 (1, or 2 with pieces), hull kind u8 (0
//! AABB, 1 OBB), a zero byte, node count u64, triangle count u64, then the nodes (first
//! u32, count u32), the hulls (AABB: min xyz, max xyz; OBB: centre xyz, three axes xyz,
//! half extents xyz; f32), the triangle numbers (u32) and the triangles' corners (9 f32
//! each). Version 2 (written where the build split triangles) then has each triangle's
//! piece (9 f32 each, [`Bvh::pieces`]). A file is read only when its length is exactly
//! what its counts imply, and is validated before use.

use crate::bvh::{Bvh, Hulls, Node};
use crate::error::{Error, InputError};
use crate::geom::{Aabb, Hit, Obb, Ray};
use glam::Vec3;
use std::path::Path;

const MAGIC: &[u8; 6] = b"OABVH\0";
/// The version of files without pieces.
const VERSION: u16 = 1;
/// The version of files with [`Bvh::pieces`] (hierarchies whose build split triangles).
const VERSION_PIECES: u16 = 2;
const HEADER: usize = 6 + 2 + 2 + 8 + 8;

fn put_f32s(out: &mut Vec<u8>, v: &[f32]) {
    for x in v {
        out.extend_from_slice(&x.to_le_bytes());
    }
}

/// Serialises a hierarchy.
pub fn to_bytes(bvh: &Bvh) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(MAGIC);
    let version = if bvh.pieces.is_empty() {
        VERSION
    } else {
        VERSION_PIECES
    };
    out.extend_from_slice(&version.to_le_bytes());
    out.push(matches!(bvh.hulls, Hulls::Obb(_)) as u8);
    out.push(0);
    out.extend_from_slice(&(bvh.nodes.len() as u64).to_le_bytes());
    out.extend_from_slice(&(bvh.triangles.len() as u64).to_le_bytes());
    for n in &bvh.nodes {
        out.extend_from_slice(&n.first.to_le_bytes());
        out.extend_from_slice(&n.count.to_le_bytes());
    }
    match &bvh.hulls {
        Hulls::Aabb(h) => h.iter().for_each(|b| {
            put_f32s(
                &mut out,
                &[b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z],
            )
        }),
        Hulls::Obb(h) => h.iter().for_each(|b| {
            put_f32s(&mut out, &b.center.to_array());
            b.axes
                .iter()
                .for_each(|a| put_f32s(&mut out, &a.to_array()));
            put_f32s(&mut out, &b.half.to_array());
        }),
    }
    for p in &bvh.prim_ids {
        out.extend_from_slice(&p.to_le_bytes());
    }
    for t in bvh.triangles.iter().chain(&bvh.pieces) {
        t.iter().for_each(|v| put_f32s(&mut out, &v.to_array()));
    }
    out
}

/// Writes a hierarchy to a file.
pub fn save(bvh: &Bvh, path: impl AsRef<Path>) -> Result<(), Error> {
    let path = path.as_ref();
    std::fs::write(path, to_bytes(bvh))
        .map_err(|e| InputError::file(path.display().to_string(), e.to_string()).into())
}

/// Reads a hierarchy from a file and validates it.
pub fn load(path: impl AsRef<Path>) -> Result<Bvh, Error> {
    let path = path.as_ref();
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| InputError::file(&name, e.to_string()))?;
    from_bytes(&name, &bytes)
}

struct Cursor<'a>(&'a [u8]);

impl Cursor<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let (a, b) = self.0.split_at(N);
        self.0 = b;
        a.try_into().expect("length checked before reading")
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn f32(&mut self) -> f32 {
        f32::from_le_bytes(self.take())
    }
    fn vec3(&mut self) -> Vec3 {
        Vec3::new(self.f32(), self.f32(), self.f32())
    }
}

/// Parses and validates a serialised hierarchy; `name` is used in errors.
pub fn from_bytes(name: &str, bytes: &[u8]) -> Result<Bvh, Error> {
    parse(name, bytes).map_err(Error::from)
}

fn parse(name: &str, bytes: &[u8]) -> Result<Bvh, InputError> {
    if bytes.len() < HEADER || &bytes[..6] != MAGIC {
        return Err(InputError::file(name, "not an .oabvh file (bad magic)"));
    }
    let version = u16::from_le_bytes([bytes[6], bytes[7]]);
    if version != VERSION && version != VERSION_PIECES {
        return Err(InputError::file(
            name,
            format!(
                "unsupported .oabvh version {version} (expected {VERSION} or {VERSION_PIECES})"
            ),
        ));
    }
    let tri_bytes: u64 = if version == VERSION_PIECES {
        4 + 72
    } else {
        4 + 36
    };
    let obb = match bytes[8] {
        0 => false,
        1 => true,
        k => return Err(InputError::file(name, format!("unknown hull kind {k}"))),
    };
    let nn = u64::from_le_bytes(bytes[10..18].try_into().expect("8 bytes"));
    let nt = u64::from_le_bytes(bytes[18..26].try_into().expect("8 bytes"));
    let hull_bytes: u64 = if obb { 15 * 4 } else { 6 * 4 };
    let expect = nn
        .checked_mul(8 + hull_bytes)
        .and_then(|a| nt.checked_mul(tri_bytes).and_then(|b| a.checked_add(b)))
        .and_then(|a| a.checked_add(HEADER as u64));
    if expect != Some(bytes.len() as u64) {
        return Err(InputError::file(
            name,
            format!("the header promises {nn} nodes and {nt} triangles, which do not fit the file's {} bytes", bytes.len()),
        ));
    }
    let (nn, nt) = (nn as usize, nt as usize);
    let mut c = Cursor(&bytes[HEADER..]);
    let nodes: Vec<Node> = (0..nn)
        .map(|_| Node {
            first: c.u32(),
            count: c.u32(),
        })
        .collect();
    let hulls = if obb {
        Hulls::Obb(
            (0..nn)
                .map(|_| Obb {
                    center: c.vec3(),
                    axes: [c.vec3(), c.vec3(), c.vec3()],
                    half: c.vec3(),
                })
                .collect(),
        )
    } else {
        Hulls::Aabb(
            (0..nn)
                .map(|_| Aabb {
                    min: c.vec3(),
                    max: c.vec3(),
                })
                .collect(),
        )
    };
    let prim_ids: Vec<u32> = (0..nt).map(|_| c.u32()).collect();
    let triangles: Vec<[Vec3; 3]> = (0..nt).map(|_| [c.vec3(), c.vec3(), c.vec3()]).collect();
    let pieces: Vec<[Vec3; 3]> = match version {
        VERSION_PIECES => (0..nt).map(|_| [c.vec3(), c.vec3(), c.vec3()]).collect(),
        _ => Vec::new(),
    };
    if triangles.iter().flatten().any(|v| !v.is_finite()) {
        return Err(InputError::file(name, "a triangle corner is not finite"));
    }
    if pieces.iter().flatten().any(|v| !v.is_finite()) {
        return Err(InputError::file(name, "a piece corner is not finite"));
    }
    let bounds = Aabb::from_points(triangles.iter().flatten());
    let bvh = Bvh {
        nodes,
        hulls,
        prim_ids,
        triangles,
        bounds,
        pieces,
    };
    bvh.validate_self()
        .map_err(|e| InputError::file(name, e.to_string()))?;
    Ok(bvh)
}

/// Parses a ray file: `ox oy oz dx dy dz [tmin tmax]` per line (tmin and tmax default to
/// 0 and infinity), blank lines and `#` comments ignored; `file` names it in errors.
pub fn parse_rays(file: &str, text: &str) -> Result<Vec<Ray>, Error> {
    parse_ray_lines(file, text).map_err(Error::from)
}

fn parse_ray_lines(file: &str, text: &str) -> Result<Vec<Ray>, InputError> {
    let mut rays = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let vals: Result<Vec<f32>, _> = line
            .split_ascii_whitespace()
            .map(str::parse::<f32>)
            .collect();
        let vals =
            vals.map_err(|_| InputError::line(file, i + 1, format!("not a number in '{line}'")))?;
        if vals.len() != 6 && vals.len() != 8 {
            return Err(InputError::line(
                file,
                i + 1,
                format!(
                    "expected 6 or 8 numbers (ox oy oz dx dy dz [tmin tmax]), found {}",
                    vals.len()
                ),
            ));
        }
        let mut r = Ray::new(
            Vec3::new(vals[0], vals[1], vals[2]),
            Vec3::new(vals[3], vals[4], vals[5]),
        );
        if vals.len() == 8 {
            r.tmin = vals[6];
            r.tmax = vals[7];
        }
        if !r.origin.is_finite() || !r.dir.is_finite() || r.tmin.is_nan() || r.tmax.is_nan() {
            return Err(InputError::line(
                file,
                i + 1,
                "origin and direction must be finite, tmin and tmax numbers",
            ));
        }
        if r.dir == Vec3::ZERO {
            return Err(InputError::line(file, i + 1, "direction is zero"));
        }
        rays.push(r);
    }
    Ok(rays)
}

/// Formats one line of a hit file: `PRIM T`, or `-1 inf` for a miss.
pub fn format_hit(h: Option<Hit>) -> String {
    match h {
        Some(h) => format!("{} {:e}", h.prim, h.t),
        None => "-1 inf".to_string(),
    }
}
