//! Agglomerative clustering by mutual nearest neighbours, shared by PLOC and the exact
//! reference builder: each round every cluster finds the partner whose merged hull has
//! the least surface area, mutual pairs merge, and the rest carry on, until one is left.
//!
//! The builders differ only in where a cluster looks for its partner: among its
//! neighbours in the current order (PLOC, which starts in Morton order) or among all
//! clusters (reference). Equal costs are told apart by a symmetric hash of the pair
//! ([`tie_broken`]), then by the lower position, which makes every round's cheapest pair
//! mutual, so each round merges at least one pair, and makes the result independent of
//! the thread count.

use super::fit::{Child, Fitter};
use super::top_split::{split_top, Item};
use super::tree::BuildTree;
use super::BuildOptions;
use crate::memory::{huge_vec, huge_vec_of};
use glam::Vec3;
use rayon::prelude::*;
use std::ops::Range;

/// Where a cluster looks for its nearest neighbour.
#[derive(Clone, Copy)]
pub(crate) enum Search {
    /// Positions within ± this many in the current order.
    Window(usize),
    /// Every other cluster.
    All,
}

/// Packs a non-negative cost and a position so that `u64` order is (cost, position)
/// order: the minimum key is the nearest neighbour with ties to the lower position.
#[inline(always)]
fn key(cost: f32, j: usize) -> u64 {
    // Costs are areas: ≥ 0 (or +∞), whose bit patterns order like their values.
    ((cost.to_bits() as u64) << 32) | j as u64
}

/// The multipliers of the tie hash's lower and higher position.
pub(crate) const TIE_LO: u32 = 0x9E37_79B9;
pub(crate) const TIE_HI: u32 = 0x85EB_CA6B;

/// Replaces the lowest 8 mantissa bits of a merge cost by a hash of the pair's
/// positions (a relative change below 2⁻¹⁵). The result is still symmetric, so the
/// cheapest pair stays mutual, but equal costs no longer all resolve towards the lowest
/// position: on regular or coincident geometry, where many merges cost the same, that
/// rule would let one cluster absorb its neighbours one per round — a chain n deep,
/// built in n rounds. Hashed ties pair clusters up at random, deterministically. (32-bit
/// arithmetic, which the vectorised box search repeats lane by lane.)
#[inline(always)]
pub(crate) fn tie_broken(cost: f32, lo: usize, hi: usize) -> f32 {
    let h = ((lo as u32).wrapping_mul(TIE_LO) ^ (hi as u32).wrapping_mul(TIE_HI)) >> 24;
    f32::from_bits((cost.to_bits() & !0xFF) | h)
}

/// Clusters per parallel task.
pub(crate) const CHUNK: usize = 2048;

/// How many clusters ahead the gathering of a chunk's shapes prefetches a merged one's
/// shape or a leaf's triangle.
const PREFETCH_ROWS: usize = 8;

/// A cluster at a position of the current order: its node id, and for a merged cluster
/// (id ≥ n) the slot of its shape among the merged shapes. A leaf (id < n, its
/// triangle's number) keeps no shape: it is computed from the triangle whenever it is
/// needed, since at 384 bytes each (oriented boxes) the leaves' shapes would be about a
/// third of a large build's peak memory.
#[derive(Clone, Copy, Debug, Default)]
struct Cl {
    id: u32,
    shape: u32,
}

/// The merged clusters' shapes: written by the merge pass's tasks through a raw pointer
/// (each slot belongs to one cluster, whose chunk alone reads and writes it in that
/// pass), and read through it by the search, which writes nothing.
struct ShapeSlots<S>(*mut S);
// SAFETY: the pointer is only used as described above, for `S: Send`.
unsafe impl<S: Send> Sync for ShapeSlots<S> {}

/// What a cluster's shape is read from: its triangle or a merged slot.
struct Store<'a, F: Fitter> {
    f: &'a F,
    tris: &'a [[Vec3; 3]],
    merged: ShapeSlots<F::Shape>,
}

impl<F: Fitter> Store<'_, F> {
    /// The shape of cluster `c`.
    ///
    /// # Safety
    /// A merged cluster's slot must have been written, and no task may be writing it.
    #[inline(always)]
    unsafe fn shape(&self, c: Cl) -> F::Shape {
        match self.tris.get(c.id as usize) {
            Some(t) => self.f.leaf_shape(t),
            // SAFETY: as the caller promises.
            None => unsafe { self.merged.0.add(c.shape as usize).read() },
        }
    }

    /// The shape of clusters `a` and `b` merged, with the widest instructions this CPU
    /// has (as [`Store::gather`]).
    ///
    /// # Safety
    /// As for [`Store::shape`], for both.
    #[inline(always)]
    unsafe fn merged_shape(&self, a: Cl, b: Cl) -> F::Shape {
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::avx2_fma() {
            // SAFETY: the CPU was just checked to support the features; the rest as the
            // caller promises.
            return unsafe { self.merged_shape_avx2(a, b) };
        }
        // SAFETY: as the caller promises.
        unsafe { self.f.merge(&self.shape(a), &self.shape(b)) }
    }

    /// [`Store::merged_shape`] compiled for AVX2 and FMA.
    ///
    /// # Safety
    /// As for [`Store::merged_shape`], on a CPU with AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn merged_shape_avx2(&self, a: Cl, b: Cl) -> F::Shape {
        // SAFETY: as the caller promises.
        unsafe { self.f.merge(&self.shape(a), &self.shape(b)) }
    }

    /// Prefetches cluster `c`'s shape if it is a merged one, else its triangle: clusters
    /// come in Morton order, triangles in the file's, so a leaf's triangle is a random
    /// read of the mesh, which the prefetch hides (it shortens large builds).
    #[inline(always)]
    fn prefetch(&self, c: Cl) {
        if c.id as usize >= self.tris.len() {
            // Only an address is formed (wrapping), never dereferenced.
            crate::memory::prefetch_bytes(
                self.merged.0.wrapping_add(c.shape as usize).cast_const(),
                std::mem::size_of::<F::Shape>(),
            );
        } else {
            crate::memory::prefetch(&self.tris[c.id as usize]);
        }
    }

    /// Prefetches what merging clusters `a` and `b` reads: each one's shape (or
    /// triangle), then its hull (in `hulls`).
    #[inline(always)]
    fn prefetch_merge(&self, hulls: &[F::Hull], a: Cl, b: Cl) {
        for c in [a, b] {
            self.prefetch(c);
            crate::memory::prefetch(&hulls[c.id as usize]);
        }
    }

    /// Merges clusters `a` and `b` (their hulls in `hulls`): writes the merged shape to
    /// slot `slot` and returns the merged node's hull.
    ///
    /// # Safety
    /// As for [`Store::merged_shape`]; `slot` must lie within the merged shapes' room,
    /// and no other task may read or write it meanwhile.
    #[inline(always)]
    unsafe fn merge(&self, hulls: &[F::Hull], a: Cl, b: Cl, slot: u32) -> F::Hull {
        // SAFETY: as the caller promises.
        let s = unsafe { self.merged_shape(a, b) };
        let hull = self.f.parent_hull(
            &s,
            child(hulls, self.tris, a.id),
            child(hulls, self.tris, b.id),
        );
        // SAFETY: as the caller promises.
        unsafe { self.merged.0.add(slot as usize).write(s) };
        hull
    }

    /// Where the shapes of `cls` are, in order, into `g`, with the widest instructions
    /// this CPU has (the leaves' shapes, 144 dot products each, are computed into
    /// `g.leaves`; the same results either way).
    ///
    /// # Safety
    /// As for [`Store::shape`], for every cluster of `cls`, for as long as `g` is read.
    unsafe fn gather(&self, cls: &[Cl], g: &mut Gathered<F::Shape>) {
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::avx2_fma() {
            // SAFETY: the CPU was just checked to support the features; the rest as the
            // caller promises.
            return unsafe { self.gather_avx2(cls, g) };
        }
        // SAFETY: as the caller promises.
        unsafe { self.gather_portable(cls, g) }
    }

    /// [`Store::gather`] compiled for AVX2 and FMA.
    ///
    /// # Safety
    /// As for [`Store::gather`], on a CPU with AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn gather_avx2(&self, cls: &[Cl], g: &mut Gathered<F::Shape>) {
        // SAFETY: as the caller promises.
        unsafe { self.gather_portable(cls, g) }
    }

    /// [`Store::gather`] with the baseline's instructions.
    ///
    /// # Safety
    /// As for [`Store::gather`].
    #[inline(always)]
    unsafe fn gather_portable(&self, cls: &[Cl], g: &mut Gathered<F::Shape>) {
        g.leaves.clear();
        for (i, &c) in cls.iter().enumerate() {
            if let Some(&ahead) = cls.get(i + PREFETCH_ROWS) {
                self.prefetch(ahead);
            }
            if let Some(t) = self.tris.get(c.id as usize) {
                g.leaves.push(self.f.leaf_shape(t));
            }
        }
        // The leaves' vector is complete, so the addresses of its shapes are final.
        let mut leaf = g.leaves.as_ptr();
        g.at.clear();
        g.at.extend(cls.iter().map(|&c| {
            if (c.id as usize) < self.tris.len() {
                let p = leaf;
                leaf = leaf.wrapping_add(1);
                p
            } else {
                self.merged.0.wrapping_add(c.shape as usize).cast_const()
            }
        }));
    }
}

/// A run of clusters' shapes as the search reads them: where each is, a leaf's computed
/// into `leaves`, a merged one's in its slot (read in place, not copied).
struct Gathered<S> {
    leaves: Vec<S>,
    at: Vec<*const S>,
}

impl<S> Gathered<S> {
    fn new() -> Self {
        Gathered {
            leaves: Vec::new(),
            at: Vec::new(),
        }
    }
}

/// For i in `rows` (lo = rows.start) and each of its r right neighbours j (of m
/// clusters in all), computes cost(i, j) once and offers it to both: `best[i − lo]` and
/// `best[j − lo]` keep the least [`key`] seen. Cluster i's shape is at `shapes[i − lo]`,
/// which must point to a shape nothing writes meanwhile.
#[inline(always)]
fn best_pairs_portable<F: Fitter>(
    f: &F,
    shapes: &[*const F::Shape],
    m: usize,
    rows: Range<usize>,
    r: usize,
    best: &mut [u64],
) {
    let lo = rows.start;
    for i in rows {
        let top = (i + r).min(m - 1);
        // SAFETY: the pointers are to shapes nothing writes (see above).
        let a = unsafe { &*shapes[i - lo] };
        let mut bi = best[i - lo];
        for j in i + 1..=top {
            let c = tie_broken(f.merged_cost(a, unsafe { &*shapes[j - lo] }), i, j);
            bi = bi.min(key(c, j));
            let bj = &mut best[j - lo];
            *bj = (*bj).min(key(c, i));
        }
        best[i - lo] = bi;
    }
}

/// The same loop compiled for AVX2 and FMA: the oriented box cost (16 frames) runs on
/// 8 lanes instead of 4.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn best_pairs_avx2<F: Fitter>(
    f: &F,
    shapes: &[*const F::Shape],
    m: usize,
    rows: Range<usize>,
    r: usize,
    best: &mut [u64],
) {
    best_pairs_portable(f, shapes, m, rows, r, best)
}

/// The search's hot loop, with the widest instructions this CPU has.
fn best_pairs<F: Fitter>(
    f: &F,
    shapes: &[*const F::Shape],
    m: usize,
    rows: Range<usize>,
    r: usize,
    best: &mut [u64],
) {
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::avx2_fma() {
        // SAFETY: the CPU was just checked to support the features the function uses.
        return unsafe { best_pairs_avx2(f, shapes, m, rows, r, best) };
    }
    best_pairs_portable(f, shapes, m, rows, r, best)
}

/// Nearest neighbour (by position) of every cluster of `cls`. Each chunk gathers its
/// clusters' shapes (and those of the r on either side) into one buffer first, leaves'
/// computed from their triangles, so the r reads of each as a neighbour hit one
/// contiguous buffer in cache.
///
/// # Safety
/// Every merged cluster's slot must have been written, and no task may be writing any.
unsafe fn nearest<F: Fitter>(store: &Store<F>, cls: &[Cl], search: Search) -> Vec<u32> {
    let f = store.f;
    let m = cls.len();
    let mut nn = vec![0u32; m];
    match search {
        Search::All => {
            let mut g = Gathered::new();
            // SAFETY: as the caller promises.
            unsafe { store.gather(cls, &mut g) };
            // Shared with the tasks as addresses (raw pointers are not `Sync`).
            let at: Vec<usize> = g.at.iter().map(|&p| p as usize).collect();
            nn.par_iter_mut().enumerate().for_each(|(i, out)| {
                let shape = |k: usize| {
                    // SAFETY: `at` holds the addresses of shapes in `g.leaves` or in
                    // merged slots, which nothing writes during the search.
                    unsafe { &*(at[k] as *const F::Shape) }
                };
                let mut best = u64::MAX;
                for j in 0..m {
                    if j != i {
                        let c = f.merged_cost(shape(i), shape(j));
                        best = best.min(key(tie_broken(c, i.min(j), i.max(j)), j));
                    }
                }
                *out = best as u32;
            })
        }
        Search::Window(r) => {
            let r = r.clamp(1, m - 1);
            nn.par_chunks_mut(CHUNK).enumerate().for_each_init(
                || (Gathered::new(), Vec::new()),
                |(shapes, best), (c, out)| {
                    // Pairs are scored from r clusters before the chunk on, so every
                    // cluster of the chunk has met all its neighbours on both sides; each
                    // pair's cost is computed once.
                    let start = c * CHUNK;
                    let lo = start.saturating_sub(r);
                    let end = start + out.len();
                    let hi = (end + r).min(m);
                    // SAFETY: as the caller promises.
                    unsafe { store.gather(&cls[lo..hi], shapes) };
                    best.clear();
                    best.resize(hi - lo, u64::MAX);
                    best_pairs(f, &shapes.at, m, lo..end, r, best);
                    for (o, out_nn) in out.iter_mut().enumerate() {
                        *out_nn = best[start + o - lo] as u32;
                    }
                },
            );
        }
    }
    nn
}

pub(crate) fn child<'a, H>(hulls: &'a [H], tris: &'a [[Vec3; 3]], id: u32) -> Child<'a, H> {
    Child {
        hull: &hulls[id as usize],
        tri: tris.get(id as usize),
    }
}

/// What cluster `i` does this round.
#[derive(Clone, Copy, PartialEq)]
pub(crate) enum Fate {
    Stays,
    Merges(usize),
    Absorbed,
}

#[inline]
pub(crate) fn fate(nn: &[u32], i: usize) -> Fate {
    let j = nn[i] as usize;
    if j < nn.len() && nn[j] as usize == i {
        if i < j {
            Fate::Merges(j)
        } else {
            Fate::Absorbed
        }
    } else {
        Fate::Stays
    }
}

/// Per chunk of [`CHUNK`] clusters: how many it keeps (those that stay or merge) and how
/// many merges it makes, so every chunk knows where it writes. Counted without branches:
/// the fates are as good as random.
pub(crate) fn chunk_counts(nn: &[u32]) -> Vec<(usize, usize)> {
    let m = nn.len();
    (0..m.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let chunk = c * CHUNK..((c + 1) * CHUNK).min(m);
            let (mut absorbed, mut pairs) = (0, 0);
            for i in chunk.clone() {
                let j = nn[i] as usize;
                let mutual = nn[j] as usize == i;
                pairs += (mutual & (i < j)) as usize;
                absorbed += (mutual & (i > j)) as usize;
            }
            (chunk.len() - absorbed, pairs)
        })
        .collect()
}

/// Every triangle's leaf hull, in room for all `2n − 1` nodes' hulls.
pub(crate) fn leaf_hulls<F: Fitter>(f: &F, tris: &[[Vec3; 3]]) -> Vec<F::Hull> {
    let mut hulls = huge_vec(2 * tris.len() - 1);
    tris.par_iter()
        .map(|t| f.leaf_hull(t))
        .collect_into_vec(&mut hulls);
    hulls
}

/// Splits `v` into consecutive pieces of the given lengths.
pub(crate) fn split_lengths<'a, T>(mut v: &'a mut [T], lens: &[usize]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(lens.len());
    for &l in lens {
        let (a, b) = v.split_at_mut(l);
        out.push(a);
        v = b;
    }
    out
}

/// Clusters the triangles, which start in the order `order`, into one tree.
///
/// Axis aligned boxes go to the box rounds where the CPU has AVX2
/// ([`super::box_cluster`]); every other case to [`cluster_in_slots`], whose merged
/// clusters keep their (large) shapes in fixed slots and whose leaves keep none.
pub(crate) fn cluster<F: Fitter>(
    f: &F,
    tris: &[[Vec3; 3]],
    order: Vec<u32>,
    search: Search,
    opts: &BuildOptions,
) -> BuildTree<F::Hull> {
    if let Search::Window(r) = search {
        if super::box_cluster::applies(f, r) {
            return super::box_cluster::cluster(f, tris, order, r, opts);
        }
    }
    cluster_in_slots(f, tris, order, search, opts)
}

/// [`cluster`] for any shape.
///
/// Only merged clusters keep a shape (in `merged`): a merge takes the slot of a merged
/// partner, and only a merge of two leaves takes a new one (of those, at most n/2), so
/// the build writes a fraction of the n shapes a slot per leaf would, and builds the same
/// trees with a smaller peak memory.
pub(crate) fn cluster_in_slots<F: Fitter>(
    f: &F,
    tris: &[[Vec3; 3]],
    order: Vec<u32>,
    search: Search,
    opts: &BuildOptions,
) -> BuildTree<F::Hull> {
    let mut rounds = Rounds::new(f, tris, &order);
    // The reference builder clusters to the root; PLOC leaves its top to the split.
    let stop = match search {
        Search::Window(_) => opts.top_clusters(tris.len()),
        Search::All => 1,
    };
    while rounds.cls.len() > stop {
        rounds.round(search);
        opts.report(rounds.progress());
    }
    rounds.finish(opts)
}

/// The state of [`cluster_in_slots`] between rounds: the tree so far, the clusters of
/// the current order, and the room a round writes into.
struct Rounds<'a, F: Fitter> {
    f: &'a F,
    tris: &'a [[Vec3; 3]],
    /// How many triangles (leaves, ids `0..n`); merged node `n + k` is the k-th merge.
    n: usize,
    /// Every node's hull: the leaves', then the merged nodes' in the order made.
    hulls: Vec<F::Hull>,
    /// Node `n + k`'s children.
    children: Vec<[u32; 2]>,
    /// The merged clusters' shapes: the slots below its length are written.
    merged: Vec<F::Shape>,
    /// The clusters of the current order.
    cls: Vec<Cl>,
    /// The next order, as a round writes it.
    next_cls: Vec<Cl>,
    /// A round's new children and hulls, in the order of its merges.
    new_children: Vec<[u32; 2]>,
    new_hulls: Vec<F::Hull>,
}

impl<'a, F: Fitter> Rounds<'a, F> {
    /// Every triangle a cluster of its own, in the order `order`, with every node's
    /// leaf hull and the room the rounds write into.
    fn new(f: &'a F, tris: &'a [[Vec3; 3]], order: &[u32]) -> Self {
        let n = tris.len();
        Rounds {
            f,
            tris,
            n,
            hulls: leaf_hulls(f, tris),
            children: huge_vec(n.saturating_sub(1)),
            // Room for every slot the merges can take (at most n/2) and the leaves left
            // for the top split (merges of two leaves plus leaves left never exceed n);
            // pages that are never written are never touched.
            merged: huge_vec(n),
            cls: order.iter().map(|&id| Cl { id, shape: 0 }).collect(),
            next_cls: huge_vec_of(n, Cl::default()),
            // A round's new children and hulls, grown to the most merges a round has made
            // (about a tenth of the clusters), not filled for the most it could (half).
            new_children: huge_vec(n / 2),
            new_hulls: huge_vec(n / 2),
        }
    }

    /// One round: every cluster finds its nearest neighbour, mutual pairs merge, and the
    /// survivors (the clusters that stay and the merged ones, in order) become the
    /// current order, at least one fewer than before.
    fn round(&mut self, search: Search) {
        let store = self.store();
        // SAFETY: slots below `merged.len()` are written; nothing writes during the
        // search.
        let nn = unsafe { nearest(&store, &self.cls, search) };
        let first_new = (self.n + self.children.len()) as u32;
        let plan = Plan::new(&nn, &self.cls, self.n, self.merged.len(), first_new);
        let across = self.merge_within_chunks(&store, &nn, &plan);
        self.merge_across_chunks(&store, across);
        // SAFETY: both merge passes of `plan` have just run.
        unsafe { self.commit(&plan) };
    }

    /// What this round reads the clusters' shapes from, the merged slots by pointer (so
    /// that the merge pass's tasks may write them).
    fn store(&mut self) -> Store<'a, F> {
        Store {
            f: self.f,
            tris: self.tris,
            merged: ShapeSlots(self.merged.as_mut_ptr()),
        }
    }

    /// The merge pass's parallel part, chunk by chunk ([`Merging::chunk`]): writes every
    /// survivor to `next_cls[..plan.kept]`, in order, and makes every merge whose partners
    /// lie in one chunk; returns, per chunk, the merges with a partner in the next chunk
    /// (at most r per chunk), their slots chosen, for [`Rounds::merge_across_chunks`].
    fn merge_within_chunks(
        &mut self,
        store: &Store<F>,
        nn: &[u32],
        plan: &Plan,
    ) -> Vec<Vec<Across>> {
        if self.new_children.len() < plan.merges {
            self.new_children.resize(plan.merges, [0; 2]);
            self.new_hulls.resize(plan.merges, F::Hull::default());
        }
        let pass = Merging {
            store,
            hulls: &self.hulls,
            cls: &self.cls,
            nn,
            plan,
        };
        split_lengths(&mut self.next_cls[..plan.kept], &plan.kept_lens)
            .into_par_iter()
            .zip(split_lengths(
                &mut self.new_children[..plan.merges],
                &plan.pair_lens,
            ))
            .zip(split_lengths(
                &mut self.new_hulls[..plan.merges],
                &plan.pair_lens,
            ))
            .enumerate()
            .map(|(c, ((out_cls, out_children), out_hulls))| {
                pass.chunk(c, out_cls, out_children, out_hulls)
            })
            .collect()
    }

    /// The merge pass's sequential part: makes the merges across chunks that
    /// [`Rounds::merge_within_chunks`] left, so that every merge of the round is made.
    fn merge_across_chunks(&mut self, store: &Store<F>, across: Vec<Vec<Across>>) {
        // Their partners' slots were left untouched by the parallel pass.
        for w in across.into_iter().flatten() {
            let (a, b) = (self.cls[w.i], self.cls[w.j]);
            // SAFETY: no task runs; the partners' slots are written (or leaves), `slot`
            // lies within the room reserved for this round.
            self.new_hulls[w.p] = unsafe { store.merge(&self.hulls, a, b, w.slot) };
            self.new_children[w.p] = [a.id, b.id];
        }
    }

    /// Ends the round: the slots its merges numbered count as written, its merges join
    /// the tree (nodes `plan.first_new` on, in order), and its survivors become the
    /// current order.
    ///
    /// # Safety
    /// Every merge of `plan` must have been made (both merge passes run).
    unsafe fn commit(&mut self, plan: &Plan) {
        let now_written = plan.written + plan.fresh.iter().sum::<usize>();
        assert!(
            now_written <= self.merged.capacity(),
            "at most n/2 merges of two leaves"
        );
        // SAFETY: every slot below `now_written` is written: the old ones before, each new
        // one by the one merge it was numbered for (all made, as the caller promises).
        unsafe { self.merged.set_len(now_written) };
        self.children
            .extend_from_slice(&self.new_children[..plan.merges]);
        self.hulls.extend_from_slice(&self.new_hulls[..plan.merges]);
        std::mem::swap(&mut self.cls, &mut self.next_cls);
        self.cls.truncate(plan.kept);
        self.next_cls.resize(plan.kept.max(1), Cl::default());
    }

    /// The share of the merges made so far (1 with one cluster left).
    fn progress(&self) -> f32 {
        1.0 - (self.cls.len() - 1) as f32 / (self.n.max(2) - 1) as f32
    }

    /// The tree: its root the one cluster left or, where several are left, the root of
    /// the top that [`split_top`] builds over them.
    fn finish(mut self, opts: &BuildOptions) -> BuildTree<F::Hull> {
        let root = if self.cls.len() == 1 {
            self.cls[0].id
        } else {
            self.split_the_top(opts)
        };
        BuildTree {
            n: self.n,
            children: self.children,
            hulls: self.hulls,
            root,
            children_first: true,
        }
    }

    /// Builds the top over the clusters left, each a leaf of it that knows its subtree's
    /// triangle count, with [`split_top`]; its nodes follow the merges'. Returns its
    /// root.
    fn split_the_top(&mut self, opts: &BuildOptions) -> u32 {
        let f = self.f;
        let count = subtree_counts(self.n, &self.children);
        let slots = self.slot_the_leaves_left();
        let frame = f.split_frame(&self.merged, &slots);
        let mut items: Vec<Item> = self
            .cls
            .iter()
            .zip(&slots)
            .map(|(c, &slot)| {
                Item::of(
                    f,
                    &self.merged[slot],
                    c.id,
                    slot as u32,
                    count[c.id as usize],
                    frame,
                )
            })
            .collect();
        let made = self.children.len();
        let top = items.len() - 1;
        self.children.resize(made + top, [0; 2]);
        self.hulls.resize(self.n + made + top, F::Hull::default());
        split_top(
            f,
            self.tris,
            &self.merged,
            &mut items,
            &mut self.children[made..],
            &mut self.hulls,
            opts.top_split.reinsert,
        )
    }

    /// Gives each leaf left a slot, after the merged clusters', holding its shape, so
    /// that the split finds every cluster's shape in one array; returns every cluster's
    /// slot, in order.
    fn slot_the_leaves_left(&mut self) -> Vec<usize> {
        let (f, tris, n) = (self.f, self.tris, self.n);
        let merged = &mut self.merged;
        self.cls
            .iter()
            .map(|c| {
                if (c.id as usize) < n {
                    merged.push(f.leaf_shape(&tris[c.id as usize]));
                    merged.len() - 1
                } else {
                    c.shape as usize
                }
            })
            .collect()
    }
}

/// A round's bookkeeping, from the neighbours alone: per chunk of [`CHUNK`] clusters,
/// how many survivors and merges it makes and where it writes them, so that the chunks
/// merge in parallel into ranges of their own.
struct Plan {
    /// Slots below this were written before the round.
    written: usize,
    /// The node id of the round's first merge.
    first_new: u32,
    /// Survivors (the clusters that stay and the merged ones) in all.
    kept: usize,
    /// Merges in all (at least one).
    merges: usize,
    /// Per chunk: its survivors.
    kept_lens: Vec<usize>,
    /// Per chunk: its merges.
    pair_lens: Vec<usize>,
    /// Per chunk: its merges of two leaves, each of which takes a new slot.
    fresh: Vec<usize>,
    /// Per chunk: the number of its first merge among the round's.
    starts: Vec<usize>,
    /// Per chunk: its first new slot (numbered chunk by chunk from `written`).
    fresh_starts: Vec<usize>,
}

impl Plan {
    /// The plan of the round in which clusters `cls` (of n triangles) have nearest
    /// neighbours `nn`, with `written` slots written and `first_new` the next node id.
    fn new(nn: &[u32], cls: &[Cl], n: usize, written: usize, first_new: u32) -> Self {
        let m = cls.len();
        let counts = chunk_counts(nn);
        let kept: usize = counts.iter().map(|c| c.0).sum();
        let merges: usize = counts.iter().map(|c| c.1).sum();
        debug_assert!(merges > 0, "the cheapest pair is always mutual");
        // New slots, for merges of two leaves, numbered chunk by chunk from `written`.
        let fresh: Vec<usize> = (0..counts.len())
            .into_par_iter()
            .map(|c| {
                (c * CHUNK..((c + 1) * CHUNK).min(m))
                    .filter(|&i| match fate(nn, i) {
                        Fate::Merges(j) => (cls[i].id as usize) < n && (cls[j].id as usize) < n,
                        _ => false,
                    })
                    .count()
            })
            .collect();
        let kept_lens: Vec<usize> = counts.iter().map(|c| c.0).collect();
        let pair_lens: Vec<usize> = counts.iter().map(|c| c.1).collect();
        let starts = run_starts(&pair_lens, 0);
        let fresh_starts = run_starts(&fresh, written);
        Plan {
            written,
            first_new,
            kept,
            merges,
            kept_lens,
            pair_lens,
            fresh,
            starts,
            fresh_starts,
        }
    }
}

/// Where each of consecutive runs of these lengths starts, the first at `base`.
fn run_starts(lens: &[usize], base: usize) -> Vec<usize> {
    let mut at = base;
    lens.iter()
        .map(|&l| {
            at += l;
            at - l
        })
        .collect()
}

/// What the merge pass's tasks share: the round's clusters, their nearest neighbours,
/// the hulls so far, and the round's plan.
struct Merging<'r, 'a, F: Fitter> {
    store: &'r Store<'a, F>,
    hulls: &'r [F::Hull],
    cls: &'r [Cl],
    nn: &'r [u32],
    plan: &'r Plan,
}

/// A merge of cluster `i` with cluster `j` of the next chunk, left for the sequential
/// pass: the round's `p`-th, into slot `slot`.
struct Across {
    i: usize,
    j: usize,
    p: usize,
    slot: u32,
}

impl<F: Fitter> Merging<'_, '_, F> {
    /// Chunk c's part of the merge pass. Its survivors go, in order, to `out_cls`; its
    /// merges (the round's from `plan.starts[c]` on) to `out_children` and `out_hulls`,
    /// in order, their shapes to the slot of a merged partner (theirs alone) or to a new
    /// one of the chunk's own. A merge with a partner in the next chunk gets its survivor
    /// (and slot) here, but its children, hull and shape are left to the sequential
    /// pass: it is returned, in order.
    fn chunk(
        &self,
        c: usize,
        out_cls: &mut [Cl],
        out_children: &mut [[u32; 2]],
        out_hulls: &mut [F::Hull],
    ) -> Vec<Across> {
        let Merging {
            store,
            hulls,
            cls,
            nn,
            plan,
        } = *self;
        let n = store.tris.len();
        let (mut k, mut p) = (0, 0);
        let mut fresh = plan.fresh_starts[c];
        let end = ((c + 1) * CHUNK).min(cls.len());
        let mut waiting = Vec::new();
        for i in c * CHUNK..end {
            // What a merge a few clusters on will read.
            if i + PREFETCH_ROWS < end {
                if let Fate::Merges(j) = fate(nn, i + PREFETCH_ROWS) {
                    store.prefetch_merge(hulls, cls[i + PREFETCH_ROWS], cls[j]);
                }
            }
            match fate(nn, i) {
                Fate::Stays => {
                    out_cls[k] = cls[i];
                    k += 1;
                }
                Fate::Merges(j) => {
                    let (a, b) = (cls[i], cls[j]);
                    let slot = slot_of(a, b, n, &mut fresh);
                    if j < end {
                        // SAFETY: both partners are this chunk's clusters, whose slots
                        // only this task touches in this pass; `slot` is one of theirs or
                        // a new one of this chunk's, in the room reserved.
                        out_hulls[p] = unsafe { store.merge(hulls, a, b, slot) };
                        out_children[p] = [a.id, b.id];
                    } else {
                        waiting.push(Across {
                            i,
                            j,
                            p: plan.starts[c] + p,
                            slot,
                        });
                    }
                    out_cls[k] = Cl {
                        id: plan.first_new + (plan.starts[c] + p) as u32,
                        shape: slot,
                    };
                    k += 1;
                    p += 1;
                }
                Fate::Absorbed => {}
            }
        }
        debug_assert_eq!(fresh - plan.fresh_starts[c], plan.fresh[c]);
        waiting
    }
}

/// The slot of the merge of clusters `a` and `b`: a merged partner's (`a`'s first) or,
/// for two leaves, the next new one, `*fresh`, which it counts on.
#[inline(always)]
fn slot_of(a: Cl, b: Cl, n: usize, fresh: &mut usize) -> u32 {
    if a.id as usize >= n {
        a.shape
    } else if b.id as usize >= n {
        b.shape
    } else {
        *fresh += 1;
        (*fresh - 1) as u32
    }
}

/// Triangles under every node of a tree whose nodes come after their children
/// (node `n + i` has children `children[i]`).
pub(crate) fn subtree_counts(n: usize, children: &[[u32; 2]]) -> Vec<u32> {
    let mut count = huge_vec_of(n + children.len(), 1u32);
    for (i, &[a, b]) in children.iter().enumerate() {
        count[n + i] = count[a as usize] + count[b as usize];
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::fit::{AabbFitter, ObbFitter};
    use crate::mesh::{corrugated_roof, random_soup, Mesh};

    /// The rounds written plainly, one thread, every cluster carrying its own shape:
    /// what [`cluster_in_slots`] must build, node for node, clustering to the root.
    fn plain_rounds<F: Fitter>(
        f: &F,
        tris: &[[Vec3; 3]],
        order: &[u32],
        r: usize,
    ) -> BuildTree<F::Hull> {
        let n = tris.len();
        let mut hulls = leaf_hulls(f, tris);
        let mut children = Vec::new();
        let mut cls: Vec<(u32, F::Shape)> = order
            .iter()
            .map(|&i| (i, f.leaf_shape(&tris[i as usize])))
            .collect();
        while cls.len() > 1 {
            let m = cls.len();
            let r = r.clamp(1, m - 1);
            let nn: Vec<u32> = (0..m)
                .map(|i| {
                    (i.saturating_sub(r)..=(i + r).min(m - 1))
                        .filter(|&j| j != i)
                        .map(|j| {
                            let c = f.merged_cost(&cls[i].1, &cls[j].1);
                            key(tie_broken(c, i.min(j), i.max(j)), j)
                        })
                        .min()
                        .expect("a neighbour") as u32
                })
                .collect();
            let mut next = Vec::new();
            for i in 0..m {
                match fate(&nn, i) {
                    Fate::Stays => next.push(cls[i]),
                    Fate::Merges(j) => {
                        let s = f.merge(&cls[i].1, &cls[j].1);
                        let (a, b) = (cls[i].0, cls[j].0);
                        let h = f.parent_hull(&s, child(&hulls, tris, a), child(&hulls, tris, b));
                        hulls.push(h);
                        children.push([a, b]);
                        next.push(((n + children.len() - 1) as u32, s));
                    }
                    Fate::Absorbed => {}
                }
            }
            cls = next;
        }
        BuildTree {
            n,
            children,
            hulls,
            root: cls[0].0,
            children_first: true,
        }
    }

    fn same_as_plain<F: Fitter>(f: &F, mesh: &Mesh, search: Search)
    where
        F::Hull: PartialEq,
    {
        let tris: Vec<[Vec3; 3]> = (0..mesh.len()).map(|i| mesh.triangle(i)).collect();
        let centroids: Vec<Vec3> = tris.iter().map(|t| (t[0] + t[1] + t[2]) / 3.0).collect();
        let order = super::super::morton::sorted_order(&centroids);
        let mut opts = BuildOptions::default();
        opts.top_split.fraction = 0.0;
        let r = match search {
            Search::Window(r) => r,
            Search::All => tris.len(),
        };
        let got = cluster_in_slots(f, &tris, order.clone(), search, &opts);
        let want = plain_rounds(f, &tris, &order, r);
        let what = format!("{} at radius {r}", mesh.name);
        assert_eq!(got.root, want.root, "{what}: roots");
        assert!(got.children == want.children, "{what}: children differ");
        assert!(got.hulls == want.hulls, "{what}: hulls differ");
    }

    /// The rounds with shapes only for merged clusters (in slots written in parallel,
    /// merges across chunks after) build the plain rounds' tree exactly, for oriented and
    /// axis aligned hulls: a soup over several chunks, the roof, and copies of a few
    /// triangles (nearly every cost ties); and searching all clusters (the reference
    /// builder).
    #[test]
    fn slot_rounds_build_the_plain_rounds_tree() {
        let soup = random_soup(5_000, 3, 10.0, 0.5);
        let mut dup_v = Vec::new();
        let mut dup_t = Vec::new();
        for k in 0..600u32 {
            let t = soup.triangle((k % 5) as usize);
            dup_v.extend_from_slice(&t);
            dup_t.push([3 * k, 3 * k + 1, 3 * k + 2]);
        }
        let copies = Mesh::new("copies", dup_v, dup_t).expect("a valid mesh");
        let roof = corrugated_roof(Default::default());
        let obb = ObbFitter::new(0.9);
        for mesh in [&soup, &roof, &copies] {
            for r in [1, 8] {
                same_as_plain(&obb, mesh, Search::Window(r));
                same_as_plain(&AabbFitter, mesh, Search::Window(r));
            }
        }
        let small = random_soup(300, 9, 4.0, 0.6);
        same_as_plain(&obb, &small, Search::All);
        same_as_plain(&AabbFitter, &small, Search::All);
    }
}
