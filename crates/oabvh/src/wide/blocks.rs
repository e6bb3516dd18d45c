//! Leaf triangles in blocks of four, coordinates in lanes, so that one ray is tested
//! against four triangles with the same SIMD instructions as one.
//!
//! The block test computes, lane for lane, exactly the operations of the scalar
//! watertight test ([`intersect_triangle`]) in the same order, so it returns the same
//! distances bit for bit; a lane where an edge function is exactly zero (where the scalar
//! test redoes its edge functions in double precision) is handed to the scalar test.
//! Empty lanes and zero-area triangles hold NaN, for which every comparison is false: they
//! are never hit and never need the scalar test.

use super::lanes::F4;
use crate::geom::{intersect_triangle, is_degenerate, PreparedRay};
use glam::Vec3;

/// Triangles per block.
pub const LANES: usize = 4;

/// Up to four triangles: `v[corner][axis][lane]`. A lane of NaN holds no triangle (or one
/// of zero area, which is never hit).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
pub struct TriBlock {
    /// Corner coordinates: corner, then axis, then lane.
    pub v: [[[f32; LANES]; 3]; 3],
}

impl TriBlock {
    /// A block of empty lanes.
    pub const EMPTY: TriBlock = TriBlock {
        v: [[[f32::NAN; LANES]; 3]; 3],
    };

    /// Puts triangle `t` in `lane` (empty if it has zero area).
    pub fn set(&mut self, lane: usize, t: &[Vec3; 3]) {
        let t = if is_degenerate(t) { [Vec3::NAN; 3] } else { *t };
        for (corner, p) in t.iter().enumerate() {
            for axis in 0..3 {
                self.v[corner][axis][lane] = p[axis];
            }
        }
    }

    /// The triangle in `lane`, or `None` for an empty lane.
    pub fn get(&self, lane: usize) -> Option<[Vec3; 3]> {
        let corner =
            |c: usize| Vec3::new(self.v[c][0][lane], self.v[c][1][lane], self.v[c][2][lane]);
        let t = [corner(0), corner(1), corner(2)];
        (!t[0].x.is_nan()).then_some(t)
    }

    /// The lanes (bit i for lane i) whose triangle `ray` hits with `tmin < t < tmax`, and
    /// each lane's distance (meaningful only for those lanes): lane for lane what
    /// `intersect_triangle` returns, bit for bit.
    #[inline(always)]
    pub fn intersect(&self, r: &PreparedRay, tmax: f32) -> (u32, [f32; LANES]) {
        let b = self;
        let [kx, ky, kz] = r.k;
        let [sx, sy, sz] = r.shear.to_array().map(F4::splat);
        let [ox, oy, oz] = r.ok.map(F4::splat);
        // Corner minus origin on the permuted axes, sheared, as in the scalar test.
        let sheared = |c: usize| {
            let x = F4::load(&b.v[c][kx]).sub(ox);
            let y = F4::load(&b.v[c][ky]).sub(oy);
            let z = F4::load(&b.v[c][kz]).sub(oz);
            (x.sub(sx.mul(z)), y.sub(sy.mul(z)), sz.mul(z))
        };
        let (ax, ay, az) = sheared(0);
        let (bx, by, bz) = sheared(1);
        let (cx, cy, cz) = sheared(2);
        let u = cx.mul(by).sub(cy.mul(bx));
        let v = ax.mul(cy).sub(ay.mul(cx));
        let w = bx.mul(ay).sub(by.mul(ax));
        let zero = F4::splat(0.0);
        // The masks stay in vector registers and only the final two are moved out: NaN
        // lanes (empty) compare false everywhere, so they are never on an edge and never
        // in range. Off the edges no edge function is ±0, so its sign bit is its sign:
        // the signs are mixed — the scalar test's "some < 0 and some > 0" — where the
        // sign bits' or is set and their and is not.
        let on_edge = u.eq(zero).or(v.eq(zero)).or(w.eq(zero));
        let mixed = u.or(v).or(w).and_not(u.and(v).and(w));
        let det = u.add(v).add(w);
        let t = u.mul(az).add(v.mul(bz)).add(w.mul(cz)).div(det);
        let in_range = F4::splat(r.ray.tmin).lt(t).and(t.lt(F4::splat(tmax)));
        let mut hit = in_range
            .and_not(det.eq(zero))
            .and_not(on_edge)
            .and_not(mixed)
            .sign_bits();
        let mut ts = t.to_array();
        let mut edge = on_edge.sign_bits();
        while edge != 0 {
            let lane = edge.trailing_zeros() as usize;
            edge &= edge - 1;
            if let Some(tri) = b.get(lane) {
                if let Some(t) = on_an_edge(r.ray, &tri, tmax) {
                    hit |= 1 << lane;
                    ts[lane] = t;
                }
            }
        }
        (hit, ts)
    }
}

/// The scalar test of a lane whose edge function is exactly zero, with the ray prepared
/// anew (the same constants, computed the same way): kept out of line, so that the
/// block test's callers need not keep a whole [`PreparedRay`] in memory for it (the ray
/// is passed by value: a reference into the prepared one would pin all of it there).
#[cold]
#[inline(never)]
fn on_an_edge(ray: crate::geom::Ray, tri: &[Vec3; 3], tmax: f32) -> Option<f32> {
    intersect_triangle(&PreparedRay::new(&ray), tri, tmax)
}

/// Lanes of a leaf's block `k` (counting from 0) that hold its triangles, for a leaf of
/// `count` triangles.
#[inline(always)]
pub(crate) fn lanes_of(k: u32, count: u32) -> u32 {
    let left = count - k * LANES as u32;
    if left >= LANES as u32 {
        (1 << LANES) - 1
    } else {
        (1 << left) - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Ray;
    use crate::rng::Rng;

    /// Every lane gives the scalar test's answer bit for bit, on random triangles, on
    /// rays through shared edges and vertices, with empty and zero-area lanes (empty
    /// lanes never hit).
    #[test]
    fn block_equals_scalar_test() {
        let mut rng = Rng::new(7);
        let point = |rng: &mut Rng| {
            Vec3::new(
                rng.f32() * 2.0 - 1.0,
                rng.f32() * 2.0 - 1.0,
                rng.f32() * 2.0 - 1.0,
            )
        };
        let mut checked = 0;
        let mut hits = 0;
        for round in 0..4000 {
            let mut tris: Vec<[Vec3; 3]> = (0..4)
                .map(|_| [point(&mut rng), point(&mut rng), point(&mut rng)])
                .collect();
            // Neighbours sharing an edge, a zero-area triangle, a copy of a corner.
            tris[1] = [tris[0][1], tris[0][0], point(&mut rng)];
            if round % 3 == 0 {
                tris[2] = [tris[2][0], tris[2][0], tris[2][1]];
            }
            let valid = if round % 5 == 0 { 0b0111 } else { 0b1111 };
            let mut b = TriBlock::EMPTY;
            for (lane, t) in tris.iter().enumerate() {
                if valid & (1 << lane) != 0 {
                    b.set(lane, t);
                }
            }
            let origin = point(&mut rng) * 3.0;
            // Aim at a corner, an edge's midpoint or a random point.
            let target = match round % 4 {
                0 => tris[0][0],
                1 => (tris[0][0] + tris[0][1]) * 0.5,
                _ => point(&mut rng),
            };
            let ray = Ray::new(origin, target - origin);
            let r = PreparedRay::new(&ray);
            let tmax = if round % 7 == 0 { 1.0 } else { f32::INFINITY };
            let (mask, ts) = b.intersect(&r, tmax);
            for (lane, t) in tris.iter().enumerate() {
                let expect = if valid & (1 << lane) != 0 {
                    intersect_triangle(&r, &crate::mesh::prepared_triangle(*t), tmax)
                } else {
                    None
                };
                let got = (mask & (1 << lane) != 0).then(|| ts[lane]);
                assert_eq!(
                    got.map(f32::to_bits),
                    expect.map(f32::to_bits),
                    "round {round}, lane {lane}: {t:?}"
                );
                checked += 1;
                hits += expect.is_some() as u32;
            }
        }
        assert!(hits > 1000, "only {hits} hits among {checked} lanes");
    }

    #[test]
    fn lanes_of_leaves() {
        assert_eq!(lanes_of(0, 1), 0b1);
        assert_eq!(lanes_of(0, 4), 0b1111);
        assert_eq!(lanes_of(0, 6), 0b1111);
        assert_eq!(lanes_of(1, 6), 0b11);
        assert_eq!(lanes_of(3, 16), 0b1111);
    }
}
