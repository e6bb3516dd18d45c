//! Boxes mode: every hull the traversal would reach, without triangles and without
//! early termination. A hull's visible surface is where the ray enters it, or where it
//! leaves it when the ray starts inside.

use crate::record::{PixelRecord, MISS};
use oabvh::glam::Vec3;
use oabvh::layout::Hulls;
use oabvh::{Bvh, Ray};

/// Entry and exit distances of a ray against the slab box `[lo, hi]` in a frame where the
/// ray is `o + t·d`, with the axis of each; NaN slabs (ray in a slab plane) are ignored.
#[inline]
pub(crate) fn slab_span(o: Vec3, d: Vec3, lo: Vec3, hi: Vec3) -> (f32, u32, f32, u32) {
    let inv = Vec3::ONE / d;
    let t0 = (lo - o) * inv;
    let t1 = (hi - o) * inv;
    let (mut near, mut na) = (f32::NEG_INFINITY, 0u32);
    let (mut far, mut fa) = (f32::INFINITY, 0u32);
    for i in 0..3 {
        let (a, b) = (t0[i].min(t1[i]), t0[i].max(t1[i]));
        if a > near {
            near = a;
            na = i as u32;
        }
        if b < far {
            far = b;
            fa = i as u32;
        }
    }
    (near, na, far, fa)
}

/// The span of `ray` through node `i`'s hull.
#[inline]
fn hull_span(hulls: &Hulls, i: usize, ray: &Ray) -> (f32, u32, f32, u32) {
    match hulls {
        Hulls::Aabb(h) => slab_span(ray.origin, ray.dir, h[i].min, h[i].max),
        Hulls::Obb(h) => {
            let b = &h[i];
            let u = ray.origin - b.center;
            let [a0, a1, a2] = b.axes;
            let o = Vec3::new(a0.dot(u), a1.dot(u), a2.dot(u));
            let d = Vec3::new(a0.dot(ray.dir), a1.dot(ray.dir), a2.dot(ray.dir));
            slab_span(o, d, -b.half, b.half)
        }
    }
}

/// Traces one ray through the hulls below `root`; with `depth`, only hulls that many
/// levels below it count and are shown.
pub(crate) fn trace_boxes(bvh: &Bvh, root: u32, depth: Option<u32>, ray: &Ray) -> PixelRecord {
    let mut rec = PixelRecord::EMPTY;
    let mut stack: Vec<(u32, u32)> = Vec::with_capacity(64);
    stack.push((root, 0));
    while let Some((node, level)) = stack.pop() {
        rec.node_tests += 1;
        let (near, na, far, fa) = hull_span(&bvh.hulls, node as usize, ray);
        if !(near <= far && far > ray.tmin && near < ray.tmax) {
            continue;
        }
        let shown = depth.is_none_or(|d| d == level);
        if shown {
            rec.hulls += 1;
            let (t, face) = if near > ray.tmin {
                (near, na)
            } else {
                (far, fa)
            };
            if t < rec.t || (t == rec.t && node < rec.prim) {
                rec.t = t;
                rec.prim = node;
                rec.face = face;
            }
        }
        let n = bvh.nodes[node as usize];
        if !n.is_leaf() && depth.is_none_or(|d| level < d) {
            stack.push((n.first + 1, level + 1));
            stack.push((n.first, level + 1));
        }
    }
    if rec.hulls == 0 {
        rec.prim = MISS;
    }
    rec
}
