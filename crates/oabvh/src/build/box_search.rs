//! The PLOC neighbour search for axis aligned boxes, eight neighbours at a time (AVX2).
//!
//! The generic search ([`super::cluster`]) scores each pair once and offers its cost to
//! both clusters, one pair at a time. For boxes the pair cost is a dozen instructions, so
//! the loop's bookkeeping dominates; here a cluster's merged boxes with its next eight
//! neighbours are computed in one register per coordinate, from the clusters' boxes laid
//! out as six coordinate columns, and the eight running bests of those neighbours stay in
//! a register that moves on by one lane per cluster (no store is reloaded). The answers
//! are the generic search's, bit for bit: the same cost expression in the same order, the
//! same tie hash, the same (cost, position) order.

use std::ops::Range;

/// The lanes of one register, and the padding the columns carry so that a full register
/// can be loaded from the last cluster's neighbours on.
pub(crate) const LANES: usize = 8;

/// The clusters' boxes in position order as six columns (min x, y, z, max x, y, z), each
/// padded by [`LANES`].
pub(crate) struct BoxColumns {
    pub(crate) c: [Vec<f32>; 6],
}

impl BoxColumns {
    /// Room for `len` boxes (zeros).
    pub(crate) fn new(len: usize) -> Self {
        Self {
            c: std::array::from_fn(|_| crate::memory::huge_vec_of(len + LANES, 0.0)),
        }
    }

    /// How many boxes there is room for.
    pub(crate) fn len(&self) -> usize {
        self.c[0].len() - LANES
    }

    /// The corners of box `k`.
    #[inline(always)]
    pub(crate) fn get(&self, k: usize) -> ([f32; 3], [f32; 3]) {
        let c = &self.c;
        ([c[0][k], c[1][k], c[2][k]], [c[3][k], c[4][k], c[5][k]])
    }
}

/// Whether this CPU runs [`nearest_in_window`].
pub(crate) fn available() -> bool {
    crate::cpu::avx2_fma()
}

/// For every cluster i in `rows` with i ≥ `out_from`, writes to `out[i − out_from]` the
/// position of its nearest neighbour within ± `r` (1 ≤ r ≤ 8) of the `m` clusters whose
/// boxes `cols` holds, by (tie-hashed cost, position). `rows` must start at most r
/// before `out_from` (or at 0), so that every output cluster meets all its neighbours on
/// the left.
///
/// # Panics
/// If [`available`] is false, `r` is outside 1–8, the columns hold fewer than `m` boxes,
/// or `out` is too short.
pub(crate) fn nearest_in_window(
    cols: &BoxColumns,
    rows: Range<usize>,
    out_from: usize,
    m: usize,
    r: usize,
    out: &mut [u32],
) {
    assert!((1..=LANES).contains(&r), "the box search takes radii 1–8");
    assert!(available(), "the box search needs AVX2");
    assert!(rows.start <= out_from && rows.end <= m && m <= i32::MAX as usize);
    assert!(m <= cols.len() && out.len() >= rows.end.saturating_sub(out_from));
    #[cfg(target_arch = "x86_64")]
    // SAFETY: AVX2 was just checked; row i loads positions i + 1 … i + 8 < m + LANES,
    // inside the padded columns, and writes out[i − out_from] for out_from ≤ i <
    // rows.end, inside `out`.
    unsafe {
        window_avx2(cols, rows, out_from, m, r, out)
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn window_avx2(
    cols: &BoxColumns,
    rows: Range<usize>,
    out_from: usize,
    m: usize,
    r: usize,
    out: &mut [u32],
) {
    use super::cluster::{TIE_HI, TIE_LO};
    use std::arch::x86_64::*;
    let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let shift = _mm256_setr_epi32(1, 2, 3, 4, 5, 6, 7, 7);
    let none = _mm256_set1_epi32(-1);
    let tie_hi = _mm256_set1_epi32(TIE_HI as i32);
    let low_bits = _mm256_set1_epi32(0xFF);
    let col = |c: usize, k: usize| cols.c[c].as_ptr().add(k);
    // The running bests (cost bits, position) of clusters i + 1 … i + 8, and of i itself.
    let (mut w_cost, mut w_pos) = (none, _mm256_setzero_si256());
    let (mut own_cost, mut own_pos) = (u32::MAX, 0u32);
    for i in rows {
        let axis = |a: usize| {
            let lo_j = _mm256_loadu_ps(col(a, i + 1));
            let hi_j = _mm256_loadu_ps(col(3 + a, i + 1));
            let lo_i = _mm256_set1_ps(*col(a, i));
            let hi_i = _mm256_set1_ps(*col(3 + a, i));
            _mm256_sub_ps(_mm256_max_ps(hi_i, hi_j), _mm256_min_ps(lo_i, lo_j))
        };
        let (ex, ey, ez) = (axis(0), axis(1), axis(2));
        // (xy + yz) + zx, doubled: the generic cost's expression, in its order.
        let area = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(ex, ey), _mm256_mul_ps(ey, ez)),
            _mm256_mul_ps(ez, ex),
        );
        let cost = _mm256_castps_si256(_mm256_add_ps(area, area));
        let j = _mm256_add_epi32(_mm256_set1_epi32((i + 1) as i32), lanes);
        let hash = _mm256_srli_epi32::<24>(_mm256_xor_si256(
            _mm256_set1_epi32((i as u32).wrapping_mul(TIE_LO) as i32),
            _mm256_mullo_epi32(j, tie_hi),
        ));
        let bits = _mm256_or_si256(_mm256_andnot_si256(low_bits, cost), hash);
        // Lanes past the radius or the last cluster never win.
        let top = (i + r).min(m - 1) as i32;
        let bits = _mm256_or_si256(bits, _mm256_cmpgt_epi32(j, _mm256_set1_epi32(top)));
        // i's own nearest: its offers from the left (lower positions) first, then these
        // (chosen without a branch, which would mispredict half the time).
        let least = horizontal_min(bits);
        let at = _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(
            bits,
            _mm256_set1_epi32(least as i32),
        )));
        let right = (i + 1) as u32 + at.trailing_zeros();
        let take = ((least < own_cost) as u32).wrapping_neg();
        own_pos = (right & take) | (own_pos & !take);
        if i >= out_from {
            *out.get_unchecked_mut(i - out_from) = own_pos;
        }
        // Offer i to its eight: a strictly lower cost wins, so ties keep the earlier,
        // lower position.
        let best = _mm256_min_epu32(w_cost, bits);
        let kept = _mm256_cmpeq_epi32(best, w_cost);
        let pos = _mm256_blendv_epi8(_mm256_set1_epi32(i as i32), w_pos, kept);
        // Cluster i + 1 is next: its best so far leaves the register, i + 9 (offered
        // nothing yet) enters.
        own_cost = _mm256_cvtsi256_si32(best) as u32;
        own_pos = _mm256_cvtsi256_si32(pos) as u32;
        w_cost = _mm256_blend_epi32::<0x80>(_mm256_permutevar8x32_epi32(best, shift), none);
        w_pos = _mm256_permutevar8x32_epi32(pos, shift);
    }
}

/// The least of eight unsigned lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn horizontal_min(v: std::arch::x86_64::__m256i) -> u32 {
    use std::arch::x86_64::*;
    let a = _mm256_min_epu32(v, _mm256_permute2x128_si256::<1>(v, v));
    let b = _mm256_min_epu32(a, _mm256_shuffle_epi32::<0b01_00_11_10>(a));
    let c = _mm256_min_epu32(b, _mm256_shuffle_epi32::<0b10_11_00_01>(b));
    _mm256_cvtsi256_si32(c) as u32
}
