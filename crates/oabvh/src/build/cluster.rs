//! Agglomerative clustering by mutual nearest neighbours, shared by PLOC and the exact
//! reference builder: each round every cluster finds the partner whose merged hull has
//! the least surface area, mutual pairs merge, and the rest carry on, until one is left.
//!
//! The builders differ only in where a cluster looks for its partner: among its
//! neighbours in the current order (PLOC, which starts in Morton order) or among all
//! clusters (reference). Ties go to the lower position, which makes every round's
//! cheapest pair mutual, so each round merges at least one pair, and makes the result
//! independent of the thread count.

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

/// How many rows ahead the search prefetches the next new neighbour's shape.
const PREFETCH_ROWS: usize = 8;

/// Where the search finds cluster `i`'s shape: through the slot map, or in a local copy
/// of a chunk's shapes (which keeps small shapes contiguous in cache).
#[derive(Clone, Copy)]
enum Shapes<'a, S> {
    Slots(&'a [S], &'a [u32]),
    Local(&'a [S], usize),
}

impl<S> Shapes<'_, S> {
    #[inline(always)]
    fn get(&self, i: usize) -> &S {
        match *self {
            Shapes::Slots(s, slot) => &s[slot[i] as usize],
            Shapes::Local(s, base) => &s[i - base],
        }
    }

    /// Prefetches cluster `i`'s shape (if there is one) when it is read through the slot
    /// map, where the hardware prefetcher cannot guess its address.
    #[inline(always)]
    fn prefetch(&self, i: usize) {
        if let Shapes::Slots(s, slot) = *self {
            if let Some(&k) = slot.get(i) {
                crate::memory::prefetch(&s[k as usize]);
            }
        }
    }
}

/// For i in `rows` (lo = rows.start) and each of its r right neighbours j (of m
/// clusters in all), computes cost(i, j) once and offers it to both: `best[i − lo]` and
/// `best[j − lo]` keep the least [`key`] seen.
#[inline(always)]
fn best_pairs_portable<F: Fitter>(
    f: &F,
    shapes: Shapes<F::Shape>,
    m: usize,
    rows: Range<usize>,
    r: usize,
    best: &mut [u64],
) {
    let lo = rows.start;
    for i in rows {
        let top = (i + r).min(m - 1);
        shapes.prefetch(i + r + PREFETCH_ROWS);
        let a = shapes.get(i);
        let mut bi = best[i - lo];
        for j in i + 1..=top {
            let c = tie_broken(f.merged_cost(a, shapes.get(j)), i, j);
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
    shapes: Shapes<F::Shape>,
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
    shapes: Shapes<F::Shape>,
    m: usize,
    rows: Range<usize>,
    r: usize,
    best: &mut [u64],
) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU was just checked to support the features the function uses.
        return unsafe { best_pairs_avx2(f, shapes, m, rows, r, best) };
    }
    best_pairs_portable(f, shapes, m, rows, r, best)
}

/// Nearest neighbour (by position) of every cluster; cluster `i` has shape
/// `shapes[slot[i]]`.
fn nearest<F: Fitter>(f: &F, shapes: &[F::Shape], slot: &[u32], search: Search) -> Vec<u32> {
    let m = slot.len();
    let mut nn = vec![0u32; m];
    match search {
        Search::All => nn.par_iter_mut().enumerate().for_each(|(i, out)| {
            let shapes = Shapes::Slots(shapes, slot);
            let mut best = u64::MAX;
            for j in 0..m {
                if j != i {
                    let c = f.merged_cost(shapes.get(i), shapes.get(j));
                    best = best.min(key(tie_broken(c, i.min(j), i.max(j)), j));
                }
            }
            *out = best as u32;
        }),
        Search::Window(r) => {
            let r = r.clamp(1, m - 1);
            nn.par_chunks_mut(CHUNK).enumerate().for_each(|(c, out)| {
                // Pairs are scored from r clusters before the chunk on, so every cluster
                // of the chunk has met all its neighbours on both sides; each pair's cost
                // is computed once.
                let start = c * CHUNK;
                let lo = start.saturating_sub(r);
                let end = start + out.len();
                let hi = (end + r).min(m);
                let mut best = vec![u64::MAX; hi - lo];
                // Small shapes (AABBs) are gathered once per chunk, so the r reads of
                // each as a neighbour hit one contiguous buffer; large ones (OBB frame
                // extents, six cache lines each) are read in place.
                if std::mem::size_of::<F::Shape>() <= 64 {
                    let local: Vec<F::Shape> =
                        slot[lo..hi].iter().map(|&s| shapes[s as usize]).collect();
                    best_pairs(f, Shapes::Local(&local, lo), m, lo..end, r, &mut best);
                } else {
                    best_pairs(f, Shapes::Slots(shapes, slot), m, lo..end, r, &mut best);
                }
                for (o, out_nn) in out.iter_mut().enumerate() {
                    *out_nn = best[start + o - lo] as u32;
                }
            });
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
/// Shapes are large (hundreds of bytes for oriented boxes), so they never move: each
/// cluster owns a slot in one array (its position in the initial order), a merged cluster
/// takes the slot of its lower partner, and only the small position → slot map is
/// compacted each round. Slots stay in position order, so the search reads them in
/// order too.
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
    let mut shapes: Vec<F::Shape> = huge_vec(n);
    order
        .par_iter()
        .map(|&i| f.leaf_shape(&tris[i as usize]))
        .collect_into_vec(&mut shapes);
    // Node id of the cluster in each slot.
    let mut slot_id = order;
    let mut slot: Vec<u32> = (0..n as u32).collect();
    let mut next_slot = huge_vec_of(n, 0u32);
    // A round's new children and hulls, grown to the most merges a round has made (about
    // a tenth of the clusters), not filled for the most it could (half).
    let mut new_children: Vec<[u32; 2]> = huge_vec(n / 2);
    let mut new_hulls: Vec<F::Hull> = huge_vec(n / 2);
    // The reference builder clusters to the root; PLOC leaves its top to the split.
    let stop = match search {
        Search::Window(_) => opts.top_clusters(n),
        Search::All => 1,
    };
    while slot.len() > stop {
        let m = slot.len();
        let nn = nearest(f, &shapes, &slot, search);
        let counts = chunk_counts(&nn);
        let kept: usize = counts.iter().map(|c| c.0).sum();
        let merges: usize = counts.iter().map(|c| c.1).sum();
        debug_assert!(merges > 0, "the cheapest pair is always mutual");
        let first_new = (n + children.len()) as u32;
        if new_children.len() < merges {
            new_children.resize(merges, [0; 2]);
            new_hulls.resize(merges, F::Hull::default());
        }
        let kept_lens: Vec<usize> = counts.iter().map(|c| c.0).collect();
        let pair_lens: Vec<usize> = counts.iter().map(|c| c.1).collect();
        let mut pair_base = 0;
        let starts: Vec<usize> = pair_lens
            .iter()
            .map(|&l| {
                pair_base += l;
                pair_base - l
            })
            .collect();
        // Slots of chunk c's clusters lie in [slot of its first cluster, slot of the next
        // chunk's first), so the slot arrays split into disjoint pieces per chunk, and a
        // merge whose partner is in the same chunk reads and writes its own piece only:
        // the merged shape replaces the lower partner's in place. A merge with a partner
        // in the next chunk (at most r per chunk) waits for the sequential pass below.
        let bounds: Vec<usize> = (1..counts.len())
            .map(|c| slot[c * CHUNK] as usize)
            .collect();
        let mut pieces = Vec::with_capacity(counts.len());
        let (mut rest_s, mut rest_i, mut at) = (&mut shapes[..], &mut slot_id[..], 0usize);
        for &b in &bounds {
            let (a, r) = rest_s.split_at_mut(b - at);
            let (ai, ri) = rest_i.split_at_mut(b - at);
            pieces.push((a, ai, at));
            (rest_s, rest_i, at) = (r, ri, b);
        }
        pieces.push((rest_s, rest_i, at));
        let hulls_now = &hulls[..];
        let across: Vec<Vec<(usize, usize, usize)>> = pieces
            .into_par_iter()
            .zip(split_lengths(&mut next_slot[..kept], &kept_lens))
            .zip(split_lengths(&mut new_children[..merges], &pair_lens))
            .zip(split_lengths(&mut new_hulls[..merges], &pair_lens))
            .enumerate()
            .map(
                |(c, ((((piece_s, piece_i, at), out_slot), out_children), out_hulls))| {
                    let (mut k, mut p) = (0, 0);
                    let end = ((c + 1) * CHUNK).min(m);
                    let len = piece_s.len();
                    let local = |i: usize| {
                        let s = slot[i] as usize;
                        (s >= at && s - at < len).then(|| s - at)
                    };
                    let mut waiting = Vec::new();
                    for (i, &own) in slot.iter().enumerate().take(end).skip(c * CHUNK) {
                        // What a merge a few clusters on will read.
                        if i + PREFETCH_ROWS < end {
                            if let Fate::Merges(j) = fate(&nn, i + PREFETCH_ROWS) {
                                for q in [i + PREFETCH_ROWS, j] {
                                    if let Some(s) = local(q) {
                                        crate::memory::prefetch(&piece_s[s]);
                                        crate::memory::prefetch(&hulls_now[piece_i[s] as usize]);
                                    }
                                }
                            }
                        }
                        match fate(&nn, i) {
                            Fate::Stays => {
                                out_slot[k] = own;
                                k += 1;
                            }
                            Fate::Merges(j) => {
                                let si = local(i).expect("a chunk's own slots are in its piece");
                                if let Some(sj) = local(j) {
                                    let s = f.merge(&piece_s[si], &piece_s[sj]);
                                    let (a, b) = (piece_i[si], piece_i[sj]);
                                    out_hulls[p] = f.parent_hull(
                                        &s,
                                        child(hulls_now, tris, a),
                                        child(hulls_now, tris, b),
                                    );
                                    out_children[p] = [a, b];
                                    piece_s[si] = s;
                                    piece_i[si] = first_new + (starts[c] + p) as u32;
                                } else {
                                    waiting.push((i, j, starts[c] + p));
                                }
                                out_slot[k] = own;
                                k += 1;
                                p += 1;
                            }
                            Fate::Absorbed => {}
                        }
                    }
                    waiting
                },
            )
            .collect();
        // Merges across chunks: their slots were left untouched by the parallel pass.
        for (i, j, p) in across.into_iter().flatten() {
            let (si, sj) = (slot[i] as usize, slot[j] as usize);
            let s = f.merge(&shapes[si], &shapes[sj]);
            let (a, b) = (slot_id[si], slot_id[sj]);
            new_hulls[p] = f.parent_hull(&s, child(&hulls, tris, a), child(&hulls, tris, b));
            new_children[p] = [a, b];
            shapes[si] = s;
            slot_id[si] = first_new + p as u32;
        }
        children.extend_from_slice(&new_children[..merges]);
        hulls.extend_from_slice(&new_hulls[..merges]);
        std::mem::swap(&mut slot, &mut next_slot);
        slot.truncate(kept);
        next_slot.resize(kept.max(1), 0);
        opts.report(1.0 - (kept - 1) as f32 / (n.max(2) - 1) as f32);
    }
    let root = if slot.len() == 1 {
        slot_id[slot[0] as usize]
    } else {
        let count = subtree_counts(n, &children);
        let mut items: Vec<Item> = slot
            .iter()
            .map(|&s| {
                let id = slot_id[s as usize];
                Item::of(f, &shapes[s as usize], id, s, count[id as usize])
            })
            .collect();
        let made = children.len();
        let top = items.len() - 1;
        children.resize(made + top, [0; 2]);
        hulls.resize(n + made + top, F::Hull::default());
        split_top(
            f,
            tris,
            &shapes,
            &mut items,
            &mut children[made..],
            &mut hulls,
            opts.reinsert,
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
