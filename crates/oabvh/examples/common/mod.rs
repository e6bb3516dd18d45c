//! What the A/B examples share: quartiles and the alternated speed comparison.
use oabvh::{Ray, WideBvh};
use std::time::Instant;

/// The median and quartiles of `v`.
pub fn quartiles(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    (v[n / 2], v[n / 4], v[(3 * n) / 4])
}

/// How much faster `b` traces `rays` than `a`: over `rounds` rounds, one pass of `b`
/// timed between two of `a`; the median ratio and its quartiles.
pub fn speed_ratio(a: &WideBvh, b: &WideBvh, rays: &[Ray], rounds: usize) -> (f64, f64, f64) {
    let pass = |w: &WideBvh| {
        let t = Instant::now();
        let hits = rays.iter().filter(|r| w.intersect(r).is_some()).count();
        std::hint::black_box(hits);
        t.elapsed().as_secs_f64()
    };
    let speed: Vec<f64> = (0..rounds)
        .map(|_| {
            let before = pass(a);
            let t = pass(b);
            let after = pass(a);
            (before + after) / (2.0 * t)
        })
        .collect();
    quartiles(speed)
}
