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
    let n = tris.len();
    let mut hulls = leaf_hulls(f, tris);
    let mut children: Vec<[u32; 2]> = huge_vec(n.saturating_sub(1));
    // Room for every slot the merges can take (at most n/2) and the leaves left for the
    // top split (merges of two leaves plus leaves left never exceed n); pages that are
    // never written are never touched.
    let mut merged: Vec<F::Shape> = huge_vec(n);
    let mut cls: Vec<Cl> = order.iter().map(|&id| Cl { id, shape: 0 }).collect();
    let mut next_cls: Vec<Cl> = huge_vec_of(n, Cl::default());
    // A round's new children and hulls, grown to the most merges a round has made (about
    // a tenth of the clusters), not filled for the most it could (half).
    let mut new_children: Vec<[u32; 2]> = huge_vec(n / 2);
    let mut new_hulls: Vec<F::Hull> = huge_vec(n / 2);
    // The reference builder clusters to the root; PLOC leaves its top to the split.
    let stop = match search {
        Search::Window(_) => opts.top_clusters(n),
        Search::All => 1,
    };
    while cls.len() > stop {
        let m = cls.len();
        let written = merged.len();
        let store = Store {
            f,
            tris,
            merged: ShapeSlots(merged.as_mut_ptr()),
        };
        // SAFETY: slots below `written` are written; nothing writes during the search.
        let nn = unsafe { nearest(&store, &cls, search) };
        let counts = chunk_counts(&nn);
        let kept: usize = counts.iter().map(|c| c.0).sum();
        let merges: usize = counts.iter().map(|c| c.1).sum();
        debug_assert!(merges > 0, "the cheapest pair is always mutual");
        // New slots, for merges of two leaves, numbered chunk by chunk from `written`.
        let fresh: Vec<usize> = (0..counts.len())
            .into_par_iter()
            .map(|c| {
                (c * CHUNK..((c + 1) * CHUNK).min(m))
                    .filter(|&i| match fate(&nn, i) {
                        Fate::Merges(j) => (cls[i].id as usize) < n && (cls[j].id as usize) < n,
                        _ => false,
                    })
                    .count()
            })
            .collect();
        let first_new = (n + children.len()) as u32;
        if new_children.len() < merges {
            new_children.resize(merges, [0; 2]);
            new_hulls.resize(merges, F::Hull::default());
        }
        let kept_lens: Vec<usize> = counts.iter().map(|c| c.0).collect();
        let pair_lens: Vec<usize> = counts.iter().map(|c| c.1).collect();
        let prefix = |lens: &[usize], base: usize| -> Vec<usize> {
            let mut at = base;
            lens.iter()
                .map(|&l| {
                    at += l;
                    at - l
                })
                .collect()
        };
        let starts = prefix(&pair_lens, 0);
        let fresh_starts = prefix(&fresh, written);
        let hulls_now = &hulls[..];
        let cls_now = &cls[..];
        let store = &store;
        // A merge whose partner is in the same chunk is done here, in parallel: the
        // merged shape goes to the slot of a merged partner (theirs alone) or to a new
        // one of the chunk's own. A merge with a partner in the next chunk (at most r per
        // chunk) waits for the sequential pass below, its slot chosen here.
        let across: Vec<Vec<(usize, usize, usize, u32)>> =
            split_lengths(&mut next_cls[..kept], &kept_lens)
                .into_par_iter()
                .zip(split_lengths(&mut new_children[..merges], &pair_lens))
                .zip(split_lengths(&mut new_hulls[..merges], &pair_lens))
                .enumerate()
                .map(|(c, ((out_cls, out_children), out_hulls))| {
                    let (mut k, mut p, mut q) = (0, 0, 0);
                    let end = ((c + 1) * CHUNK).min(m);
                    let mut waiting = Vec::new();
                    for i in c * CHUNK..end {
                        // What a merge a few clusters on will read.
                        if i + PREFETCH_ROWS < end {
                            if let Fate::Merges(j) = fate(&nn, i + PREFETCH_ROWS) {
                                for at in [i + PREFETCH_ROWS, j] {
                                    store.prefetch(cls_now[at]);
                                    crate::memory::prefetch(&hulls_now[cls_now[at].id as usize]);
                                }
                            }
                        }
                        match fate(&nn, i) {
                            Fate::Stays => {
                                out_cls[k] = cls_now[i];
                                k += 1;
                            }
                            Fate::Merges(j) => {
                                let (a, b) = (cls_now[i], cls_now[j]);
                                let slot = if a.id as usize >= n {
                                    a.shape
                                } else if b.id as usize >= n {
                                    b.shape
                                } else {
                                    q += 1;
                                    (fresh_starts[c] + q - 1) as u32
                                };
                                if j < end {
                                    // SAFETY: both partners are this chunk's clusters, whose
                                    // slots only this task touches in this pass; `slot` is
                                    // one of theirs or a new one of this chunk's.
                                    let s = unsafe { store.merged_shape(a, b) };
                                    out_hulls[p] = f.parent_hull(
                                        &s,
                                        child(hulls_now, tris, a.id),
                                        child(hulls_now, tris, b.id),
                                    );
                                    out_children[p] = [a.id, b.id];
                                    // SAFETY: as above; the slot lies in the room reserved.
                                    unsafe { store.merged.0.add(slot as usize).write(s) };
                                } else {
                                    waiting.push((i, j, starts[c] + p, slot));
                                }
                                out_cls[k] = Cl {
                                    id: first_new + (starts[c] + p) as u32,
                                    shape: slot,
                                };
                                k += 1;
                                p += 1;
                            }
                            Fate::Absorbed => {}
                        }
                    }
                    debug_assert_eq!(q, fresh[c]);
                    waiting
                })
                .collect();
        // Merges across chunks: their partners' slots were left untouched by the
        // parallel pass.
        for (i, j, p, slot) in across.into_iter().flatten() {
            let (a, b) = (cls[i], cls[j]);
            // SAFETY: no task runs; the partners' slots are written (or leaves), `slot`
            // lies within the room reserved for this round.
            let s = unsafe { store.merged_shape(a, b) };
            new_hulls[p] = f.parent_hull(&s, child(&hulls, tris, a.id), child(&hulls, tris, b.id));
            new_children[p] = [a.id, b.id];
            // SAFETY: as above.
            unsafe { store.merged.0.add(slot as usize).write(s) };
        }
        let now_written = written + fresh.iter().sum::<usize>();
        assert!(
            now_written <= merged.capacity(),
            "at most n/2 merges of two leaves"
        );
        // SAFETY: every slot below `now_written` is written: the old ones before, each new
        // one by the one merge it was numbered for.
        unsafe { merged.set_len(now_written) };
        children.extend_from_slice(&new_children[..merges]);
        hulls.extend_from_slice(&new_hulls[..merges]);
        std::mem::swap(&mut cls, &mut next_cls);
        cls.truncate(kept);
        next_cls.resize(kept.max(1), Cl::default());
        opts.report(1.0 - (kept - 1) as f32 / (n.max(2) - 1) as f32);
    }
    let root = if cls.len() == 1 {
        cls[0].id
    } else {
        let count = subtree_counts(n, &children);
        // The leaves left get slots after the merged clusters', so that the split finds
        // every cluster's shape in one array.
        let slots: Vec<usize> = cls
            .iter()
            .map(|c| {
                if (c.id as usize) < n {
                    merged.push(f.leaf_shape(&tris[c.id as usize]));
                    merged.len() - 1
                } else {
                    c.shape as usize
                }
            })
            .collect();
        let frame = f.split_frame(&merged, &slots);
        let mut items: Vec<Item> = cls
            .iter()
            .zip(&slots)
            .map(|(c, &slot)| {
                Item::of(
                    f,
                    &merged[slot],
                    c.id,
                    slot as u32,
                    count[c.id as usize],
                    frame,
                )
            })
            .collect();
        let made = children.len();
        let top = items.len() - 1;
        children.resize(made + top, [0; 2]);
        hulls.resize(n + made + top, F::Hull::default());
        split_top(
            f,
            tris,
            &merged,
            &mut items,
            &mut children[made..],
            &mut hulls,
            opts.top_split.reinsert,
        )
    };
    BuildTree {
        n,
        children,
        hulls,
        root,
        children_first: true,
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
