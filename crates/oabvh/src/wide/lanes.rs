//! Four f32 lanes: SSE on x86_64 (part of the baseline instruction set there, so no run-time
//! dispatch is needed), plain arrays elsewhere. Only what the 4-wide slab and triangle
//! tests use.
//!
//! The slab test's answers never depend on NaN in these operations (directions are kept
//! away from zero, a used lane's bounds are finite, and the NaN lanes of unused children
//! are masked off), so the SSE min/max NaN rules never matter. The triangle test does
//! meet NaN (empty lanes hold it) and relies only on comparisons being false for NaN,
//! which both forms share.

#[cfg(target_arch = "x86_64")]
mod imp {
    use std::arch::x86_64::*;

    /// Four f32 lanes.
    #[derive(Clone, Copy)]
    pub struct F4(__m128);

    // SAFETY (all blocks below): SSE and SSE2 are part of the x86_64 baseline, and the
    // loads read exactly the 16 bytes of the array they are given.
    impl F4 {
        #[inline(always)]
        pub fn splat(v: f32) -> Self {
            unsafe { F4(_mm_set1_ps(v)) }
        }
        #[inline(always)]
        pub fn load(a: &[f32; 4]) -> Self {
            unsafe { F4(_mm_loadu_ps(a.as_ptr())) }
        }
        #[inline(always)]
        pub fn sub(self, o: Self) -> Self {
            unsafe { F4(_mm_sub_ps(self.0, o.0)) }
        }
        #[inline(always)]
        pub fn mul(self, o: Self) -> Self {
            unsafe { F4(_mm_mul_ps(self.0, o.0)) }
        }
        #[inline(always)]
        pub fn min(self, o: Self) -> Self {
            unsafe { F4(_mm_min_ps(self.0, o.0)) }
        }
        #[inline(always)]
        pub fn max(self, o: Self) -> Self {
            unsafe { F4(_mm_max_ps(self.0, o.0)) }
        }
        /// Bit i set where lane i of `self` ≤ lane i of `o`.
        #[inline(always)]
        pub fn le_mask(self, o: Self) -> u32 {
            unsafe { _mm_movemask_ps(_mm_cmple_ps(self.0, o.0)) as u32 }
        }
        #[inline(always)]
        pub fn to_array(self) -> [f32; 4] {
            let mut a = [0.0f32; 4];
            unsafe { _mm_storeu_ps(a.as_mut_ptr(), self.0) };
            a
        }
        #[inline(always)]
        pub fn add(self, o: Self) -> Self {
            unsafe { F4(_mm_add_ps(self.0, o.0)) }
        }
        #[inline(always)]
        pub fn div(self, o: Self) -> Self {
            unsafe { F4(_mm_div_ps(self.0, o.0)) }
        }
        /// All bits set in lane i where lane i of `self` < lane i of `o` (false for NaN).
        #[inline(always)]
        pub fn lt(self, o: Self) -> Self {
            unsafe { F4(_mm_cmplt_ps(self.0, o.0)) }
        }
        /// All bits set in lane i where lane i of `self` == lane i of `o` (false for NaN;
        /// 0 == −0).
        #[inline(always)]
        pub fn eq(self, o: Self) -> Self {
            unsafe { F4(_mm_cmpeq_ps(self.0, o.0)) }
        }
        /// Bitwise or.
        #[inline(always)]
        pub fn or(self, o: Self) -> Self {
            unsafe { F4(_mm_or_ps(self.0, o.0)) }
        }
        /// Bitwise and.
        #[inline(always)]
        pub fn and(self, o: Self) -> Self {
            unsafe { F4(_mm_and_ps(self.0, o.0)) }
        }
        /// Bitwise `self & !o`.
        #[inline(always)]
        pub fn and_not(self, o: Self) -> Self {
            unsafe { F4(_mm_andnot_ps(o.0, self.0)) }
        }
        /// Bit i set where lane i's sign bit is.
        #[inline(always)]
        pub fn sign_bits(self) -> u32 {
            unsafe { _mm_movemask_ps(self.0) as u32 }
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod imp {
    /// Four f32 lanes.
    #[derive(Clone, Copy)]
    pub struct F4([f32; 4]);

    impl F4 {
        #[inline(always)]
        pub fn splat(v: f32) -> Self {
            F4([v; 4])
        }
        #[inline(always)]
        pub fn load(a: &[f32; 4]) -> Self {
            F4(*a)
        }
        #[inline(always)]
        fn zip(self, o: Self, f: impl Fn(f32, f32) -> f32) -> Self {
            F4(std::array::from_fn(|i| f(self.0[i], o.0[i])))
        }
        #[inline(always)]
        pub fn sub(self, o: Self) -> Self {
            self.zip(o, |a, b| a - b)
        }
        #[inline(always)]
        pub fn mul(self, o: Self) -> Self {
            self.zip(o, |a, b| a * b)
        }
        #[inline(always)]
        pub fn min(self, o: Self) -> Self {
            self.zip(o, |a, b| if a < b { a } else { b })
        }
        #[inline(always)]
        pub fn max(self, o: Self) -> Self {
            self.zip(o, |a, b| if a > b { a } else { b })
        }
        #[inline(always)]
        pub fn le_mask(self, o: Self) -> u32 {
            (0..4).fold(0, |m, i| m | ((self.0[i] <= o.0[i]) as u32) << i)
        }
        #[inline(always)]
        pub fn to_array(self) -> [f32; 4] {
            self.0
        }
        #[inline(always)]
        pub fn add(self, o: Self) -> Self {
            self.zip(o, |a, b| a + b)
        }
        #[inline(always)]
        pub fn div(self, o: Self) -> Self {
            self.zip(o, |a, b| a / b)
        }
        #[inline(always)]
        fn mask(self, o: Self, f: impl Fn(f32, f32) -> bool) -> Self {
            self.zip(o, |a, b| f32::from_bits(if f(a, b) { u32::MAX } else { 0 }))
        }
        #[inline(always)]
        fn bits(self, o: Self, f: impl Fn(u32, u32) -> u32) -> Self {
            self.zip(o, |a, b| f32::from_bits(f(a.to_bits(), b.to_bits())))
        }
        #[inline(always)]
        pub fn lt(self, o: Self) -> Self {
            self.mask(o, |a, b| a < b)
        }
        #[inline(always)]
        pub fn eq(self, o: Self) -> Self {
            self.mask(o, |a, b| a == b)
        }
        #[inline(always)]
        pub fn or(self, o: Self) -> Self {
            self.bits(o, |a, b| a | b)
        }
        #[inline(always)]
        pub fn and(self, o: Self) -> Self {
            self.bits(o, |a, b| a & b)
        }
        #[inline(always)]
        pub fn and_not(self, o: Self) -> Self {
            self.bits(o, |a, b| a & !b)
        }
        #[inline(always)]
        pub fn sign_bits(self) -> u32 {
            (0..4).fold(0, |m, i| m | (self.0[i].to_bits() >> 31) << i)
        }
    }
}

pub(crate) use imp::F4;

#[cfg(test)]
mod tests {
    use super::F4;

    #[test]
    fn lanes_compute_lane_by_lane() {
        let a = F4::load(&[1.0, -2.0, 3.0, 0.5]);
        let b = F4::load(&[2.0, -3.0, 3.0, -1.0]);
        assert_eq!(a.sub(b).to_array(), [-1.0, 1.0, 0.0, 1.5]);
        assert_eq!(a.mul(b).to_array(), [2.0, 6.0, 9.0, -0.5]);
        assert_eq!(a.min(b).to_array(), [1.0, -3.0, 3.0, -1.0]);
        assert_eq!(a.max(b).to_array(), [2.0, -2.0, 3.0, 0.5]);
        assert_eq!(a.le_mask(b), 0b0101);
        assert_eq!(a.add(b).to_array(), [3.0, -5.0, 6.0, -0.5]);
        assert_eq!(a.div(b).to_array(), [0.5, 2.0 / 3.0, 1.0, -0.5]);
        assert_eq!(a.lt(b).sign_bits(), 0b0001);
        assert_eq!(a.eq(b).sign_bits(), 0b0100);
        let nan = F4::load(&[f32::NAN, 0.0, -0.0, 1.0]);
        assert_eq!(nan.eq(F4::splat(0.0)).sign_bits(), 0b0110);
        assert_eq!(nan.lt(F4::splat(2.0)).sign_bits(), 0b1110);
        // Comparison lanes are all ones or all zeros; the bitwise operations act on bits.
        let bits = |v: F4| v.to_array().map(f32::to_bits);
        assert_eq!(bits(a.lt(b)), [u32::MAX, 0, 0, 0]);
        assert_eq!(a.sign_bits(), 0b0010);
        let (ab, bb) = (bits(a), bits(b));
        assert_eq!(bits(a.or(b)), std::array::from_fn(|i| ab[i] | bb[i]));
        assert_eq!(bits(a.and(b)), std::array::from_fn(|i| ab[i] & bb[i]));
        assert_eq!(bits(a.and_not(b)), std::array::from_fn(|i| ab[i] & !bb[i]));
        // Signs mixed where the or of the sign bits is set and their and is not.
        let (p, q) = (
            F4::load(&[1.0, -1.0, -1.0, 2.0]),
            F4::load(&[2.0, -3.0, 4.0, -0.5]),
        );
        assert_eq!(p.or(q).and_not(p.and(q)).sign_bits(), 0b1100);
        assert_eq!(F4::splat(7.0).to_array(), [7.0; 4]);
    }
}
