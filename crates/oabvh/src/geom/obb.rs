use super::{fmax, fmin, slab_order, Aabb, PreparedRay, EPS};
use glam::{DVec3, Vec3};

/// An oriented box: the points `p` with `|axes[i]·(p − center)| ≤ half[i]` for i = 0, 1, 2.
///
/// `axes` are unit and orthogonal up to rounding; the definition above is what containment,
/// validation and the ray test use, so the box is exactly what is stored.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obb {
    /// Centre in world space.
    pub center: Vec3,
    /// The box's axes in world space (rows of the world→box rotation).
    pub axes: [Vec3; 3],
    /// Half extents along the axes.
    pub half: Vec3,
}

/// Relative padding added to fitted half extents. Projecting a point into the frame
/// rounds by at most 3ε|p|₁, converting the frame's centre back to world space and the
/// axes' deviation from orthonormality by about 6ε|mid|₁; 16ε of the magnitudes covers
/// both twice over, so the stored box holds every point it was fitted to.
const FIT_PAD: f32 = 16.0 * EPS;

impl Default for Obb {
    fn default() -> Self {
        Self {
            center: Vec3::ZERO,
            axes: [Vec3::X, Vec3::Y, Vec3::Z],
            half: Vec3::ZERO,
        }
    }
}

impl Obb {
    /// An axis aligned box as an oriented one.
    pub fn from_aabb(b: &Aabb) -> Self {
        Self::from_frame_bounds([Vec3::X, Vec3::Y, Vec3::Z], b.min, b.max)
    }

    /// The box in frame `axes` whose local coordinates span `[lo, hi]`, padded for rounding.
    pub fn from_frame_bounds(axes: [Vec3; 3], lo: Vec3, hi: Vec3) -> Self {
        let mid = (lo + hi) * 0.5;
        let half = (hi - lo) * 0.5;
        let center = axes[0] * mid.x + axes[1] * mid.y + axes[2] * mid.z;
        let pad = FIT_PAD
            * (center.abs().element_sum() + half.element_sum() + mid.abs().element_sum())
            + f32::MIN_POSITIVE;
        Self {
            center,
            axes,
            half: half + Vec3::splat(pad),
        }
    }

    /// The tightest box in frame `axes` holding `points`.
    pub fn fit<'a>(axes: [Vec3; 3], points: impl IntoIterator<Item = &'a Vec3>) -> Self {
        let mut lo = Vec3::INFINITY;
        let mut hi = Vec3::NEG_INFINITY;
        for p in points {
            let l = Vec3::new(axes[0].dot(*p), axes[1].dot(*p), axes[2].dot(*p));
            lo = lo.min(l);
            hi = hi.max(l);
        }
        Self::from_frame_bounds(axes, lo, hi)
    }

    /// Surface area 2(xy + yz + zx) of the full extents.
    #[inline]
    pub fn surface_area(&self) -> f32 {
        let h = self.half;
        8.0 * (h.x * h.y + h.y * h.z + h.z * h.x)
    }

    /// The interval of `dir·p` over the box's points.
    #[inline]
    pub fn interval(&self, dir: Vec3) -> (f32, f32) {
        let mid = dir.dot(self.center);
        let r = self.half.x * dir.dot(self.axes[0]).abs()
            + self.half.y * dir.dot(self.axes[1]).abs()
            + self.half.z * dir.dot(self.axes[2]).abs();
        (mid - r, mid + r)
    }

    /// Support of the box along `dir`: the largest `dir·p` over its points.
    #[inline]
    pub fn support(&self, dir: Vec3) -> f32 {
        self.interval(dir).1
    }

    /// The smallest box in frame `axes` that holds all of `boxes` (a union of oriented
    /// boxes needs a frame: theirs, a fixed one, or any other).
    pub fn union_in(axes: [Vec3; 3], boxes: &[Obb]) -> Self {
        let mut lo = Vec3::INFINITY;
        let mut hi = Vec3::NEG_INFINITY;
        for b in boxes {
            for i in 0..3 {
                let (l, h) = b.interval(axes[i]);
                lo[i] = lo[i].min(l);
                hi[i] = hi[i].max(h);
            }
        }
        Self::from_frame_bounds(axes, lo, hi)
    }

    /// The eight corners.
    pub fn corners(&self) -> [Vec3; 8] {
        let mut out = [Vec3::ZERO; 8];
        for (i, c) in out.iter_mut().enumerate() {
            let s = |b: usize| if i >> b & 1 == 1 { 1.0 } else { -1.0 };
            *c = self.center
                + self.axes[0] * (s(0) * self.half.x)
                + self.axes[1] * (s(1) * self.half.y)
                + self.axes[2] * (s(2) * self.half.z);
        }
        out
    }

    /// The axis aligned box around this one.
    pub fn aabb(&self) -> Aabb {
        let e = Vec3::new(
            self.support(Vec3::X) - self.center.x,
            self.support(Vec3::Y) - self.center.y,
            self.support(Vec3::Z) - self.center.z,
        );
        Aabb {
            min: self.center - e,
            max: self.center + e,
        }
    }

    /// Exact containment by the definition above, evaluated in f64.
    pub fn contains_point(&self, p: Vec3) -> bool {
        let d = p.as_dvec3() - self.center.as_dvec3();
        (0..3).all(|i| {
            let a: DVec3 = self.axes[i].as_dvec3();
            a.dot(d).abs() <= self.half[i] as f64
        })
    }

    /// Fast f32 containment, for heuristics only (the push-to-origin phase).
    #[inline]
    pub fn contains_point_approx(&self, p: Vec3) -> bool {
        let d = p - self.center;
        self.axes[0].dot(d).abs() <= self.half.x
            && self.axes[1].dot(d).abs() <= self.half.y
            && self.axes[2].dot(d).abs() <= self.half.z
    }

    /// The slab test in the box's frame: the entry distance (at least `tmin`) if the ray
    /// meets the box before `tmax`.
    ///
    /// Conservative: transforming the ray into the frame rounds by a few ε of the distance
    /// between the origin and the box; the slabs are widened by the ray's padding
    /// (`PreparedRay::padded_for`), which bounds that error inside the scene.
    #[inline]
    pub fn intersect(&self, r: &PreparedRay, tmax: f32) -> Option<f32> {
        let u = r.ray.origin - self.center;
        let d = r.ray.dir;
        let [a0, a1, a2] = self.axes;
        let o = Vec3::new(a0.dot(u), a1.dot(u), a2.dot(u));
        let dl = Vec3::new(a0.dot(d), a1.dot(d), a2.dot(d));
        let h = self.half + Vec3::splat(r.pad);
        let inv = Vec3::ONE / dl;
        let t0 = (-h - o) * inv;
        let t1 = (h - o) * inv;
        let (tn, tf) = slab_order(t0, t1);
        let near = fmax(tn.x, fmax(tn.y, fmax(tn.z, r.ray.tmin)));
        let far = fmin(tf.x, fmin(tf.y, fmin(tf.z, tmax)));
        if near <= far {
            Some(near)
        } else {
            None
        }
    }
}
