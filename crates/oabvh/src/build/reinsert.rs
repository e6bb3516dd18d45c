//! Reinsertion (after Bittner, Hapala and Havran 2013, and Meister and Bittner 2018): a
//! tree's subtrees are taken out one at a time and put back where their axis aligned box
//! adds the least surface area, found by branch and bound from the root; each move
//! lowers the tree's SAH cost by its boxes or, where the old place is the best, leaves
//! it. The hulls of the nodes whose subtrees changed are then fitted again, to their
//! whole sets. PLOC runs it over the top of its tree, the part its top split builds
//! (see [`super::top_split`]), whose leaves are the clusters.

use super::binned::Bounds;
use super::fit::{Child, Fitter};
use crate::geom::Hull;
use glam::Vec3;
use rayon::prelude::*;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

const NONE: u32 = u32::MAX;

/// A search entry: its lower bound, node and induced cost (min-heap by bound).
struct Entry(f32, u32, f32);

impl PartialEq for Entry {
    fn eq(&self, o: &Self) -> bool {
        self.0 == o.0
    }
}
impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Entry {
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0)
    }
}

/// The tree as reinsertion edits it: leaves `0..n`, inner node `n + k` with
/// `children[k]`, every node's parent (`NONE` for the root) and axis aligned box.
struct Topo {
    n: usize,
    children: Vec<[u32; 2]>,
    parent: Vec<u32>,
    boxes: Vec<Bounds>,
    root: u32,
}

impl Topo {
    fn kids(&self, id: u32) -> Option<[u32; 2]> {
        (id as usize >= self.n).then(|| self.children[id as usize - self.n])
    }

    /// Recomputes boxes from `id` up to the root.
    fn refit_up(&mut self, mut id: u32) {
        while id != NONE {
            let [a, b] = self.children[id as usize - self.n];
            self.boxes[id as usize] = self.boxes[a as usize].union(&self.boxes[b as usize]);
            id = self.parent[id as usize];
        }
    }

    fn replace_child(&mut self, p: u32, old: u32, new: u32) {
        if p == NONE {
            self.root = new;
        } else {
            let c = &mut self.children[p as usize - self.n];
            if c[0] == old {
                c[0] = new;
            } else {
                c[1] = new;
            }
        }
        self.parent[new as usize] = p;
    }

    /// Takes subtree `x` (below the root's children) out and puts it back where it adds
    /// the least area; returns the area saved (0 where the old place is the best, up to
    /// rounding).
    fn reinsert(&mut self, x: u32, heap: &mut BinaryHeap<Entry>) -> f32 {
        let p = self.parent[x as usize];
        let g = self.parent[p as usize];
        let [a, b] = self.children[p as usize - self.n];
        let s = if a == x { b } else { a };
        // Out: the sibling takes the parent's place.
        let mut gain = self.boxes[p as usize].half_area();
        self.replace_child(g, p, s);
        let mut up = g;
        while up != NONE {
            let old = self.boxes[up as usize].half_area();
            let [a, b] = self.children[up as usize - self.n];
            self.boxes[up as usize] = self.boxes[a as usize].union(&self.boxes[b as usize]);
            gain += old - self.boxes[up as usize].half_area();
            up = self.parent[up as usize];
        }
        // Search: inserting beside node y costs area(y ∪ x) plus the growth of y's
        // ancestors (induced).
        let bx = self.boxes[x as usize];
        let ax = bx.half_area();
        let (mut best, mut best_at) = (f32::INFINITY, s);
        heap.clear();
        heap.push(Entry(ax, self.root, 0.0));
        while let Some(Entry(bound, y, induced)) = heap.pop() {
            if bound >= best {
                break;
            }
            let merged = self.boxes[y as usize].union(&bx).half_area();
            let c = induced + merged;
            if c < best {
                best = c;
                best_at = y;
            }
            if let Some(k) = self.kids(y) {
                let ind = induced + merged - self.boxes[y as usize].half_area();
                if ind + ax < best {
                    for c in k {
                        heap.push(Entry(ind + ax, c, ind));
                    }
                }
            }
        }
        // In: the old parent node becomes the new parent of `best_at` and `x`.
        let y = best_at;
        let yp = self.parent[y as usize];
        self.replace_child(yp, y, p);
        self.children[p as usize - self.n] = [y, x];
        self.parent[y as usize] = p;
        self.parent[x as usize] = p;
        self.refit_up(p);
        gain - best
    }
}

/// Subtrees with more leaves than this are fitted in parallel.
const PARALLEL_LEAVES: u32 = 4096;

/// Moves between checks of what they saved.
const BATCH: usize = 1024;
/// Reinsertion stops after a batch that saved less than this fraction of the cost.
const MIN_BATCH_GAIN: f64 = 1e-4;
/// Moves that saved less than this fraction of the cost in all are dropped, and the tree
/// kept as it was: renumbering it and fitting its hulls again would cost more build time
/// than they save (0.02: where moves save less, they save under 1 %, measured).
const MIN_TOTAL_GAIN: f64 = 0.02;

/// What reinsertion reads of a tree's leaves (numbered `0..len`).
pub(crate) trait Leaves<F: Fitter>: Sync {
    /// How many leaves.
    fn len(&self) -> usize;
    /// Leaf `i`'s axis aligned box.
    fn bounds(&self, i: usize) -> Bounds;
    /// Leaf `i`'s shape (the fitter's, over all its triangles).
    fn shape(&self, i: usize) -> F::Shape;
    /// Leaf `i`'s hull.
    fn hull(&self, i: usize) -> F::Hull;
    /// Its triangle where the leaf is one (the oriented fitter may align a parent to it).
    fn tri(&self, i: usize) -> Option<&[Vec3; 3]>;
}

/// A tree over `leaves`: inner node `len + k` has children `children[k]` (ids below
/// `len` are leaves) and hull `hulls[k]`; every inner node comes after its children.
pub(crate) struct Tree<'a, H> {
    pub children: &'a mut [[u32; 2]],
    pub hulls: &'a mut [H],
    pub root: u32,
}

/// Lowers `tree`'s SAH cost by reinserting the `fraction` of its nodes whose parents'
/// boxes their siblings leave the most unexplained, then fits again the hulls of the
/// nodes whose subtrees changed. Inner nodes are renumbered in post order (depth first,
/// left before right), still each after its children; returns the root's new id. Where
/// the moves save too little ([`MIN_TOTAL_GAIN`], or half of it in the first batch) the
/// tree is left as it was.
pub(crate) fn optimize<F: Fitter, L: Leaves<F>>(
    f: &F,
    leaves: &L,
    mut tree: Tree<F::Hull>,
    fraction: f32,
) -> u32 {
    let n = leaves.len();
    if n < 4 || fraction.is_nan() || fraction <= 0.0 {
        return tree.root;
    }
    let mut topo = Topo::new(leaves, tree.children, tree.root);
    let mut cand = Candidates::pick(&topo, fraction);
    let Some(dirty) = move_while_it_pays(&mut topo, &mut cand) else {
        return tree.root;
    };
    drop(cand);
    let order = PostOrder::of(&topo);
    order.renumber(&topo, &mut tree);
    order.refit(f, leaves, tree, &dirty)
}

impl Topo {
    /// The tree over `leaves` with inner node `n + k`'s children `children[k]` (each
    /// after its children) and root `root`, every node's box fitted to its leaves'.
    fn new<F: Fitter, L: Leaves<F>>(leaves: &L, children: &[[u32; 2]], root: u32) -> Topo {
        let n = leaves.len();
        let mut parent = vec![NONE; 2 * n - 1];
        for (i, c) in children.iter().enumerate() {
            for &k in c {
                parent[k as usize] = (n + i) as u32;
            }
        }
        let mut boxes: Vec<Bounds> = (0..n).into_par_iter().map(|i| leaves.bounds(i)).collect();
        boxes.reserve(n - 1);
        for c in children.iter() {
            let b = boxes[c[0] as usize].union(&boxes[c[1] as usize]);
            boxes.push(b);
        }
        Topo {
            n,
            children: children.to_vec(),
            parent,
            boxes,
            root,
        }
    }

    /// The candidate scores of inner node `n + i`'s children: the area of their parent
    /// that their sibling leaves unexplained, or −∞ (never moved) below the root.
    #[inline]
    fn scores(&self, i: usize) -> [(f32, u32); 2] {
        let n = self.n;
        let [a, b] = self.children[i];
        if self.parent[n + i] == NONE {
            return [(f32::NEG_INFINITY, a), (f32::NEG_INFINITY, b)];
        }
        let (aa, ab) = (
            self.boxes[a as usize].half_area(),
            self.boxes[b as usize].half_area(),
        );
        let ap = self.boxes[n + i].half_area();
        [(ap - ab, a), (ap - aa, b)]
    }

    /// The tree's cost by its boxes: Σ of the inner nodes' areas, in id order.
    fn cost(&self) -> f64 {
        self.boxes[self.n..]
            .iter()
            .map(|b| b.half_area() as f64)
            .sum()
    }

    /// The parent and grandparent of candidate `x` (scored `score`) where it may move
    /// now: it was scored (not −∞) and is neither the root nor a child of the root,
    /// whatever the moves before made it; else `None`.
    #[inline]
    fn movable(&self, score: f32, x: u32) -> Option<(u32, u32)> {
        let p = self.parent[x as usize];
        if score == f32::NEG_INFINITY || p == NONE || self.parent[p as usize] == NONE {
            return None;
        }
        Some((p, self.parent[p as usize]))
    }
}

/// Orders candidates best (highest score) first.
#[inline(always)]
fn best_first(a: &(f32, u32), b: &(f32, u32)) -> Ordering {
    b.0.total_cmp(&a.0)
}

/// The nodes to move: two scored per inner node ([`Topo::scores`]), of which the best
/// `k` come first, and the first batch of them in order.
struct Candidates {
    pairs: Vec<[(f32, u32); 2]>,
    /// How many are moved at most: the `fraction` of the nodes.
    k: usize,
    /// The first batch's length.
    first: usize,
}

impl Candidates {
    /// Scores every node below the root's children (read parent by parent, in id order)
    /// and picks the best `fraction` of the tree's nodes (at least one); only the first
    /// batch is put in order before it is known whether to go on.
    fn pick(topo: &Topo, fraction: f32) -> Self {
        let n = topo.n;
        let total = 2 * n - 1;
        let count = ((total as f64 * fraction as f64) as usize).max(1);
        let mut pairs = Vec::new();
        (0..n - 1)
            .into_par_iter()
            .map(|i| topo.scores(i))
            .collect_into_vec(&mut pairs);
        let cand = pairs.as_flattened_mut();
        let k = count.min(cand.len());
        cand.select_nth_unstable_by(k - 1, best_first);
        let cand = &mut cand[..k];
        let first = BATCH.min(k);
        if first < k {
            cand.select_nth_unstable_by(first - 1, best_first);
        }
        cand[..first].sort_unstable_by(best_first);
        Candidates { pairs, k, first }
    }

    /// The best `k`.
    fn best(&mut self) -> &mut [(f32, u32)] {
        &mut self.pairs.as_flattened_mut()[..self.k]
    }

    /// Puts the candidates after the first batch in order too.
    fn order_the_rest(&mut self) {
        let first = self.first;
        self.best()[first..].sort_unstable_by(best_first);
    }
}

/// Moves the candidates in order, batch by batch, while the batches pay
/// ([`Savings`]); returns the nodes whose subtrees changed (each with its ancestors),
/// or `None` where the moves saved too little to keep.
fn move_while_it_pays(topo: &mut Topo, cand: &mut Candidates) -> Option<Vec<bool>> {
    let k = cand.k;
    let mut moves = Moves::new(2 * topo.n - 1);
    let mut savings = Savings::of(topo);
    let mut done = 0;
    while done < k {
        let end = (done + BATCH).min(k);
        let saved = moves.apply(topo, &cand.best()[done..end]);
        savings.book(saved);
        if done == 0 {
            if savings.first_batch_too_little(saved) {
                return None;
            }
            cand.order_the_rest();
        }
        done = end;
        if savings.batch_too_little(saved) {
            break;
        }
    }
    (!savings.too_little_in_all()).then_some(moves.dirty)
}

/// The moves made so far: every node whose subtree they changed is marked dirty.
struct Moves {
    dirty: Vec<bool>,
    /// The search's heap, kept between moves.
    heap: BinaryHeap<Entry>,
}

impl Moves {
    /// None made yet, in a tree of `total` nodes.
    fn new(total: usize) -> Self {
        Moves {
            dirty: vec![false; total],
            heap: BinaryHeap::new(),
        }
    }

    /// Reinserts the batch's candidates in order ([`Topo::reinsert`]), those that may
    /// move then ([`Topo::movable`]), and marks what they changed; returns the area they
    /// saved, summed in order.
    fn apply(&mut self, topo: &mut Topo, batch: &[(f32, u32)]) -> f64 {
        let mut saved = 0.0f64;
        for &(score, x) in batch {
            let Some((p, g)) = topo.movable(score, x) else {
                continue;
            };
            saved += topo.reinsert(x, &mut self.heap) as f64;
            self.mark(topo, p, g);
        }
        saved
    }

    /// Marks what the move of a node from under parent `p` (then under `g`) changed:
    /// `p`, the ancestors it left and those it joined.
    #[inline]
    fn mark(&mut self, topo: &Topo, p: u32, g: u32) {
        // Every ancestor of a marked node is marked, so marking up a path stops at a
        // marked node; `p`, the moved parent, is marked afresh (its ancestors are new).
        self.dirty[p as usize] = true;
        for start in [g, topo.parent[p as usize]] {
            let mut up = start;
            while up != NONE && !self.dirty[up as usize] {
                self.dirty[up as usize] = true;
                up = topo.parent[up as usize];
            }
        }
    }
}

/// The tree's cost by its boxes (Σ inner areas) before the moves and after the batches
/// so far: once a batch saves less than [`MIN_BATCH_GAIN`] of it, the rest would save
/// less.
struct Savings {
    start: f64,
    cost: f64,
}

impl Savings {
    /// Before any move.
    fn of(topo: &Topo) -> Self {
        let start = topo.cost();
        Savings { start, cost: start }
    }

    /// Takes a batch's saving off the cost.
    #[inline]
    fn book(&mut self, saved: f64) {
        self.cost -= saved;
    }

    /// Whether the first batch saved too little to go on: the first batch saves the
    /// most, so where it saves less than half of [`MIN_TOTAL_GAIN`], the rest cannot make
    /// up the difference.
    #[inline]
    fn first_batch_too_little(&self, saved: f64) -> bool {
        saved < 0.5 * MIN_TOTAL_GAIN * self.start
    }

    /// Whether a batch (booked) saved too little for another: less than
    /// [`MIN_BATCH_GAIN`] of the cost now.
    #[inline]
    fn batch_too_little(&self, saved: f64) -> bool {
        saved < MIN_BATCH_GAIN * self.cost
    }

    /// Whether the moves saved too little in all to keep: less than [`MIN_TOTAL_GAIN`]
    /// of the cost before them.
    #[inline]
    fn too_little_in_all(&self) -> bool {
        self.cost > (1.0 - MIN_TOTAL_GAIN) * self.start
    }
}

/// The moved tree's inner nodes in post order (depth first, left before right), so
/// that each subtree's inner nodes are one range of the new ids.
struct PostOrder {
    /// The old id of each new inner node `n + k`.
    inner: Vec<u32>,
    /// Leaves under each node (by old id; 1 for a leaf).
    size: Vec<u32>,
    /// Each node's new id (a leaf's is its own).
    new_id: Vec<u32>,
}

impl PostOrder {
    /// The order of `topo`'s nodes.
    fn of(topo: &Topo) -> Self {
        let n = topo.n;
        let total = 2 * n - 1;
        let mut inner = Vec::with_capacity(n - 1);
        let mut size = vec![1u32; total];
        let mut new_id = vec![NONE; total];
        let mut stack = vec![(topo.root, false)];
        while let Some((id, expanded)) = stack.pop() {
            match topo.kids(id) {
                Some([a, b]) if !expanded => {
                    stack.push((id, true));
                    stack.push((b, false));
                    stack.push((a, false));
                }
                Some([a, b]) => {
                    size[id as usize] = size[a as usize] + size[b as usize];
                    new_id[id as usize] = (n + inner.len()) as u32;
                    inner.push(id);
                }
                None => new_id[id as usize] = id,
            }
        }
        PostOrder {
            inner,
            size,
            new_id,
        }
    }

    /// Writes `topo` to `tree` in the new ids: each inner node's children, and its hull
    /// as it was before the moves (moved to its new id).
    fn renumber<H: Hull>(&self, topo: &Topo, tree: &mut Tree<H>) {
        let n = topo.n;
        let new_id = &self.new_id;
        let old_hulls: Vec<H> = tree.hulls.to_vec();
        let children: Vec<[u32; 2]> = self
            .inner
            .par_iter()
            .map(|&id| topo.children[id as usize - n].map(|c| new_id[c as usize]))
            .collect();
        tree.children.copy_from_slice(&children);
        tree.hulls
            .par_iter_mut()
            .zip(&self.inner)
            .for_each(|(h, &id)| *h = old_hulls[id as usize - n]);
    }

    /// Fits again, in the renumbered `tree`, the hulls of the nodes marked `dirty` (by
    /// old id); returns the root's new id, the last.
    fn refit<F: Fitter, L: Leaves<F>>(
        &self,
        f: &F,
        leaves: &L,
        tree: Tree<F::Hull>,
        dirty: &[bool],
    ) -> u32 {
        let n = leaves.len();
        let refit = Refit {
            f,
            leaves,
            n,
            children: tree.children,
            dirty: &self
                .inner
                .iter()
                .map(|&id| dirty[id as usize])
                .collect::<Vec<_>>(),
            size: &self
                .inner
                .iter()
                .map(|&id| self.size[id as usize])
                .collect::<Vec<_>>(),
        };
        let root = (2 * n - 2) as u32;
        refit.refit(root, tree.hulls);
        root
    }
}

/// The hulls' fit after the moves, over inner ids in post order.
struct Refit<'a, F: Fitter, L> {
    f: &'a F,
    leaves: &'a L,
    n: usize,
    children: &'a [[u32; 2]],
    dirty: &'a [bool],
    /// Leaves under each inner node.
    size: &'a [u32],
}

impl<F: Fitter, L: Leaves<F>> Refit<'_, F, L> {
    /// The shape of subtree `id`, fitting the hulls of its changed nodes; `hulls` holds
    /// the hulls of its inner nodes (its range of inner ids, `id`'s last).
    fn refit(&self, id: u32, hulls: &mut [F::Hull]) -> F::Shape {
        let n = self.n;
        if (id as usize) < n {
            return self.leaves.shape(id as usize);
        }
        let i = id as usize - n;
        if !self.dirty[i] {
            return self.shape(id);
        }
        let [a, b] = self.children[i];
        let inner = |c: u32| {
            (c as usize)
                .checked_sub(n)
                .map_or(0, |k| self.size[k] as usize - 1)
        };
        let (lh, rest) = hulls.split_at_mut(inner(a));
        let (rh, mine) = rest.split_at_mut(inner(b));
        let (sa, sb) = if self.size[i] > PARALLEL_LEAVES {
            rayon::join(|| self.refit(a, lh), || self.refit(b, rh))
        } else {
            (self.refit(a, lh), self.refit(b, rh))
        };
        let hull_of = |c: u32, h: &[F::Hull]| match (c as usize).checked_sub(n) {
            None => self.leaves.hull(c as usize),
            Some(_) => *h.last().expect("an inner child's hull"),
        };
        let (ha, hb) = (hull_of(a, lh), hull_of(b, rh));
        let tri = |c: u32| {
            ((c as usize) < n)
                .then(|| self.leaves.tri(c as usize))
                .flatten()
        };
        let shape = self.f.merge(&sa, &sb);
        mine[0] = self.f.parent_hull(
            &shape,
            Child {
                hull: &ha,
                tri: tri(a),
            },
            Child {
                hull: &hb,
                tri: tri(b),
            },
        );
        shape
    }

    /// The shape of an unchanged subtree: its leaves' shapes merged.
    fn shape(&self, id: u32) -> F::Shape {
        let n = self.n;
        if (id as usize) < n {
            return self.leaves.shape(id as usize);
        }
        let i = id as usize - n;
        let [a, b] = self.children[i];
        if self.size[i] > PARALLEL_LEAVES {
            let (sa, sb) = rayon::join(|| self.shape(a), || self.shape(b));
            return self.f.merge(&sa, &sb);
        }
        let mut s = F::Shape::default();
        let mut stack = vec![id];
        while let Some(c) = stack.pop() {
            if (c as usize) < n {
                s = self.f.merge(&s, &self.leaves.shape(c as usize));
            } else {
                stack.extend(self.children[c as usize - n]);
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::fit::{AabbFitter, ObbFitter};
    use crate::rng::Rng;
    use glam::Vec3A;

    struct Tris<'a, F: Fitter>(&'a F, Vec<[Vec3; 3]>);

    impl<F: Fitter> Leaves<F> for Tris<'_, F> {
        fn len(&self) -> usize {
            self.1.len()
        }
        fn bounds(&self, i: usize) -> Bounds {
            let [a, b, c] = self.1[i].map(Vec3A::from);
            Bounds {
                lo: a.min(b).min(c),
                hi: a.max(b).max(c),
            }
        }
        fn shape(&self, i: usize) -> F::Shape {
            self.0.leaf_shape(&self.1[i])
        }
        fn hull(&self, i: usize) -> F::Hull {
            self.0.leaf_hull(&self.1[i])
        }
        fn tri(&self, i: usize) -> Option<&[Vec3; 3]> {
            Some(&self.1[i])
        }
    }

    /// Every inner hull fitted from scratch, and the Σ of inner box areas, of a tree
    /// whose inner nodes follow their children; also checks that each leaf is reached
    /// once from the root.
    fn fit_all<F: Fitter>(
        f: &F,
        l: &Tris<F>,
        children: &[[u32; 2]],
        root: u32,
    ) -> (Vec<F::Hull>, f64) {
        let n = l.len();
        let mut shapes: Vec<Option<F::Shape>> = (0..n).map(|i| Some(l.shape(i))).collect();
        let mut hulls = Vec::new();
        let mut boxes: Vec<Bounds> = (0..n).map(|i| l.bounds(i)).collect();
        let mut cost = 0.0;
        for (k, &[a, b]) in children.iter().enumerate() {
            assert!(
                (a as usize) < n + k && (b as usize) < n + k,
                "a child after its parent"
            );
            let sa = shapes[a as usize].take().expect("a node with one parent");
            let sb = shapes[b as usize].take().expect("a node with one parent");
            let s = f.merge(&sa, &sb);
            let hull_of = |c: u32| {
                if (c as usize) < n {
                    l.hull(c as usize)
                } else {
                    hulls[c as usize - n]
                }
            };
            let tri = |c: u32| ((c as usize) < n).then(|| &l.1[c as usize]);
            let h = f.parent_hull(
                &s,
                Child {
                    hull: &hull_of(a),
                    tri: tri(a),
                },
                Child {
                    hull: &hull_of(b),
                    tri: tri(b),
                },
            );
            hulls.push(h);
            shapes.push(Some(s));
            let bx = boxes[a as usize].union(&boxes[b as usize]);
            cost += bx.half_area() as f64;
            boxes.push(bx);
        }
        assert_eq!(root as usize, n + children.len() - 1);
        assert_eq!(shapes.iter().filter(|s| s.is_some()).count(), 1, "one root");
        (hulls, cost)
    }

    /// Random triangles paired badly (in random order, as a balanced tree): reinsertion
    /// keeps a tree over every leaf with children first, lowers its box cost, and its
    /// hulls are exactly those fitted again from scratch (those it refitted and those it
    /// kept), for both fitters.
    fn check<F: Fitter>(f: &F, seed: u64) {
        let mut rng = Rng::new(seed);
        // One tree large enough for the parallel refit.
        let n = if seed == 3 {
            9000
        } else {
            300 + seed as usize * 50
        };
        let tris: Vec<[Vec3; 3]> = (0..n)
            .map(|_| {
                let c = Vec3::new(
                    rng.range(-9.0, 9.0),
                    rng.range(-9.0, 9.0),
                    rng.range(-1.0, 1.0),
                );
                [0; 3].map(|_| c + rng.unit_vector() * rng.range(0.05, 3.0))
            })
            .collect();
        let l = Tris(f, tris);
        // A balanced tree over the leaves in random order.
        let mut level: Vec<u32> = (0..n as u32).collect();
        for i in (1..n).rev() {
            level.swap(i, rng.below(i + 1));
        }
        let mut children = Vec::new();
        while level.len() > 1 {
            let mut next = Vec::new();
            for pair in level.chunks(2) {
                if let [a, b] = pair {
                    children.push([*a, *b]);
                    next.push((n + children.len() - 1) as u32);
                } else {
                    next.push(pair[0]);
                }
            }
            level = next;
        }
        let root = level[0];
        let (mut hulls, before) = fit_all(f, &l, &children, root);
        let new_root = optimize(
            f,
            &l,
            Tree {
                children: &mut children,
                hulls: &mut hulls,
                root,
            },
            1.0,
        );
        let (fresh, after) = fit_all(f, &l, &children, new_root);
        assert!(after < 0.9 * before, "box cost {before} -> {after}");
        let bits = |h: &F::Hull| format!("{h:?}");
        for (k, (a, b)) in hulls.iter().zip(&fresh).enumerate() {
            assert_eq!(bits(a), bits(b), "inner node {k}");
        }
    }

    #[test]
    fn reinsertion_lowers_the_cost_and_keeps_exact_hulls() {
        for seed in 0..4 {
            check(&AabbFitter, seed);
            check(&ObbFitter::new(0.9), seed);
        }
    }
}
