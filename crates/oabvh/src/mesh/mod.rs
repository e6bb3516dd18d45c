//! Triangle meshes: positions and triangles in file order, and generated test scenes.

mod generate;
mod obj;
mod ply;
mod scenes;

pub use generate::{clutter_room, corrugated_roof, random_soup, uv_sphere, RoofParams};
pub use scenes::{box_forest, city, machine_parts};

use crate::error::{Error, InputError};
use crate::geom::Aabb;
use glam::Vec3;
use std::path::Path;

/// The teapot (Martin Newell, 1975; public domain), embedded as the default mesh.
const EMBEDDED_TEAPOT: &str = include_str!("../../assets/teapot.obj");

/// An indexed triangle mesh. Triangle `i` is `triangles[i]`: triangles are numbered in
/// file order, a polygon of k corners v0 … v(k−1) split into the fan (v0, vi, vi+1).
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Vertex positions, all finite.
    pub positions: Vec<Vec3>,
    /// Vertex indices of each triangle, all `< positions.len()`.
    pub triangles: Vec<[u32; 3]>,
    /// Where the mesh came from (a path or a generator's name), for messages.
    pub name: String,
}

impl Mesh {
    /// Builds a mesh from positions and triangles, checking that it is usable: at least one
    /// triangle, every index in range, every coordinate finite.
    pub fn new(
        name: impl Into<String>,
        positions: Vec<Vec3>,
        triangles: Vec<[u32; 3]>,
    ) -> Result<Self, Error> {
        let mesh = Self {
            positions,
            triangles,
            name: name.into(),
        };
        mesh.check()?;
        Ok(mesh)
    }

    /// Loads a `.obj` or `.ply` file, chosen by extension.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, Error> {
        Self::read(path.as_ref()).map_err(Error::from)
    }

    fn read(path: &Path) -> Result<Self, InputError> {
        let name = path.display().to_string();
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        let mesh = match ext.as_deref() {
            Some("obj") => {
                let bytes =
                    std::fs::read(path).map_err(|e| InputError::file(&name, e.to_string()))?;
                obj::parse(&name, &bytes)?
            }
            Some("ply") => {
                let file = std::fs::File::open(path)
                    .map_err(|e| InputError::file(&name, e.to_string()))?;
                let len = file.metadata().map(|m| m.len()).unwrap_or(u64::MAX);
                ply::parse(&name, std::io::BufReader::new(file), len)?
            }
            _ => {
                return Err(InputError::file(
                    &name,
                    "unknown mesh format (expected a .obj or .ply file)",
                ))
            }
        };
        mesh.check()?;
        Ok(mesh)
    }

    /// Parses Wavefront OBJ text; `name` is used in error messages.
    pub fn from_obj_bytes(name: &str, bytes: &[u8]) -> Result<Self, Error> {
        let mesh = obj::parse(name, bytes)?;
        mesh.check()?;
        Ok(mesh)
    }

    /// Parses a PLY file (ASCII or binary) from memory; `name` is used in error messages.
    pub fn from_ply_bytes(name: &str, bytes: &[u8]) -> Result<Self, Error> {
        let mesh = ply::parse(name, std::io::Cursor::new(bytes), bytes.len() as u64)?;
        mesh.check()?;
        Ok(mesh)
    }

    /// The mesh embedded in the library: the Utah teapot (992 triangles, public domain).
    pub fn embedded() -> Self {
        Self::from_obj_bytes("<embedded teapot>", EMBEDDED_TEAPOT.as_bytes())
            .expect("the embedded teapot parses")
    }

    /// Writes the mesh as Wavefront OBJ: one `v` line per position and one `f` line per
    /// triangle, in order, so that [`Mesh::load`] reads back the same triangles with the
    /// same numbers. Coordinates are written in the shortest form that reads back exactly.
    pub fn write_obj(&self, mut out: impl std::io::Write) -> std::io::Result<()> {
        let name = self.name.replace(['\n', '\r'], " ");
        writeln!(out, "# {name} ({} triangles)", self.len())?;
        for p in &self.positions {
            writeln!(out, "v {} {} {}", p.x, p.y, p.z)?;
        }
        for [a, b, c] in &self.triangles {
            writeln!(out, "f {} {} {}", a + 1, b + 1, c + 1)?;
        }
        Ok(())
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// True when the mesh has no triangles (a checked mesh never is).
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// The three corners of triangle `i`.
    #[inline]
    pub fn triangle(&self, i: usize) -> [Vec3; 3] {
        let [a, b, c] = self.triangles[i];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// The axis aligned bounding box of all vertices used by triangles.
    pub fn bounds(&self) -> Aabb {
        let mut b = Aabb::EMPTY;
        for t in &self.triangles {
            for &v in t {
                b.grow(self.positions[v as usize]);
            }
        }
        b
    }

    fn check(&self) -> Result<(), InputError> {
        if self.triangles.is_empty() {
            return Err(InputError::file(&self.name, "the mesh has no triangles"));
        }
        if self.triangles.len() > u32::MAX as usize / 2 {
            return Err(InputError::file(
                &self.name,
                "too many triangles (at most 2^31)",
            ));
        }
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(InputError::element(
                &self.name,
                "vertex",
                i,
                format!("coordinate is not finite: {:?}", self.positions[i]),
            ));
        }
        let n = self.positions.len();
        if let Some(i) = self
            .triangles
            .iter()
            .position(|t| t.iter().any(|&v| v as usize >= n))
        {
            return Err(InputError::element(
                &self.name,
                "triangle",
                i,
                format!(
                    "vertex index out of range: {:?} with {} vertices",
                    self.triangles[i], n
                ),
            ));
        }
        Ok(())
    }
}

/// A triangle ready for the watertight test: unchanged, or, when it has zero area,
/// collapsed onto its first corner so that no ray ever hits it (a degenerate triangle
/// keeps its number and is never hit).
pub(crate) fn prepared_triangle(t: [Vec3; 3]) -> [Vec3; 3] {
    if crate::geom::is_degenerate(&t) {
        [t[0]; 3]
    } else {
        t
    }
}

impl Mesh {
    /// All triangles in file order, prepared for the watertight test.
    pub fn prepared_triangles(&self) -> Vec<[Vec3; 3]> {
        (0..self.len())
            .map(|i| prepared_triangle(self.triangle(i)))
            .collect()
    }
}
