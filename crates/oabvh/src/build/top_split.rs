//! The top of a PLOC tree by top-down binned SAH over its last clusters.
//!
//! Clustering by the least merged surface area builds good small subtrees, but as clusters
//! grow, the greedy pairing joins clusters that a split seeing all of them at once would
//! keep apart: even the exact agglomerative clustering (the reference builder, Walter et
//! al. 2008) needs more node tests per ray than a binned SAH split (Wald 2007). So PLOC
//! stops once its clusters average a few triangles ([`TopSplitConfig::fraction`]) and the
//! tree above them is split top-down, by the axis aligned boxes of the clusters and their
//! triangle counts; the hulls of the new nodes are fitted to their whole sets as
//! everywhere else.
//!
//! [`TopSplitConfig::fraction`]: super::TopSplitConfig::fraction

use super::binned::{self, Binned};
use super::fit::{Child, Fitter};
use super::reinsert;
use glam::{Vec3, Vec3A};

/// Item counts above which the two halves are split in parallel.
const PARALLEL_MIN: usize = 4096;
/// Past this depth splits are at the middle, which bounds the depth by 48 + log2 m.
const MAX_SAH_DEPTH: usize = 48;

/// One cluster left by the clustering.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Item {
    /// Its axis aligned box.
    pub lo: Vec3A,
    pub hi: Vec3A,
    /// Its node id.
    pub id: u32,
    /// Where its shape is in the shapes given to [`split_top`].
    pub slot: u32,
    /// Its triangles.
    pub count: u32,
}

impl Binned for Item {
    fn lo(&self) -> Vec3A {
        self.lo
    }
    fn hi(&self) -> Vec3A {
        self.hi
    }
    fn count(&self) -> u32 {
        self.count
    }
}

impl Item {
    /// The cluster with node id `id` whose shape is `shape` (at `slot`), over `count`
    /// triangles.
    /// Its box is the shape's in the fitter's split frame `frame` ([`Fitter::split_frame`]).
    pub fn of<F: Fitter>(
        f: &F,
        shape: &F::Shape,
        id: u32,
        slot: u32,
        count: u32,
        frame: usize,
    ) -> Self {
        let b = f.split_bounds(shape, frame);
        Item {
            lo: b.min.into(),
            hi: b.max.into(),
            id,
            slot,
            count,
        }
    }
}

/// What the split reads of the tree the clustering left.
struct Below<'a, F: Fitter> {
    f: &'a F,
    tris: &'a [[Vec3; 3]],
    /// The clusters' shapes, by [`Item::slot`].
    shapes: &'a [F::Shape],
    /// Hulls of every node so far (ids below `first_id`).
    hulls: &'a [F::Hull],
    /// The id of the first node the split makes.
    first_id: u32,
}

/// Builds the tree over `items` (at least one), whose shapes are `shapes[item.slot]`.
/// `hulls` holds every node's hull so far (ids `0..first_id`) and room for the
/// `items.len() − 1` inner nodes the split makes; they take ids `first_id..`, each after
/// its descendants, with node `first_id + k`'s children written to `children[k]` and its
/// hull to `hulls[first_id + k]`. Returns the root's id.
pub(crate) fn split_top<F: Fitter>(
    f: &F,
    tris: &[[Vec3; 3]],
    shapes: &[F::Shape],
    items: &mut [Item],
    children: &mut [[u32; 2]],
    hulls: &mut [F::Hull],
    reinsert: f32,
) -> u32 {
    assert!(!items.is_empty() && children.len() == items.len() - 1);
    let first_id = hulls.len() - children.len();
    let (below, above) = hulls.split_at_mut(first_id);
    let below = Below {
        f,
        tris,
        shapes,
        hulls: below,
        first_id: first_id as u32,
    };
    let root = subtree(&below, items, 0, children, above, 0).0;
    if reinsert > 0.0 && items.len() >= 4 {
        return reinsert_top(&below, items, children, above, root, reinsert);
    }
    root
}

/// The top's clusters, as the leaves [`reinsert::optimize`] reads.
struct Clusters<'a, F: Fitter> {
    below: &'a Below<'a, F>,
    items: &'a [Item],
}

impl<F: Fitter> reinsert::Leaves<F> for Clusters<'_, F> {
    fn len(&self) -> usize {
        self.items.len()
    }
    fn bounds(&self, i: usize) -> binned::Bounds {
        binned::Bounds {
            lo: self.items[i].lo,
            hi: self.items[i].hi,
        }
    }
    fn shape(&self, i: usize) -> F::Shape {
        self.below.shapes[self.items[i].slot as usize]
    }
    fn hull(&self, i: usize) -> F::Hull {
        self.below.hulls[self.items[i].id as usize]
    }
    fn tri(&self, i: usize) -> Option<&[Vec3; 3]> {
        self.below.tris.get(self.items[i].id as usize)
    }
}

/// Reinserts nodes of the top over `items` (its leaves; inner node `first_id + k` has
/// `children[k]` and `hulls[k]`, the root `root`); returns the new root's id.
fn reinsert_top<F: Fitter>(
    below: &Below<F>,
    items: &[Item],
    children: &mut [[u32; 2]],
    hulls: &mut [F::Hull],
    root: u32,
    fraction: f32,
) -> u32 {
    let (m, first) = (items.len() as u32, below.first_id);
    // Each cluster's position, by its id (all below `first`).
    let mut local = vec![u32::MAX; first as usize];
    for (i, it) in items.iter().enumerate() {
        local[it.id as usize] = i as u32;
    }
    let to_local = |c: u32| {
        if c >= first {
            m + (c - first)
        } else {
            local[c as usize]
        }
    };
    for c in children.iter_mut() {
        *c = c.map(to_local);
    }
    let new_root = reinsert::optimize(
        below.f,
        &Clusters { below, items },
        reinsert::Tree {
            children,
            hulls,
            root: to_local(root),
        },
        fraction,
    );
    let to_global = |c: u32| {
        if c >= m {
            first + (c - m)
        } else {
            items[c as usize].id
        }
    };
    for c in children.iter_mut() {
        *c = c.map(to_global);
    }
    to_global(new_root)
}

/// The subtree over `items`, its inner nodes at offsets `base..` of the top's (the root
/// last). Returns its root's id, shape and hull.
fn subtree<F: Fitter>(
    ctx: &Below<F>,
    items: &mut [Item],
    base: usize,
    children: &mut [[u32; 2]],
    hulls: &mut [F::Hull],
    depth: usize,
) -> (u32, F::Shape, F::Hull) {
    if let [one] = items {
        return (
            one.id,
            ctx.shapes[one.slot as usize],
            ctx.hulls[one.id as usize],
        );
    }
    let m = items.len();
    let mid = if depth < MAX_SAH_DEPTH {
        split(items)
    } else {
        None
    }
    .unwrap_or(m / 2);
    let (l, r) = items.split_at_mut(mid);
    let (lc, rest) = children.split_at_mut(mid - 1);
    let (rc, own_c) = rest.split_at_mut(r.len() - 1);
    let (lh, rest) = hulls.split_at_mut(mid - 1);
    let (rh, own_h) = rest.split_at_mut(r.len() - 1);
    let rb = base + mid - 1;
    let ((li, ls, lhull), (ri, rs, rhull)) = if l.len() + r.len() > PARALLEL_MIN {
        rayon::join(
            || subtree(ctx, l, base, lc, lh, depth + 1),
            || subtree(ctx, r, rb, rc, rh, depth + 1),
        )
    } else {
        (
            subtree(ctx, l, base, lc, lh, depth + 1),
            subtree(ctx, r, rb, rc, rh, depth + 1),
        )
    };
    let shape = ctx.f.merge(&ls, &rs);
    let hull = ctx.f.parent_hull(
        &shape,
        Child {
            hull: &lhull,
            tri: ctx.tris.get(li as usize),
        },
        Child {
            hull: &rhull,
            tri: ctx.tris.get(ri as usize),
        },
    );
    own_c[0] = [li, ri];
    own_h[0] = hull;
    (ctx.first_id + (base + m - 2) as u32, shape, hull)
}

/// Partitions `items` by the binned split of least `count · area` and returns how many
/// go first, or `None` where no split separates them (all centres in one bin).
fn split(items: &mut [Item]) -> Option<usize> {
    if items.len() == 2 {
        // Two items split one way only.
        return Some(1);
    }
    let best = binned::best(items)?;
    Some(binned::partition(items, &best))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::fit::{AabbFitter, Fitter};
    use crate::geom::Aabb;

    /// Unit triangles at the given x offsets, as leaves (ids = triangle numbers).
    fn leaves(xs: &[f32]) -> (Vec<[Vec3; 3]>, Vec<Item>, Vec<crate::build::fit::AabbShape>) {
        let tris: Vec<[Vec3; 3]> = xs
            .iter()
            .map(|&x| {
                [
                    Vec3::new(x, 0.0, 0.0),
                    Vec3::new(x + 1.0, 0.0, 0.0),
                    Vec3::new(x, 1.0, 0.0),
                ]
            })
            .collect();
        let f = AabbFitter;
        let shapes: Vec<_> = tris.iter().map(|t| f.leaf_shape(t)).collect();
        let items = (0..tris.len() as u32)
            .map(|i| Item::of(&f, &shapes[i as usize], i, i, 1, 0))
            .collect();
        (tris, items, shapes)
    }

    /// What [`top`] made.
    struct Top {
        root: u32,
        children: Vec<[u32; 2]>,
        hulls: Vec<Aabb>,
        tris: Vec<[Vec3; 3]>,
    }

    /// Splits triangles at these x offsets.
    fn top(xs: &[f32]) -> Top {
        let (tris, mut items, shapes) = leaves(xs);
        let f = AabbFitter;
        let n = tris.len();
        let mut hulls: Vec<Aabb> = tris.iter().map(|t| f.leaf_hull(t)).collect();
        hulls.resize(2 * n - 1, Aabb::EMPTY);
        let mut children = vec![[0u32; 2]; n - 1];
        let root = split_top(
            &f,
            &tris,
            &shapes,
            &mut items,
            &mut children,
            &mut hulls,
            0.0,
        );
        let hulls = hulls.split_off(n);
        Top {
            root,
            children,
            hulls,
            tris,
        }
    }

    /// Leaves under node `id` (ids below `n` are leaves).
    fn under(id: u32, n: u32, children: &[[u32; 2]]) -> Vec<u32> {
        if id < n {
            return vec![id];
        }
        let [a, b] = children[(id - n) as usize];
        let mut v = under(a, n, children);
        v.extend(under(b, n, children));
        v.sort_unstable();
        v
    }

    #[test]
    fn the_split_separates_two_groups_and_every_node_follows_its_children() {
        // Ten triangles near 0 and six near 100, shuffled.
        let xs = [
            100.0, 3.0, 0.0, 104.0, 7.0, 1.0, 9.0, 102.0, 2.0, 5.0, 108.0, 4.0, 6.0, 110.0, 8.0,
            112.0,
        ];
        let Top {
            root,
            children,
            hulls,
            tris,
        } = top(&xs);
        let n = xs.len() as u32;
        assert_eq!(root, 2 * n - 2, "the root is the last node");
        let [a, b] = children[(root - n) as usize];
        let groups = [under(a, n, &children), under(b, n, &children)];
        let near: Vec<u32> = (0..n).filter(|&i| xs[i as usize] < 50.0).collect();
        let far: Vec<u32> = (0..n).filter(|&i| xs[i as usize] > 50.0).collect();
        assert!(
            groups == [near.clone(), far.clone()] || groups == [far, near],
            "{groups:?}"
        );
        for (k, &[a, b]) in children.iter().enumerate() {
            let id = n + k as u32;
            assert!(
                a < id && b < id,
                "node {id} comes before a child ({a}, {b})"
            );
            // Each hull is the box of the triangles under it.
            let want = under(id, n, &children).iter().fold(Aabb::EMPTY, |acc, &t| {
                acc.union(&Aabb::from_points(&tris[t as usize]))
            });
            assert_eq!(hulls[k], want, "node {id}");
        }
        assert_eq!(under(root, n, &children), (0..n).collect::<Vec<_>>());
    }

    #[test]
    fn coincident_items_split_in_halves() {
        let xs = [3.0; 1000];
        let Top { root, children, .. } = top(&xs);
        let n = xs.len() as u32;
        let depth = |id: u32| {
            let mut best = 0;
            let mut stack = vec![(id, 0)];
            while let Some((i, d)) = stack.pop() {
                best = best.max(d);
                if i >= n {
                    let [a, b] = children[(i - n) as usize];
                    stack.push((a, d + 1));
                    stack.push((b, d + 1));
                }
            }
            best
        };
        assert_eq!(depth(root), 10, "1000 items in halves are 10 levels deep");
        assert_eq!(under(root, n, &children), (0..n).collect::<Vec<_>>());
    }
}
