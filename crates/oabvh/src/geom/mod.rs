//! Geometry: rays, hulls (axis aligned and oriented boxes), the watertight triangle test,
//! the fixed set of rotations that oriented boxes are fitted in and a mesh's own frame.

mod aabb;
pub(crate) mod mesh_frame;
mod obb;
mod ray;
pub mod rotations;
mod triangle;

pub use aabb::Aabb;
pub use obb::Obb;
pub(crate) use ray::slab_pad;
pub use ray::{Hit, PreparedRay, Ray};
pub use triangle::{intersect_triangle, is_degenerate};

/// Unit roundoff of f32 arithmetic.
pub(crate) const EPS: f32 = f32::EPSILON * 0.5;

/// γ(n) = nε/(1−nε): the bound on relative error of n chained f32 operations.
pub(crate) const fn gamma(n: i32) -> f32 {
    (n as f32 * EPS) / (1.0 - n as f32 * EPS)
}

/// Per axis, the nearer and farther of two slab distances. Where one is NaN (a ray
/// parallel to a slab with its origin exactly on the slab's plane: 0·∞), it stays in place
/// and the other is kept too; the NaN then drops out of [`fmax`]/[`fmin`] accumulation
/// (candidate first, accumulator second), so that slab constrains nothing: touching counts
/// as inside, which keeps the test conservative.
#[inline(always)]
pub(crate) fn slab_order(t0: glam::Vec3, t1: glam::Vec3) -> (glam::Vec3, glam::Vec3) {
    let pick = |a: f32, b: f32| if b < a { (b, a) } else { (a, b) };
    let (x0, x1) = pick(t0.x, t1.x);
    let (y0, y1) = pick(t0.y, t1.y);
    let (z0, z1) = pick(t0.z, t1.z);
    (glam::Vec3::new(x0, y0, z0), glam::Vec3::new(x1, y1, z1))
}

/// Max that compiles to one instruction (NaN handling of `f32::max` is not needed here,
/// and the plain compare lets the compiler vectorise the hot loops).
#[inline(always)]
pub(crate) fn fmax(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// Min counterpart of [`fmax`].
#[inline(always)]
pub(crate) fn fmin(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// What a hierarchy needs of a hull type: a conservative ray test and containment.
pub trait Hull: Copy + Default + Send + Sync + std::fmt::Debug + 'static {
    /// Entry distance (≥ `tmin`) if the ray meets the hull at or before `tmax`; never
    /// misses a point of the hull (conservative under rounding).
    fn intersect(&self, ray: &PreparedRay, tmax: f32) -> Option<f32>;
    /// Exact containment of a point (used by validation).
    fn contains_point(&self, p: glam::Vec3) -> bool;
    /// Fast containment, allowed to round either way (used by heuristics only).
    fn contains_point_approx(&self, p: glam::Vec3) -> bool;
}

impl Hull for Aabb {
    #[inline]
    fn intersect(&self, ray: &PreparedRay, tmax: f32) -> Option<f32> {
        Aabb::intersect(self, ray, tmax)
    }
    fn contains_point(&self, p: glam::Vec3) -> bool {
        Aabb::contains_point(self, p)
    }
    #[inline]
    fn contains_point_approx(&self, p: glam::Vec3) -> bool {
        Aabb::contains_point(self, p)
    }
}

impl Hull for Obb {
    #[inline]
    fn intersect(&self, ray: &PreparedRay, tmax: f32) -> Option<f32> {
        Obb::intersect(self, ray, tmax)
    }
    fn contains_point(&self, p: glam::Vec3) -> bool {
        Obb::contains_point(self, p)
    }
    #[inline]
    fn contains_point_approx(&self, p: glam::Vec3) -> bool {
        Obb::contains_point_approx(self, p)
    }
}
