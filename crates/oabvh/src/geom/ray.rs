use glam::Vec3;

/// A ray `origin + t·dir` for `tmin < t < tmax`. `dir` need not be unit length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Where the ray starts.
    pub origin: Vec3,
    /// Its direction; t is measured in units of this vector.
    pub dir: Vec3,
    /// Hits at or before this distance are ignored.
    pub tmin: f32,
    /// Hits at or beyond this distance are ignored.
    pub tmax: f32,
}

impl Ray {
    /// A ray over `0 < t < ∞`.
    pub fn new(origin: Vec3, dir: Vec3) -> Self {
        Self {
            origin,
            dir,
            tmin: 0.0,
            tmax: f32::INFINITY,
        }
    }

    /// The point at distance `t`.
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.dir * t
    }
}

/// The closest intersection found: the triangle's number in the mesh and the distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Triangle number in file order.
    pub prim: u32,
    /// Distance along the ray, in units of its direction.
    pub t: f32,
}

impl Hit {
    /// Whether `(prim, t)` is a better closest hit than `self`: nearer, or as near with a
    /// smaller triangle number, so every tracer breaks ties the same way.
    #[inline]
    pub fn is_beaten_by(&self, prim: u32, t: f32) -> bool {
        t < self.t || (t == self.t && prim < self.prim)
    }
}

/// A ray with what every hull and triangle test needs precomputed once.
#[derive(Clone, Copy, Debug)]
pub struct PreparedRay {
    /// The ray itself.
    pub ray: Ray,
    /// Componentwise 1/dir (±∞ for zero components).
    pub inv_dir: Vec3,
    /// Slab planes are moved outwards by this much (see [`PreparedRay::padded_for`]).
    pub pad: f32,
    /// Origin shifted by +pad (for the lower slab planes of AABB tests).
    pub(crate) origin_lo: Vec3,
    /// Origin shifted by −pad (for the upper slab planes).
    pub(crate) origin_hi: Vec3,
    /// Watertight test: the axes permuted so that `kz` is the direction's dominant one
    /// (`[kx, ky, kz]`, kx and ky swapped where d\[kz\] < 0 to keep the winding).
    pub(crate) k: [usize; 3],
    /// The origin's coordinates on those axes, `o[kx], o[ky], o[kz]`.
    pub(crate) ok: [f32; 3],
    /// The shear: `x' = p[kx] − s.x·p[kz]`, `y' = p[ky] − s.y·p[kz]`, `z' = s.z·p[kz]`
    /// for p relative to the origin.
    pub(crate) shear: Vec3,
}

impl PreparedRay {
    /// Precomputes the ray's constants.
    #[inline]
    pub fn new(ray: &Ray) -> Self {
        // On arrays rather than through glam's per-component index, which branches.
        let d = ray.dir.to_array();
        let o = ray.origin.to_array();
        let a = ray.dir.abs();
        let kz = if a.x > a.y {
            if a.x > a.z {
                0
            } else {
                2
            }
        } else if a.y > a.z {
            1
        } else {
            2
        };
        // The two axes after kz, cyclically.
        const NEXT: [[usize; 2]; 3] = [[1, 2], [2, 0], [0, 1]];
        let [mut kx, mut ky] = NEXT[kz];
        // Keep the triangle's winding when the dominant component is negative.
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        Self {
            ray: *ray,
            pad: 0.0,
            origin_lo: ray.origin,
            origin_hi: ray.origin,
            inv_dir: Vec3::ONE / ray.dir,
            k: [kx, ky, kz],
            ok: [o[kx], o[ky], o[kz]],
            shear: Vec3::new(d[kx] / d[kz], d[ky] / d[kz], 1.0 / d[kz]),
        }
    }

    /// Pads every hull test of this ray for a scene within `scene`, so that no hull
    /// misses a hit the triangle test reports.
    ///
    /// Both the watertight triangle test and the transform of the ray into an oriented
    /// box's frame round by a few ε of the distance between the ray origin and the
    /// geometry; the triangle test may thus accept a point that far outside its triangle.
    /// Widening every slab by 32ε·(|o − c|₁ + 3|h|₁), c and h the centre and half extent
    /// of the scene's bounding box, bounds both for every point of the scene.
    #[inline]
    pub fn padded_for(self, scene: &super::Aabb) -> Self {
        let pad = slab_pad(self.ray.origin, scene);
        self.with_pad(pad)
    }

    /// Pads every hull test by `pad` ([`PreparedRay::padded_for`]'s, computed apart).
    #[inline]
    pub(crate) fn with_pad(mut self, pad: f32) -> Self {
        self.pad = pad;
        self.origin_lo = self.ray.origin + Vec3::splat(pad);
        self.origin_hi = self.ray.origin - Vec3::splat(pad);
        self
    }
}

/// [`PreparedRay::padded_for`]'s padding of a ray from `origin`.
#[inline]
pub(crate) fn slab_pad(origin: Vec3, scene: &super::Aabb) -> f32 {
    let c = scene.center();
    let h = scene.extent() * 0.5;
    32.0 * super::EPS * ((origin - c).abs().element_sum() + 3.0 * h.abs().element_sum())
}
