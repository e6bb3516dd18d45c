//! Linear BVH (Lauterbach et al. 2009; Karras 2012): the triangles in Morton order of
//! their centroids, each node split where its codes' highest differing bit changes (a
//! binary search, no cost evaluated), ties at the middle. The fastest build by far and
//! the weakest hierarchy: for scenes rebuilt every frame, where build time counts more
//! than tracing time.

use super::fit::Fitter;
use super::morton;
use super::top_down::{self, Splitter};
use super::BuildOptions;
use crate::bvh::{Bvh, Hulls};
use crate::geom::Aabb;
use glam::Vec3;
use rayon::prelude::*;

/// Items are positions in Morton order; `codes[i]` is position i's code (cut to its top
/// 42 bits, the precision of the sort up to 2²² triangles; the full sort of larger meshes
/// orders those bits too).
struct Codes {
    order: Vec<u32>,
    codes: Vec<u64>,
}

impl Splitter for Codes {
    type Item = u32;
    fn prim(&self, item: u32) -> u32 {
        self.order[item as usize]
    }
    fn split(&self, items: &mut [u32], _depth: usize) -> usize {
        // Items are a run of consecutive positions, already in order.
        let code = |i: u32| self.codes[i as usize];
        let (first, last) = (code(items[0]), code(items[items.len() - 1]));
        if first == last {
            return items.len() / 2;
        }
        let bit = 1u64 << (63 - (first ^ last).leading_zeros());
        items.partition_point(|&i| code(i) & bit == 0)
    }
}

pub(crate) fn build<F: Fitter>(
    f: &F,
    tris: &[[Vec3; 3]],
    opts: &BuildOptions,
    wrap: fn(Vec<F::Hull>) -> Hulls,
) -> Bvh {
    let centroids: Vec<Vec3> = tris
        .par_iter()
        .map(|t| Aabb::from_points(t).center())
        .collect();
    let (order, codes) = morton::sorted_with_codes(&centroids);
    let items = (0..tris.len() as u32).collect();
    top_down::build(f, &Codes { order, codes }, tris, items, opts, wrap)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Splits fall where the highest differing bit changes, ties at the middle.
    #[test]
    fn splits_at_the_highest_differing_bit() {
        let codes = Codes {
            order: (0..6).collect(),
            codes: vec![0b0001, 0b0010, 0b0011, 0b0100, 0b0101, 0b1000],
        };
        let mut items: Vec<u32> = (0..6).collect();
        assert_eq!(codes.split(&mut items, 0), 5);
        assert_eq!(codes.split(&mut items[..5], 1), 3);
        assert_eq!(codes.split(&mut items[..3], 2), 1);
        let same = Codes {
            order: (0..5).collect(),
            codes: vec![7; 5],
        };
        assert_eq!(same.split(&mut items[..5], 0), 2);
    }

    /// The leaves come out in Morton order, and every subtree holds a run of codes
    /// that no other subtree's codes interleave.
    #[test]
    fn leaves_follow_morton_order() {
        let m = crate::mesh::random_soup(5000, 9, 4.0, 0.3);
        let tris: Vec<[Vec3; 3]> = (0..m.len()).map(|i| m.triangle(i)).collect();
        let opts = BuildOptions::new(super::super::Builder::Lbvh, crate::HullKind::Aabb);
        let bvh = build(
            &super::super::fit::AabbFitter,
            &tris,
            &opts,
            crate::bvh::Hulls::Aabb,
        );
        let centroids: Vec<Vec3> = tris.iter().map(|t| Aabb::from_points(t).center()).collect();
        let (order, codes) = morton::sorted_with_codes(&centroids);
        assert_eq!(bvh.prim_ids, order);
        // An inner node's children split its code range at one bit: every code of the
        // first child is below every code of the second.
        fn range(bvh: &crate::Bvh, i: usize) -> (u32, u32) {
            let n = bvh.nodes[i];
            if n.is_leaf() {
                (n.first, n.first + n.count)
            } else {
                let (a, _) = range(bvh, n.first as usize);
                let (_, b) = range(bvh, n.first as usize + 1);
                (a, b)
            }
        }
        let mut checked = 0;
        for (i, n) in bvh.nodes.iter().enumerate() {
            if n.is_leaf() {
                continue;
            }
            let (a, mid) = range(&bvh, n.first as usize);
            let (mid2, b) = range(&bvh, n.first as usize + 1);
            assert_eq!((mid, range(&bvh, i)), (mid2, (a, b)));
            let (l, r) = (
                &codes[a as usize..mid as usize],
                &codes[mid as usize..b as usize],
            );
            assert!(l.last() < r.first() || l.first() == r.last(), "node {i}");
            checked += 1;
        }
        assert_eq!(checked, m.len() - 1);
    }
}
