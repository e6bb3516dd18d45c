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

/// A triangle while building: its box and centroid travel with it, so that the passes
/// over a node's triangles read them in order rather than gathering them from arrays
/// indexed by triangle.
#[derive(Clone, Copy)]
struct Ref {
    bounds: Aabb,
    centroid: Vec3,
    prim: u32,
}

struct Ctx;

/// Finds the best binned split of `prims`; returns the number of triangles that go left
/// after partitioning `prims` in place, or None to split at the median of `prims`.
///
/// One pass over the triangles bins all three axes, and only occupied bins are visited:
/// near the leaves a node has a few triangles in a few of the 32 bins, and sweeping all of
/// them on every axis was most of the build (72 % of dragon's). The choice is the one the
/// dense sweep over every bin makes (the tests keep that sweep and compare): a boundary's
/// cost depends only on which occupied bins lie on each side, the dense sweep keeps the
/// first boundary of equal cost, and that is the one after each occupied bin.
fn split<T>(
    prims: &mut [T],
    centroid: impl Fn(&T) -> Vec3,
    bbox: impl Fn(&T) -> Aabb,
) -> Option<usize> {
    use std::mem::MaybeUninit;
    let mut cb = Aabb::EMPTY;
    for p in prims.iter() {
        cb.grow(centroid(p));
    }
    let ext = cb.extent();
    let scale = Vec3::from_array(std::array::from_fn(|a| {
        if ext[a] > 0.0 {
            BINS as f32 / ext[a]
        } else {
            0.0
        }
    }));
    let bin_of =
        |c: Vec3, axis: usize| (((c[axis] - cb.min[axis]) * scale[axis]) as usize).min(BINS - 1);
    // Bin boxes are written when first occupied (`occupied` says which), so that a small
    // node does not clear 96 of them.
    let mut bounds = [[MaybeUninit::<Aabb>::uninit(); BINS]; 3];
    let mut counts = [[0u32; BINS]; 3];
    let mut occupied = [0u32; 3];
    // The axes along which the centroids spread (fixed arrays here: allocations per
    // node cost more than the small nodes' binning).
    let mut axes = [0usize; 3];
    let mut n_axes = 0;
    for a in 0..3 {
        if ext[a] > 0.0 {
            axes[n_axes] = a;
            n_axes += 1;
        }
    }
    let axes = &axes[..n_axes];
    for p in prims.iter() {
        let c = centroid(p);
        let bx = bbox(p);
        for &axis in axes {
            let b = bin_of(c, axis);
            let slot = &mut bounds[axis][b];
            if occupied[axis] & (1 << b) == 0 {
                occupied[axis] |= 1 << b;
                slot.write(bx);
            } else {
                // SAFETY: an occupied bin's box was written when it was first occupied.
                let cur = unsafe { slot.assume_init_ref() };
                *slot = MaybeUninit::new(cur.union(&bx));
            }
            counts[axis][b] += 1;
        }
    }
    const _: () = assert!(BINS <= 32);
    let mut best: Option<(f32, usize, usize)> = None; // cost, axis, bin boundary
    for &axis in axes {
        let mut bins = [0usize; BINS];
        let mut n_bins = 0;
        let mut rest = occupied[axis];
        while rest != 0 {
            bins[n_bins] = rest.trailing_zeros() as usize;
            rest &= rest - 1;
            n_bins += 1;
        }
        let bins = &bins[..n_bins];
        // SAFETY: these bins are occupied, so their boxes were written.
        let bin = |b: usize| unsafe { bounds[axis][b].assume_init_ref() };
        // Right sides: the union of the occupied bins from the k-th on, for k ≥ 1.
        let mut right = [(0f32, 0u32); BINS];
        let mut acc = Aabb::EMPTY;
        let mut cnt = 0;
        for k in (1..bins.len()).rev() {
            acc = acc.union(bin(bins[k]));
            cnt += counts[axis][bins[k]];
            right[k] = (acc.surface_area(), cnt);
        }
        let mut left = Aabb::EMPTY;
        let mut lc = 0;
        for k in 1..bins.len() {
            left = left.union(bin(bins[k - 1]));
            lc += counts[axis][bins[k - 1]];
            let (right_area, rc) = right[k];
            let cost = lc as f32 * left.surface_area() + rc as f32 * right_area;
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, bins[k - 1] + 1));
            }
        }
    }
    let (_, axis, boundary) = best?;
    let mut i = 0;
    for j in 0..prims.len() {
        if bin_of(centroid(&prims[j]), axis) < boundary {
            prims.swap(i, j);
            i += 1;
        }
    }
    Some(i)
}

impl Splitter for Ctx {
    type Item = Ref;
    fn prim(&self, item: Ref) -> u32 {
        item.prim
    }
    fn split(&self, prims: &mut [Ref], depth: usize) -> usize {
        let mid = if depth < MAX_SAH_DEPTH {
            split(prims, |r| r.centroid, |r| r.bounds)
        } else {
            None
        };
        match mid {
            Some(m) if m > 0 && m < prims.len() => m,
            _ => {
                // Median in index order: keeps subtrees balanced where centroids coincide.
                prims.sort_unstable_by_key(|r| r.prim);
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
    let refs: Vec<Ref> = tris
        .par_iter()
        .enumerate()
        .map(|(i, t)| {
            let bounds = Aabb::from_points(t);
            Ref {
                bounds,
                centroid: bounds.center(),
                prim: i as u32,
            }
        })
        .collect();
    top_down::build(f, &Ctx, tris, refs, opts, wrap)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{corrugated_roof, random_soup, Mesh, RoofParams};
    use crate::rng::Rng;

    /// Triangles' boxes and centroids by triangle number, for the reference split.
    struct Arrays<'a> {
        boxes: &'a [Aabb],
        centroids: &'a [Vec3],
    }

    /// The split as it was first written, sweeping every bin of every axis in a pass of
    /// its own: the reference [`split`] must agree with.
    fn split_dense(ctx: &Arrays, prims: &mut [u32]) -> Option<usize> {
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

    /// The sparse one-pass split chooses as the dense sweep does, partition for
    /// partition, on random subsets of several meshes (sizes 2 to 5,000, many of them
    /// small, where occupied bins are few), including coincident centroids.
    #[test]
    fn sparse_split_equals_the_dense_sweep() {
        let mut rng = Rng::new(11);
        let mut checked = 0;
        for mesh in [
            Mesh::embedded(),
            random_soup(5000, 5, 10.0, 0.5),
            corrugated_roof(RoofParams::default()),
        ] {
            let tris: Vec<[Vec3; 3]> = (0..mesh.len()).map(|i| mesh.triangle(i)).collect();
            let boxes: Vec<Aabb> = tris.iter().map(Aabb::from_points).collect();
            let mut centroids: Vec<Vec3> = boxes.iter().map(|b| b.center()).collect();
            // Some triangles share a centroid with another.
            for i in (0..centroids.len()).step_by(17).skip(1) {
                centroids[i] = centroids[i - 1];
            }
            let ctx = Arrays {
                boxes: &boxes,
                centroids: &centroids,
            };
            for round in 0..400 {
                let n = match round % 4 {
                    0 => 2 + rng.below(6),
                    1 => 2 + rng.below(40),
                    2 => 2 + rng.below(400),
                    _ => 2 + rng.below(5000),
                }
                .min(tris.len());
                let mut prims: Vec<u32> = (0..n).map(|_| rng.below(tris.len()) as u32).collect();
                let mut dense = prims.clone();
                let a = split(
                    &mut prims,
                    |&p| centroids[p as usize],
                    |&p| boxes[p as usize],
                );
                let b = split_dense(&ctx, &mut dense);
                assert_eq!(a, b, "{} round {round}, {n} triangles", mesh.name);
                assert_eq!(
                    prims, dense,
                    "{} round {round}: another partition",
                    mesh.name
                );
                checked += 1;
            }
        }
        assert_eq!(checked, 1200);
    }
}
