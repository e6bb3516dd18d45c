//! Agglomerative clustering by mutual nearest neighbours, shared by PLOC and the exact
//! reference builder: each round every cluster finds the partner whose merged hull has
//! the least surface area, mutual pairs merge, and the rest carry on, until one is left.
//!
//! The builders differ only in where a cluster looks for its partner: among its
//! neighbours in Morton order (PLOC) or among all clusters (reference). Ties go to the
//! lower position, which makes every round's globally cheapest pair mutual, so each round
//! merges at least one pair, and makes the result independent of the thread count.

use super::fit::{Child, Fitter};
use super::tree::BuildTree;
use super::BuildOptions;
use glam::Vec3;
use rayon::prelude::*;

/// Where a cluster looks for its nearest neighbour.
#[derive(Clone, Copy)]
pub(crate) enum Search {
    /// Positions within ± this many in the current order.
    Window(usize),
    /// Every other cluster.
    All,
}

#[inline]
fn better(c: f32, j: usize, best: (f32, usize)) -> bool {
    c < best.0 || (c == best.0 && j < best.1)
}

/// Nearest neighbour (by position) of every cluster.
fn nearest<F: Fitter>(f: &F, shapes: &[F::Shape], search: Search) -> Vec<u32> {
    let m = shapes.len();
    match search {
        Search::All => (0..m)
            .into_par_iter()
            .map(|i| {
                let mut best = (f32::INFINITY, usize::MAX);
                for j in 0..m {
                    if j != i {
                        let c = f.merged_cost(&shapes[i], &shapes[j]);
                        if better(c, j, best) {
                            best = (c, j);
                        }
                    }
                }
                best.1 as u32
            })
            .collect(),
        Search::Window(r) => {
            let r = r.clamp(1, m - 1);
            // cost[i·r + k] = cost(i, i + k + 1): each pair evaluated once.
            let mut cost = vec![f32::INFINITY; m * r];
            cost.par_chunks_mut(r * 64).enumerate().for_each(|(chunk, out)| {
                for (o, c) in out.chunks_mut(r).enumerate() {
                    let i = chunk * 64 + o;
                    for (k, slot) in c.iter_mut().enumerate() {
                        let j = i + k + 1;
                        if j < m {
                            *slot = f.merged_cost(&shapes[i], &shapes[j]);
                        }
                    }
                }
            });
            (0..m)
                .into_par_iter()
                .map(|i| {
                    let mut best = (f32::INFINITY, usize::MAX);
                    for k in (0..r.min(i)).rev() {
                        let j = i - k - 1;
                        let c = cost[j * r + k];
                        if better(c, j, best) {
                            best = (c, j);
                        }
                    }
                    for k in 0..r {
                        let j = i + k + 1;
                        if j >= m {
                            break;
                        }
                        let c = cost[i * r + k];
                        if better(c, j, best) {
                            best = (c, j);
                        }
                    }
                    best.1 as u32
                })
                .collect()
        }
    }
}

fn child<'a, H>(hulls: &'a [H], tris: &'a [[Vec3; 3]], id: u32) -> Child<'a, H> {
    Child {
        hull: &hulls[id as usize],
        tri: tris.get(id as usize),
    }
}

/// Clusters the triangles, which start in the order `order`, into one tree.
pub(crate) fn cluster<F: Fitter>(
    f: &F,
    tris: &[[Vec3; 3]],
    order: Vec<u32>,
    search: Search,
    opts: &BuildOptions,
) -> BuildTree<F::Hull> {
    let n = tris.len();
    let mut hulls: Vec<F::Hull> = Vec::with_capacity(2 * n - 1);
    tris.par_iter().map(|t| f.leaf_hull(t)).collect_into_vec(&mut hulls);
    let mut children: Vec<[u32; 2]> = Vec::with_capacity(n.saturating_sub(1));
    let mut ids = order;
    let mut shapes: Vec<F::Shape> = ids.par_iter().map(|&i| f.leaf_shape(&tris[i as usize])).collect();
    while ids.len() > 1 {
        let m = ids.len();
        let nn = nearest(f, &shapes, search);
        // pair_of[i]: index into `pairs` if cluster i starts a merge.
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for i in 0..m {
            let j = nn[i] as usize;
            if i < j && nn[j] as usize == i {
                pairs.push((i as u32, j as u32));
            }
        }
        debug_assert!(!pairs.is_empty(), "the cheapest pair is always mutual");
        let merged: Vec<(F::Shape, F::Hull)> = pairs
            .par_iter()
            .map(|&(i, j)| {
                let (i, j) = (i as usize, j as usize);
                let s = f.merge(&shapes[i], &shapes[j]);
                let h = f.parent_hull(&s, child(&hulls, tris, ids[i]), child(&hulls, tris, ids[j]));
                (s, h)
            })
            .collect();
        let first_new = (n + children.len()) as u32;
        let mut new_index = vec![u32::MAX; m];
        for (p, &(i, j)) in pairs.iter().enumerate() {
            children.push([ids[i as usize], ids[j as usize]]);
            new_index[i as usize] = p as u32;
            new_index[j as usize] = u32::MAX - 1;
        }
        hulls.extend(merged.iter().map(|(_, h)| *h));
        let (next_ids, next_shapes): (Vec<u32>, Vec<F::Shape>) = (0..m)
            .into_par_iter()
            .filter_map(|i| match new_index[i] {
                u32::MAX => Some((ids[i], shapes[i].clone())),
                k if k == u32::MAX - 1 => None,
                p => Some((first_new + p, merged[p as usize].0.clone())),
            })
            .unzip();
        ids = next_ids;
        shapes = next_shapes;
        opts.report(1.0 - (ids.len() - 1) as f32 / (n.max(2) - 1) as f32);
    }
    BuildTree {
        n,
        children,
        hulls,
        root: ids[0],
    }
}
