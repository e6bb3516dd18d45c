//! The ordered stack traversal of the binary hierarchy: an optional first phase that
//! pushes down to the deepest node holding the ray origin (siblings saved for later),
//! then hull and triangle tests, nearer child first, skipping anything farther than the
//! best hit.

use crate::bvh::{Bvh, Hulls, Node};
use crate::geom::{intersect_triangle, Aabb, Hit, Hull, PreparedRay, Ray};
use glam::Vec3;

/// Choices for a traversal.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TraceOptions {
    /// Start with the push-to-origin phase, which descends to the deepest node holding the
    /// ray origin.
    pub push_to_origin: bool,
    /// The node whose subtree is traced (0, the root, traces everything): how the
    /// renderer and the viewer's head-node slider show how one subtree's hulls fit. Where
    /// the build split triangles ([`crate::Bvh::pieces`]), a subtree may hold pieces of a
    /// triangle: hits of it outside the subtree's hulls may then be missed.
    pub root: u32,
}

/// Work done by traversals, summed over rays.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Rays traced.
    pub rays: u64,
    /// Ray–hull tests (a binary node's two children count two).
    pub node_tests: u64,
    /// Ray–triangle tests.
    pub tri_tests: u64,
    /// Point-in-hull tests of the push-to-origin phase.
    pub origin_tests: u64,
    /// Ray–hull tests made after the closest hit had been found (the cost of climbing
    /// out of the tree; the cost mode tints them red). Closest-hit queries only.
    pub node_tests_after_hit: u64,
    /// Ray–triangle tests made after the closest hit had been found.
    pub tri_tests_after_hit: u64,
}

impl Counters {
    /// Adds another set of counts.
    pub fn add(&mut self, o: &Counters) {
        self.rays += o.rays;
        self.node_tests += o.node_tests;
        self.tri_tests += o.tri_tests;
        self.origin_tests += o.origin_tests;
        self.node_tests_after_hit += o.node_tests_after_hit;
        self.tri_tests_after_hit += o.tri_tests_after_hit;
    }

    /// Node tests per ray.
    pub fn node_tests_per_ray(&self) -> f64 {
        self.node_tests as f64 / self.rays.max(1) as f64
    }

    /// Triangle tests per ray.
    pub fn tri_tests_per_ray(&self) -> f64 {
        self.tri_tests as f64 / self.rays.max(1) as f64
    }
}

/// A stack entry: a node and the distance at which the ray enters its hull. Nodes saved
/// by the push-to-origin phase have not been tested yet: their flag bit is set.
const UNTESTED: u32 = 1 << 31;

/// A traversal stack: 64 entries inline (enough for any hierarchy of depth ≤ 64),
/// spilling to the heap for deeper trees, so no depth can overflow it. The inline entries
/// start uninitialised, because zeroing 512 bytes per ray is a measurable share of a
/// ray's cost.
pub(crate) struct Stack {
    inline: [std::mem::MaybeUninit<(u32, f32)>; 64],
    len: usize,
    spill: Vec<(u32, f32)>,
}

impl Stack {
    #[inline]
    pub(crate) fn new() -> Self {
        Self {
            inline: [std::mem::MaybeUninit::uninit(); 64],
            len: 0,
            spill: Vec::new(),
        }
    }
    #[inline]
    pub(crate) fn push(&mut self, e: (u32, f32)) {
        if self.len < 64 {
            self.inline[self.len].write(e);
            self.len += 1;
        } else {
            self.spill.push(e);
        }
    }
    #[inline]
    pub(crate) fn pop(&mut self) -> Option<(u32, f32)> {
        if let Some(e) = self.spill.pop() {
            return Some(e);
        }
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        // SAFETY: entries below `len` were written by `push`.
        Some(unsafe { self.inline[self.len].assume_init() })
    }
}

/// The closest hit so far, shared by the binary and the wide traversal: the range a
/// triangle must hit in, the tie rule, and when the final hit was found (for the climb-out
/// counts); plus the binary hierarchy's one-triangle-at-a-time leaf loop.
pub(crate) struct Closest {
    /// Best hit so far; its `t` culls everything farther (`ray.tmax` before any hit).
    pub(crate) hit: Hit,
    found: bool,
    at_hit: (u64, u64),
    /// [`Closest::limit`], kept up to date by [`Closest::offer`] so that a leaf test
    /// reads it instead of recomputing it.
    limit: f32,
}

impl Closest {
    #[inline(always)]
    pub(crate) fn new(ray: &Ray) -> Self {
        Self {
            hit: Hit {
                prim: u32::MAX,
                t: ray.tmax,
            },
            found: false,
            at_hit: (0, 0),
            limit: ray.tmax,
        }
    }

    /// The far end of the range a triangle must hit in: the best distance itself stays
    /// eligible, so ties resolve to the smaller triangle number.
    #[inline(always)]
    pub(crate) fn limit(&self) -> f32 {
        self.limit
    }

    /// Offers a hit of triangle `prim` at `t` (found with [`Closest::limit`]).
    #[inline(always)]
    pub(crate) fn offer(&mut self, prim: u32, t: f32, c: &Counters) {
        if !self.found || self.hit.is_beaten_by(prim, t) {
            self.hit = Hit { prim, t };
            self.found = true;
            self.limit = t.next_up();
            self.at_hit = (c.node_tests, c.tri_tests);
        }
    }

    /// Tests stored triangles `first..first + count`. For an any-hit query (`ANY`),
    /// returns the first hit found.
    #[inline(always)]
    pub(crate) fn test_leaf<const ANY: bool>(
        &mut self,
        r: &PreparedRay,
        tris: &[[Vec3; 3]],
        prims: &[u32],
        first: u32,
        count: u32,
        c: &mut Counters,
    ) -> Option<Hit> {
        let tmax = self.limit();
        for i in first..first + count {
            c.tri_tests += 1;
            if let Some(t) = intersect_triangle(r, &tris[i as usize], tmax) {
                let prim = prims[i as usize];
                if ANY {
                    return Some(Hit { prim, t });
                }
                self.offer(prim, t, c);
            }
        }
        None
    }

    /// The closest hit, adding the climb-out counts.
    #[inline(always)]
    pub(crate) fn finish(self, c: &mut Counters) -> Option<Hit> {
        if self.found {
            c.node_tests_after_hit += c.node_tests - self.at_hit.0;
            c.tri_tests_after_hit += c.tri_tests - self.at_hit.1;
        }
        self.found.then_some(self.hit)
    }
}

struct View<'a, H> {
    nodes: &'a [Node],
    hulls: &'a [H],
    tris: &'a [[Vec3; 3]],
    prims: &'a [u32],
    bounds: &'a Aabb,
}

#[inline(always)]
fn traverse<H: Hull, const ANY: bool>(
    v: &View<H>,
    ray: &Ray,
    opts: TraceOptions,
    c: &mut Counters,
) -> Option<Hit> {
    c.rays += 1;
    let r = PreparedRay::new(ray).padded_for(v.bounds);
    let mut best = Closest::new(ray);
    let mut node = opts.root;
    c.node_tests += 1;
    v.hulls.get(node as usize)?.intersect(&r, ray.tmax)?;
    let mut stack = Stack::new();
    if opts.push_to_origin {
        loop {
            let n = v.nodes[node as usize];
            if n.is_leaf() {
                break;
            }
            let (a, b) = (n.first, n.first + 1);
            c.origin_tests += 1;
            if v.hulls[a as usize].contains_point_approx(ray.origin) {
                stack.push((b | UNTESTED, f32::NEG_INFINITY));
                node = a;
                continue;
            }
            c.origin_tests += 1;
            if v.hulls[b as usize].contains_point_approx(ray.origin) {
                stack.push((a | UNTESTED, f32::NEG_INFINITY));
                node = b;
                continue;
            }
            break;
        }
    }
    'outer: loop {
        let n = v.nodes[node as usize];
        if n.is_leaf() {
            if let Some(h) = best.test_leaf::<ANY>(&r, v.tris, v.prims, n.first, n.count, c) {
                return Some(h);
            }
        } else {
            let (a, b) = (n.first, n.first + 1);
            c.node_tests += 2;
            let ta = v.hulls[a as usize].intersect(&r, best.hit.t);
            let tb = v.hulls[b as usize].intersect(&r, best.hit.t);
            match (ta, tb) {
                (Some(x), Some(y)) => {
                    if x <= y {
                        stack.push((b, y));
                        node = a;
                    } else {
                        stack.push((a, x));
                        node = b;
                    }
                    continue;
                }
                (Some(_), None) => {
                    node = a;
                    continue;
                }
                (None, Some(_)) => {
                    node = b;
                    continue;
                }
                (None, None) => {}
            }
        }
        while let Some((e, t)) = stack.pop() {
            if e & UNTESTED != 0 {
                let id = e & !UNTESTED;
                c.node_tests += 1;
                if v.hulls[id as usize].intersect(&r, best.hit.t).is_some() {
                    node = id;
                    continue 'outer;
                }
            } else if t <= best.hit.t {
                node = e;
                continue 'outer;
            }
        }
        break;
    }
    best.finish(c)
}

impl Bvh {
    fn view<'a, H>(&'a self, hulls: &'a [H]) -> View<'a, H> {
        View {
            nodes: &self.nodes,
            hulls,
            tris: &self.triangles,
            prims: &self.prim_ids,
            bounds: &self.bounds,
        }
    }

    fn dispatch<const ANY: bool>(
        &self,
        ray: &Ray,
        opts: TraceOptions,
        c: &mut Counters,
    ) -> Option<Hit> {
        match &self.hulls {
            Hulls::Aabb(h) => traverse::<_, ANY>(&self.view(h), ray, opts, c),
            Hulls::Obb(h) => traverse::<_, ANY>(&self.view(h), ray, opts, c),
        }
    }

    /// The closest hit with `tmin < t < tmax`; ties go to the smaller triangle number.
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        self.dispatch::<false>(ray, TraceOptions::default(), &mut Counters::default())
    }

    /// [`Bvh::intersect`] with options, adding the work done to `counters`.
    pub fn intersect_with(
        &self,
        ray: &Ray,
        opts: TraceOptions,
        counters: &mut Counters,
    ) -> Option<Hit> {
        self.dispatch::<false>(ray, opts, counters)
    }

    /// Whether anything is hit with `tmin < t < tmax` (shadow rays).
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.dispatch::<true>(ray, TraceOptions::default(), &mut Counters::default())
            .is_some()
    }

    /// Any hit with `tmin < t < tmax`, not necessarily the closest, counting work.
    pub fn any_hit_with(
        &self,
        ray: &Ray,
        opts: TraceOptions,
        counters: &mut Counters,
    ) -> Option<Hit> {
        self.dispatch::<true>(ray, opts, counters)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pushes and pops, thousands deep (far past the 64 inline entries, into the heap
    /// spill and back), come back last in, first out.
    #[test]
    fn stack_spills_and_refills_in_order() {
        let mut s = Stack::new();
        let mut model = Vec::new();
        let mut rng = crate::rng::Rng::new(7);
        for step in 0..20_000u32 {
            // Mostly pushes at first, mostly pops later: the depth climbs to thousands.
            let push = rng.f32() < if step < 10_000 { 0.7 } else { 0.3 };
            if push {
                let e = (step, step as f32 * 0.5);
                s.push(e);
                model.push(e);
            } else {
                assert_eq!(s.pop(), model.pop(), "step {step}");
            }
        }
        while let Some(e) = model.pop() {
            assert_eq!(s.pop(), Some(e));
        }
        assert_eq!(s.pop(), None);
    }
}
