//! Hull fitting: what a cluster carries while it is being merged (its *shape*), the cost
//! of merging two (the surface area of the merged hull), and the final hull of a node.
//!
//! For oriented boxes the shape is the cluster's exact extent in each of the fixed
//! rotations ([`FIXED_ROTATIONS`]; the last replaced by the mesh's own frame where it has
//! one, [`ObbFitter::for_mesh`]). Merging is a componentwise min/max, and the merge cost
//! is the smallest surface area over those rotations: the OBB surface area over the fixed
//! set, exact for the whole subtree, never inherited from a child. The final hull of a node
//! also tries its children's frames (where thin slanted geometry keeps its own orientation
//! up the tree), with the children's extents bounded by their vertices (leaves) or their
//! hulls' support functions (inner nodes), and keeps the axis aligned frame unless an
//! oriented one is clearly smaller.

use crate::geom::mesh_frame::{mesh_frame, right_triangle_frame};
use crate::geom::rotations::{fixed_frames, Frame, FIXED_ROTATIONS, IDENTITY};
use crate::geom::{fmax, fmin, Aabb, Hull, Obb};
use glam::{Vec3, Vec3A};

/// A child given to [`Fitter::parent_hull`]: its final hull and, for a leaf, its triangle.
pub(crate) struct Child<'a, H> {
    pub hull: &'a H,
    pub tri: Option<&'a [Vec3; 3]>,
}

/// Everything a builder needs to know about a hull type.
pub(crate) trait Fitter: Sync {
    /// What a cluster carries while merging.
    type Shape: Copy + Default + Send + Sync;
    /// The final hull type.
    type Hull: Hull;
    fn leaf_shape(&self, tri: &[Vec3; 3]) -> Self::Shape;
    fn leaf_hull(&self, tri: &[Vec3; 3]) -> Self::Hull;
    fn merge(&self, a: &Self::Shape, b: &Self::Shape) -> Self::Shape;
    /// Grows `shape` by a triangle: `merge(shape, leaf_shape(tri))`, in place where a
    /// shape is large enough for the copies to matter.
    #[inline]
    fn grow(&self, shape: &mut Self::Shape, tri: &[Vec3; 3]) {
        *shape = self.merge(shape, &self.leaf_shape(tri));
    }
    /// Surface area of the hull of the union of two clusters.
    fn merged_cost(&self, a: &Self::Shape, b: &Self::Shape) -> f32;
    /// The shape's (min, max) corners where shapes are axis aligned boxes, which lets the
    /// PLOC search use its vectorised box kernel (whose cost must then equal
    /// [`Fitter::merged_cost`] bit for bit); `None` for other shapes.
    fn corners(&self, _shape: &Self::Shape) -> Option<([f32; 3], [f32; 3])> {
        None
    }
    /// The box shape with these corners, where shapes are axis aligned boxes.
    fn box_with_corners(&self, _lo: [f32; 3], _hi: [f32; 3]) -> Option<Self::Shape> {
        None
    }
    /// The axis aligned box of a shape.
    fn bounds(&self, shape: &Self::Shape) -> Aabb;
    /// The frame the top split divides the clusters `shapes[slots]` in: 0, the world's,
    /// unless the fitter has the mesh's own frame and their boxes are smaller in it
    /// ([`ObbFitter::for_mesh`]).
    fn split_frame(&self, _shapes: &[Self::Shape], _slots: &[usize]) -> usize {
        0
    }
    /// The box of a shape in split frame `frame` ([`Fitter::split_frame`]), as an
    /// [`Aabb`] of that frame's coordinates.
    fn split_bounds(&self, shape: &Self::Shape, _frame: usize) -> Aabb {
        self.bounds(shape)
    }
    /// The final hull of a node whose subtree's shape is `merged`.
    fn parent_hull(
        &self,
        merged: &Self::Shape,
        a: Child<Self::Hull>,
        b: Child<Self::Hull>,
    ) -> Self::Hull;
}

/// Axis aligned boxes. While clustering, a box is kept as two aligned SIMD vectors,
/// which makes the merge cost a handful of vector instructions.
pub(crate) struct AabbFitter;

/// A box as two 16-byte aligned vectors.
#[derive(Clone, Copy, Debug)]
pub(crate) struct AabbShape {
    min: Vec3A,
    max: Vec3A,
}

impl Default for AabbShape {
    fn default() -> Self {
        Self {
            min: Vec3A::INFINITY,
            max: Vec3A::NEG_INFINITY,
        }
    }
}

impl Fitter for AabbFitter {
    type Shape = AabbShape;
    type Hull = Aabb;
    fn leaf_shape(&self, tri: &[Vec3; 3]) -> AabbShape {
        let b = Aabb::from_points(tri);
        AabbShape {
            min: b.min.into(),
            max: b.max.into(),
        }
    }
    fn leaf_hull(&self, tri: &[Vec3; 3]) -> Aabb {
        Aabb::from_points(tri)
    }
    #[inline]
    fn merge(&self, a: &AabbShape, b: &AabbShape) -> AabbShape {
        AabbShape {
            min: a.min.min(b.min),
            max: a.max.max(b.max),
        }
    }
    #[inline]
    fn merged_cost(&self, a: &AabbShape, b: &AabbShape) -> f32 {
        let e = a.max.max(b.max) - a.min.min(b.min);
        // Spelled out, in the order the vectorised box search repeats.
        let area = e.x * e.y + e.y * e.z + e.z * e.x;
        area + area
    }
    fn corners(&self, s: &AabbShape) -> Option<([f32; 3], [f32; 3])> {
        Some((s.min.into(), s.max.into()))
    }
    fn box_with_corners(&self, lo: [f32; 3], hi: [f32; 3]) -> Option<AabbShape> {
        Some(AabbShape {
            min: lo.into(),
            max: hi.into(),
        })
    }
    fn bounds(&self, s: &AabbShape) -> Aabb {
        Aabb {
            min: s.min.into(),
            max: s.max.into(),
        }
    }
    fn parent_hull(&self, merged: &AabbShape, _: Child<Aabb>, _: Child<Aabb>) -> Aabb {
        Aabb {
            min: merged.min.into(),
            max: merged.max.into(),
        }
    }
}

const K: usize = FIXED_ROTATIONS;
// The minimum over frames is taken by halving, which needs a power of two.
const _: () = assert!(K.is_power_of_two());

/// A cluster's extents in each fixed rotation: `lo[axis][k]`, `hi[axis][k]`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FrameExtents {
    lo: [[f32; K]; 3],
    hi: [[f32; K]; 3],
}

impl Default for FrameExtents {
    fn default() -> Self {
        Self {
            lo: [[f32::INFINITY; K]; 3],
            hi: [[f32::NEG_INFINITY; K]; 3],
        }
    }
}

impl FrameExtents {
    /// Surface area in fixed frame k (without the factor 2).
    #[inline(always)]
    fn half_area(&self, k: usize) -> f32 {
        let ex = self.hi[0][k] - self.lo[0][k];
        let ey = self.hi[1][k] - self.lo[1][k];
        let ez = self.hi[2][k] - self.lo[2][k];
        ex * ey + ey * ez + ez * ex
    }
}

/// Oriented boxes fitted over the fixed rotations (with the mesh's own frame) and the
/// children's frames.
pub(crate) struct ObbFitter {
    /// The fixed rotations, the last replaced by the mesh's own frame where it has one
    /// ([`ObbFitter::for_mesh`]).
    frames: [Frame; K],
    /// Whether the last frame is the mesh's own ([`ObbFitter::for_mesh`]).
    mesh_frame: bool,
    /// `soa[a][c][k]`: component c of axis a of fixed frame k, so projecting a point on
    /// axis a of all frames is one vectorisable loop over k.
    soa: [[[f32; K]; 3]; 3],
    keep_aabb_ratio: f32,
}

impl ObbFitter {
    /// The fitter over the fixed rotations alone (for tests of any hierarchy).
    #[cfg(test)]
    pub fn new(keep_aabb_ratio: f32) -> Self {
        Self::with_frames(*fixed_frames(), keep_aabb_ratio)
    }

    /// The fitter for `tris`: the fixed rotations, of which the last (the one the
    /// farthest-point choice found last, the least needed) gives way to the mesh's own
    /// frame ([`mesh_frame`]) where it has one — a building turned away from the axes —
    /// and the top split then divides clusters by their boxes in that frame. Together
    /// they let a turned building need about the tests per ray of the unturned one
    /// (docs/performance.md, "Turned architecture").
    pub fn for_mesh(tris: &[[Vec3; 3]], keep_aabb_ratio: f32) -> Self {
        let mut frames = *fixed_frames();
        let found = mesh_frame(tris);
        if let Some(f) = found {
            frames[K - 1] = f;
        }
        Self {
            mesh_frame: found.is_some(),
            ..Self::with_frames(frames, keep_aabb_ratio)
        }
    }

    fn with_frames(frames: [Frame; K], keep_aabb_ratio: f32) -> Self {
        let mut soa = [[[0f32; K]; 3]; 3];
        for (k, f) in frames.iter().enumerate() {
            for a in 0..3 {
                for c in 0..3 {
                    soa[a][c][k] = f[a][c];
                }
            }
        }
        Self {
            frames,
            mesh_frame: false,
            soa,
            keep_aabb_ratio,
        }
    }

    /// Bounds of a child in `frame`: exact from its corners for a leaf, from the support
    /// function of its hull otherwise (conservative).
    fn child_bounds(frame: &Frame, c: &Child<Obb>, lo: &mut Vec3, hi: &mut Vec3) {
        match c.tri {
            Some(t) => {
                for p in t {
                    let l = Vec3::new(frame[0].dot(*p), frame[1].dot(*p), frame[2].dot(*p));
                    *lo = lo.min(l);
                    *hi = hi.max(l);
                }
            }
            None => {
                for (i, &a) in frame.iter().enumerate() {
                    let (l, h) = c.hull.interval(a);
                    lo[i] = lo[i].min(l);
                    hi[i] = hi[i].max(h);
                }
            }
        }
    }
}

fn box_half_area(lo: Vec3, hi: Vec3) -> f32 {
    let e = hi - lo;
    e.x * e.y + e.y * e.z + e.z * e.x
}

/// The triangle's own frame: x along its longest edge, z along its normal. (A right
/// triangle's frame along its legs bounds it in a rectangle of the same least area, but
/// as leaves' frames those make hierarchies of long thin strips, such as the corrugated
/// roof's, need more tests per ray; they are offered to its parent instead, where the two
/// halves of a rectangle then get the rectangle: [`ObbFitter::parent_hull`].)
fn triangle_frame(t: &[Vec3; 3]) -> Option<Frame> {
    let e = [t[1] - t[0], t[2] - t[1], t[0] - t[2]];
    let i = (0..3)
        .max_by(|&a, &b| e[a].length_squared().total_cmp(&e[b].length_squared()))
        .unwrap_or(0);
    let x = e[i].try_normalize()?;
    let z = e[0].cross(e[1]).try_normalize()?;
    let y = z.cross(x).try_normalize()?;
    // Re-derive z so the frame is orthonormal to rounding.
    Some([x, y, x.cross(y)])
}

impl Fitter for ObbFitter {
    type Shape = FrameExtents;
    type Hull = Obb;

    #[inline(always)]
    fn leaf_shape(&self, tri: &[Vec3; 3]) -> FrameExtents {
        // The empty shape's infinities give way to the corners' extents exactly.
        let mut s = FrameExtents::default();
        self.grow(&mut s, tri);
        s
    }

    #[inline(always)]
    fn grow(&self, s: &mut FrameExtents, tri: &[Vec3; 3]) {
        for a in 0..3 {
            let [fx, fy, fz] = &self.soa[a];
            for k in 0..K {
                let d0 = fx[k] * tri[0].x + fy[k] * tri[0].y + fz[k] * tri[0].z;
                let d1 = fx[k] * tri[1].x + fy[k] * tri[1].y + fz[k] * tri[1].z;
                let d2 = fx[k] * tri[2].x + fy[k] * tri[2].y + fz[k] * tri[2].z;
                s.lo[a][k] = fmin(s.lo[a][k], fmin(fmin(d0, d1), d2));
                s.hi[a][k] = fmax(s.hi[a][k], fmax(fmax(d0, d1), d2));
            }
        }
    }

    fn leaf_hull(&self, tri: &[Vec3; 3]) -> Obb {
        match triangle_frame(tri) {
            Some(f) => Obb::fit(f, tri),
            None => Obb::fit(IDENTITY, tri),
        }
    }

    #[inline(always)]
    fn merge(&self, a: &FrameExtents, b: &FrameExtents) -> FrameExtents {
        let mut s = *a;
        for ax in 0..3 {
            for k in 0..K {
                s.lo[ax][k] = fmin(a.lo[ax][k], b.lo[ax][k]);
                s.hi[ax][k] = fmax(a.hi[ax][k], b.hi[ax][k]);
            }
        }
        s
    }

    #[inline]
    fn merged_cost(&self, a: &FrameExtents, b: &FrameExtents) -> f32 {
        // Areas of all frames first (a loop the compiler vectorises), then their minimum.
        let mut area = [0f32; K];
        for (k, out) in area.iter_mut().enumerate() {
            let ex = fmax(a.hi[0][k], b.hi[0][k]) - fmin(a.lo[0][k], b.lo[0][k]);
            let ey = fmax(a.hi[1][k], b.hi[1][k]) - fmin(a.lo[1][k], b.lo[1][k]);
            let ez = fmax(a.hi[2][k], b.hi[2][k]) - fmin(a.lo[2][k], b.lo[2][k]);
            *out = ex * ey + ey * ez + ez * ex;
        }
        let mut w = K;
        while w > 1 {
            w /= 2;
            for k in 0..w {
                area[k] = fmin(area[k], area[k + w]);
            }
        }
        2.0 * area[0]
    }

    fn bounds(&self, s: &FrameExtents) -> Aabb {
        // Fixed frame 0 is the identity.
        Aabb {
            min: Vec3::new(s.lo[0][0], s.lo[1][0], s.lo[2][0]),
            max: Vec3::new(s.hi[0][0], s.hi[1][0], s.hi[2][0]),
        }
    }

    /// The mesh's own frame where the clusters' boxes in it have a smaller total area
    /// than in the world's (a turned building's), else the world's.
    fn split_frame(&self, shapes: &[FrameExtents], slots: &[usize]) -> usize {
        if !self.mesh_frame {
            return 0;
        }
        let total =
            |k: usize| -> f64 { slots.iter().map(|&s| shapes[s].half_area(k) as f64).sum() };
        if total(K - 1) < total(0) {
            K - 1
        } else {
            0
        }
    }

    fn split_bounds(&self, s: &FrameExtents, k: usize) -> Aabb {
        Aabb {
            min: Vec3::new(s.lo[0][k], s.lo[1][k], s.lo[2][k]),
            max: Vec3::new(s.hi[0][k], s.hi[1][k], s.hi[2][k]),
        }
    }

    fn parent_hull(&self, m: &FrameExtents, a: Child<Obb>, b: Child<Obb>) -> Obb {
        let aabb_area = m.half_area(0);
        let (mut best_k, mut best_area) = (0, aabb_area);
        for k in 1..K {
            let area = m.half_area(k);
            if area < best_area {
                best_k = k;
                best_area = area;
            }
        }
        let corner = |k: usize| {
            (
                Vec3::new(m.lo[0][k], m.lo[1][k], m.lo[2][k]),
                Vec3::new(m.hi[0][k], m.hi[1][k], m.hi[2][k]),
            )
        };
        let (mut frame, (mut lo, mut hi)) = (self.frames[best_k], corner(best_k));
        // The children's frames, and a right-triangle leaf's frame along its legs.
        let legs = |c: &Child<Obb>| c.tri.and_then(right_triangle_frame);
        let candidates = [Some(a.hull.axes), Some(b.hull.axes), legs(&a), legs(&b)];
        for f in candidates.into_iter().flatten() {
            if f == IDENTITY {
                continue;
            }
            let (mut clo, mut chi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
            Self::child_bounds(&f, &a, &mut clo, &mut chi);
            Self::child_bounds(&f, &b, &mut clo, &mut chi);
            let area = box_half_area(clo, chi);
            if area < best_area {
                best_area = area;
                frame = f;
                lo = clo;
                hi = chi;
            }
        }
        if best_area > self.keep_aabb_ratio * aabb_area {
            frame = IDENTITY;
            (lo, hi) = corner(0);
        }
        Obb::from_frame_bounds(frame, lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// The oriented fitter's in-place `grow` is `merge` with the leaf shape, bit for bit.
    #[test]
    fn grow_in_place_is_merge_with_the_leaf_shape() {
        let f = ObbFitter::new(0.9);
        let mut rng = Rng::new(3);
        let (mut grown, mut merged) = (FrameExtents::default(), FrameExtents::default());
        for _ in 0..200 {
            let t = [0; 3].map(|_| rng.unit_vector() * rng.range(0.1, 10.0));
            f.grow(&mut grown, &t);
            merged = f.merge(&merged, &f.leaf_shape(&t));
            let bits = |s: &FrameExtents| {
                (
                    s.lo.map(|a| a.map(f32::to_bits)),
                    s.hi.map(|a| a.map(f32::to_bits)),
                )
            };
            assert_eq!(bits(&grown), bits(&merged));
        }
    }

    /// The two halves of a rectangle turned away from every fixed rotation take the
    /// rectangle's frame, so their parent's box is the rectangle itself (in the frame of
    /// their shared diagonal it would have twice the area), and a right triangle's own
    /// box is still the least rectangle about it.
    #[test]
    fn halves_of_a_turned_rectangle_share_its_frame() {
        let f = ObbFitter::new(0.9);
        for (k, angles) in [(0.5, 0.7, 0.3), (1.0, 0.4, 0.6), (0.2, 1.3, 2.1)]
            .into_iter()
            .enumerate()
        {
            let q = glam::Quat::from_euler(glam::EulerRot::XYZ, angles.0, angles.1, angles.2);
            let (a, b) = (3.0, 1.0 + k as f32);
            let p = [(0.0, 0.0), (a, 0.0), (a, b), (0.0, b)].map(|(x, y)| q * Vec3::new(x, y, 0.0));
            let (t1, t2) = ([p[0], p[1], p[2]], [p[0], p[2], p[3]]);
            let (h1, h2) = (f.leaf_hull(&t1), f.leaf_hull(&t2));
            // A flat box a × b has the surface area 2ab.
            for h in [&h1, &h2] {
                assert!(
                    (h.surface_area() - 2.0 * a * b).abs() < 1e-4 * a * b,
                    "{angles:?}: {h:?}"
                );
            }
            let m = f.merge(&f.leaf_shape(&t1), &f.leaf_shape(&t2));
            let child = |hull, tri| Child {
                hull,
                tri: Some(tri),
            };
            let parent = f.parent_hull(&m, child(&h1, &t1), child(&h2, &t2));
            assert!(
                (parent.surface_area() - 2.0 * a * b).abs() < 1e-4 * a * b,
                "{angles:?}: parent {} against {}",
                parent.surface_area(),
                2.0 * a * b
            );
        }
    }
}
