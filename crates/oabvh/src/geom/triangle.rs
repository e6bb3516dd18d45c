//! The watertight ray–triangle test of Woop, Benthin and Wald (JCGT 2013): the ray is
//! sheared so that it runs along +z from the origin; edge functions are evaluated in 2D and
//! redone in double precision when one is exactly zero, so no ray slips through a shared
//! edge or vertex.

use super::ray::PreparedRay;
use glam::Vec3;

/// Whether a triangle has zero area (exactly, from its f32 corners). Such triangles keep
/// their numbers but are never hit (SPEC.md).
pub fn is_degenerate(t: &[Vec3; 3]) -> bool {
    let d = |v: Vec3| v.as_dvec3();
    let n = (d(t[1]) - d(t[0])).cross(d(t[2]) - d(t[0]));
    n == glam::DVec3::ZERO
}

/// Distance to the intersection of `ray` and triangle `v` if `tmin < t < tmax`.
/// Both faces count. A degenerate triangle stored as one point three times (see
/// `PreparedTriangles`) gives zero edge functions and never hits.
#[inline]
pub fn intersect_triangle(ray: &PreparedRay, v: &[Vec3; 3], tmax: f32) -> Option<f32> {
    let o = ray.ray.origin;
    let a = v[0] - o;
    let b = v[1] - o;
    let c = v[2] - o;
    // Each row has at most two nonzero entries: x' = p[kx] − s.x·p[kz], bit for bit.
    let shear = |r: Vec3, p: Vec3| p.x * r.x + p.y * r.y + p.z * r.z;
    let (ax, ay) = (shear(ray.sx, a), shear(ray.sy, a));
    let (bx, by) = (shear(ray.sx, b), shear(ray.sy, b));
    let (cx, cy) = (shear(ray.sx, c), shear(ray.sy, c));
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
    let (az, bz, cz) = (shear(ray.sz, a), shear(ray.sz, b), shear(ray.sz, c));
    let t = (u * az + vv * bz + w * cz) / det;
    if t > ray.ray.tmin && t < tmax {
        Some(t)
    } else {
        None
    }
}
