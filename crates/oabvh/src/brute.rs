//! Brute force: every triangle tested. The answer every hierarchy must equal, and what
//! a renderer draws when it is asked to trace without one.

use crate::geom::{intersect_triangle, Hit, PreparedRay, Ray};
use crate::traverse::Counters;
use glam::Vec3;

/// The closest hit over `triangles` (prepared, in file order: index = triangle number),
/// with the same test and tie rule as the hierarchy's traversal.
pub fn brute_force_intersect(
    triangles: &[[Vec3; 3]],
    ray: &Ray,
    counters: &mut Counters,
) -> Option<Hit> {
    counters.rays += 1;
    counters.tri_tests += triangles.len() as u64;
    let r = PreparedRay::new(ray);
    let mut best: Option<Hit> = None;
    for (i, t) in triangles.iter().enumerate() {
        let tmax = best.map_or(ray.tmax, |b| b.t);
        // Strictly nearer only: with triangles in increasing order, ties keep the smaller.
        if let Some(d) = intersect_triangle(&r, t, tmax) {
            best = Some(Hit {
                prim: i as u32,
                t: d,
            });
        }
    }
    best
}
