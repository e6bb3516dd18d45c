//! The tracing form of a hierarchy: 8-wide nodes whose eight child boxes share one frame,
//! with SAH-chosen leaves of several triangles.
//!
//! A binary [`Bvh`] is collapsed by the SAH: which binary subtrees become leaves (at most
//! [`WideOptions::max_leaf`] triangles) and which binary nodes become a wide node's
//! children is chosen to minimise the estimated cost of the whole wide hierarchy, by a
//! dynamic programme over the binary one (the optimal collapse). Each wide node
//! has one rotation (for oriented hierarchies) chosen from its binary node's own oriented
//! box, the axis aligned frame and its children's frames by the estimated surface area of
//! the eight child boxes — unless, over the whole hierarchy, the axis aligned frame would
//! cost little more area ([`WideOptions::rotation_cost`]), in which case every node is
//! axis aligned and the ray is never rotated; the boxes are then fitted exactly to the
//! children's vertices in that frame. A ray is rotated once per node and its eight child
//! boxes are tested together with SIMD (four-lane groups); a leaf's triangles are stored
//! and tested four at a time (see [`TriBlock`]).

mod blocks;
mod collapse;
mod lanes;
mod traverse;

pub use blocks::{TriBlock, LANES};
#[cfg(feature = "testing")]
pub use traverse::set_avx;

use crate::bvh::{Bvh, HullKind};
use crate::error::Error;
use crate::geom::rotations::{Frame, IDENTITY};
use glam::{DVec3, Vec3, Vec3A};

/// The wide collapse: how a binary hierarchy is collapsed into a wide one.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct WideOptions {
    /// Most triangles in one leaf (1 to [`MAX_LEAF`]).
    pub max_leaf: u32,
    /// Cost of testing one block of up to four triangles (one SIMD test, see
    /// [`TriBlock`]) relative to visiting one wide node (its eight child boxes) in the
    /// SAH that shapes the collapse. A subtree chosen as one leaf stays one leaf: the SAH
    /// prices a block by its box's area, not by how full it is, so spreading a leaf's
    /// halves over two slots would leave emptier blocks.
    pub tri_cost: f32,
    /// How much more a visit of a rotated node costs than one of an axis aligned node
    /// (rotating the ray): oriented frames are kept only if, summed over the hierarchy,
    /// the axis aligned frame's estimated child box areas exceed theirs by more than this
    /// fraction; otherwise every node is axis aligned and the traversal skips the
    /// rotation. 0 keeps every chosen frame; the default, 0.2, is what a rotated visit
    /// costs the traversal.
    pub rotation_cost: f32,
}

impl Default for WideOptions {
    fn default() -> Self {
        Self {
            max_leaf: 8,
            tri_cost: 1.0,
            rotation_cost: 0.2,
        }
    }
}

/// Number of children of a wide node.
pub const WIDTH: usize = 8;
/// Groups of four lanes per node (one SSE register each). Eight children, as in Ylitie,
/// Karras & Laine 2017: faster than four and as fast as sixteen with less memory,
/// measured (docs/levers.md).
pub(crate) const GROUPS: usize = WIDTH / 4;

/// Flag of a child reference that names a leaf.
pub(crate) const LEAF: u32 = 1 << 31;
/// Bits of a leaf reference holding the first triangle.
pub(crate) const FIRST_BITS: u32 = 27;
/// Largest triangle count a wide hierarchy accepts (the leaf reference's index field).
pub const MAX_TRIANGLES: usize = 1 << FIRST_BITS;
/// Largest leaf.
pub const MAX_LEAF: u32 = 16;

/// One wide node: up to eight children whose boxes are given in the node's frame.
///
/// A point p is in child i's box when `plane(a, i) ≤ R[a]·(p − c) ≤ plane(3 + a, i)` for
/// each axis a (evaluated exactly), R being the node's rotation ([`WideBvh::rot`]) and c
/// [`WideParts::origin`]. A child reference is a wide node index, or
/// `LEAF | (count − 1) << 27 | first` for a leaf of `count` triangles in the blocks from
/// `first` on (the last block's lanes beyond `count` are empty).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct WideNode {
    /// Lower bounds on x, y, z then upper bounds on x, y, z, one lane per child, in groups
    /// of four lanes (one SSE register each); [`WideNode::plane`] reads one. Lanes beyond
    /// [`WideNode::len`] hold NaN: the AVX2 traversal relies on it to skip them without a
    /// lane mask ([`WideBvh::validate`] checks it).
    pub planes: [[[f32; 4]; GROUPS]; 6],
    /// Child references.
    pub child: [u32; WIDTH],
    /// Number of children (1 to 8); lanes beyond it are never reported as hit.
    pub len: u32,
}

/// Columns of a node's world→frame rotation: the traversal rotates the ray as
/// `c[0]·o.x + c[1]·o.y + c[2]·o.z`, three vector multiply-adds. Kept as aligned 16-byte
/// vectors so each is one load, and apart from the nodes, so that a node of an axis
/// aligned hierarchy is four cache lines (256 bytes) and carries none.
pub type FrameColumns = [Vec3A; 3];

impl WideNode {
    /// Plane `p` (0–2 lower x, y, z; 3–5 upper) of child `i`.
    pub fn plane(&self, p: usize, i: usize) -> f32 {
        self.planes[p][i / 4][i % 4]
    }

    /// Sets plane `p` of child `i`.
    pub fn set_plane(&mut self, p: usize, i: usize, v: f32) {
        self.planes[p][i / 4][i % 4] = v;
    }

    /// Child `i`: `Ok(node)` for an inner node, `Err((first block, triangles))` for a leaf.
    pub fn child(&self, i: usize) -> Result<u32, (u32, u32)> {
        decode(self.child[i])
    }

    /// Child `i`'s box as (lower, upper) frame coordinates.
    pub fn child_bounds(&self, i: usize) -> (Vec3, Vec3) {
        (
            Vec3::new(self.plane(0, i), self.plane(1, i), self.plane(2, i)),
            Vec3::new(self.plane(3, i), self.plane(4, i), self.plane(5, i)),
        )
    }
}

// Six planes × eight lanes, eight references and the count: 228 bytes, padded to four
// cache lines by the 64-byte alignment.
const _: () = assert!(std::mem::size_of::<WideNode>() == 256);

/// The transpose of a 3×3 matrix given as three vectors.
pub(crate) fn transpose(m: &[Vec3; 3]) -> [Vec3; 3] {
    std::array::from_fn(|i| Vec3::new(m[0][i], m[1][i], m[2][i]))
}

/// Decodes a child reference.
#[inline(always)]
pub(crate) fn decode(r: u32) -> Result<u32, (u32, u32)> {
    if r & LEAF == 0 {
        Ok(r)
    } else {
        Err((r & ((1 << FIRST_BITS) - 1), ((r >> FIRST_BITS) & 15) + 1))
    }
}

/// A leaf reference.
pub(crate) fn leaf_ref(first: u32, count: u32) -> u32 {
    debug_assert!((1..=MAX_LEAF).contains(&count) && (first as usize) < MAX_TRIANGLES);
    LEAF | (count - 1) << FIRST_BITS | first
}

/// The arrays a [`WideBvh`] is made of (docs/design.md, "The wide tracing form"). A
/// `WideBvh` is read through them (it dereferences to its parts) but never changed in
/// place: the traversal indexes them unchecked, which is sound because every `WideBvh`
/// has had its links checked (by [`WideBvh::new`], or by the full [`WideBvh::validate`]
/// in [`WideBvh::from_parts`]). A hierarchy is changed by taking it apart
/// ([`WideBvh::into_parts`]) and putting it together again.
#[derive(Clone, Debug)]
pub struct WideParts {
    /// Nodes, root first.
    pub nodes: Vec<WideNode>,
    /// Mesh triangle number of each block lane (`4·block + lane`); `u32::MAX` for lanes
    /// that hold no triangle.
    pub prim_ids: Vec<u32>,
    /// Leaf triangles, four to a block; each leaf starts a new block.
    pub blocks: Vec<TriBlock>,
    /// Bounding box of the triangles (sets the rounding margin of the box tests).
    pub bounds: crate::Aabb,
    /// The point every node frame is centred on (the centre of `bounds`).
    pub origin: Vec3,
    /// Each node's rotation as columns (node i's at i); empty when every frame is the
    /// identity ([`WideBvh::rotated`] is false).
    pub frames: Vec<FrameColumns>,
    /// The hull kind of the binary hierarchy it came from.
    pub hull: HullKind,
    /// Where the build split triangles ([`crate::Bvh::pieces`]): the piece each lane's
    /// boxes bound (`4·block + lane`; zeros in lanes without a triangle). Empty otherwise.
    pub pieces: Vec<[Vec3; 3]>,
}

/// An 8-wide hierarchy for tracing, made from a binary [`Bvh`] by [`WideBvh::new`]. It
/// returns exactly the hits of the binary one (and of brute force). Its arrays are read
/// through [`WideParts`], which it dereferences to.
#[derive(Clone, Debug)]
pub struct WideBvh {
    parts: WideParts,
}

impl std::ops::Deref for WideBvh {
    type Target = WideParts;
    #[inline(always)]
    fn deref(&self) -> &WideParts {
        &self.parts
    }
}

/// Summary figures of a wide hierarchy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WideStats {
    /// Wide nodes.
    pub nodes: usize,
    /// Leaves.
    pub leaves: usize,
    /// Mean triangles per leaf.
    pub mean_leaf: f64,
    /// Mean children per node.
    pub mean_children: f64,
    /// Nodes whose frame is not the identity.
    pub rotated_nodes: usize,
    /// Bytes of nodes, frames, triangle blocks, triangle numbers and pieces (lengths, not
    /// capacities): all tracing needs beyond the mesh, which it never reads.
    pub bytes: usize,
}

/// Frame coordinates `rot·(p − c)`, in f64 (the definition boxes are fitted and checked by).
#[inline]
pub(crate) fn to_frame(rot: &Frame, c: Vec3, p: Vec3) -> DVec3 {
    let d = p.as_dvec3() - c.as_dvec3();
    DVec3::new(
        rot[0].as_dvec3().dot(d),
        rot[1].as_dvec3().dot(d),
        rot[2].as_dvec3().dot(d),
    )
}

impl WideBvh {
    /// Collapses `bvh` into a wide hierarchy. Fails for leaves of more than
    /// [`MAX_LEAF`] triangles or more than [`MAX_TRIANGLES`] triangles.
    pub fn new(bvh: &Bvh, opts: &WideOptions) -> Result<Self, Error> {
        collapse::collapse(bvh, opts).map_err(Error::Unsupported)
    }

    /// A hierarchy made or changed outside [`WideBvh::new`], after [`WideBvh::validate`]
    /// has accepted it (its error otherwise).
    pub fn from_parts(parts: WideParts) -> Result<Self, Error> {
        let w = WideBvh { parts };
        w.validate()?;
        Ok(w)
    }

    /// The hierarchy's arrays, to change and put together again by
    /// [`WideBvh::from_parts`].
    pub fn into_parts(self) -> WideParts {
        self.parts
    }

    /// The collapse's hierarchy, its links checked (a failure would be a bug of the
    /// collapse, reported rather than traced).
    pub(crate) fn checked(parts: WideParts) -> Result<Self, String> {
        let w = WideBvh { parts };
        w.check_links()
            .map_err(|e| format!("the wide collapse made a broken hierarchy: {e}"))?;
        Ok(w)
    }

    /// What the traversal's unchecked indexing relies on, in one pass over the nodes:
    /// there is a root; frames are one per node or none; every block has its four
    /// triangle numbers; every used lane's child is a node or a run of blocks in range;
    /// every unused lane's planes are NaN (the AVX2 node test, which tests all eight
    /// lanes, never hits one).
    fn check_links(&self) -> Result<(), String> {
        let (nn, nb) = (self.nodes.len(), self.blocks.len());
        if nn == 0 {
            return Err("no nodes".into());
        }
        if self.rotated() && self.frames.len() != nn {
            return Err(format!("{} node frames for {nn} nodes", self.frames.len()));
        }
        if self.prim_ids.len() != nb * LANES {
            return Err(format!(
                "{} triangle numbers for {nb} blocks of {LANES}",
                self.prim_ids.len()
            ));
        }
        for (i, n) in self.nodes.iter().enumerate() {
            if n.len == 0 || n.len > WIDTH as u32 {
                return Err(format!("wide node {i}: {} children", n.len));
            }
            for lane in 0..WIDTH {
                if lane >= n.len as usize {
                    if (0..6).any(|p| !n.plane(p, lane).is_nan()) {
                        return Err(format!(
                            "wide node {i}: unused lane {lane} holds a box, not NaN"
                        ));
                    }
                    continue;
                }
                match n.child(lane) {
                    Ok(c) if c as usize >= nn => {
                        return Err(format!("wide node {i}: child {c} out of range"));
                    }
                    Err((first, count)) if (first + count.div_ceil(LANES as u32)) as usize > nb => {
                        return Err(format!(
                            "wide node {i}: blocks from {first} for {count} triangles out of range ({nb} stored)"
                        ));
                    }
                    _ => {}
                }
            }
        }
        Ok(())
    }

    /// [`WideBvh::new`] with default options.
    pub fn from_bvh(bvh: &Bvh) -> Result<Self, Error> {
        Self::new(bvh, &WideOptions::default())
    }

    /// Whether any node is rotated (false: every frame is the identity, and the traversal
    /// skips rotating the ray).
    pub fn rotated(&self) -> bool {
        !self.frames.is_empty()
    }

    /// Rows of node `i`'s world→frame rotation: its frame axes (the identity where the
    /// hierarchy is axis aligned).
    pub fn rot(&self, i: usize) -> Frame {
        match self.frames.get(i) {
            Some(c) => transpose(&c.map(Vec3::from)),
            None => IDENTITY,
        }
    }

    /// Node, leaf and size figures.
    pub fn stats(&self) -> WideStats {
        let mut leaves = 0usize;
        let mut leaf_tris = 0usize;
        let mut children = 0usize;
        for n in &self.nodes {
            children += n.len as usize;
            for i in 0..n.len as usize {
                if let Err((_, c)) = n.child(i) {
                    leaves += 1;
                    leaf_tris += c as usize;
                }
            }
        }
        WideStats {
            nodes: self.nodes.len(),
            leaves,
            mean_leaf: leaf_tris as f64 / leaves.max(1) as f64,
            mean_children: children as f64 / self.nodes.len().max(1) as f64,
            rotated_nodes: (0..self.nodes.len())
                .filter(|&i| self.rot(i) != IDENTITY)
                .count(),
            bytes: self.nodes.len() * std::mem::size_of::<WideNode>()
                + self.frames.len() * std::mem::size_of::<FrameColumns>()
                + self.blocks.len() * (std::mem::size_of::<TriBlock>() + 4 * LANES)
                + self.pieces.len() * std::mem::size_of::<[Vec3; 3]>(),
        }
    }

    /// Checks links (every node reached once, every block in exactly one leaf, every
    /// triangle number once, or at least once where the build split triangles) and that
    /// every child box holds every vertex (of the pieces, where split) under it, exactly
    /// by its definition.
    pub fn validate(&self) -> Result<(), Error> {
        self.check_all().map_err(Error::InvalidHierarchy)
    }

    /// [`WideBvh::validate`]'s checks, the first problem found.
    fn check_all(&self) -> Result<(), String> {
        // The lengths, child counts, unused lanes and ranges first.
        self.check_links()?;
        let nn = self.nodes.len();
        let nb = self.blocks.len();
        let split = !self.pieces.is_empty();
        if split && self.pieces.len() != self.prim_ids.len() {
            return Err(format!(
                "{} pieces for {} lanes",
                self.pieces.len(),
                self.prim_ids.len()
            ));
        }
        let tris = match split {
            false => self.prim_ids.iter().filter(|&&p| p != u32::MAX).count(),
            true => self
                .prim_ids
                .iter()
                .filter(|&&p| p != u32::MAX)
                .max()
                .map_or(0, |&m| m as usize + 1),
        };
        let mut seen_node = vec![false; nn];
        let mut seen_block = vec![false; nb];
        let mut seen_prim = vec![false; tris];
        // (node, the boxes that must hold its vertices: (node, lane) pairs on the path)
        let mut stack: Vec<(u32, Vec<(u32, usize)>)> = vec![(0, Vec::new())];
        seen_node[0] = true;
        let holds = |path: &[(u32, usize)], p: Vec3| -> Option<(u32, usize)> {
            path.iter().copied().find(|&(n, lane)| {
                let node = &self.nodes[n as usize];
                let f = to_frame(&self.rot(n as usize), self.origin, p);
                (0..3).any(|a| {
                    f[a] < node.plane(a, lane) as f64 || f[a] > node.plane(3 + a, lane) as f64
                })
            })
        };
        while let Some((i, path)) = stack.pop() {
            let n = &self.nodes[i as usize];
            for lane in 0..n.len as usize {
                let mut sub = path.clone();
                sub.push((i, lane));
                match n.child(lane) {
                    Ok(c) => {
                        // In range: `check_links` saw to it.
                        if seen_node[c as usize] {
                            return Err(format!("wide node {i}: child {c} is shared"));
                        }
                        seen_node[c as usize] = true;
                        stack.push((c, sub));
                    }
                    Err((first, count)) => {
                        // In range: `check_links` saw to it.
                        let range = first as usize..(first + count.div_ceil(LANES as u32)) as usize;
                        for (k, b) in range.clone().enumerate() {
                            if std::mem::replace(&mut seen_block[b], true) {
                                return Err(format!("wide node {i}: block {b} is in two leaves"));
                            }
                            let valid = blocks::lanes_of(k as u32, count);
                            for l in 0..LANES {
                                let prim = self.prim_ids[b * LANES + l];
                                let tri = self.blocks[b].get(l);
                                if valid & (1 << l) == 0 {
                                    if prim != u32::MAX || tri.is_some() {
                                        return Err(format!(
                                            "block {b}: lane {l} lies beyond its leaf but is not empty"
                                        ));
                                    }
                                    continue;
                                }
                                if prim as usize >= tris
                                    || (std::mem::replace(&mut seen_prim[prim as usize], true)
                                        && !split)
                                {
                                    return Err(format!(
                                        "block {b}: lane {l} has triangle number {prim}, out of range or repeated"
                                    ));
                                }
                                let bounded = match split {
                                    true => Some(self.pieces[b * LANES + l]),
                                    false => tri,
                                };
                                for v in bounded.into_iter().flatten() {
                                    if let Some((bn, bl)) = holds(&sub, v) {
                                        return Err(format!(
                                            "wide node {bn}: child {bl}'s box does not hold vertex {v} of triangle {prim}"
                                        ));
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        if let Some(i) = seen_node.iter().position(|s| !s) {
            return Err(format!("wide node {i} is not reachable from the root"));
        }
        if let Some(b) = seen_block.iter().position(|s| !s) {
            return Err(format!("block {b} is in no leaf"));
        }
        if let Some(p) = seen_prim.iter().position(|s| !s) {
            return Err(format!("triangle {p} is in no leaf"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::{build, BuildOptions};
    use crate::mesh::{corrugated_roof, RoofParams};

    /// The link check the unchecked traversal relies on refuses each broken link, as a
    /// hierarchy made by the collapse (`WideBvh::checked`) or handed in whole
    /// (`WideBvh::from_parts`): a child node or a leaf's blocks out of range, a lane
    /// beyond a node's children holding a box, triangle numbers missing.
    #[test]
    fn link_check_refuses_broken_links() {
        let roof = corrugated_roof(RoofParams::default());
        let bvh = build(&roof, &BuildOptions::default()).unwrap();
        let w = WideBvh::from_bvh(&bvh).unwrap();
        let parts = w.into_parts();
        let (i, lane_node, lane_leaf) = parts
            .nodes
            .iter()
            .enumerate()
            .find_map(|(i, n)| {
                let lanes = 0..n.len as usize;
                let node = lanes.clone().find(|&l| n.child(l).is_ok())?;
                let leaf = lanes.clone().find(|&l| n.child(l).is_err())?;
                Some((i, node, leaf))
            })
            .expect("some node has both a node and a leaf child");
        let broken = |change: &dyn Fn(&mut WideParts)| {
            let mut p = parts.clone();
            change(&mut p);
            let made = WideBvh::checked(p.clone()).unwrap_err();
            let handed = WideBvh::from_parts(p).unwrap_err().to_string();
            (made, handed)
        };
        let nn = parts.nodes.len() as u32;
        let (made, handed) = broken(&|p| p.nodes[i].child[lane_node] = nn);
        assert!(
            made.contains("out of range") && handed.contains("out of range"),
            "{made} / {handed}"
        );
        let nb = parts.blocks.len() as u32;
        let (made, _) = broken(&|p| p.nodes[i].child[lane_leaf] = leaf_ref(nb - 1, 5));
        assert!(made.contains("blocks from"), "{made}");
        let (made, _) = broken(&|p| {
            let n = &mut p.nodes[i];
            n.len = lane_node.max(lane_leaf) as u32;
        });
        assert!(made.contains("unused lane"), "{made}");
        let (made, _) = broken(&|p| {
            p.prim_ids.pop();
        });
        assert!(made.contains("triangle numbers for"), "{made}");
        assert!(WideBvh::from_parts(parts).is_ok());
    }
}
