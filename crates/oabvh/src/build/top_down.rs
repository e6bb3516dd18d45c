//! The recursion shared by the top-down builders (binned SAH, LBVH): a [`Splitter`]
//! divides a node's items in two, the halves are built (in parallel above a size), and
//! hulls are fitted bottom-up on the way back, so the same topology can carry axis
//! aligned or oriented boxes. Nodes are written straight into the final layout (depth
//! first, siblings adjacent, as [`BuildTree::flatten`](super::tree::BuildTree::flatten)
//! lays out the bottom-up builders' trees): a node's subtree of m leaves takes 2m − 1
//! slots, so each half's slots are known when it is split off, and the leaves come out
//! in the items' final order.

use super::fit::{Child, Fitter};
use super::tree::{finish, par_filled};
use super::BuildOptions;
use crate::bvh::{Bvh, Hulls, Node};
use glam::Vec3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Below this many items a subtree is built on the current thread.
pub(crate) const PARALLEL_MIN: usize = 4096;

/// `rayon::join(a, b)` for the halves of a node of more than [`PARALLEL_MIN`] items, of
/// `sizes` items each, adding to the progress `(done, of, opts)` the halves small enough
/// to be built on one thread. Counting per such subtree rather than per leaf: a counter
/// shared by the threads and bumped at every leaf would cost more than the rest of a
/// leaf's work (its cache line moving between the cores).
pub(crate) fn join_counted<RA: Send, RB: Send>(
    (done, of, opts): (&AtomicUsize, usize, &BuildOptions),
    sizes: [usize; 2],
    a: impl FnOnce() -> RA + Send,
    b: impl FnOnce() -> RB + Send,
) -> (RA, RB) {
    let sequential: usize = sizes.into_iter().filter(|&l| l <= PARALLEL_MIN).sum();
    let built = rayon::join(a, b);
    if sequential > 0 {
        let so_far = done.fetch_add(sequential, Ordering::Relaxed) + sequential;
        // Below 1 (spatial splits count pieces, which outnumber the triangles): the build
        // reports 1 itself when it is done.
        opts.report((so_far as f32 / of as f32).min(0.99));
    }
    built
}

/// How a top-down builder divides a node.
pub(crate) trait Splitter: Sync {
    /// What stands for a triangle while building.
    type Item: Copy + Send + Sync;
    /// The triangle an item stands for.
    fn prim(&self, item: Self::Item) -> u32;
    /// Reorders `items` (at least two) so that the first `m` go to one child and the
    /// rest to the other; returns `m`, from 1 to `items.len() − 1`.
    fn split(&self, items: &mut [Self::Item], depth: usize) -> usize;
}

struct Ctx<'a, F: Fitter, S: Splitter> {
    f: &'a F,
    s: &'a S,
    tris: &'a [[Vec3; 3]],
    n: usize,
    done: AtomicUsize,
    opts: &'a BuildOptions,
}

/// Where a subtree goes: its root's slot, its descendants' slots from `base` on, and the
/// index of its first leaf.
struct Out<'a, H> {
    node: &'a mut Node,
    hull: &'a mut H,
    nodes: &'a mut [Node],
    hulls: &'a mut [H],
    base: u32,
    first: u32,
}

/// Builds the subtree over `items` into `out`; returns its shape and, for a leaf, its
/// triangle (which the oriented fitter's parent may align to).
fn build_rec<'t, F: Fitter, S: Splitter>(
    ctx: &Ctx<'t, F, S>,
    items: &mut [S::Item],
    out: Out<F::Hull>,
    depth: usize,
) -> (F::Shape, Option<&'t [Vec3; 3]>) {
    if items.len() == 1 {
        let tri = &ctx.tris[ctx.s.prim(items[0]) as usize];
        *out.node = Node {
            first: out.first,
            count: 1,
        };
        *out.hull = ctx.f.leaf_hull(tri);
        return (ctx.f.leaf_shape(tri), Some(tri));
    }
    let mid = ctx.s.split(items, depth);
    debug_assert!(mid > 0 && mid < items.len());
    *out.node = Node {
        first: out.base,
        count: 0,
    };
    // The children's pair, then the left subtree's descendants, then the right one's.
    let left_slots = 2 * mid - 2;
    let (pair_n, rest_n) = out.nodes.split_at_mut(2);
    let (pair_h, rest_h) = out.hulls.split_at_mut(2);
    let ([ln, rn], [lh, rh]) = (pair_n, pair_h) else {
        unreachable!("a pair")
    };
    let (l_nodes, r_nodes) = rest_n.split_at_mut(left_slots);
    let (l_hulls, r_hulls) = rest_h.split_at_mut(left_slots);
    let left = Out {
        node: ln,
        hull: lh,
        nodes: l_nodes,
        hulls: l_hulls,
        base: out.base + 2,
        first: out.first,
    };
    let right = Out {
        node: rn,
        hull: rh,
        nodes: r_nodes,
        hulls: r_hulls,
        base: out.base + 2 + left_slots as u32,
        first: out.first + mid as u32,
    };
    let (l_items, r_items) = items.split_at_mut(mid);
    let ((lsh, lt), (rsh, rt)) = if l_items.len() + r_items.len() > PARALLEL_MIN {
        let sizes = [l_items.len(), r_items.len()];
        join_counted(
            (&ctx.done, ctx.n, ctx.opts),
            sizes,
            || build_rec(ctx, l_items, left, depth + 1),
            || build_rec(ctx, r_items, right, depth + 1),
        )
    } else {
        (
            build_rec(ctx, l_items, left, depth + 1),
            build_rec(ctx, r_items, right, depth + 1),
        )
    };
    let shape = ctx.f.merge(&lsh, &rsh);
    *out.hull = ctx.f.parent_hull(
        &shape,
        Child {
            hull: &*lh,
            tri: lt,
        },
        Child {
            hull: &*rh,
            tri: rt,
        },
    );
    (shape, None)
}

/// The hierarchy over `items` (one per triangle of `tris`), divided by `s`.
pub(crate) fn build<F: Fitter, S: Splitter>(
    f: &F,
    s: &S,
    tris: &[[Vec3; 3]],
    mut items: Vec<S::Item>,
    opts: &BuildOptions,
    wrap: fn(Vec<F::Hull>) -> Hulls,
) -> Bvh {
    let n = tris.len();
    debug_assert_eq!(items.len(), n);
    // Filled in parallel: the first touch of fresh pages is much of these buffers' cost.
    let mut nodes = par_filled(2 * n - 1, Node::default());
    let mut hulls = par_filled(2 * n - 1, F::Hull::default());
    let ctx = Ctx {
        f,
        s,
        tris,
        n,
        done: AtomicUsize::new(0),
        opts,
    };
    let (node, nodes_rest) = nodes.split_first_mut().expect("at least one node");
    let (hull, hulls_rest) = hulls.split_first_mut().expect("at least one hull");
    let out = Out {
        node,
        hull,
        nodes: nodes_rest,
        hulls: hulls_rest,
        base: 1,
        first: 0,
    };
    build_rec(&ctx, &mut items, out, 0);
    let mut leaf_ids = crate::memory::huge_vec(n);
    items
        .par_iter()
        .map(|&i| s.prim(i))
        .collect_into_vec(&mut leaf_ids);
    finish(nodes, hulls, leaf_ids, tris, None, wrap)
}
