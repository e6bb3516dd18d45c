//! Morton codes: 21 bits per axis of each centroid on a cube grid over the centroids'
//! bounding box.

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

/// The 63-bit Morton code of `p` on a cube grid over `bounds`: every axis is scaled by the
/// box's largest extent, so that a cell is a cube and neighbours in code order are near in
/// space whatever the box's shape. Scaling each axis by its own extent would give a flat
/// scene's height (a city's few metres) as many bits as its length (kilometres of
/// streets): the top bits would sort by height, and PLOC's search window along the order
/// would hold far-apart triangles of equal height (on a generated city, 1.16× the tests
/// per ray). This is the uniform grid of Vinkler, Bittner and Havran, "Extended Morton
/// Codes for High Performance Bounding Volume Hierarchy Construction", HPG 2017.
pub(crate) fn code(p: Vec3, bounds: &Aabb) -> u64 {
    let side = bounds.extent().max_element();
    let scale = |v: f32, lo: f32| -> u64 {
        if side > 0.0 {
            (((v - lo) / side) * 2_097_151.0).clamp(0.0, 2_097_151.0) as u64
        } else {
            0
        }
    };
    let x = scale(p.x, bounds.min.x);
    let y = scale(p.y, bounds.min.y);
    let z = scale(p.z, bounds.min.z);
    spread21(x) | spread21(y) << 1 | spread21(z) << 2
}

/// Indices of `points` sorted by Morton code, ties by index: deterministic.
///
/// Up to 2²² points the code is cut to its top 42 bits (14 per axis, a 16384³ grid) and
/// packed with the index into one u64, which sorts about twice as fast as pairs.
pub(crate) fn sorted_order(points: &[Vec3]) -> Vec<u32> {
    sorted::<false>(points).0
}

/// [`sorted_order`] and each sorted point's code cut to its top 42 bits (which the order
/// sorts, whichever precision it used).
pub(crate) fn sorted_with_codes(points: &[Vec3]) -> (Vec<u32>, Vec<u64>) {
    sorted::<true>(points)
}

/// The sorted order, and with `CODES` the codes of [`sorted_with_codes`].
fn sorted<const CODES: bool>(points: &[Vec3]) -> (Vec<u32>, Vec<u64>) {
    let bounds = Aabb::from_points(points);
    if points.len() <= 1 << 22 {
        let mut keys: Vec<u64> = crate::memory::huge_vec(points.len());
        points
            .par_iter()
            .enumerate()
            .map(|(i, &p)| (code(p, &bounds) >> 21) << 22 | i as u64)
            .collect_into_vec(&mut keys);
        bucket_sort_keys(&mut keys);
        let mut order = crate::memory::huge_vec(keys.len());
        keys.par_iter()
            .map(|&k| (k & ((1 << 22) - 1)) as u32)
            .collect_into_vec(&mut order);
        let codes = if CODES {
            keys.par_iter().map(|&k| k >> 22).collect()
        } else {
            Vec::new()
        };
        return (order, codes);
    }
    let mut keyed: Vec<(u64, u32)> = points
        .par_iter()
        .enumerate()
        .map(|(i, &p)| (code(p, &bounds), i as u32))
        .collect();
    keyed.par_sort_unstable();
    let codes = if CODES {
        keyed.par_iter().map(|&(c, _)| c >> 21).collect()
    } else {
        Vec::new()
    };
    (keyed.into_iter().map(|(_, i)| i).collect(), codes)
}

/// Bits of the first (most significant) digit: 2,048 buckets, whose counters stay in the
/// L1 cache.
const TOP_BITS: u32 = 11;

/// Keys per parallel task of the bucketing pass.
const SORT_CHUNK: usize = 1 << 16;

/// Sorts keys `code << 22 | index` (42 code bits, distinct indices): a parallel
/// bucketing by the code's top 11 bits, then each bucket (a few hundred keys, in cache)
/// sorted on its own, in parallel. The keys are distinct, so the result is the full sort,
/// whatever the thread count, and several times faster than a sequential radix sort of
/// the code bits (four 11-bit passes).
fn bucket_sort_keys(keys: &mut Vec<u64>) {
    const BUCKETS: usize = 1 << TOP_BITS;
    let digit = |k: u64| (k >> (22 + 42 - TOP_BITS)) as usize & (BUCKETS - 1);
    // Each chunk bucketed on its own (a counting sort, stable), with its bucket starts.
    let chunks: Vec<(Vec<u64>, Vec<usize>)> = keys
        .par_chunks(SORT_CHUNK)
        .map(|chunk| {
            let mut start = vec![0usize; BUCKETS + 1];
            for &k in chunk {
                start[digit(k) + 1] += 1;
            }
            for b in 0..BUCKETS {
                start[b + 1] += start[b];
            }
            let mut at = start.clone();
            let mut local = vec![0u64; chunk.len()];
            for &k in chunk {
                let d = digit(k);
                local[at[d]] = k;
                at[d] += 1;
            }
            (local, start)
        })
        .collect();
    let sizes: Vec<usize> = (0..BUCKETS)
        .map(|b| chunks.iter().map(|(_, s)| s[b + 1] - s[b]).sum())
        .collect();
    // Bucket by bucket: the chunks' shares in chunk order, then sorted in cache.
    let mut out = crate::memory::huge_vec_of(keys.len(), 0u64);
    crate::build::cluster::split_lengths(&mut out[..], &sizes)
        .into_par_iter()
        .enumerate()
        .for_each(|(b, bucket)| {
            let mut at = 0;
            for (local, start) in &chunks {
                let part = &local[start[b]..start[b + 1]];
                bucket[at..at + part.len()].copy_from_slice(part);
                at += part.len();
            }
            bucket.sort_unstable();
        });
    *keys = out;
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
        let (same, codes) = sorted_with_codes(&pts);
        assert_eq!(same, order);
        assert!(order
            .iter()
            .zip(&codes)
            .all(|(&i, &c)| c == code(pts[i as usize], &b) >> 21));
    }

    /// On a flat scene, the order follows the long axes first: a quarter of the order is
    /// one quadrant of the ground, not a band of one height across all of it (what scaling
    /// each axis by its own extent gives).
    #[test]
    fn flat_scenes_are_ordered_by_their_long_axes() {
        let pts: Vec<Vec3> = (0..64 * 64 * 2)
            .map(|i| {
                let (x, z, y) = (i % 64, i / 64 % 64, i / 4096);
                Vec3::new(x as f32 * 10.0, y as f32, z as f32 * 10.0)
            })
            .collect();
        let order = sorted_order(&pts);
        for quarter in order.chunks(order.len() / 4) {
            let b =
                Aabb::from_points(&quarter.iter().map(|&i| pts[i as usize]).collect::<Vec<_>>());
            assert!(b.extent().x <= 320.0 && b.extent().z <= 320.0, "{b:?}");
            assert_eq!(b.extent().y, 1.0, "{b:?}");
        }
    }

    /// The bucket sort equals a comparison sort of the packed keys, ties (equal codes,
    /// frequent here) included, and for codes that differ only in high or only in low
    /// digits.
    #[test]
    fn bucket_sort_equals_full_sort() {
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
            bucket_sort_keys(&mut keys);
            assert_eq!(keys, want, "{bits} code bits");
        }
    }
}
