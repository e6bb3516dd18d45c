//! Top-down binned SAH (Wald 2007): at each node the triangle centroids are binned along
//! each axis and the split with the least SAH cost of axis aligned boxes is taken, down to
//! one triangle per leaf ([`top_down`] fits the hulls).

use super::binned::{self, Binned};
use super::fit::Fitter;
use super::top_down::{self, Splitter};
use super::BuildOptions;
use crate::bvh::{Bvh, Hulls};
use crate::geom::Aabb;
use glam::{Vec3, Vec3A};

const BINS: usize = 32;
/// Past this depth splits are object medians, which bounds the depth by 48 + log2 n.
const MAX_SAH_DEPTH: usize = 48;

/// A triangle while building: its box and centroid travel with it, so that the passes
/// over a node's triangles read them in order rather than gathering them from arrays
/// indexed by triangle.
#[derive(Clone, Copy)]
struct Ref {
    bounds: Aabb,
    prim: u32,
}

struct Ctx;

impl Binned for Ref {
    #[inline(always)]
    fn lo(&self) -> Vec3A {
        self.bounds.min.into()
    }
    #[inline(always)]
    fn hi(&self) -> Vec3A {
        self.bounds.max.into()
    }
    #[inline(always)]
    fn count(&self) -> u32 {
        1
    }
}

/// Partitions `prims` by the binned split of least SAH cost ([`binned`], over the
/// triangles' boxes, binned by their centres) and returns how many go first, or `None`
/// where every centroid falls in one bin.
fn split(prims: &mut [Ref]) -> Option<usize> {
    let best = binned::best_in::<BINS, _>(prims)?;
    Some(binned::partition(prims, &best))
}

impl Splitter for Ctx {
    type Item = Ref;
    fn prim(&self, item: Ref) -> u32 {
        item.prim
    }
    fn split(&self, prims: &mut [Ref], depth: usize) -> usize {
        let mid = if depth < MAX_SAH_DEPTH {
            split(prims)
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
        .map(|(i, t)| Ref {
            bounds: Aabb::from_points(t),
            prim: i as u32,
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

    /// A plain SAH sweep over every bin of every axis, each in a pass of its own: the
    /// reference [`split`] must agree with.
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

    /// The shared binned split chooses as the plain sweep does, partition for partition,
    /// on random subsets of several meshes (sizes 2 to 5,000, many of them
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
            let mut boxes: Vec<Aabb> = tris.iter().map(Aabb::from_points).collect();
            // Some triangles share a box, so a centroid, with another.
            for i in (0..boxes.len()).step_by(17).skip(1) {
                boxes[i] = boxes[i - 1];
            }
            let centroids: Vec<Vec3> = boxes.iter().map(|b| b.center()).collect();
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
                let mut dense: Vec<u32> = (0..n).map(|_| rng.below(tris.len()) as u32).collect();
                let mut refs: Vec<Ref> = dense
                    .iter()
                    .map(|&p| Ref {
                        bounds: boxes[p as usize],
                        prim: p,
                    })
                    .collect();
                let a = split(&mut refs);
                let b = split_dense(&ctx, &mut dense);
                let prims: Vec<u32> = refs.iter().map(|r| r.prim).collect();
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
