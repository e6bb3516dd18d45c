//! Top-down binned SAH (Wald 2007): at each node the triangle centroids are binned along
//! each axis and the split with the least SAH cost of axis aligned boxes is taken, down to
//! one triangle per leaf. Hulls are fitted bottom-up on the way back, so the same topology
//! can carry axis aligned or oriented boxes.

use super::fit::{Child, Fitter};
use super::tree::BuildTree;
use super::BuildOptions;
use crate::geom::Aabb;
use glam::Vec3;
use std::sync::atomic::{AtomicUsize, Ordering};

const BINS: usize = 32;
/// Below this many triangles a subtree is built on the current thread.
const PARALLEL_MIN: usize = 4096;
/// Past this depth splits are object medians, which bounds the depth by 48 + log2 n.
const MAX_SAH_DEPTH: usize = 48;

struct Ctx<'a, F: Fitter> {
    f: &'a F,
    tris: &'a [[Vec3; 3]],
    boxes: &'a [Aabb],
    centroids: &'a [Vec3],
    leaf_hulls: &'a [F::Hull],
    n: usize,
    done: AtomicUsize,
    opts: &'a BuildOptions,
}

/// Finds the best binned split of `prims`; returns the number of triangles that go left
/// after partitioning `prims` in place, or None to split at the median of `prims`.
fn split<F: Fitter>(ctx: &Ctx<F>, prims: &mut [u32]) -> Option<usize> {
    let mut cb = Aabb::EMPTY;
    for &p in prims.iter() {
        cb.grow(ctx.centroids[p as usize]);
    }
    let ext = cb.extent();
    let mut best: Option<(f32, usize, usize)> = None; // cost, axis, bin boundary
    for axis in 0..3 {
        if ext[axis] <= 0.0 {
            continue;
        }
        let scale = BINS as f32 / ext[axis];
        let bin_of = |p: u32| {
            (((ctx.centroids[p as usize][axis] - cb.min[axis]) * scale) as usize).min(BINS - 1)
        };
        let mut bounds = [Aabb::EMPTY; BINS];
        let mut counts = [0usize; BINS];
        for &p in prims.iter() {
            let b = bin_of(p);
            bounds[b] = bounds[b].union(&ctx.boxes[p as usize]);
            counts[b] += 1;
        }
        let mut right_area = [0f32; BINS];
        let mut acc = Aabb::EMPTY;
        let mut cnt = 0;
        let mut right_count = [0usize; BINS];
        for b in (1..BINS).rev() {
            acc = acc.union(&bounds[b]);
            cnt += counts[b];
            right_area[b] = acc.surface_area();
            right_count[b] = cnt;
        }
        let mut left = Aabb::EMPTY;
        let mut lc = 0;
        for b in 1..BINS {
            left = left.union(&bounds[b - 1]);
            lc += counts[b - 1];
            if lc == 0 || right_count[b] == 0 {
                continue;
            }
            let cost = lc as f32 * left.surface_area() + right_count[b] as f32 * right_area[b];
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, b));
            }
        }
    }
    let (_, axis, boundary) = best?;
    let scale = BINS as f32 / ext[axis];
    let goes_left = |p: u32| {
        ((((ctx.centroids[p as usize][axis] - cb.min[axis]) * scale) as usize).min(BINS - 1))
            < boundary
    };
    let mut i = 0;
    for j in 0..prims.len() {
        if goes_left(prims[j]) {
            prims.swap(i, j);
            i += 1;
        }
    }
    Some(i)
}

/// Builds the subtree over `prims`; its inner nodes take ids `base..`, written to `slots`
/// (`slots[0]` its root). Returns the subtree root's id, shape and hull.
fn build_rec<F: Fitter>(
    ctx: &Ctx<F>,
    prims: &mut [u32],
    base: u32,
    slots: &mut [([u32; 2], F::Hull)],
    depth: usize,
) -> (u32, F::Shape, F::Hull) {
    if prims.len() == 1 {
        let p = prims[0] as usize;
        let done = ctx.done.fetch_add(1, Ordering::Relaxed) + 1;
        if done.is_multiple_of(65536) {
            ctx.opts.report(done as f32 / ctx.n as f32);
        }
        return (prims[0], ctx.f.leaf_shape(&ctx.tris[p]), ctx.leaf_hulls[p]);
    }
    let mid = if depth < MAX_SAH_DEPTH {
        split(ctx, prims)
    } else {
        None
    };
    let mid = match mid {
        Some(m) if m > 0 && m < prims.len() => m,
        _ => {
            // Median in index order: keeps subtrees balanced where centroids coincide.
            prims.sort_unstable();
            prims.len() / 2
        }
    };
    let (left, right) = prims.split_at_mut(mid);
    let (root_slot, rest) = slots.split_first_mut().expect("a slot per inner node");
    let (ls, rs) = rest.split_at_mut(mid - 1);
    let (lb, rb) = (base + 1, base + mid as u32);
    let ((li, lsh, lh), (ri, rsh, rh)) = if left.len() + right.len() > PARALLEL_MIN {
        rayon::join(
            || build_rec(ctx, left, lb, ls, depth + 1),
            || build_rec(ctx, right, rb, rs, depth + 1),
        )
    } else {
        (
            build_rec(ctx, left, lb, ls, depth + 1),
            build_rec(ctx, right, rb, rs, depth + 1),
        )
    };
    let shape = ctx.f.merge(&lsh, &rsh);
    // Leaf ids are triangle numbers (< n); inner ids are n and up, beyond `tris`.
    let tri = |id: u32| ctx.tris.get(id as usize);
    let hull = ctx.f.parent_hull(
        &shape,
        Child {
            hull: &lh,
            tri: tri(li),
        },
        Child {
            hull: &rh,
            tri: tri(ri),
        },
    );
    *root_slot = ([li, ri], hull);
    (base, shape, hull)
}

pub(crate) fn build<F: Fitter>(
    f: &F,
    tris: &[[Vec3; 3]],
    opts: &BuildOptions,
) -> BuildTree<F::Hull> {
    use rayon::prelude::*;
    let n = tris.len();
    let boxes: Vec<Aabb> = tris.par_iter().map(Aabb::from_points).collect();
    let centroids: Vec<Vec3> = boxes.par_iter().map(|b| b.center()).collect();
    let leaf_hulls: Vec<F::Hull> = tris.par_iter().map(|t| f.leaf_hull(t)).collect();
    let mut prims: Vec<u32> = (0..n as u32).collect();
    let mut slots = vec![([0u32; 2], F::Hull::default()); n - 1];
    let ctx = Ctx {
        f,
        tris,
        boxes: &boxes,
        centroids: &centroids,
        leaf_hulls: &leaf_hulls,
        n,
        done: AtomicUsize::new(0),
        opts,
    };
    let root = if n == 1 {
        0
    } else {
        build_rec(&ctx, &mut prims, n as u32, &mut slots, 0).0
    };
    let mut hulls = leaf_hulls;
    hulls.extend(slots.iter().map(|s| s.1));
    BuildTree {
        n,
        children: slots.into_iter().map(|s| s.0).collect(),
        hulls,
        root,
        children_first: false,
    }
}
