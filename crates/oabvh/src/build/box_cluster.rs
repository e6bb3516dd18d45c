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
    let mut hulls = leaf_hulls(f, tris);
    hulls.resize(2 * n - 1, F::Hull::default());
    let mut children: Vec<[u32; 2]> = huge_vec_of(n - 1, [0; 2]);
    let mut cols = BoxColumns::new(n);
    let chunk_lens: Vec<usize> = (0..n.div_ceil(CHUNK))
        .map(|c| CHUNK.min(n - c * CHUNK))
        .collect();
    split_columns(&mut cols, &chunk_lens)
        .into_par_iter()
        .enumerate()
        .for_each(|(c, piece)| {
            for k in 0..chunk_lens[c] {
                // Triangles are read in Morton order, out of memory order.
                if let Some(&t) = order.get(c * CHUNK + k + 16) {
                    crate::memory::prefetch(&tris[t as usize]);
                }
                let (lo, hi) = f
                    .corners(&f.leaf_shape(&tris[order[c * CHUNK + k] as usize]))
                    .expect("box shapes have corners");
                for a in 0..3 {
                    piece[a][k] = lo[a];
                    piece[3 + a][k] = hi[a];
                }
            }
        });
    let mut next = BoxColumns::new(n);
    // Node id of the cluster at each position.
    let mut ids = order;
    let mut next_ids = huge_vec_of(n, 0u32);
    let mut nn = huge_vec_of(n, 0u32);
    let mut made = 0;
    let mut m = n;
    let stop = opts.top_clusters(n);
    while m > stop {
        let r = radius.clamp(1, m - 1);
        nn[..m]
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, out)| {
                let start = c * CHUNK;
                let rows = start.saturating_sub(r)..start + out.len();
                box_search::nearest_in_window(&cols, rows, start, m, r, out);
            });
        let nn = &nn[..m];
        let counts = chunk_counts(nn);
        let kept_lens: Vec<usize> = counts.iter().map(|c| c.0).collect();
        let pair_lens: Vec<usize> = counts.iter().map(|c| c.1).collect();
        let kept: usize = kept_lens.iter().sum();
        let merges: usize = pair_lens.iter().sum();
        debug_assert!(merges > 0, "the cheapest pair is always mutual");
        let first_new = (n + made) as u32;
        let (old_hulls, new_hulls) = hulls.split_at_mut(n + made);
        let old_hulls = &*old_hulls;
        let mut pair_start = 0;
        split_columns(&mut next, &kept_lens)
            .into_par_iter()
            .zip(split_lengths(&mut next_ids[..kept], &kept_lens))
            .zip(split_lengths(
                &mut children[made..made + merges],
                &pair_lens,
            ))
            .zip(split_lengths(&mut new_hulls[..merges], &pair_lens))
            .zip(
                pair_lens
                    .iter()
                    .map(|&l| {
                        pair_start += l;
                        pair_start - l
                    })
                    .collect::<Vec<_>>(),
            )
            .enumerate()
            .for_each(
                |(c, ((((out_cols, out_ids), out_children), out_hulls), first_pair))| {
                    let (mut k, mut p) = (0, 0);
                    for i in c * CHUNK..((c + 1) * CHUNK).min(m) {
                        let (lo, hi, id) = match fate(nn, i) {
                            Fate::Stays => {
                                let (lo, hi) = cols.get(i);
                                (lo, hi, ids[i])
                            }
                            Fate::Merges(j) => {
                                let shape = |k: usize| {
                                    let (lo, hi) = cols.get(k);
                                    f.box_with_corners(lo, hi).expect("box shapes have corners")
                                };
                                // The fitter's own merge, so boxes merge one way only.
                                let s = f.merge(&shape(i), &shape(j));
                                let (lo, hi) = f.corners(&s).expect("box shapes have corners");
                                let (a, b) = (ids[i], ids[j]);
                                out_hulls[p] = f.parent_hull(
                                    &s,
                                    child(old_hulls, tris, a),
                                    child(old_hulls, tris, b),
                                );
                                out_children[p] = [a, b];
                                p += 1;
                                (lo, hi, first_new + (first_pair + p - 1) as u32)
                            }
                            Fate::Absorbed => continue,
                        };
                        for a in 0..3 {
                            out_cols[a][k] = lo[a];
                            out_cols[3 + a][k] = hi[a];
                        }
                        out_ids[k] = id;
                        k += 1;
                    }
                },
            );
        std::mem::swap(&mut cols, &mut next);
        std::mem::swap(&mut ids, &mut next_ids);
        made += merges;
        m = kept;
        opts.report(1.0 - (kept - 1) as f32 / (n.max(2) - 1) as f32);
    }
    let root = if m == 1 {
        ids[0]
    } else {
        // The top, split over the clusters left (their shapes rebuilt from the columns).
        let count = subtree_counts(n, &children[..made]);
        let shapes: Vec<F::Shape> = (0..m)
            .map(|i| {
                let (lo, hi) = cols.get(i);
                f.box_with_corners(lo, hi).expect("box shapes have corners")
            })
            .collect();
        let mut items: Vec<Item> = (0..m)
            .map(|i| Item::of(f, &shapes[i], ids[i], i as u32, count[ids[i] as usize], 0))
            .collect();
        split_top(
            f,
            tris,
            &shapes,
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
