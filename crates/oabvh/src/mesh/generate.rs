//! Generated meshes for tests and demos.

use super::Mesh;
use crate::rng::Rng;
use glam::{Mat3, Vec3};
use std::f32::consts::{PI, TAU};

/// A UV sphere of `stacks` × `slices` quads (poles as triangle fans).
pub fn uv_sphere(stacks: u32, slices: u32, radius: f32, center: Vec3) -> Mesh {
    let stacks = stacks.max(2);
    let slices = slices.max(3);
    let mut positions = vec![center + Vec3::Y * radius];
    for i in 1..stacks {
        let theta = PI * i as f32 / stacks as f32;
        for j in 0..slices {
            let phi = TAU * j as f32 / slices as f32;
            positions.push(
                center
                    + radius
                        * Vec3::new(
                            theta.sin() * phi.cos(),
                            theta.cos(),
                            theta.sin() * phi.sin(),
                        ),
            );
        }
    }
    positions.push(center - Vec3::Y * radius);
    let south = positions.len() as u32 - 1;
    let ring = |i: u32, j: u32| 1 + (i - 1) * slices + (j % slices);
    let mut triangles = Vec::new();
    for j in 0..slices {
        triangles.push([0, ring(1, j + 1), ring(1, j)]);
    }
    for i in 1..stacks - 1 {
        for j in 0..slices {
            let (a, b, c, d) = (
                ring(i, j),
                ring(i, j + 1),
                ring(i + 1, j + 1),
                ring(i + 1, j),
            );
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    for j in 0..slices {
        triangles.push([south, ring(stacks - 1, j), ring(stacks - 1, j + 1)]);
    }
    Mesh {
        positions,
        triangles,
        name: format!("<uv sphere {stacks}x{slices}>"),
    }
}

/// `count` random triangles with corners in a cube of side `extent`, each triangle at most
/// `size` across: overlapping, intersecting, of every orientation.
pub fn random_soup(count: usize, seed: u64, extent: f32, size: f32) -> Mesh {
    let mut rng = Rng::new(seed);
    let mut positions = Vec::with_capacity(count * 3);
    let mut triangles = Vec::with_capacity(count);
    for i in 0..count {
        let c = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * extent;
        for _ in 0..3 {
            positions.push(c + rng.unit_vector() * size * 0.5 * rng.f32());
        }
        let b = 3 * i as u32;
        triangles.push([b, b + 1, b + 2]);
    }
    Mesh {
        positions,
        triangles,
        name: format!("<random soup {count}>"),
    }
}

/// The six faces of a cube whose corner i has x, y, z from bits 0, 1, 2 of i, each as
/// its four corners in order around it.
pub(super) const CUBE_FACES: [[usize; 4]; 6] = [
    [0, 1, 3, 2],
    [4, 6, 7, 5],
    [0, 4, 5, 1],
    [2, 3, 7, 6],
    [0, 2, 6, 4],
    [1, 5, 7, 3],
];

/// A closed cubic room of side 10 (each wall two triangles) holding `count` small random
/// triangles ([`random_soup`], at most 0.8 across) and two large slanted triangles across
/// it: large triangles over small geometry, as in architectural scenes, where spatial
/// splits pay.
pub fn clutter_room(count: usize, seed: u64) -> Mesh {
    let mut m = random_soup(count, seed, 10.0, 0.8);
    let base = m.positions.len() as u32;
    let corner = |i: u32| Vec3::new((i & 1) as f32, (i >> 1 & 1) as f32, (i >> 2) as f32) * 10.0;
    m.positions.extend((0..8).map(corner));
    m.positions.extend([
        Vec3::new(0.5, 0.5, 0.5),
        Vec3::new(9.5, 4.0, 9.0),
        Vec3::new(1.0, 9.5, 6.0),
        Vec3::new(9.0, 0.5, 1.0),
        Vec3::new(0.5, 6.0, 9.5),
        Vec3::new(8.0, 9.5, 4.0),
    ]);
    for [a, b, c, d] in CUBE_FACES.map(|f| f.map(|i| i as u32)) {
        m.triangles.push([base + a, base + b, base + c]);
        m.triangles.push([base + a, base + c, base + d]);
    }
    m.triangles
        .extend([[8, 9, 10], [11, 12, 13]].map(|t| t.map(|i| base + i)));
    m.name = format!("<clutter room {count}>");
    m
}

/// Shape of a [`corrugated_roof`].
#[derive(Clone, Copy, Debug)]
pub struct RoofParams {
    /// Number of sine waves across the roof.
    pub waves: u32,
    /// Flat strips per wave.
    pub segments_per_wave: u32,
    /// Rows along the roof's length (each strip is split into this many quads).
    pub rows: u32,
    /// Length along the corrugation.
    pub length: f32,
    /// Width across the waves.
    pub width: f32,
    /// Wave amplitude.
    pub amplitude: f32,
    /// Tilt of the roof plane in degrees (about two axes, so no slope is axis aligned).
    pub tilt_degrees: f32,
}

impl Default for RoofParams {
    fn default() -> Self {
        Self {
            waves: 48,
            segments_per_wave: 8,
            rows: 6,
            length: 20.0,
            width: 12.0,
            amplitude: 0.25,
            tilt_degrees: 30.0,
        }
    }
}

/// A corrugated roof: long thin strips along sine waves, tilted. Every triangle is far
/// longer than it is wide and slanted, the case where axis aligned boxes are poor.
pub fn corrugated_roof(p: RoofParams) -> Mesh {
    let cols = p.waves.max(1) * p.segments_per_wave.max(1);
    let rows = p.rows.max(1);
    let tilt = p.tilt_degrees.to_radians();
    let rot = Mat3::from_rotation_y(0.6 * tilt) * Mat3::from_rotation_x(tilt);
    let mut positions = Vec::new();
    for r in 0..=rows {
        let y = p.length * r as f32 / rows as f32;
        for c in 0..=cols {
            let x = p.width * c as f32 / cols as f32;
            let z = p.amplitude * (TAU * p.waves as f32 * x / p.width).sin();
            positions.push(rot * Vec3::new(x, z, y));
        }
    }
    let at = |r: u32, c: u32| r * (cols + 1) + c;
    let mut triangles = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            triangles.push([at(r, c), at(r, c + 1), at(r + 1, c + 1)]);
            triangles.push([at(r, c), at(r + 1, c + 1), at(r + 1, c)]);
        }
    }
    Mesh {
        positions,
        triangles,
        name: "<corrugated roof>".to_string(),
    }
}
