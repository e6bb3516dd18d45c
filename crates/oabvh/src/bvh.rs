//! The flat hierarchy every builder produces and every consumer reads.

use crate::error::Error;
use crate::geom::{Aabb, Hull, Obb};
use crate::mesh::Mesh;
use glam::Vec3;
use std::fmt;
use std::str::FromStr;

/// Which kind of hull the nodes have.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum HullKind {
    /// Axis aligned boxes.
    Aabb,
    /// Oriented boxes, each fitted to its whole subtree.
    Obb,
}

impl HullKind {
    /// The lower-case name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            HullKind::Aabb => "aabb",
            HullKind::Obb => "obb",
        }
    }
}

impl fmt::Display for HullKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.name())
    }
}

impl FromStr for HullKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        match s {
            "aabb" => Ok(HullKind::Aabb),
            "obb" => Ok(HullKind::Obb),
            _ => Err(Error::Unsupported(format!(
                "unknown hull '{s}' (expected obb or aabb)"
            ))),
        }
    }
}

/// One node: a leaf holds `count ≥ 1` triangles starting at `first` (in the hierarchy's
/// triangle order); an inner node has `count == 0` and children `first` and `first + 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[repr(C)]
pub struct Node {
    /// First child (inner) or first triangle (leaf).
    pub first: u32,
    /// Number of triangles; 0 for an inner node.
    pub count: u32,
}

impl Node {
    /// Whether the node is a leaf.
    #[inline]
    pub fn is_leaf(&self) -> bool {
        self.count > 0
    }
}

/// The hulls of all nodes, one per node, of one kind.
#[derive(Clone, Debug)]
pub enum Hulls {
    /// Axis aligned boxes.
    Aabb(Vec<Aabb>),
    /// Oriented boxes.
    Obb(Vec<Obb>),
}

impl Hulls {
    /// Number of hulls.
    pub fn len(&self) -> usize {
        match self {
            Hulls::Aabb(v) => v.len(),
            Hulls::Obb(v) => v.len(),
        }
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The kind of hull.
    pub fn kind(&self) -> HullKind {
        match self {
            Hulls::Aabb(_) => HullKind::Aabb,
            Hulls::Obb(_) => HullKind::Obb,
        }
    }

    /// Surface area of node `i`'s hull.
    pub fn surface_area(&self, i: usize) -> f32 {
        match self {
            Hulls::Aabb(v) => v[i].surface_area(),
            Hulls::Obb(v) => v[i].surface_area(),
        }
    }

    /// Node `i`'s hull as an oriented box (an AABB becomes an axis aligned OBB).
    pub fn as_obb(&self, i: usize) -> Obb {
        match self {
            Hulls::Aabb(v) => Obb::from_aabb(&v[i]),
            Hulls::Obb(v) => v[i],
        }
    }
}

/// A bounding volume hierarchy over a mesh's triangles.
///
/// Nodes are numbered depth first: the root is 0, the two children of a node are
/// adjacent, and a left subtree is numbered before its right sibling. Triangles are
/// stored in leaf order (`triangles[i]` is mesh triangle `prim_ids[i]`), with degenerate
/// triangles collapsed to a point so that no test ever hits them.
#[derive(Clone, Debug)]
pub struct Bvh {
    /// All nodes, root first.
    pub nodes: Vec<Node>,
    /// One hull per node.
    pub hulls: Hulls,
    /// Mesh triangle number of each stored triangle.
    pub prim_ids: Vec<u32>,
    /// The triangles' corners in leaf order, ready for the watertight test.
    pub triangles: Vec<[Vec3; 3]>,
    /// Bounding box of the triangles (sets the rounding margin of hull tests).
    pub bounds: Aabb,
    /// Where the build split triangles (spatial splits): the piece of `triangles[i]` that
    /// its leaf's hull bounds. Empty when every leaf bounds its whole triangle.
    pub pieces: Vec<[Vec3; 3]>,
}

/// Summary figures of a hierarchy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BvhStats {
    /// Mesh triangles (each counted once, however many pieces it was split into).
    pub triangles: usize,
    /// Stored triangles, one per leaf slot: `triangles` plus the extra pieces of spatial
    /// splits.
    pub references: usize,
    /// Nodes, inner and leaves.
    pub nodes: usize,
    /// Leaves.
    pub leaves: usize,
    /// Largest number of edges from the root to a leaf.
    pub depth: usize,
    /// SAH cost with C_node = C_tri = 1 (defined in docs/formats.md, "Measures").
    pub sah_cost: f64,
    /// Bytes of its arrays as traced (nodes, hulls, triangle numbers, stored triangles
    /// and pieces; lengths, not capacities): what it needs beyond the mesh, which tracing
    /// never reads.
    pub bytes: usize,
}

impl Bvh {
    /// What each stored triangle's leaf hull bounds: its piece where the build split
    /// triangles, otherwise the triangle itself.
    pub fn bounded(&self) -> &[[Vec3; 3]] {
        if self.pieces.is_empty() {
            &self.triangles
        } else {
            &self.pieces
        }
    }

    /// The kind of hull the nodes have.
    pub fn hull_kind(&self) -> HullKind {
        self.hulls.kind()
    }

    /// SAH cost: Σ inner SA/SA(root) + Σ leaves count·SA/SA(root), SA of each node's own
    /// hull (docs/formats.md, "Measures").
    pub fn sah_cost(&self) -> f64 {
        let root = self.hulls.surface_area(0) as f64;
        if root <= 0.0 {
            return self.nodes.iter().map(|n| n.count.max(1) as f64).sum();
        }
        let total: f64 = self
            .nodes
            .iter()
            .enumerate()
            .map(|(i, n)| self.hulls.surface_area(i) as f64 * n.count.max(1) as f64)
            .sum();
        total / root
    }

    /// Depth of every node (root 0), by one pass over the depth-first numbering.
    pub fn node_depths(&self) -> Vec<u32> {
        let mut depth = vec![0u32; self.nodes.len()];
        for (i, n) in self.nodes.iter().enumerate() {
            if !n.is_leaf() {
                let d = depth[i] + 1;
                depth[n.first as usize] = d;
                depth[n.first as usize + 1] = d;
            }
        }
        depth
    }

    /// The mesh triangle numbers under node `node`, in leaf order (empty when `node` is
    /// out of range).
    pub fn subtree_prims(&self, node: u32) -> Vec<u32> {
        let mut out = Vec::new();
        if node as usize >= self.nodes.len() {
            return out;
        }
        let mut stack = vec![node];
        while let Some(i) = stack.pop() {
            let n = self.nodes[i as usize];
            if n.is_leaf() {
                let r = n.first as usize..(n.first + n.count) as usize;
                out.extend_from_slice(&self.prim_ids[r]);
            } else {
                stack.push(n.first + 1);
                stack.push(n.first);
            }
        }
        out
    }

    /// The node reached from the root by a path of child choices, `0` for a node's first
    /// child and `1` for its second (the empty path is the root): a way to pick a subtree
    /// by depth.
    pub fn node_at_path(&self, path: &str) -> Result<u32, Error> {
        let mut node = 0u32;
        for (depth, ch) in path.chars().enumerate() {
            let n = self.nodes[node as usize];
            let step = match ch {
                '0' => 0,
                '1' => 1,
                _ => {
                    return Err(Error::InvalidHierarchy(format!(
                        "path '{path}': '{ch}' is not 0 or 1"
                    )))
                }
            };
            if n.is_leaf() {
                return Err(Error::InvalidHierarchy(format!(
                    "path '{path}': node {node} at depth {depth} is a leaf"
                )));
            }
            node = n.first + step;
        }
        Ok(node)
    }

    /// Triangles, nodes, leaves, depth and SAH cost.
    pub fn stats(&self) -> BvhStats {
        let depths = self.node_depths();
        // With pieces, every triangle number up to the largest is stored (validate).
        let triangles = if self.pieces.is_empty() {
            self.triangles.len()
        } else {
            self.prim_ids.iter().max().map_or(0, |&m| m as usize + 1)
        };
        BvhStats {
            triangles,
            references: self.triangles.len(),
            nodes: self.nodes.len(),
            leaves: self.nodes.iter().filter(|n| n.is_leaf()).count(),
            depth: depths.iter().copied().max().unwrap_or(0) as usize,
            sah_cost: self.sah_cost(),
            bytes: self.bytes(),
        }
    }

    /// [`BvhStats::bytes`].
    fn bytes(&self) -> usize {
        use std::mem::size_of;
        let hulls = match &self.hulls {
            Hulls::Aabb(v) => v.len() * size_of::<Aabb>(),
            Hulls::Obb(v) => v.len() * size_of::<Obb>(),
        };
        self.nodes.len() * size_of::<Node>()
            + hulls
            + self.prim_ids.len() * size_of::<u32>()
            + (self.triangles.len() + self.pieces.len()) * size_of::<[Vec3; 3]>()
    }

    /// Checks the hierarchy against its mesh: every child and triangle index in range,
    /// every node reached exactly once from the root, every mesh triangle stored exactly
    /// once (or, where the build split triangles, its pieces tiling it) and unchanged,
    /// and every node's hull containing every vertex of its subtree (exactly, in f64; of
    /// the pieces, where there are pieces). Returns the first problem found.
    pub fn validate(&self, mesh: &Mesh) -> Result<(), Error> {
        match &self.hulls {
            Hulls::Aabb(h) => self.validate_with(Some(mesh), h),
            Hulls::Obb(h) => self.validate_with(Some(mesh), h),
        }
        .map_err(Error::InvalidHierarchy)
    }

    /// The checks of [`Bvh::validate`] without a mesh: links, every stored triangle in
    /// exactly one leaf, ids a permutation (with pieces: every id from 0 to the largest,
    /// its pieces tiling its stored triangle), and every hull containing the stored
    /// corners (or pieces) of its subtree. Used for hierarchies read from files.
    pub fn validate_self(&self) -> Result<(), Error> {
        match &self.hulls {
            Hulls::Aabb(h) => self.validate_with(None, h),
            Hulls::Obb(h) => self.validate_with(None, h),
        }
        .map_err(Error::InvalidHierarchy)
    }

    fn validate_with<H: Hull>(&self, mesh: Option<&Mesh>, hulls: &[H]) -> Result<(), String> {
        let nn = self.nodes.len();
        let nt = self.triangles.len();
        if nn == 0 {
            return Err("no nodes".into());
        }
        if hulls.len() != nn {
            return Err(format!("{} hulls for {} nodes", hulls.len(), nn));
        }
        if self.prim_ids.len() != nt {
            return Err(format!(
                "{} triangle ids for {} triangles",
                self.prim_ids.len(),
                nt
            ));
        }
        let split = !self.pieces.is_empty();
        if split && self.pieces.len() != nt {
            return Err(format!("{} pieces for {} triangles", self.pieces.len(), nt));
        }
        if let Some(mesh) = mesh {
            if nt != mesh.len() && !(split && nt > mesh.len()) {
                return Err(format!("{} triangles stored, mesh has {}", nt, mesh.len()));
            }
        }
        // Parent of each node and of each stored triangle, checking every link once.
        let mut parent = vec![u32::MAX; nn];
        let mut tri_leaf = vec![u32::MAX; nt];
        parent[0] = 0;
        let mut stack = vec![0u32];
        while let Some(i) = stack.pop() {
            let n = self.nodes[i as usize];
            if n.is_leaf() {
                let end = n.first as usize + n.count as usize;
                if end > nt {
                    return Err(format!(
                        "leaf {i}: triangles {}..{end} out of range",
                        n.first
                    ));
                }
                for (t, leaf) in tri_leaf
                    .iter_mut()
                    .enumerate()
                    .take(end)
                    .skip(n.first as usize)
                {
                    if *leaf != u32::MAX {
                        return Err(format!("stored triangle {t} is in two leaves"));
                    }
                    *leaf = i;
                }
            } else {
                for c in [n.first, n.first.wrapping_add(1)] {
                    if c as usize >= nn || c == 0 {
                        return Err(format!("node {i}: child {c} out of range"));
                    }
                    if parent[c as usize] != u32::MAX {
                        return Err(format!("node {c} has two parents"));
                    }
                    parent[c as usize] = i;
                    stack.push(c);
                }
            }
        }
        if let Some(i) = parent.iter().position(|&p| p == u32::MAX) {
            return Err(format!("node {i} is not reachable from the root"));
        }
        if let Some(t) = tri_leaf.iter().position(|&l| l == u32::MAX) {
            return Err(format!("stored triangle {t} is in no leaf"));
        }
        let prims = match (split, mesh) {
            (false, _) => nt,
            (true, Some(mesh)) => mesh.len(),
            (true, None) => self.prim_ids.iter().max().map_or(0, |&m| m as usize + 1),
        };
        let mut seen = vec![false; prims];
        for (t, &p) in self.prim_ids.iter().enumerate() {
            let p = p as usize;
            if p >= prims || (seen[p] && !split) {
                return Err(format!(
                    "triangle id {p} at {t} is out of range or repeated"
                ));
            }
            seen[p] = true;
        }
        if let Some(p) = seen.iter().position(|s| !s) {
            return Err(format!("triangle {p} is in no leaf"));
        }
        if split {
            self.validate_pieces(mesh, prims)?;
        }
        use rayon::prelude::*;
        (0..nt).into_par_iter().try_for_each(|t| {
            let prim = self.prim_ids[t] as usize;
            let verts = match mesh {
                Some(mesh) => {
                    let verts = mesh.triangle(prim);
                    if self.triangles[t] != crate::mesh::prepared_triangle(verts) {
                        return Err(format!(
                            "stored triangle {t} differs from mesh triangle {prim}"
                        ));
                    }
                    verts
                }
                None => self.triangles[t],
            };
            let bounded = if split { self.pieces[t] } else { verts };
            let mut node = tri_leaf[t];
            loop {
                for v in bounded {
                    if !hulls[node as usize].contains_point(v) {
                        return Err(format!(
                            "node {node}: hull {:?} does not contain vertex {v} of triangle {prim}",
                            hulls[node as usize]
                        ));
                    }
                }
                if node == 0 {
                    break;
                }
                node = parent[node as usize];
            }
            Ok(())
        })
    }

    /// Where the build split triangles: every piece lies on its triangle, the pieces of
    /// a triangle add up to its area, and every stored copy of a triangle is the same.
    fn validate_pieces(&self, mesh: Option<&Mesh>, prims: usize) -> Result<(), String> {
        use glam::DVec3;
        let mut first = vec![u32::MAX; prims];
        let mut area = vec![0f64; prims];
        let mut count = vec![0u32; prims];
        for (t, (&p, piece)) in self.prim_ids.iter().zip(&self.pieces).enumerate() {
            let p = p as usize;
            let stored = self.triangles[t];
            match first[p] {
                u32::MAX => first[p] = t as u32,
                f if self.triangles[f as usize] != stored => {
                    return Err(format!(
                        "stored triangles {f} and {t}, both triangle {p}, differ"
                    ));
                }
                _ => {}
            }
            let tri = mesh.map_or(stored, |m| m.triangle(p)).map(|v| v.as_dvec3());
            let piece = piece.map(|v| v.as_dvec3());
            let (e1, e2) = (tri[1] - tri[0], tri[2] - tri[0]);
            let n = e1.cross(e2);
            let size = e1.length().max(e2.length()).max((tri[2] - tri[1]).length());
            let tol = cut_rounding(&tri) + 1e-5 * size;
            let nn = n.length_squared();
            for v in piece {
                let inside = if nn > 0.0 {
                    // Distance from the plane and from each edge's line, inwards.
                    let d = v - tri[0];
                    let off = n.dot(d).abs() / nn.sqrt();
                    let edge = |a: DVec3, b: DVec3| n.cross(b - a).dot(v - a) / nn.sqrt();
                    off <= tol
                        && edge(tri[0], tri[1]) >= -tol
                        && edge(tri[1], tri[2]) >= -tol
                        && edge(tri[2], tri[0]) >= -tol
                } else {
                    let lo = tri[0].min(tri[1]).min(tri[2]) - DVec3::splat(tol);
                    let hi = tri[0].max(tri[1]).max(tri[2]) + DVec3::splat(tol);
                    v.cmpge(lo).all() && v.cmple(hi).all()
                };
                if !inside {
                    return Err(format!(
                        "stored triangle {t}: piece corner {v} is not on triangle {p}"
                    ));
                }
            }
            area[p] += (piece[1] - piece[0]).cross(piece[2] - piece[0]).length() / 2.0;
            count[p] += 1;
        }
        for (p, &a) in area.iter().enumerate() {
            let stored = self.triangles[first[p] as usize];
            if stored[0] == stored[1] && stored[1] == stored[2] {
                // Degenerate: stored as one point, never hit, never cut.
                continue;
            }
            let tri = match mesh {
                Some(m) => m.triangle(p),
                None => stored,
            }
            .map(|v| v.as_dvec3());
            let want = (tri[1] - tri[0]).cross(tri[2] - tri[0]).length() / 2.0;
            let perimeter: f64 = (0..3).map(|i| (tri[(i + 1) % 3] - tri[i]).length()).sum();
            // Each piece's corners may sit a rounding away from where they belong.
            let tol = 1e-4 * want + count[p] as f64 * perimeter * cut_rounding(&tri);
            if (a - want).abs() > tol {
                return Err(format!(
                    "the pieces of triangle {p} cover area {a}, the triangle has {want}"
                ));
            }
        }
        Ok(())
    }
}

/// How far a cut point may be from where it belongs: the cuts compute corners in f32, a
/// few roundings of the coordinates' magnitude each, nested at most a few dozen deep.
fn cut_rounding(tri: &[glam::DVec3; 3]) -> f64 {
    let m = tri
        .iter()
        .map(|v| v.abs().max_element())
        .fold(0.0, f64::max);
    64.0 * f32::EPSILON as f64 * m.max(f64::MIN_POSITIVE)
}
