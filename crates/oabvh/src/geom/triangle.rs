//! The watertight ray–triangle test of Woop, Benthin and Wald (JCGT 2013): the ray is
//! sheared so that it runs along +z from the origin; edge functions are evaluated in 2D and
//! redone in double precision when one is exactly zero, so no ray slips through a shared
//! edge or vertex.

use super::ray::PreparedRay;
use glam::Vec3;

/// Whether a triangle has zero area (exactly, from its f32 corners). Such triangles keep
/// their numbers but are never hit (docs/formats.md).
pub fn is_degenerate(t: &[Vec3; 3]) -> bool {
    let d = |v: Vec3| v.as_dvec3();
    let n = (d(t[1]) - d(t[0])).cross(d(t[2]) - d(t[0]));
    n == glam::DVec3::ZERO
}

/// Distance to the intersection of `ray` and triangle `v` if `tmin < t < tmax`.
/// Both faces count. A degenerate triangle stored as one point three times (as
/// `Bvh::triangles` holds it) gives zero edge functions and never hits.
#[inline]
pub fn intersect_triangle(ray: &PreparedRay, v: &[Vec3; 3], tmax: f32) -> Option<f32> {
    let [kx, ky, kz] = ray.k;
    let s = ray.shear;
    // Corner minus origin on the permuted axes, then sheared: x' = p[kx] − s.x·p[kz].
    let sheared = |p: &Vec3| {
        let p = p.as_ref();
        let (x, y, z) = (p[kx] - ray.ok[0], p[ky] - ray.ok[1], p[kz] - ray.ok[2]);
        (x - s.x * z, y - s.y * z, s.z * z)
    };
    let (ax, ay, az) = sheared(&v[0]);
    let (bx, by, bz) = sheared(&v[1]);
    let (cx, cy, cz) = sheared(&v[2]);
    let mut u = cx * by - cy * bx;
    let mut vv = ax * cy - ay * cx;
    let mut w = bx * ay - by * ax;
    if u == 0.0 || vv == 0.0 || w == 0.0 {
        let (ax, ay, bx, by, cx, cy) = (
            ax as f64, ay as f64, bx as f64, by as f64, cx as f64, cy as f64,
        );
        u = (cx * by - cy * bx) as f32;
        vv = (ax * cy - ay * cx) as f32;
        w = (bx * ay - by * ax) as f32;
    }
    if (u < 0.0 || vv < 0.0 || w < 0.0) && (u > 0.0 || vv > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + vv + w;
    if det == 0.0 {
        return None;
    }
    let t = (u * az + vv * bz + w * cz) / det;
    if t > ray.ray.tmin && t < tmax {
        Some(t)
    } else {
        None
    }
}
