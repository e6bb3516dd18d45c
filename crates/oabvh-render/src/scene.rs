//! What every renderer needs of a mesh and its hierarchy.

use oabvh::glam::Vec3;
use oabvh::{Bvh, Mesh};

/// A hierarchy with the per-triangle data the modes need: triangles in mesh order (for
/// brute force) and their unit geometric normals (for shading).
#[derive(Clone, Debug)]
pub struct Scene {
    /// The hierarchy traced.
    pub bvh: Bvh,
    /// Mesh triangles in file order, degenerate ones collapsed to a point.
    pub mesh_triangles: Vec<[Vec3; 3]>,
    /// Unit geometric normal of each mesh triangle (zero for degenerate ones).
    pub normals: Vec<Vec3>,
    /// Depth of each node (root 0).
    pub depths: Vec<u32>,
}

impl Scene {
    /// Prepares a mesh and the hierarchy built over it.
    pub fn new(mesh: &Mesh, bvh: Bvh) -> Self {
        let mesh_triangles = mesh.prepared_triangles();
        Self::from_parts(bvh, mesh_triangles)
    }

    /// The bounding box of node `node`'s triangles (the mesh's for the root): what camera
    /// presets frame when one subtree is traced.
    pub fn subtree_bounds(&self, node: u32) -> oabvh::Aabb {
        if node == 0 {
            return self.bvh.bounds;
        }
        let mut b = oabvh::Aabb::EMPTY;
        for p in self.bvh.subtree_prims(node) {
            for v in &self.mesh_triangles[p as usize] {
                b.grow(*v);
            }
        }
        if b.is_empty() {
            self.bvh.bounds
        } else {
            b
        }
    }

    /// Prepares a hierarchy alone (its stored triangles give the mesh order back; a
    /// triangle split into pieces is stored once per piece, the same each time).
    pub fn from_bvh(bvh: Bvh) -> Self {
        let n = bvh.prim_ids.iter().max().map_or(0, |&m| m as usize + 1);
        let mut tris = vec![[Vec3::ZERO; 3]; n];
        for (t, &p) in bvh.triangles.iter().zip(&bvh.prim_ids) {
            tris[p as usize] = *t;
        }
        Self::from_parts(bvh, tris)
    }

    /// Prepares a hierarchy and its triangles in mesh order (for instance both read
    /// from an `.oabvh` file).
    pub fn from_parts(bvh: Bvh, mesh_triangles: Vec<[Vec3; 3]>) -> Self {
        let normals = mesh_triangles
            .iter()
            .map(|t| (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero())
            .collect();
        let depths = bvh.node_depths();
        Self {
            bvh,
            mesh_triangles,
            normals,
            depths,
        }
    }
}
