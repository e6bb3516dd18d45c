//! Small subtrees re-split top-down with triangles counted in blocks of four, so that the
//! collapse into the 8-wide form (whose leaves are whole binary subtrees, tested four
//! triangles at a time) finds full blocks to take as leaves.
//!
//! PLOC's clustering pairs triangles by the smallest merged hull and knows nothing of
//! blocks, so its small subtrees split 5 + 3 as readily as 4 + 4, and the wide form's
//! leaves were 76–81 % full on the shared meshes. Rebuilding every subtree of at most 16
//! triangles by a full sweep over centroids whose cost counts `area × ⌈count / 4⌉` per
//! side (Embree's convention) makes them 88–89 % full on sponza and the bunny and lowers
//! the wide form's SAH there by 2–5 %, for diffuse rays 1–9 % faster; with the sweep
//! it costs 1.13–1.28× the build time (each hull is still fitted once: the clustering
//! runs with [`ShapesOnly`]), so it is an option
//! ([`BuildOptions::block_split`](super::BuildOptions)), off by default.

use super::fit::{Child, Fitter};
use super::tree::{BuildTree, SubtreeSlots, PARALLEL_NODES};
use crate::geom::Aabb;
use glam::{Vec3, Vec3A};

/// A fitter that clusters exactly as `F` does (the same shapes, merges and costs, which
/// are all PLOC, its top split and reinsertion decide by) but fits no inner hull: every
/// one is left as `F::Hull::default()`, for [`resplit`] to fit, once, after the tree is
/// built. Leaves get `F`'s hulls.
pub(crate) struct ShapesOnly<'a, F>(pub(crate) &'a F);

impl<F: Fitter> Fitter for ShapesOnly<'_, F> {
    type Shape = F::Shape;
    type Hull = F::Hull;
    #[inline(always)]
    fn leaf_shape(&self, tri: &[Vec3; 3]) -> F::Shape {
        self.0.leaf_shape(tri)
    }
    fn leaf_hull(&self, tri: &[Vec3; 3]) -> F::Hull {
        self.0.leaf_hull(tri)
    }
    #[inline(always)]
    fn merge(&self, a: &F::Shape, b: &F::Shape) -> F::Shape {
        self.0.merge(a, b)
    }
    #[inline(always)]
    fn grow(&self, shape: &mut F::Shape, tri: &[Vec3; 3]) {
        self.0.grow(shape, tri)
    }
    #[inline(always)]
    fn merged_cost(&self, a: &F::Shape, b: &F::Shape) -> f32 {
        self.0.merged_cost(a, b)
    }
    fn corners(&self, shape: &F::Shape) -> Option<([f32; 3], [f32; 3])> {
        self.0.corners(shape)
    }
    fn box_with_corners(&self, lo: [f32; 3], hi: [f32; 3]) -> Option<F::Shape> {
        self.0.box_with_corners(lo, hi)
    }
    fn bounds(&self, shape: &F::Shape) -> Aabb {
        self.0.bounds(shape)
    }
    fn split_frame(&self, shapes: &[F::Shape], slots: &[usize]) -> usize {
        self.0.split_frame(shapes, slots)
    }
    fn split_bounds(&self, shape: &F::Shape, frame: usize) -> Aabb {
        self.0.split_bounds(shape, frame)
    }
    fn parent_hull(&self, _: &F::Shape, _: Child<F::Hull>, _: Child<F::Hull>) -> F::Hull {
        F::Hull::default()
    }
}

/// PLOC's tree over `tris` with `opts`, its small subtrees re-split where
/// [`BuildOptions::block_split`](super::BuildOptions) asks for it: then the clustering
/// runs with [`ShapesOnly`] and [`resplit`] fits every inner hull, so each is fitted
/// once, as without the split.
pub(crate) fn ploc_tree<F: Fitter>(
    f: &F,
    tris: &[[Vec3; 3]],
    opts: &super::BuildOptions,
) -> BuildTree<F::Hull> {
    // Exactly where `resplit` would return the tree untouched, with hulls unfitted.
    if opts.block_split.min(MAX_LEAVES) < 3 || tris.len() < 3 {
        return super::ploc::build(f, tris, opts);
    }
    resplit(
        super::ploc::build(&ShapesOnly(f), tris, opts),
        f,
        tris,
        opts.block_split,
    )
}

/// The largest subtree (in triangles) that may be re-split; larger settings are clamped.
pub(crate) const MAX_LEAVES: usize = 64;

/// A triangle of a subtree being re-split: its id, box and centroid.
#[derive(Clone, Copy, Default)]
struct Item {
    leaf: u32,
    /// The box as aligned vectors, so the sweep's unions are one instruction each.
    lo: Vec3A,
    hi: Vec3A,
    c: Vec3,
}

/// Blocks of four triangles for `n` triangles, as the cost's weight.
#[inline]
fn blocks(n: usize) -> f32 {
    n.div_ceil(4) as f32
}

/// Half the surface area of the box `lo`–`hi` (a non-empty one).
#[inline]
fn half_area(lo: Vec3A, hi: Vec3A) -> f32 {
    let e = hi - lo;
    e.x * e.y + e.y * e.z + e.z * e.x
}

/// Where everything goes: the tree's children and hulls by id, written per subtree.
struct Out<'a, F: Fitter> {
    f: &'a F,
    tris: &'a [[Vec3; 3]],
    n: u32,
    sizes: &'a [u32],
    max_leaves: u32,
    /// The tree's [`BuildTree::children_first`].
    children_first: bool,
    children: SubtreeSlots<[u32; 2]>,
    hulls: SubtreeSlots<F::Hull>,
}

/// Rebuilds the topology of every maximal subtree with at most `max_leaves` triangles
/// (clamped to [`MAX_LEAVES`]; below 3 nothing changes) by a full-sweep SAH that rounds
/// each side's count up to blocks of four, reusing the subtree's inner ids in an order
/// that keeps [`BuildTree::children_first`], and fits every inner hull again with `f`
/// (each to its whole set, from its children, as the builders do, so that a refit with
/// `f` gives the same hulls). Leaves keep their hulls. Large subtrees run in parallel.
pub(crate) fn resplit<F: Fitter>(
    mut tree: BuildTree<F::Hull>,
    f: &F,
    tris: &[[Vec3; 3]],
    max_leaves: usize,
) -> BuildTree<F::Hull> {
    let max_leaves = max_leaves.min(MAX_LEAVES);
    if max_leaves < 3 || tree.n < 3 {
        return tree;
    }
    let sizes = tree.sizes();
    let out = Out {
        f,
        tris,
        n: tree.n as u32,
        sizes: &sizes,
        max_leaves: max_leaves as u32,
        children_first: tree.children_first,
        children: SubtreeSlots(tree.children.as_mut_ptr()),
        hulls: SubtreeSlots(tree.hulls.as_mut_ptr()),
    };
    out.visit(tree.root);
    tree
}

impl<F: Fitter> Out<'_, F> {
    /// The children of inner node `id`.
    ///
    /// SAFETY (for the callers): `id` is an inner id of the calling task's subtree.
    #[inline]
    unsafe fn children_of(&self, id: u32) -> [u32; 2] {
        *self.children.0.add((id - self.n) as usize)
    }

    /// Fits the subtree at `id`, re-splitting its small subtrees; returns its shape.
    fn visit(&self, id: u32) -> F::Shape {
        if id < self.n {
            return self.f.leaf_shape(&self.tris[id as usize]);
        }
        // Node count 2k − 1 for k triangles.
        let leaves = self.sizes[id as usize].div_ceil(2);
        if leaves <= self.max_leaves {
            return self.small(id);
        }
        // SAFETY: `id` is an inner id of this task's subtree.
        let [a, b] = unsafe { self.children_of(id) };
        let (sa, sb) = if self.sizes[id as usize] > PARALLEL_NODES {
            rayon::join(|| self.visit(a), || self.visit(b))
        } else {
            (self.visit(a), self.visit(b))
        };
        self.fit(id, [a, b], sa, sb)
    }

    /// Fits inner node `id` with children `[a, b]` (hulls written) and their shapes.
    #[inline(always)]
    fn fit(&self, id: u32, [a, b]: [u32; 2], sa: F::Shape, sb: F::Shape) -> F::Shape {
        let merged = self.f.merge(&sa, &sb);
        let child = |c: u32| Child {
            // SAFETY: the child's hull is this task's, written before (or a leaf's,
            // never written); nothing writes it again.
            hull: unsafe { &*self.hulls.0.add(c as usize) },
            tri: (c < self.n).then(|| &self.tris[c as usize]),
        };
        let h = self.f.parent_hull(&merged, child(a), child(b));
        // SAFETY: `id` is an inner id of this task's subtree, inside the 2n − 1 hulls.
        unsafe { *self.hulls.0.add(id as usize) = h };
        merged
    }

    /// Re-splits the subtree at `id` (at most `max_leaves` triangles) and fits it.
    fn small(&self, id: u32) -> F::Shape {
        let mut w = Work {
            items: [Item::default(); MAX_LEAVES],
            sorted: [[0; MAX_LEAVES]; 3],
            left: [false; MAX_LEAVES],
            ids: [0; MAX_LEAVES],
            next: 0,
        };
        let (mut m, mut k) = (0, 0);
        let mut stack = [0u32; MAX_LEAVES];
        let mut depth = 1;
        stack[0] = id;
        while depth > 0 {
            depth -= 1;
            let i = stack[depth];
            if i < self.n {
                let t = &self.tris[i as usize];
                let b = Aabb::from_points(t);
                w.items[m] = Item {
                    leaf: i,
                    lo: b.min.into(),
                    hi: b.max.into(),
                    c: (t[0] + t[1] + t[2]) / 3.0,
                };
                m += 1;
            } else {
                w.ids[k] = i;
                k += 1;
                // SAFETY: `i` is an inner id of this subtree.
                let [a, b] = unsafe { self.children_of(i) };
                // The stack holds disjoint subtrees, so never more entries than leaves.
                stack[depth] = a;
                stack[depth + 1] = b;
                depth += 2;
            }
        }
        // Post order numbers inner nodes children first: ascending ids where parents
        // have larger ids than their children, else descending. Either way the root
        // keeps its id (the largest or smallest of its subtree).
        w.ids[..k].sort_unstable();
        if !self.children_first {
            w.ids[..k].reverse();
        }
        // Each axis's order of the items by centroid (ties by id), sorted once here and
        // kept by stable partitions below.
        for (axis, order) in w.sorted.iter_mut().enumerate() {
            let order = &mut order[..m];
            for (i, o) in order.iter_mut().enumerate() {
                *o = i as u8;
            }
            let it = &w.items;
            order.sort_unstable_by(|&a, &b| {
                let (a, b) = (&it[a as usize], &it[b as usize]);
                a.c[axis].total_cmp(&b.c[axis]).then(a.leaf.cmp(&b.leaf))
            });
        }
        let (root, shape) = self.split(&mut w, m);
        debug_assert_eq!(root, id);
        debug_assert_eq!(w.next, k);
        shape
    }

    /// Splits the `m` items by the block-counting sweep, recursively, with the widest
    /// instructions this CPU has (the shapes' merges are most of the work, as in the
    /// clustering); the inner nodes take `w.ids` in post order. Returns the subtree's id
    /// and shape.
    fn split(&self, w: &mut Work, m: usize) -> (u32, F::Shape) {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU was just checked to support the features.
            return unsafe { self.split_avx2(w, 0, m) };
        }
        self.split_portable(w, 0, m)
    }

    /// [`Out::split_step`] recursing with the baseline's instructions.
    fn split_portable(&self, w: &mut Work, s: usize, e: usize) -> (u32, F::Shape) {
        self.split_step(w, s, e, |o, w, s, e| o.split_portable(w, s, e))
    }

    /// [`Out::split_step`] compiled for AVX2 and FMA.
    ///
    /// # Safety
    /// Only on a CPU with AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn split_avx2(&self, w: &mut Work, s: usize, e: usize) -> (u32, F::Shape) {
        // SAFETY: as the caller promises.
        self.split_step(w, s, e, |o, w, s, e| unsafe { o.split_avx2(w, s, e) })
    }

    /// Splits the items at positions `s..e` of the sorted orders by the block-counting
    /// sweep, `rec` making the two halves.
    #[inline(always)]
    fn split_step(
        &self,
        w: &mut Work,
        s: usize,
        e: usize,
        rec: impl Fn(&Self, &mut Work, usize, usize) -> (u32, F::Shape),
    ) -> (u32, F::Shape) {
        let m = e - s;
        if m == 1 {
            let l = w.items[w.sorted[0][s] as usize].leaf;
            return (l, self.f.leaf_shape(&self.tris[l as usize]));
        }
        // (cost, axis, left count); ties keep the first axis and the smallest count.
        let mut best = (f32::INFINITY, 0, m / 2);
        let mut right = [0f32; MAX_LEAVES];
        for axis in 0..3 {
            let order = &w.sorted[axis][s..e];
            let item = |i: usize| &w.items[order[i] as usize];
            let (mut lo, mut hi) = (item(m - 1).lo, item(m - 1).hi);
            for i in (1..m).rev() {
                lo = lo.min(item(i).lo);
                hi = hi.max(item(i).hi);
                right[i] = half_area(lo, hi) * blocks(m - i);
            }
            let (mut lo, mut hi) = (item(0).lo, item(0).hi);
            for (i, r) in right.iter().enumerate().take(m).skip(1) {
                lo = lo.min(item(i - 1).lo);
                hi = hi.max(item(i - 1).hi);
                let c = half_area(lo, hi) * blocks(i) + r;
                if c < best.0 {
                    best = (c, axis, i);
                }
            }
        }
        let (_, axis, at) = best;
        // The other axes' orders split stably into the left and right sets.
        for (i, &o) in w.sorted[axis][s..e].iter().enumerate() {
            w.left[o as usize] = i < at;
        }
        for other in (0..3).filter(|&a| a != axis) {
            let mut tmp = [0u8; MAX_LEAVES];
            let order = &mut w.sorted[other][s..e];
            let (mut l, mut r) = (0, at);
            for &o in order.iter() {
                if w.left[o as usize] {
                    tmp[l] = o;
                    l += 1;
                } else {
                    tmp[r] = o;
                    r += 1;
                }
            }
            order.copy_from_slice(&tmp[..m]);
        }
        let (a, sa) = rec(self, w, s, s + at);
        let (b, sb) = rec(self, w, s + at, e);
        let id = w.ids[w.next];
        w.next += 1;
        // SAFETY: `id` is an inner id of this task's subtree.
        unsafe { *self.children.0.add((id - self.n) as usize) = [a, b] };
        (id, self.fit(id, [a, b], sa, sb))
    }
}

/// One small subtree's triangles, their orders by centroid per axis, and its inner ids.
struct Work {
    items: [Item; MAX_LEAVES],
    /// Per axis, positions into `items` sorted by centroid.
    sorted: [[u8; MAX_LEAVES]; 3],
    /// Per item, whether it goes to the left of the split being made.
    left: [bool; MAX_LEAVES],
    /// The subtree's inner ids in the order they are handed out.
    ids: [u32; MAX_LEAVES],
    next: usize,
}

#[cfg(test)]
mod tests {
    use super::super::fit::{AabbFitter, ObbFitter};
    use super::super::{build, ploc, BuildOptions};
    use super::*;
    use crate::mesh::{corrugated_roof, random_soup, Mesh, RoofParams};
    use crate::wide::{WideBvh, LANES};

    fn triangles(m: &Mesh) -> Vec<[Vec3; 3]> {
        (0..m.len()).map(|i| m.triangle(i)).collect()
    }

    /// Checks `tree` is a binary tree over all `n` leaves, rooted at `root`, whose inner
    /// ids all follow (or all precede) their children's as `children_first` says; returns
    /// the leaf count of every id.
    fn check_shape<H>(tree: &BuildTree<H>, what: &str) -> Vec<u32> {
        let n = tree.n as u32;
        let mut seen = vec![false; 2 * tree.n - 1];
        let mut leaves = vec![0u32; 2 * tree.n - 1];
        fn walk<H>(
            t: &BuildTree<H>,
            id: u32,
            seen: &mut [bool],
            leaves: &mut [u32],
            what: &str,
        ) -> u32 {
            assert!(!seen[id as usize], "{what}: id {id} reached twice");
            seen[id as usize] = true;
            let n = t.n as u32;
            let count = if id < n {
                1
            } else {
                let [a, b] = t.children[(id - n) as usize];
                for c in [a, b] {
                    if c >= n {
                        assert_eq!(c < id, t.children_first, "{what}: {id} → {c}");
                    }
                }
                walk(t, a, seen, leaves, what) + walk(t, b, seen, leaves, what)
            };
            leaves[id as usize] = count;
            count
        }
        let total = walk(tree, tree.root, &mut seen, &mut leaves, what);
        assert_eq!(total, n, "{what}");
        assert!(seen.iter().all(|&s| s), "{what}: an id is unreachable");
        leaves
    }

    /// The same tree with its inner ids in the opposite order (parents before
    /// children), which no builder makes but the trees allow.
    fn reversed<H: Copy>(t: BuildTree<H>) -> BuildTree<H> {
        let (n, m) = (t.n as u32, t.children.len() as u32);
        let flip = |c: u32| if c < n { c } else { n + (m - 1 - (c - n)) };
        let mut hulls = t.hulls.clone();
        for i in 0..m {
            hulls[flip(n + i) as usize] = t.hulls[(n + i) as usize];
        }
        BuildTree {
            n: t.n,
            children: t.children.iter().rev().map(|c| c.map(flip)).collect(),
            hulls,
            root: flip(t.root),
            children_first: !t.children_first,
        }
    }

    /// Leaf blocks of four triangles in the 8-wide form.
    fn blocks_of(mesh: &Mesh, opts: &BuildOptions) -> u32 {
        let w = WideBvh::from_bvh(&build(mesh, opts).unwrap()).unwrap();
        w.nodes
            .iter()
            .flat_map(|n| (0..n.len as usize).map(move |c| n.child(c)))
            .filter_map(|c| c.err().map(|(_, count)| count.div_ceil(LANES as u32)))
            .sum()
    }

    /// The re-split keeps a tree over every triangle with its root, the whole tree
    /// above the small subtrees and the id order the passes rely on; every hull is the
    /// one a refit with the same fitter gives (each node fitted to its whole set); and
    /// every small subtree's top split is the block-counting sweep's best, checked
    /// against all splits of its triangles by centroid order. Oriented and axis aligned,
    /// on a soup large enough for parallel subtrees, the roof and the teapot.
    #[test]
    fn resplit_keeps_a_valid_tree_fitted_to_its_sets() {
        fn check<F: Fitter>(f: &F, tris: &[[Vec3; 3]], what: &str)
        where
            F::Hull: PartialEq + std::fmt::Debug,
        {
            let opts = BuildOptions::default();
            let k = 16;
            let old = ploc::build(f, tris, &opts);
            let old_leaves = check_shape(&old, what);
            let old_children = old.children.clone();
            let new = resplit(ploc::build(f, tris, &opts), f, tris, k);
            // The build's way, clustering without fitting inner hulls, decides the same
            // and fits the same.
            let built = ploc_tree(
                f,
                tris,
                &BuildOptions {
                    block_split: k,
                    ..opts.clone()
                },
            );
            assert_eq!(built.children, new.children, "{what}");
            assert!(built.hulls == new.hulls, "{what}");
            let leaves = check_shape(&new, what);
            assert_eq!(new.root, old.root, "{what}");
            let n = new.n as u32;
            let mut changed = 0;
            for (i, (now, was)) in new.children.iter().zip(&old_children).enumerate() {
                let id = n as usize + i;
                if old_leaves[id] as usize > k {
                    // Above the small subtrees nothing moves.
                    assert_eq!(now, was, "{what}: {id}");
                    assert_eq!(leaves[id], old_leaves[id], "{what}");
                } else if now != was {
                    changed += 1;
                }
            }
            assert!(changed > 0, "{what}: nothing was re-split");
            // Each small root's split: no split of its triangles in centroid order along
            // an axis costs less than the one made (the sweep is exhaustive).
            let tri_box = |l: u32| Aabb::from_points(&tris[l as usize]);
            let set = |id: u32| {
                let mut out = Vec::new();
                let mut st = vec![id];
                while let Some(i) = st.pop() {
                    if i < n {
                        out.push(i);
                    } else {
                        st.extend(new.children[(i - n) as usize]);
                    }
                }
                out
            };
            let cost = |ls: &[u32]| {
                let b = ls.iter().fold(Aabb::EMPTY, |b, &l| b.union(&tri_box(l)));
                half_area(b.min.into(), b.max.into()) * blocks(ls.len())
            };
            let mut parent = vec![u32::MAX; 2 * new.n - 1];
            for (p, c) in new.children.iter().enumerate() {
                for &c in c {
                    parent[c as usize] = n + p as u32;
                }
            }
            let mut small_roots = 0;
            for i in 0..new.children.len() {
                let id = n + i as u32;
                let small = leaves[id as usize] as usize <= k;
                let parent_small = parent[id as usize] != u32::MAX
                    && leaves[parent[id as usize] as usize] as usize <= k;
                if !small || parent_small || leaves[id as usize] < 3 {
                    continue;
                }
                small_roots += 1;
                let [a, b] = new.children[i];
                let made = cost(&set(a)) + cost(&set(b));
                let all = set(id);
                for axis in 0..3 {
                    let mut s = all.clone();
                    let c = |l: u32| {
                        (tris[l as usize][0] + tris[l as usize][1] + tris[l as usize][2]) / 3.0
                    };
                    s.sort_by(|&x, &y| c(x)[axis].total_cmp(&c(y)[axis]).then(x.cmp(&y)));
                    for at in 1..s.len() {
                        let other = cost(&s[..at]) + cost(&s[at..]);
                        assert!(
                            made <= other * (1.0 + 1e-5),
                            "{what}: {id} axis {axis} at {at}: {made} > {other}"
                        );
                    }
                }
                if small_roots > 200 {
                    break;
                }
            }
            assert!(small_roots > 0, "{what}");
            let refit = resplit(ploc::build(f, tris, &opts), f, tris, k).refit(f, tris);
            let differ = (0..new.hulls.len())
                .filter(|&i| refit.hulls[i] != new.hulls[i])
                .count();
            assert_eq!(differ, 0, "{what}: {differ} hulls differ from a refit");
            // Parents numbered before children: the same re-split, numbered that way.
            let back = resplit(reversed(ploc::build(f, tris, &opts)), f, tris, k);
            check_shape(&back, what);
            let back = reversed(back);
            assert_eq!(back.children, new.children, "{what}: reversed");
            assert!(back.hulls == new.hulls, "{what}: reversed");
        }
        for (name, mesh) in [
            ("teapot", Mesh::embedded()),
            ("soup", random_soup(40_000, 5, 10.0, 0.5)),
            ("roof", corrugated_roof(RoofParams::default())),
        ] {
            let tris = triangles(&mesh);
            check(&ObbFitter::new(0.9), &tris, &format!("{name} obb"));
            check(&AabbFitter, &tris, &format!("{name} aabb"));
        }
    }

    /// What the re-split is for: the wide form's leaves come in fewer, fuller blocks of
    /// four (the teapot's from 78 % to 90 % full at 16) than PLOC's own subtrees give;
    /// and a size below 3 changes nothing.
    #[test]
    fn resplit_fills_the_wide_forms_leaf_blocks() {
        let mesh = Mesh::embedded();
        let n = mesh.len() as f64;
        let off = |k| BuildOptions {
            block_split: k,
            ..BuildOptions::default()
        };
        let with = blocks_of(&mesh, &off(16));
        let without = blocks_of(&mesh, &off(0));
        assert_eq!(blocks_of(&mesh, &off(2)), without);
        let fill = |b: u32| n / (4.0 * b as f64);
        eprintln!(
            "teapot leaf blocks {:.3} vs {:.3} full",
            fill(with),
            fill(without)
        );
        assert!(
            fill(with) > fill(without) + 0.05,
            "{:.3} vs {:.3}",
            fill(with),
            fill(without)
        );
    }
}
