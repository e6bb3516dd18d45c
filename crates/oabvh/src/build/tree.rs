//! The binary tree builders produce, and its flattening into a [`Bvh`].

use crate::bvh::{Bvh, Hulls, Node};
use crate::geom::{Aabb, Hull};
use glam::Vec3;

/// Leaves are the triangles (id = triangle number, `0..n`); inner node `n + i` has
/// children `children[i]`. Every builder fills `hulls` for all `2n − 1` ids.
pub(crate) struct BuildTree<H> {
    pub n: usize,
    pub children: Vec<[u32; 2]>,
    pub hulls: Vec<H>,
    pub root: u32,
}

impl<H: Hull> BuildTree<H> {
    /// Lays the tree out depth first with siblings adjacent; triangles in leaf order.
    pub fn flatten(&self, prepared: &[[Vec3; 3]], wrap: impl FnOnce(Vec<H>) -> Hulls) -> Bvh {
        let total = 2 * self.n - 1;
        let mut nodes = Vec::with_capacity(total);
        let mut hulls = Vec::with_capacity(total);
        let mut prim_ids = Vec::with_capacity(self.n);
        let mut triangles = Vec::with_capacity(self.n);
        nodes.push(Node::default());
        hulls.push(H::default());
        let mut stack = vec![(self.root, 0usize)];
        while let Some((id, slot)) = stack.pop() {
            hulls[slot] = self.hulls[id as usize];
            if (id as usize) < self.n {
                nodes[slot] = Node {
                    first: prim_ids.len() as u32,
                    count: 1,
                };
                prim_ids.push(id);
                triangles.push(prepared[id as usize]);
            } else {
                let [l, r] = self.children[id as usize - self.n];
                let j = nodes.len();
                nodes[slot] = Node {
                    first: j as u32,
                    count: 0,
                };
                nodes.extend([Node::default(); 2]);
                hulls.extend([H::default(); 2]);
                // Right first on the stack, so the left subtree is laid out first.
                stack.push((r, j + 1));
                stack.push((l, j));
            }
        }
        let bounds = Aabb::from_points(triangles.iter().flatten());
        Bvh {
            nodes,
            hulls: wrap(hulls),
            prim_ids,
            triangles,
            bounds,
        }
    }
}
