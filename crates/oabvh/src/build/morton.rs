//! Morton codes: 21 bits per axis of each centroid within the centroids' bounding box.

use crate::geom::Aabb;
use glam::Vec3;
use rayon::prelude::*;

fn spread21(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | x << 32) & 0x1f00000000ffff;
    x = (x | x << 16) & 0x1f0000ff0000ff;
    x = (x | x << 8) & 0x100f00f00f00f00f;
    x = (x | x << 4) & 0x10c30c30c30c30c3;
    x = (x | x << 2) & 0x1249249249249249;
    x
}

/// The 63-bit Morton code of `p` in `bounds`.
pub(crate) fn code(p: Vec3, bounds: &Aabb) -> u64 {
    let ext = bounds.extent();
    let scale = |v: f32, lo: f32, e: f32| -> u64 {
        if e > 0.0 {
            (((v - lo) / e) * 2_097_151.0).clamp(0.0, 2_097_151.0) as u64
        } else {
            0
        }
    };
    let x = scale(p.x, bounds.min.x, ext.x);
    let y = scale(p.y, bounds.min.y, ext.y);
    let z = scale(p.z, bounds.min.z, ext.z);
    spread21(x) | spread21(y) << 1 | spread21(z) << 2
}

/// Indices of `points` sorted by Morton code, ties by index: deterministic.
///
/// Up to 2²² points the code is cut to its top 42 bits (14 per axis, a 16384³ grid) and
/// packed with the index into one u64, which sorts about twice as fast as pairs.
pub(crate) fn sorted_order(points: &[Vec3]) -> Vec<u32> {
    let bounds = Aabb::from_points(points);
    if points.len() <= 1 << 22 {
        let mut keys: Vec<u64> = points
            .par_iter()
            .enumerate()
            .map(|(i, &p)| (code(p, &bounds) >> 21) << 22 | i as u64)
            .collect();
        radix_sort_codes(&mut keys);
        return keys
            .into_iter()
            .map(|k| (k & ((1 << 22) - 1)) as u32)
            .collect();
    }
    let mut keyed: Vec<(u64, u32)> = points
        .par_iter()
        .enumerate()
        .map(|(i, &p)| (code(p, &bounds), i as u32))
        .collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// Bits per radix pass: four passes cover the 42 code bits, and a pass's 2,048 counters
/// stay in the L1 cache.
const RADIX_BITS: u32 = 11;

/// Sorts keys `code << 22 | index` whose indices arrive in increasing order: a stable
/// least-significant-digit radix sort of the 42 code bits alone leaves equal codes in
/// index order, so the result equals a full sort of the keys. On dragon's 871,414 keys
/// the whole Morton step takes ~30 ms instead of ~40 with rayon's parallel sort on two
/// threads.
fn radix_sort_codes(keys: &mut Vec<u64>) {
    const PASSES: usize = 42usize.div_ceil(RADIX_BITS as usize);
    const BUCKETS: usize = 1 << RADIX_BITS;
    let digit =
        |k: u64, pass: usize| ((k >> (22 + RADIX_BITS as usize * pass)) as usize) & (BUCKETS - 1);
    // All passes' histograms in one read.
    let mut counts = vec![[0usize; BUCKETS]; PASSES];
    for &k in keys.iter() {
        for (pass, c) in counts.iter_mut().enumerate() {
            c[digit(k, pass)] += 1;
        }
    }
    let mut other = vec![0u64; keys.len()];
    for (pass, c) in counts.iter_mut().enumerate() {
        if c.contains(&keys.len()) {
            continue; // every key has the same digit: the pass would not move anything
        }
        let mut at = 0;
        for n in c.iter_mut() {
            (*n, at) = (at, at + *n);
        }
        for &k in keys.iter() {
            let d = digit(k, pass);
            other[c[d]] = k;
            c[d] += 1;
        }
        std::mem::swap(keys, &mut other);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_interleave_axes() {
        let b = Aabb {
            min: Vec3::ZERO,
            max: Vec3::ONE,
        };
        assert_eq!(code(Vec3::ZERO, &b), 0);
        assert_eq!(code(Vec3::new(1.0, 0.0, 0.0), &b), spread21(0x1f_ffff));
        assert_eq!(code(Vec3::ONE, &b), (1u64 << 63) - 1);
        assert!(code(Vec3::new(0.0, 0.0, 0.6), &b) > code(Vec3::new(0.4, 0.4, 0.4), &b));
    }

    #[test]
    fn order_is_a_permutation_sorted_by_code() {
        let mut rng = crate::rng::Rng::new(3);
        let pts: Vec<Vec3> = (0..10_000)
            .map(|_| Vec3::new(rng.f32(), rng.f32(), rng.f32()))
            .collect();
        let order = sorted_order(&pts);
        let mut seen = order.clone();
        seen.sort_unstable();
        assert!(seen.iter().enumerate().all(|(i, &v)| v as usize == i));
        let b = Aabb::from_points(&pts);
        assert!(order
            .windows(2)
            .all(|w| code(pts[w[0] as usize], &b) >> 21 <= code(pts[w[1] as usize], &b) >> 21));
    }

    /// The radix sort equals a comparison sort of the packed keys, ties (equal codes,
    /// frequent here) included, and for codes that differ only in high or only in low
    /// digits.
    #[test]
    fn radix_sort_equals_full_sort() {
        let mut rng = crate::rng::Rng::new(11);
        for bits in [3u32, 12, 30, 42] {
            let mut keys: Vec<u64> = (0..50_000u64)
                .map(|i| {
                    let c = (rng.f32() as f64 * (1u64 << bits) as f64) as u64;
                    let c = if bits == 3 { c << 39 } else { c };
                    c << 22 | i
                })
                .collect();
            let mut want = keys.clone();
            want.sort_unstable();
            radix_sort_codes(&mut keys);
            assert_eq!(keys, want, "{bits} code bits");
        }
    }
}
