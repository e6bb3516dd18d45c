//! PLOC's rounds for axis aligned boxes, which are small enough to move: each round
//! writes the surviving clusters' boxes, compacted in position order, into the next
//! round's columns, so the vectorised neighbour search ([`super::box_search`]) reads
//! them where they lie, with no slot map to follow and nothing to gather. The merges,
//! node ids and hulls are [`super::cluster::cluster`]'s, decision for decision; only
//! the data layout differs (oriented boxes' shapes, hundreds of bytes each, stay put
//! there).

use super::box_search::{self, BoxColumns};
use super::cluster::{
    child, chunk_counts, fate, leaf_hulls, split_lengths, subtree_counts, Fate, CHUNK,
};
use super::fit::Fitter;
use super::top_split::{split_top, Item};
use super::tree::BuildTree;
use super::BuildOptions;
use crate::memory::huge_vec_of;
use glam::Vec3;
use rayon::prelude::*;

/// Whether [`cluster`] takes the build: box shapes, a radius the kernel covers, and a CPU
/// that runs it.
pub(crate) fn applies<F: Fitter>(f: &F, radius: usize) -> bool {
    radius <= box_search::LANES
        && f.corners(&F::Shape::default()).is_some()
        && box_search::available()
}

/// The six column pieces one chunk writes, for consecutive chunks of the given lengths.
fn split_columns<'a>(cols: &'a mut BoxColumns, lens: &[usize]) -> Vec<[&'a mut [f32]; 6]> {
    let mut per_column: Vec<_> = cols
        .c
        .iter_mut()
        .map(|c| split_lengths(&mut c[..], lens).into_iter())
        .collect();
    (0..lens.len())
        .map(|_| std::array::from_fn(|a| per_column[a].next().expect("one piece per chunk")))
        .collect()
}

/// Clusters the triangles, which start in the order `order`, into one tree, each
/// cluster looking for its partner within ± `radius` positions. Requires [`applies`].
pub(crate) fn cluster<F: Fitter>(
    f: &F,
    tris: &[[Vec3; 3]],
    order: Vec<u32>,
    radius: usize,
    opts: &BuildOptions,
) -> BuildTree<F::Hull> {
    let n = tris.len();
    let mut tree = Grown::leaves(f, tris);
    let mut live = Live::leaves(f, tris, order);
    let stop = opts.top_clusters(n);
    while live.m > stop {
        live.find_partners(radius);
        let plan = Plan::of(&live.nn[..live.m]);
        live.merge(f, tris, &plan, &mut tree);
        live.compact(plan.kept);
        opts.report(progress(n, live.m));
    }
    let root = live.root(f, tris, &mut tree, opts);
    BuildTree {
        n,
        children: tree.children,
        hulls: tree.hulls,
        root,
        children_first: true,
    }
}

/// The hierarchy as the rounds grow it.
struct Grown<H> {
    /// Every node's hull: the n leaves', then the merges' in the order they were made.
    hulls: Vec<H>,
    /// Every merge's children (node ids), room for all n − 1.
    children: Vec<[u32; 2]>,
    /// How many merges there are so far; merge `k` is node n + k.
    made: usize,
}

impl<H: Default + Clone> Grown<H> {
    /// The leaves' hulls, with room for every merge's hull and children, and no merges.
    fn leaves<F: Fitter<Hull = H>>(f: &F, tris: &[[Vec3; 3]]) -> Self {
        let n = tris.len();
        let mut hulls = leaf_hulls(f, tris);
        hulls.resize(2 * n - 1, H::default());
        Self {
            hulls,
            children: huge_vec_of(n - 1, [0; 2]),
            made: 0,
        }
    }
}

/// The clusters alive at the start of a round, in position order, with the room the
/// round writes the next round's into.
struct Live {
    /// The clusters' boxes, position `i` the cluster at `i`.
    cols: BoxColumns,
    /// Node id of the cluster at each position.
    ids: Vec<u32>,
    /// The nearest neighbour's position of each cluster (this round's search).
    nn: Vec<u32>,
    /// How many clusters are alive.
    m: usize,
    /// The next round's boxes and ids, written by [`Live::merge`].
    next: BoxColumns,
    next_ids: Vec<u32>,
}

impl Live {
    /// The n leaves as the live clusters, in the order `order`: position k holds the box
    /// and the id of triangle `order[k]`.
    fn leaves<F: Fitter>(f: &F, tris: &[[Vec3; 3]], order: Vec<u32>) -> Self {
        let n = tris.len();
        let cols = leaf_columns(f, tris, &order);
        Self {
            cols,
            next: BoxColumns::new(n),
            ids: order,
            next_ids: huge_vec_of(n, 0u32),
            nn: huge_vec_of(n, 0u32),
            m: n,
        }
    }

    /// Nearest neighbours in the window: `nn[i]` is the position of cluster i's least
    /// cost partner within ± `radius` (clamped to 1 … m − 1), the lowest position among
    /// equal (tie-hashed) costs; searched in parallel, one task per [`CHUNK`] clusters.
    fn find_partners(&mut self, radius: usize) {
        let (cols, m) = (&self.cols, self.m);
        let r = radius.clamp(1, m - 1);
        self.nn[..m]
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, out)| {
                let start = c * CHUNK;
                let rows = start.saturating_sub(r)..start + out.len();
                box_search::nearest_in_window(cols, rows, start, m, r, out);
            });
    }

    /// Merge: every mutual pair (i, j), i < j, becomes one new node, its box the fitter's
    /// merge of theirs, its hull and children written to `tree` in position order, and
    /// `tree.made` counts it. The clusters kept (those that stay and the merges, each at
    /// the place of its lower partner) go, in position order, to the next round's boxes
    /// and ids; [`Live::compact`] makes them the live ones. One task per [`CHUNK`]
    /// clusters, each writing where `plan` says.
    fn merge<F: Fitter>(
        &mut self,
        f: &F,
        tris: &[[Vec3; 3]],
        plan: &Plan,
        tree: &mut Grown<F::Hull>,
    ) {
        let n = tris.len();
        let made = tree.made;
        let (old_hulls, new_hulls) = tree.hulls.split_at_mut(n + made);
        let round = Round {
            f,
            tris,
            cols: &self.cols,
            ids: &self.ids,
            nn: &self.nn[..self.m],
            old_hulls,
            first_new: (n + made) as u32,
        };
        split_columns(&mut self.next, &plan.kept_lens)
            .into_par_iter()
            .zip(split_lengths(
                &mut self.next_ids[..plan.kept],
                &plan.kept_lens,
            ))
            .zip(split_lengths(
                &mut tree.children[made..made + plan.merges],
                &plan.pair_lens,
            ))
            .zip(split_lengths(
                &mut new_hulls[..plan.merges],
                &plan.pair_lens,
            ))
            .zip(plan.pair_starts.par_iter().copied())
            .enumerate()
            .for_each(|(c, ((((cols, ids), children), hulls), first_pair))| {
                round.chunk(
                    c,
                    ChunkOut {
                        cols,
                        ids,
                        children,
                        hulls,
                        first_pair,
                    },
                );
            });
        tree.made += plan.merges;
    }

    /// Compact: the `kept` clusters [`Live::merge`] wrote become the live ones, in the
    /// same positions; the old round's room is the next round's.
    fn compact(&mut self, kept: usize) {
        std::mem::swap(&mut self.cols, &mut self.next);
        std::mem::swap(&mut self.ids, &mut self.next_ids);
        self.m = kept;
    }

    /// The root's node id: the one cluster left's, or, with more left, the top split's
    /// over them (their shapes rebuilt from the columns), which writes the top's merges
    /// after `tree`'s.
    fn root<F: Fitter>(
        &self,
        f: &F,
        tris: &[[Vec3; 3]],
        tree: &mut Grown<F::Hull>,
        opts: &BuildOptions,
    ) -> u32 {
        let (m, made) = (self.m, tree.made);
        if m == 1 {
            return self.ids[0];
        }
        let count = subtree_counts(tris.len(), &tree.children[..made]);
        let shapes: Vec<F::Shape> = (0..m).map(|i| shape_at(f, &self.cols, i)).collect();
        let ids = &self.ids;
        let mut items: Vec<Item> = (0..m)
            .map(|i| Item::of(f, &shapes[i], ids[i], i as u32, count[ids[i] as usize], 0))
            .collect();
        split_top(
            f,
            tris,
            &shapes,
            &mut items,
            &mut tree.children[made..],
            &mut tree.hulls,
            opts.top_split.reinsert,
        )
    }
}

/// Progress: the share of the merges to the top made once `kept` of n clusters are left.
#[inline]
fn progress(n: usize, kept: usize) -> f32 {
    1.0 - (kept - 1) as f32 / (n.max(2) - 1) as f32
}

/// The leaves' boxes in the order `order`: position k holds the corners of triangle
/// `order[k]`'s leaf shape. One task per [`CHUNK`] positions.
fn leaf_columns<F: Fitter>(f: &F, tris: &[[Vec3; 3]], order: &[u32]) -> BoxColumns {
    let n = tris.len();
    let mut cols = BoxColumns::new(n);
    let chunk_lens: Vec<usize> = (0..n.div_ceil(CHUNK))
        .map(|c| CHUNK.min(n - c * CHUNK))
        .collect();
    split_columns(&mut cols, &chunk_lens)
        .into_par_iter()
        .enumerate()
        .for_each(|(c, mut piece)| {
            for k in 0..chunk_lens[c] {
                // Triangles are read in Morton order, out of memory order.
                if let Some(&t) = order.get(c * CHUNK + k + 16) {
                    crate::memory::prefetch(&tris[t as usize]);
                }
                let (lo, hi) = f
                    .corners(&f.leaf_shape(&tris[order[c * CHUNK + k] as usize]))
                    .expect("box shapes have corners");
                put_corners(&mut piece, k, lo, hi);
            }
        });
    cols
}

/// How a round's survivors and merges fall to the chunks of [`CHUNK`] clusters, so that
/// every chunk knows where it writes.
struct Plan {
    /// Per chunk, the clusters it keeps (those that stay, and its merges).
    kept_lens: Vec<usize>,
    /// Per chunk, the merges it makes.
    pair_lens: Vec<usize>,
    /// Per chunk, how many merges the chunks before it make.
    pair_starts: Vec<usize>,
    /// The clusters kept in all.
    kept: usize,
    /// The merges in all (never 0).
    merges: usize,
}

impl Plan {
    /// Mutual pairs: the plan of the round whose nearest neighbours are `nn`.
    fn of(nn: &[u32]) -> Self {
        let counts = chunk_counts(nn);
        let kept_lens: Vec<usize> = counts.iter().map(|c| c.0).collect();
        let pair_lens: Vec<usize> = counts.iter().map(|c| c.1).collect();
        let kept: usize = kept_lens.iter().sum();
        let merges: usize = pair_lens.iter().sum();
        debug_assert!(merges > 0, "the cheapest pair is always mutual");
        let mut pair_start = 0;
        let pair_starts = pair_lens
            .iter()
            .map(|&l| {
                pair_start += l;
                pair_start - l
            })
            .collect();
        Self {
            kept_lens,
            pair_lens,
            pair_starts,
            kept,
            merges,
        }
    }
}

/// What every chunk of a round's merge reads.
struct Round<'a, F: Fitter> {
    f: &'a F,
    tris: &'a [[Vec3; 3]],
    /// The live clusters' boxes and node ids.
    cols: &'a BoxColumns,
    ids: &'a [u32],
    /// The live clusters' nearest neighbours (m of them).
    nn: &'a [u32],
    /// The hulls of the nodes made before this round.
    old_hulls: &'a [F::Hull],
    /// The node id of the round's first merge.
    first_new: u32,
}

/// Where one chunk of a round's merge writes.
struct ChunkOut<'a, H> {
    /// The next round's boxes and ids of the clusters the chunk keeps.
    cols: [&'a mut [f32]; 6],
    ids: &'a mut [u32],
    /// The children and hulls of the chunk's merges.
    children: &'a mut [[u32; 2]],
    hulls: &'a mut [H],
    /// How many merges the chunks before make.
    first_pair: usize,
}

impl<F: Fitter> Round<'_, F> {
    /// Chunk `c`'s part of [`Live::merge`]: its clusters that stay and its merges, in
    /// position order, to `out`; the absorbed partners left out.
    #[inline]
    fn chunk(&self, c: usize, mut out: ChunkOut<'_, F::Hull>) {
        let m = self.nn.len();
        let (mut k, mut p) = (0, 0);
        for i in c * CHUNK..((c + 1) * CHUNK).min(m) {
            let (lo, hi, id) = match fate(self.nn, i) {
                Fate::Stays => {
                    let (lo, hi) = self.cols.get(i);
                    (lo, hi, self.ids[i])
                }
                Fate::Merges(j) => {
                    let (lo, hi) = self.pair(i, j, &mut out.hulls[p], &mut out.children[p]);
                    p += 1;
                    (lo, hi, self.first_new + (out.first_pair + p - 1) as u32)
                }
                Fate::Absorbed => continue,
            };
            put_corners(&mut out.cols, k, lo, hi);
            out.ids[k] = id;
            k += 1;
        }
    }

    /// Merges the clusters at positions i and j: writes the new node's hull and children
    /// and returns its box's corners.
    #[inline(always)]
    fn pair(
        &self,
        i: usize,
        j: usize,
        hull: &mut F::Hull,
        children: &mut [u32; 2],
    ) -> ([f32; 3], [f32; 3]) {
        let f = self.f;
        // The fitter's own merge, so boxes merge one way only.
        let s = f.merge(&shape_at(f, self.cols, i), &shape_at(f, self.cols, j));
        let (lo, hi) = f.corners(&s).expect("box shapes have corners");
        let (a, b) = (self.ids[i], self.ids[j]);
        *hull = f.parent_hull(
            &s,
            child(self.old_hulls, self.tris, a),
            child(self.old_hulls, self.tris, b),
        );
        *children = [a, b];
        (lo, hi)
    }
}

/// The fitter's shape of the box at position `k` of `cols`.
#[inline(always)]
fn shape_at<F: Fitter>(f: &F, cols: &BoxColumns, k: usize) -> F::Shape {
    let (lo, hi) = cols.get(k);
    f.box_with_corners(lo, hi).expect("box shapes have corners")
}

/// Writes corners `lo`, `hi` to position `k` of the six column pieces.
#[inline(always)]
fn put_corners(cols: &mut [&mut [f32]; 6], k: usize, lo: [f32; 3], hi: [f32; 3]) {
    for a in 0..3 {
        cols[a][k] = lo[a];
        cols[3 + a][k] = hi[a];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::box_search::{nearest_in_window, BoxColumns};
    use crate::build::cluster::{cluster_in_slots, tie_broken, Search};
    use crate::build::fit::AabbFitter;
    use crate::mesh::Mesh;
    use crate::mesh::{random_soup, uv_sphere};

    fn skipped() -> bool {
        let no = !box_search::available();
        if no {
            eprintln!("skipped: this CPU has no AVX2, so the box rounds never run");
        }
        no
    }

    /// The generic rounds and the box rounds build `mesh` with the same radius.
    fn same_tree(mesh: &Mesh, r: usize) {
        let tris: Vec<[Vec3; 3]> = (0..mesh.len()).map(|i| mesh.triangle(i)).collect();
        let centroids: Vec<Vec3> = tris.iter().map(|t| (t[0] + t[1] + t[2]) / 3.0).collect();
        let order = super::super::morton::sorted_order(&centroids);
        let opts = BuildOptions::default();
        let slots = cluster_in_slots(&AabbFitter, &tris, order.clone(), Search::Window(r), &opts);
        let boxes = cluster(&AabbFitter, &tris, order, r, &opts);
        let what = format!("{} at radius {r}", mesh.name);
        assert_eq!(slots.root, boxes.root, "{what}: roots");
        assert!(slots.children == boxes.children, "{what}: children differ");
        assert!(slots.hulls == boxes.hulls, "{what}: hulls differ");
    }

    #[test]
    fn box_rounds_build_the_generic_rounds_tree() {
        if skipped() {
            return;
        }
        // A real mesh; a soup over several chunks; a sphere, whose regular rings make
        // many equal costs; and copies of a few triangles, where nearly all costs tie.
        let soup = random_soup(7_000, 5, 10.0, 0.5);
        let mut dup_v = Vec::new();
        let mut dup_t = Vec::new();
        for k in 0..900u32 {
            let t = soup.triangle((k % 7) as usize);
            dup_v.extend_from_slice(&t);
            dup_t.push([3 * k, 3 * k + 1, 3 * k + 2]);
        }
        let copies = Mesh::new("copies", dup_v, dup_t).expect("a valid mesh");
        let meshes = [
            Mesh::embedded(),
            soup,
            uv_sphere(40, 60, 1.0, Vec3::ZERO),
            copies,
        ];
        for mesh in &meshes {
            for r in [1, 3, 8] {
                same_tree(mesh, r);
            }
        }
    }

    #[test]
    fn window_search_finds_the_least_cost_then_lowest_position() {
        if skipped() {
            return;
        }
        let mut rng = crate::rng::Rng::new(11);
        for m in [2usize, 3, 9, 17, 100, 2_100] {
            // Integer corners on a coarse grid: many merged boxes share a cost.
            let corners: Vec<([f32; 3], [f32; 3])> = (0..m)
                .map(|_| {
                    let lo: [f32; 3] = std::array::from_fn(|_| (rng.f32() * 4.0).floor());
                    let hi = lo.map(|x| x + (rng.f32() * 3.0).floor());
                    (lo, hi)
                })
                .collect();
            let mut cols = BoxColumns::new(m);
            for (k, (lo, hi)) in corners.iter().enumerate() {
                for a in 0..3 {
                    cols.c[a][k] = lo[a];
                    cols.c[3 + a][k] = hi[a];
                }
            }
            let shape = |k: usize| {
                AabbFitter
                    .box_with_corners(corners[k].0, corners[k].1)
                    .unwrap()
            };
            for r in 1..=8usize.min(m - 1) {
                // Two pieces, as two chunks would search them.
                let split = m / 2;
                let mut out = vec![u32::MAX; m];
                let (left, right) = out.split_at_mut(split);
                nearest_in_window(&cols, 0..split, 0, m, r, left);
                nearest_in_window(&cols, split.saturating_sub(r)..m, split, m, r, right);
                for (i, &got) in out.iter().enumerate() {
                    let want = (i.saturating_sub(r)..=(i + r).min(m - 1))
                        .filter(|&j| j != i)
                        .map(|j| {
                            let c = AabbFitter.merged_cost(&shape(i), &shape(j));
                            (tie_broken(c, i.min(j), i.max(j)).to_bits(), j as u32)
                        })
                        .min()
                        .expect("every cluster has a neighbour")
                        .1;
                    assert_eq!(got, want, "cluster {i} of {m} at radius {r}");
                }
            }
        }
    }
}
