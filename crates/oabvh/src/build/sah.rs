//! Top-down binned SAH (Wald 2007): at each node the triangle centroids are binned along
//! each axis and the split with the least SAH cost of axis aligned boxes is taken, down to
//! one triangle per leaf ([`top_down`] fits the hulls).

use super::fit::Fitter;
use super::top_down::{self, Splitter};
use super::BuildOptions;
use crate::bvh::{Bvh, Hulls};
use crate::geom::Aabb;
use glam::Vec3;

const BINS: usize = 32;
/// Past this depth splits are object medians, which bounds the depth by 48 + log2 n.
const MAX_SAH_DEPTH: usize = 48;

struct Ctx<'a> {
    boxes: &'a [Aabb],
    centroids: &'a [Vec3],
}

/// Finds the best binned split of `prims`; returns the number of triangles that go left
/// after partitioning `prims` in place, or None to split at the median of `prims`.
fn split(ctx: &Ctx, prims: &mut [u32]) -> Option<usize> {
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

impl Splitter for Ctx<'_> {
    type Item = u32;
    fn prim(&self, item: u32) -> u32 {
        item
    }
    fn split(&self, prims: &mut [u32], depth: usize) -> usize {
        let mid = if depth < MAX_SAH_DEPTH {
            split(self, prims)
        } else {
            None
        };
        match mid {
            Some(m) if m > 0 && m < prims.len() => m,
            _ => {
                // Median in index order: keeps subtrees balanced where centroids coincide.
                prims.sort_unstable();
                prims.len() / 2
            }
        }
    }
}

pub(crate) fn build<F: Fitter>(
    f: &F,
    tris: &[[Vec3; 3]],
    opts: &BuildOptions,
    wrap: fn(Vec<F::Hull>) -> Hulls,
) -> Bvh {
    use rayon::prelude::*;
    let boxes: Vec<Aabb> = tris.par_iter().map(Aabb::from_points).collect();
    let centroids: Vec<Vec3> = boxes.par_iter().map(|b| b.center()).collect();
    let ctx = Ctx {
        boxes: &boxes,
        centroids: &centroids,
    };
    top_down::build(f, &ctx, tris, (0..tris.len() as u32).collect(), opts, wrap)
}
