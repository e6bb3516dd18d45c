//! The binary tree builders produce, and its flattening into a [`Bvh`].

use crate::bvh::{Bvh, Hulls, Node};
use crate::geom::{Aabb, Hull};
use crate::mesh::prepared_triangle;
use glam::Vec3;
use rayon::prelude::*;

/// Leaves are the triangles (id = triangle number, `0..n`); inner node `n + i` has
/// children `children[i]`. Every builder fills `hulls` for all `2n − 1` ids.
pub(crate) struct BuildTree<H> {
    pub n: usize,
    pub children: Vec<[u32; 2]>,
    pub hulls: Vec<H>,
    pub root: u32,
    /// Whether every inner node's id is larger than its children's (true) or smaller
    /// (false): the direction of one pass that visits children before parents.
    pub children_first: bool,
}

pub(crate) fn par_filled<T: Copy + Send + Sync>(len: usize, value: T) -> Vec<T> {
    let mut v = crate::memory::huge_vec(len);
    (0..len)
        .into_par_iter()
        .map(|_| value)
        .collect_into_vec(&mut v);
    v
}

/// Subtrees with more nodes than this are laid out in parallel.
pub(crate) const PARALLEL_NODES: u32 = 16_384;

/// Where one subtree goes: the slots of its descendants and of its triangles.
struct Out<'a, H> {
    nodes: &'a mut [Node],
    hulls: &'a mut [H],
    /// Leaf ids, in leaf order.
    prims: &'a mut [u32],
    /// Index of `nodes[0]` in the whole array.
    base: u32,
    /// Index of `prims[0]` in the whole array.
    tri_base: u32,
}

impl<H: Hull> BuildTree<H> {
    /// Node count of every subtree, by id.
    pub(crate) fn sizes(&self) -> Vec<u32> {
        let n = self.n;
        let mut size = crate::memory::huge_vec_of(n + self.children.len(), 1u32);
        let mut visit = |i: usize| {
            let [l, r] = self.children[i];
            size[n + i] = 1 + size[l as usize] + size[r as usize];
        };
        if self.children_first {
            (0..self.children.len()).for_each(&mut visit);
        } else {
            (0..self.children.len()).rev().for_each(&mut visit);
        }
        size
    }

    /// Lays the tree out depth first with siblings adjacent (a node's children are the
    /// next free pair when it is visited, left subtree before right); triangles in leaf
    /// order. Each subtree's descendants occupy one contiguous range, so disjoint subtrees
    /// are written in parallel.
    ///
    /// `tris` are the mesh's triangles. Where the build split them, leaves are `pieces`
    /// and `prims` maps each leaf to its triangle (otherwise leaf id = triangle number).
    pub fn flatten(
        &self,
        tris: &[[Vec3; 3]],
        pieces: Option<(&[[Vec3; 3]], &[u32])>,
        wrap: impl FnOnce(Vec<H>) -> Hulls,
    ) -> Bvh {
        let total = 2 * self.n - 1;
        let sizes = self.sizes();
        // Filled in parallel: the first touch of fresh pages (page faults) is most of the
        // cost of these large buffers.
        let mut nodes = par_filled(total, Node::default());
        let mut hulls = par_filled(total, H::default());
        // Leaf ids in leaf order, then what they stand for.
        let mut leaf_ids = par_filled(self.n, 0u32);
        let (root_node, desc_nodes) = nodes.split_first_mut().expect("at least one node");
        let (root_hull, desc_hulls) = hulls.split_first_mut().expect("at least one hull");
        let out = Out {
            nodes: desc_nodes,
            hulls: desc_hulls,
            prims: &mut leaf_ids,
            base: 1,
            tri_base: 0,
        };
        self.fill(self.root, root_node, root_hull, out, &sizes);
        finish(nodes, hulls, leaf_ids, tris, pieces, wrap)
    }

    fn fill(&self, id: u32, node: &mut Node, hull: &mut H, out: Out<H>, sizes: &[u32]) {
        *hull = self.hulls[id as usize];
        if (id as usize) < self.n {
            *node = Node {
                first: out.tri_base,
                count: 1,
            };
            out.prims[0] = id;
            return;
        }
        if sizes[id as usize] <= PARALLEL_NODES {
            return self.fill_sequential(id, node, out, sizes);
        }
        let [l, r] = self.children[id as usize - self.n];
        *node = Node {
            first: out.base,
            count: 0,
        };
        let ls = sizes[l as usize];
        let (pair_n, rest_n) = out.nodes.split_at_mut(2);
        let (pair_h, rest_h) = out.hulls.split_at_mut(2);
        let (ln, rn) = pair_n.split_at_mut(1);
        let (lh, rh) = pair_h.split_at_mut(1);
        let (l_nodes, r_nodes) = rest_n.split_at_mut(ls as usize - 1);
        let (l_hulls, r_hulls) = rest_h.split_at_mut(ls as usize - 1);
        let l_leaves = ls.div_ceil(2);
        let (l_prims, r_prims) = out.prims.split_at_mut(l_leaves as usize);
        let left = Out {
            nodes: l_nodes,
            hulls: l_hulls,
            prims: l_prims,
            base: out.base + 2,
            tri_base: out.tri_base,
        };
        let right = Out {
            nodes: r_nodes,
            hulls: r_hulls,
            prims: r_prims,
            base: out.base + 2 + ls - 1,
            tri_base: out.tri_base + l_leaves,
        };
        rayon::join(
            || self.fill(l, &mut ln[0], &mut lh[0], left, sizes),
            || self.fill(r, &mut rn[0], &mut rh[0], right, sizes),
        );
    }

    /// The same layout with an explicit stack, for a subtree whose root's hull is written.
    fn fill_sequential(&self, id: u32, node: &mut Node, out: Out<H>, sizes: &[u32]) {
        // (id, slot relative to out.base, base of its descendants, its first triangle)
        let mut stack: Vec<(u32, u32, u32, u32)> = Vec::new();
        let mut visit =
            |id: u32, base: u32, tri_base: u32, stack: &mut Vec<(u32, u32, u32, u32)>| -> Node {
                if (id as usize) < self.n {
                    let k = (tri_base - out.tri_base) as usize;
                    out.prims[k] = id;
                    return Node {
                        first: tri_base,
                        count: 1,
                    };
                }
                let [l, r] = self.children[id as usize - self.n];
                let ls = sizes[l as usize];
                stack.push((r, base + 1, base + 2 + ls - 1, tri_base + ls.div_ceil(2)));
                stack.push((l, base, base + 2, tri_base));
                Node {
                    first: base,
                    count: 0,
                }
            };
        *node = visit(id, out.base, out.tri_base, &mut stack);
        while let Some((id, slot, base, tri_base)) = stack.pop() {
            let s = (slot - out.base) as usize;
            out.hulls[s] = self.hulls[id as usize];
            out.nodes[s] = visit(id, base, tri_base, &mut stack);
        }
    }
}

/// The hierarchy laid out in `nodes` and `hulls` with `leaf_ids` (leaf order) as a [`Bvh`]:
/// the leaves' triangles prepared for the watertight test, and, where the build split
/// triangles, `pieces` (see [`BuildTree::flatten`]).
pub(crate) fn finish<H: Hull>(
    nodes: Vec<Node>,
    hulls: Vec<H>,
    leaf_ids: Vec<u32>,
    tris: &[[Vec3; 3]],
    pieces: Option<(&[[Vec3; 3]], &[u32])>,
    wrap: impl FnOnce(Vec<H>) -> Hulls,
) -> Bvh {
    let leaf_ids_len = leaf_ids.len();
    let (prim_ids, pieces) = match pieces {
        // Pieces are kept where some triangle was cut.
        Some((p, prims)) if p.len() > tris.len() => (
            leaf_ids.par_iter().map(|&l| prims[l as usize]).collect(),
            leaf_ids.par_iter().map(|&l| p[l as usize]).collect(),
        ),
        Some((_, prims)) => (
            leaf_ids.par_iter().map(|&l| prims[l as usize]).collect(),
            Vec::new(),
        ),
        None => (leaf_ids, Vec::new()),
    };
    let mut triangles = crate::memory::huge_vec(leaf_ids_len);
    prim_ids
        .par_iter()
        .map(|&p| prepared_triangle(tris[p as usize]))
        .collect_into_vec(&mut triangles);
    let bounds = triangles
        .par_iter()
        .fold(|| Aabb::EMPTY, |b, t| b.union(&Aabb::from_points(t)))
        .reduce(|| Aabb::EMPTY, |a, b| a.union(&b));
    Bvh {
        nodes,
        hulls: wrap(hulls),
        prim_ids,
        triangles,
        bounds,
        pieces,
    }
}

/// Per-id entries (hulls) written from the tasks of [`BuildTree::refit`]: each id belongs
/// to one subtree and each task to one subtree, so no two tasks write the same slot or
/// read one another's.
pub(crate) struct SubtreeSlots<T>(pub(crate) *mut T);
// SAFETY: the pointer is only used as described above, for `T: Send`.
unsafe impl<T: Send> Sync for SubtreeSlots<T> {}

impl<H: Hull + Send + Sync> BuildTree<H> {
    /// The same topology (taken over, not copied) with every hull fitted by `f`: leaves to
    /// their triangles, inner nodes to their whole sets (from the children's shapes,
    /// bottom-up), in parallel over large subtrees; only the shapes of the nodes on each
    /// task's path are held at once. The tree must be one the builders made (each id below
    /// one parent, reached once from the root).
    pub(crate) fn refit<F: super::fit::Fitter>(
        self,
        f: &F,
        tris: &[[Vec3; 3]],
    ) -> BuildTree<F::Hull> {
        let mut hulls: Vec<F::Hull> = par_filled(2 * self.n - 1, F::Hull::default());
        let sizes = self.sizes();
        let out = SubtreeSlots(hulls.as_mut_ptr());
        self.refit_from(f, tris, &sizes, &out, self.root);
        BuildTree {
            n: self.n,
            children: self.children,
            hulls,
            root: self.root,
            children_first: self.children_first,
        }
    }

    /// [`BuildTree::refit`] of the subtree at `id`; returns its shape.
    fn refit_from<F: super::fit::Fitter>(
        &self,
        f: &F,
        tris: &[[Vec3; 3]],
        sizes: &[u32],
        out: &SubtreeSlots<F::Hull>,
        id: u32,
    ) -> F::Shape {
        use super::fit::Child;
        let n = self.n as u32;
        let write = |i: u32, h: F::Hull| {
            debug_assert!((i as usize) < 2 * self.n - 1);
            // SAFETY: `i` is an id of this subtree, written once, here (see `SubtreeSlots`),
            // and inside the vector of 2n − 1 hulls.
            unsafe { *out.0.add(i as usize) = h };
        };
        if id < n {
            let tri = &tris[id as usize];
            write(id, f.leaf_hull(tri));
            return f.leaf_shape(tri);
        }
        let [a, b] = self.children[(id - n) as usize];
        let (sa, sb) = if sizes[id as usize] > PARALLEL_NODES {
            rayon::join(
                || self.refit_from(f, tris, sizes, out, a),
                || self.refit_from(f, tris, sizes, out, b),
            )
        } else {
            (
                self.refit_from(f, tris, sizes, out, a),
                self.refit_from(f, tris, sizes, out, b),
            )
        };
        let merged = f.merge(&sa, &sb);
        let child = |c: u32| Child {
            // SAFETY: the child's hull was written by its subtree's call above, which has
            // returned; nothing writes it again.
            hull: unsafe { &*out.0.add(c as usize) },
            tri: (c < n).then(|| &tris[c as usize]),
        };
        let h = f.parent_hull(&merged, child(a), child(b));
        write(id, h);
        merged
    }
}

#[cfg(test)]
mod tests {
    use super::super::fit::{AabbFitter, Fitter, ObbFitter};
    use super::super::{ploc, BuildOptions};
    use super::*;
    use crate::mesh::{corrugated_roof, random_soup, Mesh, RoofParams};

    fn triangles(m: &Mesh) -> Vec<[Vec3; 3]> {
        (0..m.len()).map(|i| m.triangle(i)).collect()
    }

    /// Refitting a PLOC tree with its own fitter gives back every hull the build made,
    /// bit for bit (the clustering, the top split and reinsertion all fit each node to
    /// its whole set, as the refit does), on meshes large enough for the parallel
    /// subtrees; so a refit with another fitter fits each node to its whole set too.
    #[test]
    fn refit_with_the_builders_fitter_reproduces_its_hulls() {
        fn check<F: Fitter>(f: &F, tris: &[[Vec3; 3]], what: &str)
        where
            F::Hull: PartialEq + std::fmt::Debug,
        {
            let tree = ploc::build(f, tris, &BuildOptions::default());
            let again = ploc::build(f, tris, &BuildOptions::default()).refit(f, tris);
            assert_eq!(again.children, tree.children, "{what}");
            assert_eq!(again.root, tree.root, "{what}");
            let differ = (0..tree.hulls.len())
                .filter(|&i| again.hulls[i] != tree.hulls[i])
                .count();
            assert_eq!(differ, 0, "{what}: {differ} hulls differ");
        }
        for (name, mesh) in [
            ("teapot", Mesh::embedded()),
            ("soup", random_soup(40_000, 3, 10.0, 0.5)),
            ("roof", corrugated_roof(RoofParams::default())),
        ] {
            let tris = triangles(&mesh);
            check(&AabbFitter, &tris, &format!("{name}, boxes"));
            check(&ObbFitter::new(0.9), &tris, &format!("{name}, oriented"));
        }
    }
}
