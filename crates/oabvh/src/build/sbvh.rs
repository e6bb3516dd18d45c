//! Spatial splits (Stich, Friedrich and Dietrich 2009): the top-down binned SAH build,
//! where a node may also be divided by a plane that cuts the triangles crossing it, when
//! that costs less SAH than any partition of whole triangles. A cut triangle becomes
//! pieces that tile it (the part on one side of the plane, a triangle, and the part on
//! the other, a quadrilateral as two triangles); each piece is a leaf whose hull bounds
//! the piece, while the leaf still tests the whole mesh triangle, so hits stay exact and
//! the closest hit is found (the pieces cover the triangle, each inside its leaf's hull).

use super::binned::{self, Binned, Bounds, Choice};
use super::fit::{Child, Fitter};
use super::top_down::{join_counted, PARALLEL_MIN};
use super::tree::{par_filled, BuildTree};
use super::BuildOptions;
use glam::{Vec3, Vec3A};
use std::sync::atomic::AtomicUsize;

/// Bins per axis, of the object split (as the `sah` builder, so that without cuts the two
/// build the same tree) and of the spatial split.
const BINS: usize = 32;
/// Past this depth splits are medians of the references, which bounds the depth.
const MAX_SAH_DEPTH: usize = 64;
/// Spatial splits are tried where the best object split's two boxes overlap by more
/// than this fraction of the root's surface area (Stich et al.'s α). 1e-2 rather than
/// their 1e-5: builds about twice as fast for the same tests per ray, measured
/// (docs/levers.md).
const MIN_OVERLAP: f32 = 1e-2;

/// A reference: a piece of mesh triangle `prim` (the whole triangle until it is cut) and
/// the piece's box.
#[derive(Clone, Copy, Debug)]
struct Ref {
    lo: Vec3A,
    hi: Vec3A,
    tri: [Vec3; 3],
    prim: u32,
}

impl Ref {
    fn new(tri: [Vec3; 3], prim: u32) -> Self {
        let [a, b, c] = tri.map(Vec3A::from);
        Self {
            lo: a.min(b).min(c),
            hi: a.max(b).max(c),
            tri,
            prim,
        }
    }
}

impl Binned for Ref {
    fn lo(&self) -> Vec3A {
        self.lo
    }
    fn hi(&self) -> Vec3A {
        self.hi
    }
    fn count(&self) -> u32 {
        1
    }
}

/// The topology and hulls as built, before ids.
enum Tree<H> {
    Leaf(Ref, H),
    /// Children, hull and leaf count.
    Node(Box<[Tree<H>; 2]>, H, u32),
}

impl<H> Tree<H> {
    fn hull(&self) -> &H {
        match self {
            Tree::Leaf(_, h) | Tree::Node(_, h, _) => h,
        }
    }

    fn leaves(&self) -> u32 {
        match self {
            Tree::Leaf(..) => 1,
            Tree::Node(_, _, leaves) => *leaves,
        }
    }
}

/// A built subtree, its shape and, for a leaf, its triangle (which the oriented fitter's
/// parent may align to).
type Built<F> = (
    Tree<<F as Fitter>::Hull>,
    <F as Fitter>::Shape,
    Option<[Vec3; 3]>,
);

struct Ctx<'a, F: Fitter> {
    f: &'a F,
    root_area: f32,
    n: usize,
    done: AtomicUsize,
    opts: &'a BuildOptions,
}

/// A point where the segment `from`–`to`, which crosses the plane `x[axis] = s`, meets
/// it (its coordinate on `axis` exactly `s`).
fn on_plane(from: Vec3, to: Vec3, axis: usize, s: f32) -> Vec3 {
    let mut p = from + (to - from) * ((s - from[axis]) / (to[axis] - from[axis]));
    p[axis] = s;
    p
}

/// The box of the part of triangle `t` between the planes `lo` and `hi` across `axis`:
/// its corners inside and its edges' crossings of the two planes.
fn clipped_box(t: &[Vec3; 3], axis: usize, lo: f32, hi: f32) -> Bounds {
    let mut b = Bounds::EMPTY;
    for i in 0..3 {
        let (p, q) = (t[i], t[(i + 1) % 3]);
        let (a, c) = (p[axis], q[axis]);
        if lo <= a && a <= hi {
            b.grow(p.into(), p.into());
        }
        for s in [lo, hi] {
            if (a < s && s < c) || (c < s && s < a) {
                let x = Vec3A::from(on_plane(p, q, axis, s));
                b.grow(x, x);
            }
        }
    }
    b
}

/// Cuts triangle `t`, which has corners strictly on both sides of the plane
/// `x[axis] = s`, into pieces below and above it (one or two on each side).
fn cut(t: &[Vec3; 3], axis: usize, s: f32, below: &mut Vec<[Vec3; 3]>, above: &mut Vec<[Vec3; 3]>) {
    let side = |v: Vec3| (v[axis] > s) as i32 - (v[axis] < s) as i32;
    let sides = t.map(side);
    let mut put = |piece: [Vec3; 3], s: i32| {
        if s < 0 {
            below.push(piece)
        } else {
            above.push(piece)
        }
    };
    if let Some(o) = (0..3).find(|&i| sides[i] == 0) {
        // A corner on the plane: the opposite edge is cut, two triangles.
        let (x, y) = ((o + 1) % 3, (o + 2) % 3);
        let p = on_plane(t[x], t[y], axis, s);
        put([t[o], t[x], p], sides[x]);
        put([t[o], p, t[y]], sides[y]);
        return;
    }
    // The corner alone on its side: a triangle there, a quadrilateral on the other.
    let lone = (0..3)
        .find(|&i| sides[(i + 1) % 3] == sides[(i + 2) % 3])
        .expect("two corners share a side");
    let (a, b, c) = (t[lone], t[(lone + 1) % 3], t[(lone + 2) % 3]);
    let (p, q) = (on_plane(a, b, axis, s), on_plane(a, c, axis, s));
    put([a, p, q], sides[lone]);
    put([p, b, c], -sides[lone]);
    put([p, c, q], -sides[lone]);
}

/// A spatial split: its cost (in the unit of [`Choice::cost`]), the plane
/// `x[axis] = at`, and each side's box and reference count as binned.
#[derive(Clone, Copy)]
struct Plane {
    cost: f32,
    axis: usize,
    at: f32,
    sides: [Bounds; 2],
    counts: [u32; 2],
}

/// The best plane across `bounds` at a bin boundary.
fn spatial_split(refs: &[Ref], bounds: &Bounds) -> Option<Plane> {
    let ext = bounds.hi - bounds.lo;
    let mut best: Option<Plane> = None;
    for axis in 0..3 {
        if ext[axis] <= 0.0 {
            continue;
        }
        let (lo, scale) = (bounds.lo[axis], BINS as f32 / ext[axis]);
        let plane = |b: usize| {
            if b == BINS {
                bounds.hi[axis]
            } else {
                lo + b as f32 * ext[axis] / BINS as f32
            }
        };
        let bin_of = |x: f32| (((x - lo) * scale) as usize).min(BINS - 1);
        let mut boxes = [Bounds::EMPTY; BINS];
        let mut entries = [0u32; BINS];
        let mut exits = [0u32; BINS];
        for r in refs {
            let (b0, b1) = (bin_of(r.lo[axis]), bin_of(r.hi[axis]));
            entries[b0] += 1;
            exits[b1] += 1;
            if b0 == b1 {
                boxes[b0].grow(r.lo, r.hi);
                continue;
            }
            for (b, bx) in boxes.iter_mut().enumerate().take(b1 + 1).skip(b0) {
                let c = clipped_box(&r.tri, axis, plane(b), plane(b + 1));
                bx.grow(c.lo, c.hi);
            }
        }
        let mut right = [(Bounds::EMPTY, 0u32); BINS];
        let (mut acc, mut cnt) = (Bounds::EMPTY, 0);
        for b in (1..BINS).rev() {
            acc.grow(boxes[b].lo, boxes[b].hi);
            cnt += exits[b];
            right[b] = (acc, cnt);
        }
        let (mut left, mut lc) = (Bounds::EMPTY, 0);
        for b in 1..BINS {
            left.grow(boxes[b - 1].lo, boxes[b - 1].hi);
            lc += entries[b - 1];
            let (rb, rc) = right[b];
            if lc == 0 || rc == 0 {
                continue;
            }
            let cost = lc as f32 * left.half_area() + rc as f32 * rb.half_area();
            if best.is_none_or(|p| cost < p.cost) {
                best = Some(Plane {
                    cost,
                    axis,
                    at: plane(b),
                    sides: [left, rb],
                    counts: [lc, rc],
                });
            }
        }
    }
    best
}

/// Divides `refs` by `plane`, cutting those that cross it where that costs less SAH than
/// putting them whole on one side (Stich et al.'s reference unsplitting) and the budget
/// allows (the largest first). Returns the sides and the references the cuts added.
fn split_at_plane(refs: &[Ref], plane: &Plane, budget: usize) -> (Vec<Ref>, Vec<Ref>, usize) {
    let (axis, s) = (plane.axis, plane.at);
    let (mut left, mut right) = (Vec::new(), Vec::new());
    let mut crossing = Vec::new();
    for &r in refs {
        if r.hi[axis] <= s {
            left.push(r);
        } else if r.lo[axis] >= s {
            right.push(r);
        } else {
            crossing.push(r);
        }
    }
    let area = |r: &Ref| Bounds { lo: r.lo, hi: r.hi }.half_area();
    crossing.sort_by(|a, b| area(b).total_cmp(&area(a)));
    let [mut lb, mut rb] = plane.sides;
    let [mut lc, mut rc] = plane.counts.map(|c| c as f32);
    let (mut below, mut above) = (Vec::new(), Vec::new());
    let mut added = 0;
    for r in crossing {
        let with = |b: &Bounds| {
            let mut b = *b;
            b.grow(r.lo, r.hi);
            b.half_area()
        };
        let split = lc * lb.half_area() + rc * rb.half_area();
        let to_left = lc * with(&lb) + (rc - 1.0) * rb.half_area();
        let to_right = (lc - 1.0) * lb.half_area() + rc * with(&rb);
        below.clear();
        above.clear();
        cut(&r.tri, axis, s, &mut below, &mut above);
        let extra = below.len() + above.len() - 1;
        if split <= to_left.min(to_right) && added + extra <= budget {
            added += extra;
            left.extend(below.iter().map(|&t| Ref::new(t, r.prim)));
            right.extend(above.iter().map(|&t| Ref::new(t, r.prim)));
        } else if to_left <= to_right {
            lb.grow(r.lo, r.hi);
            rc -= 1.0;
            left.push(r);
        } else {
            rb.grow(r.lo, r.hi);
            lc -= 1.0;
            right.push(r);
        }
    }
    (left, right, added)
}

/// The merged shape of `refs`' triangles.
fn shape_of<'r, F: Fitter>(f: &F, refs: impl IntoIterator<Item = &'r Ref>) -> F::Shape {
    let mut shape = F::Shape::default();
    refs.into_iter().for_each(|r| f.grow(&mut shape, &r.tri));
    shape
}

/// `count · hull area` of a side, by the fitter's merge cost (for oriented boxes the
/// least area over the fixed rotations).
fn side_cost<F: Fitter>(f: &F, shape: &F::Shape, count: usize) -> f32 {
    count as f32 * f.merged_cost(shape, shape)
}

/// Σ count · hull area of the object split's sides (or the median halves where there is
/// none), without moving the references.
fn whole_cost<F: Fitter>(f: &F, refs: &[Ref], object: Option<&Choice>) -> f32 {
    let first = object.map(|o| refs.iter().filter(|r| o.first(*r)).count());
    match first {
        Some(m) if m > 0 && m < refs.len() => {
            let o = object.expect("an object split");
            let pick = |side: bool| refs.iter().filter(move |r| o.first(*r) == side);
            side_cost(f, &shape_of(f, pick(true)), m)
                + side_cost(f, &shape_of(f, pick(false)), refs.len() - m)
        }
        _ => {
            let mut whole = refs.to_vec();
            median_order(&mut whole);
            let (a, b) = whole.split_at(whole.len() / 2);
            side_cost(f, &shape_of(f, a), a.len()) + side_cost(f, &shape_of(f, b), b.len())
        }
    }
}

/// Whether cutting into `sides` costs less, by the hulls' own areas, than the object split
/// (or the median halves where there is none). The binned box SAH picks the plane, but
/// oriented hulls already fit the long slanted triangles that boxes fit badly, and once
/// references are kept whole a side is not what the bins estimated: cutting wherever
/// the bins say so makes hierarchies that need more tests per ray (on the corrugated
/// roof, with either hull). Both costs are taken on two threads where the node is large
/// (the top of the tree, where the other thread would wait).
fn cut_fits_better<F: Fitter>(
    f: &F,
    refs: &[Ref],
    object: Option<&Choice>,
    sides: [&[Ref]; 2],
) -> bool {
    let cut = || {
        side_cost(f, &shape_of(f, sides[0]), sides[0].len())
            + side_cost(f, &shape_of(f, sides[1]), sides[1].len())
    };
    let whole = || whole_cost(f, refs, object);

    let (cut, whole) = if refs.len() > PARALLEL_MIN {
        rayon::join(cut, whole)
    } else {
        (cut(), whole())
    };
    cut < whole
}

/// Orders references by (triangle, corners), for median halves where no split separates
/// them.
fn median_order(refs: &mut [Ref]) {
    refs.sort_unstable_by_key(|r| (r.prim, r.tri.map(|v| v.to_array().map(f32::to_bits))));
}

/// Builds the subtree over `refs`, which may add at most `budget` references by cuts,
/// fitting its hulls on the way back (on the threads that built it). Object splits
/// partition `refs` in place; only a cut makes new lists (its sides, with the pieces).
fn build_rec<F: Fitter>(ctx: &Ctx<F>, refs: &mut [Ref], budget: usize, depth: usize) -> Built<F> {
    if refs.len() == 1 {
        let r = refs[0];
        let (hull, shape) = (ctx.f.leaf_hull(&r.tri), ctx.f.leaf_shape(&r.tri));
        return (Tree::Leaf(r, hull), shape, Some(r.tri));
    }
    let count = refs.len();
    let object = (depth < MAX_SAH_DEPTH)
        .then(|| binned::best_in::<BINS, _>(refs))
        .flatten();
    let overlap = |o: &Choice| {
        let [a, b] = o.sides;
        Bounds {
            lo: a.lo.max(b.lo),
            hi: a.hi.min(b.hi),
        }
        .half_area()
    };
    let spatial = match &object {
        _ if depth >= MAX_SAH_DEPTH || budget == 0 => None,
        Some(o) if overlap(o) <= MIN_OVERLAP * ctx.root_area => None,
        _ => {
            let mut bounds = Bounds::EMPTY;
            refs.iter().for_each(|r| bounds.grow(r.lo, r.hi));
            spatial_split(refs, &bounds)
        }
    };
    let cut = match spatial {
        Some(p) if object.as_ref().is_none_or(|o| p.cost < o.cost) => {
            let (l, r, _) = split_at_plane(refs, &p, budget);
            let sides = !l.is_empty() && !r.is_empty();
            (sides && cut_fits_better(ctx.f, refs, object.as_ref(), [&l, &r])).then_some((l, r))
        }
        _ => None,
    };
    let ((lt, ls, ltri), (rt, rs, rtri)) = match cut {
        Some((mut left, mut right)) => children(ctx, &mut left, &mut right, count, budget, depth),
        None => {
            let mid = object
                .map(|o| binned::partition(refs, &o))
                .filter(|&m| m > 0 && m < count)
                .unwrap_or_else(|| {
                    median_order(refs);
                    count / 2
                });
            let (left, right) = refs.split_at_mut(mid);
            children(ctx, left, right, count, budget, depth)
        }
    };
    let shape = ctx.f.merge(&ls, &rs);
    let hull = ctx.f.parent_hull(
        &shape,
        Child {
            hull: lt.hull(),
            tri: ltri.as_ref(),
        },
        Child {
            hull: rt.hull(),
            tri: rtri.as_ref(),
        },
    );
    let leaves = lt.leaves() + rt.leaves();
    (Tree::Node(Box::new([lt, rt]), hull, leaves), shape, None)
}

/// Builds a node's two children (of a node of `count` references and `budget`), in
/// parallel where they are large.
fn children<F: Fitter>(
    ctx: &Ctx<F>,
    left: &mut [Ref],
    right: &mut [Ref],
    count: usize,
    budget: usize,
    depth: usize,
) -> (Built<F>, Built<F>) {
    let (nl, nr) = (left.len(), right.len());
    // What is left of the budget goes to the children by their sizes.
    let rest = budget - (nl + nr - count);
    let left_budget = (rest as u64 * nl as u64 / (nl + nr) as u64) as usize;
    let right_budget = rest - left_budget;
    if nl + nr > PARALLEL_MIN {
        join_counted(
            (&ctx.done, ctx.n, ctx.opts),
            [nl, nr],
            || build_rec(ctx, left, left_budget, depth + 1),
            || build_rec(ctx, right, right_budget, depth + 1),
        )
    } else {
        (
            build_rec(ctx, left, left_budget, depth + 1),
            build_rec(ctx, right, right_budget, depth + 1),
        )
    }
}

/// Where a subtree's ids go: its leaves' pieces, triangles and hulls, numbered from
/// `leaf_base`, and its inner nodes, numbered from `inner_base` (children before
/// parents, the left subtree's before the right one's).
struct Emit<'a, H> {
    pieces: &'a mut [[Vec3; 3]],
    prims: &'a mut [u32],
    leaf_hulls: &'a mut [H],
    inner: &'a mut [([u32; 2], H)],
    leaf_base: u32,
    inner_base: u32,
}

/// Inner node ids before all leaves are counted: this bit and the inner node's index.
const INNER: u32 = 1 << 31;

/// Writes `t` into `out`, disjoint subtrees in parallel above [`PARALLEL_MIN`] leaves
/// (the tree is also freed there); returns the root's id.
fn emit<H: Copy + Send>(t: Tree<H>, out: Emit<H>) -> u32 {
    match t {
        Tree::Leaf(r, hull) => {
            out.pieces[0] = r.tri;
            out.prims[0] = r.prim;
            out.leaf_hulls[0] = hull;
            out.leaf_base
        }
        Tree::Node(kids, hull, leaves) => {
            let [l, r] = *kids;
            let nl = l.leaves() as usize;
            let (lp, rp) = out.pieces.split_at_mut(nl);
            let (lprim, rprim) = out.prims.split_at_mut(nl);
            let (lh, rh) = out.leaf_hulls.split_at_mut(nl);
            let (mine, inner) = out.inner.split_last_mut().expect("an inner node");
            let (li, ri) = inner.split_at_mut(nl - 1);
            let left = Emit {
                pieces: lp,
                prims: lprim,
                leaf_hulls: lh,
                inner: li,
                leaf_base: out.leaf_base,
                inner_base: out.inner_base,
            };
            let right = Emit {
                pieces: rp,
                prims: rprim,
                leaf_hulls: rh,
                inner: ri,
                leaf_base: out.leaf_base + nl as u32,
                inner_base: out.inner_base + nl as u32 - 1,
            };
            let ids = if leaves as usize > PARALLEL_MIN {
                let (a, b) = rayon::join(|| emit(l, left), || emit(r, right));
                [a, b]
            } else {
                [emit(l, left), emit(r, right)]
            };
            *mine = (ids, hull);
            INNER | (out.inner_base + leaves - 2)
        }
    }
}

/// The tree, the pieces its leaves bound and the mesh triangle of each piece.
pub(crate) fn build<F: Fitter>(
    f: &F,
    tris: &[[Vec3; 3]],
    opts: &BuildOptions,
) -> (BuildTree<F::Hull>, Vec<[Vec3; 3]>, Vec<u32>) {
    use rayon::prelude::*;
    let n = tris.len();
    let mut refs: Vec<Ref> = tris
        .par_iter()
        .enumerate()
        // A degenerate triangle (never hit) as the point the traversal stores for it, so
        // that it is never cut.
        .map(|(i, t)| Ref::new(crate::mesh::prepared_triangle(*t), i as u32))
        .collect();
    let mut root = Bounds::EMPTY;
    refs.iter().for_each(|r| root.grow(r.lo, r.hi));
    let ctx = Ctx {
        f,
        root_area: root.half_area(),
        n,
        done: AtomicUsize::new(0),
        opts,
    };
    let budget = opts.spatial_budget(n);
    let (tree, ..) = build_rec(&ctx, &mut refs, budget, 0);
    drop(refs);
    let m = tree.leaves() as usize;
    let mut pieces = par_filled(m, [Vec3::ZERO; 3]);
    let mut prims = par_filled(m, 0u32);
    let mut leaf_hulls = par_filled(2 * m - 1, F::Hull::default());
    let mut inner = par_filled(m - 1, ([0u32; 2], F::Hull::default()));
    let root_id = emit(
        tree,
        Emit {
            pieces: &mut pieces,
            prims: &mut prims,
            leaf_hulls: &mut leaf_hulls[..m],
            inner: &mut inner,
            leaf_base: 0,
            inner_base: 0,
        },
    );
    let id = |c: u32| {
        if c & INNER != 0 {
            m as u32 + (c & !INNER)
        } else {
            c
        }
    };
    let mut hulls = leaf_hulls;
    hulls[m..]
        .par_iter_mut()
        .zip(&inner)
        .for_each(|(h, s)| *h = s.1);
    let tree = BuildTree {
        n: m,
        children: inner.par_iter().map(|s| s.0.map(id)).collect(),
        hulls,
        root: id(root_id),
        children_first: true,
    };
    (tree, pieces, prims)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Aabb;
    use crate::rng::Rng;

    fn area(t: &[Vec3; 3]) -> f64 {
        let [a, b, c] = t.map(|v| v.as_dvec3());
        (b - a).cross(c - a).length() / 2.0
    }

    /// Random triangles cut by random planes across them: the pieces lie on their side
    /// of the plane (exactly), inside the triangle, and add up to its area.
    #[test]
    fn cuts_tile_the_triangle_on_their_sides() {
        let mut rng = Rng::new(5);
        for _ in 0..2000 {
            let t = [0; 3].map(|_| rng.unit_vector() * rng.range(0.1, 10.0));
            let axis = rng.below(3);
            let (lo, hi) = (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]));
            let s = rng.range(lo[axis], hi[axis]);
            if !(lo[axis] < s && s < hi[axis]) {
                continue;
            }
            let (mut below, mut above) = (Vec::new(), Vec::new());
            cut(&t, axis, s, &mut below, &mut above);
            assert!(!below.is_empty() && !above.is_empty());
            assert!(below.len() + above.len() <= 3);
            assert!(below.iter().flatten().all(|v| v[axis] <= s));
            assert!(above.iter().flatten().all(|v| v[axis] >= s));
            let sum: f64 = below.iter().chain(&above).map(area).sum();
            assert!(
                (sum - area(&t)).abs() <= 1e-4 * area(&t),
                "{sum} vs {}",
                area(&t)
            );
        }
    }

    /// The object split's cost taken in place is the cost of the sides that
    /// partitioning the references would give, for both fitters, on random triangles.
    #[test]
    fn whole_cost_in_place_equals_the_partitioned_sides() {
        use crate::build::fit::{AabbFitter, ObbFitter};
        fn check<F: Fitter>(f: &F, refs: &[Ref]) {
            let object = binned::best_in::<BINS, _>(refs).expect("a split");
            let mut moved = refs.to_vec();
            let m = binned::partition(&mut moved, &object);
            assert!(m > 0 && m < moved.len());
            let (a, b) = moved.split_at(m);
            let want =
                side_cost(f, &shape_of(f, a), a.len()) + side_cost(f, &shape_of(f, b), b.len());
            assert_eq!(whole_cost(f, refs, Some(&object)).to_bits(), want.to_bits());
        }
        let mut rng = Rng::new(11);
        for round in 0..20 {
            let refs: Vec<Ref> = (0..50 + 40 * round)
                .map(|i| {
                    let c = Vec3::new(
                        rng.range(-5.0, 5.0),
                        rng.range(-5.0, 5.0),
                        rng.range(-5.0, 5.0),
                    );
                    let t = [0; 3].map(|_| c + rng.unit_vector() * rng.range(0.1, 2.0));
                    Ref::new(t, i)
                })
                .collect();
            check(&AabbFitter, &refs);
            check(&ObbFitter::new(0.9), &refs);
        }
    }

    /// A corner on the plane: the opposite edge is cut, one piece on each side.
    #[test]
    fn a_corner_on_the_plane_makes_two_pieces() {
        let t = [
            Vec3::ZERO,
            Vec3::new(2.0, 1.0, 0.0),
            Vec3::new(1.0, 3.0, 0.0),
        ];
        let (mut below, mut above) = (Vec::new(), Vec::new());
        cut(&t, 0, 1.0, &mut below, &mut above);
        assert_eq!((below.len(), above.len()), (1, 1));
        let sum: f64 = below.iter().chain(&above).map(area).sum();
        assert!((sum - area(&t)).abs() < 1e-6);
    }

    /// The box of a triangle's part between two planes is the box of the pieces that two
    /// cuts leave between them.
    #[test]
    fn clipped_boxes_bound_the_part_between_the_planes() {
        let mut rng = Rng::new(8);
        let mut checked = 0;
        for _ in 0..2000 {
            let t = [0; 3].map(|_| rng.unit_vector() * rng.range(0.1, 10.0));
            let axis = rng.below(3);
            let (lo, hi) = (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]));
            let (a, b) = (rng.range(lo[axis], hi[axis]), rng.range(lo[axis], hi[axis]));
            let (a, b) = (a.min(b), a.max(b));
            if !(lo[axis] < a && a < b && b < hi[axis]) {
                continue;
            }
            let (mut below, mut above) = (Vec::new(), Vec::new());
            cut(&t, axis, a, &mut below, &mut above);
            let mut between = Vec::new();
            for p in &above {
                let (plo, phi) = (p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2]));
                if phi[axis] <= b {
                    between.push(*p);
                } else if plo[axis] < b {
                    let mut rest = Vec::new();
                    cut(p, axis, b, &mut between, &mut rest);
                }
            }
            let want = Aabb::from_points(between.iter().flatten());
            let got = clipped_box(&t, axis, a, b);
            let tol = 1e-4 * (hi - lo).max_element();
            assert!(
                (Vec3::from(got.lo) - want.min).abs().max_element() <= tol
                    && (Vec3::from(got.hi) - want.max).abs().max_element() <= tol,
                "{got:?} vs {want:?}"
            );
            checked += 1;
        }
        assert!(checked > 500);
    }
}
