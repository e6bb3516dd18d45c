//! Cameras, the standard ray sets (primary, inside, diffuse) and random test rays.

use crate::bvh::Bvh;
use crate::geom::{Aabb, Hit, Ray};
use crate::mesh::Mesh;
use crate::rng::Rng;
use glam::Vec3;
use rayon::prelude::*;

/// A pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position.
    pub eye: Vec3,
    /// Point looked at.
    pub target: Vec3,
    /// Up hint.
    pub up: Vec3,
    /// Vertical field of view in degrees.
    pub vfov_degrees: f32,
}

impl Camera {
    /// A camera from `eye` to `target` with 60° field of view and up +Y, or +Z when the
    /// view is within about 8° of vertical (docs/formats.md).
    pub fn look_at(eye: Vec3, target: Vec3) -> Self {
        let fwd = (target - eye).normalize_or(Vec3::NEG_Z);
        let up = if fwd.y.abs() > 8f32.to_radians().cos() {
            Vec3::Z
        } else {
            Vec3::Y
        };
        Self {
            eye,
            target,
            up,
            vfov_degrees: 60.0,
        }
    }

    /// The standard `primary` camera (docs/formats.md) for a mesh with bounding box `b`.
    pub fn primary(b: &Aabb) -> Self {
        let c = b.center();
        let l = b.extent().length();
        Self::look_at(c + 0.9 * l * Vec3::new(0.55, 0.35, 0.75).normalize(), c)
    }

    /// The standard `inside` camera (docs/formats.md) for a mesh with bounding box `b`.
    pub fn inside(b: &Aabb) -> Self {
        let c = b.center();
        Self::look_at(c, c + Vec3::new(1.0, -0.15, 0.3))
    }

    /// The ray through the centre of pixel (x, y) of a `w`×`h` image, row 0 at the top.
    pub fn ray(&self, x: u32, y: u32, w: u32, h: u32) -> Ray {
        let fwd = (self.target - self.eye).normalize_or(Vec3::NEG_Z);
        let right = fwd.cross(self.up).normalize_or(Vec3::X);
        let up = right.cross(fwd);
        let tan = (self.vfov_degrees.to_radians() * 0.5).tan();
        let aspect = w as f32 / h as f32;
        let px = (2.0 * (x as f32 + 0.5) / w as f32 - 1.0) * tan * aspect;
        let py = (1.0 - 2.0 * (y as f32 + 0.5) / h as f32) * tan;
        Ray::new(self.eye, (fwd + right * px + up * py).normalize())
    }

    /// All rays of a `w`×`h` image, row by row from the top.
    pub fn rays(&self, w: u32, h: u32) -> Vec<Ray> {
        (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| self.ray(x, y, w, h))
            .collect()
    }
}

/// The names of the standard ray sets.
pub const RAY_SETS: [&str; 3] = ["primary", "inside", "diffuse"];

/// A standard ray set (docs/formats.md) at `res`×`res`: `primary`, `inside` or `diffuse`
/// (which traces the other two with `bvh` to find its origins). Deterministic.
pub fn standard_rays(name: &str, mesh: &Mesh, bvh: &Bvh, res: u32) -> Option<Vec<Ray>> {
    let b = mesh.bounds();
    match name {
        "primary" => Some(Camera::primary(&b).rays(res, res)),
        "inside" => Some(Camera::inside(&b).rays(res, res)),
        "diffuse" => {
            let mut incoming = Camera::inside(&b).rays(res, res);
            incoming.extend(Camera::primary(&b).rays(res, res));
            Some(diffuse_rays(mesh, &b, &incoming, |r| bvh.intersect(r)))
        }
        _ => None,
    }
}

/// One cosine-weighted bounce from each hit of `incoming`, about the geometric normal
/// turned to face the ray, the origin lifted 1e-4·L off the surface (docs/formats.md).
pub fn diffuse_rays(
    mesh: &Mesh,
    bounds: &Aabb,
    incoming: &[Ray],
    trace: impl Fn(&Ray) -> Option<Hit> + Sync,
) -> Vec<Ray> {
    let offset = 1e-4 * bounds.extent().length();
    let hits: Vec<Option<Hit>> = incoming.par_iter().map(&trace).collect();
    let mut rng = Rng::new(0x0D1F_F05E);
    let mut out = Vec::new();
    for (r, h) in incoming.iter().zip(hits) {
        let Some(h) = h else { continue };
        let [a, b, c] = mesh.triangle(h.prim as usize);
        let mut n = (b - a).cross(c - a).normalize_or_zero();
        if n == Vec3::ZERO {
            continue;
        }
        if n.dot(r.dir) > 0.0 {
            n = -n;
        }
        let (u1, u2) = (rng.f32(), rng.f32());
        let (s, phi) = (u1.sqrt(), std::f32::consts::TAU * u2);
        let (t1, t2) = n.any_orthonormal_pair();
        let dir = (t1 * (s * phi.cos()) + t2 * (s * phi.sin()) + n * (1.0 - u1).max(0.0).sqrt())
            .normalize();
        out.push(Ray::new(r.at(h.t) + n * offset, dir));
    }
    out
}

/// `count` random rays for testing: half from random points in (and around) the bounding
/// box in random directions, half aimed from such points at random points on random
/// triangles, so many of them hit and many graze.
pub fn random_rays(mesh: &Mesh, count: usize, seed: u64) -> Vec<Ray> {
    let b = mesh.bounds();
    let c = b.center();
    let e = b.extent().max(Vec3::splat(1e-6)) * 0.75;
    let mut rng = Rng::new(seed);
    (0..count)
        .map(|i| {
            let o = c + Vec3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            ) * e;
            if i % 2 == 0 {
                Ray::new(o, rng.unit_vector())
            } else {
                let [p, q, r] = mesh.triangle(rng.below(mesh.len()));
                let (mut u, mut v) = (rng.f32(), rng.f32());
                if u + v > 1.0 {
                    (u, v) = (1.0 - u, 1.0 - v);
                }
                let target = p + (q - p) * u + (r - p) * v;
                Ray::new(o, target - o)
            }
        })
        .collect()
}
