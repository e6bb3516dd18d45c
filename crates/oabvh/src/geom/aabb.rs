use super::{fmax, fmin, gamma, slab_order, PreparedRay};
use glam::Vec3;

/// An axis aligned box. `EMPTY` (min = +∞, max = −∞) is the identity of `union`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Smallest corner.
    pub min: Vec3,
    /// Largest corner.
    pub max: Vec3,
}

impl Default for Aabb {
    fn default() -> Self {
        Self::EMPTY
    }
}

impl Aabb {
    /// The empty box.
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::INFINITY,
        max: Vec3::NEG_INFINITY,
    };

    /// The box of a set of points.
    pub fn from_points<'a>(points: impl IntoIterator<Item = &'a Vec3>) -> Self {
        let mut b = Self::EMPTY;
        for p in points {
            b.grow(*p);
        }
        b
    }

    /// Extends the box to hold `p`.
    #[inline]
    pub fn grow(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    /// The smallest box holding both.
    #[inline]
    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    /// True for the empty box.
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x || self.min.y > self.max.y || self.min.z > self.max.z
    }

    /// Edge lengths.
    #[inline]
    pub fn extent(&self) -> Vec3 {
        self.max - self.min
    }

    /// Centre point.
    #[inline]
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }

    /// Surface area, 0 for the empty box.
    #[inline]
    pub fn surface_area(&self) -> f32 {
        let e = self.extent();
        if e.x < 0.0 || e.y < 0.0 || e.z < 0.0 {
            return 0.0;
        }
        2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
    }

    /// Whether `p` lies inside or on the box.
    #[inline]
    pub fn contains_point(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// Whether `o` lies inside or on the box.
    pub fn contains_aabb(&self, o: &Aabb) -> bool {
        o.is_empty() || (self.contains_point(o.min) && self.contains_point(o.max))
    }

    /// The slab test: the entry distance (at least `tmin`) if the ray meets the box before
    /// `tmax`. Conservative: the far distance is widened by 2γ(3) (Ize 2013), and the
    /// slabs by the ray's padding (folded into two shifted origins, so it costs nothing
    /// here); a ray parallel to a slab gives ±∞, never NaN trouble.
    #[inline]
    pub fn intersect(&self, r: &PreparedRay, tmax: f32) -> Option<f32> {
        let inv = r.inv_dir;
        let t0 = (self.min - r.origin_lo) * inv;
        let t1 = (self.max - r.origin_hi) * inv;
        let (tn, tf) = slab_order(t0, t1);
        let near = fmax(tn.x, fmax(tn.y, fmax(tn.z, r.ray.tmin)));
        let k = 1.0 + 2.0 * gamma(3);
        let far = fmin(tf.x * k, fmin(tf.y * k, fmin(tf.z * k, tmax)));
        if near <= far {
            Some(near)
        } else {
            None
        }
    }
}
