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

/// How long building `mesh` with `b` takes against `a`: over `rounds` alternated pairs
/// of builds, the median ratio and its quartiles; and the last build of each.
pub fn build_ratio(
    mesh: &oabvh::Mesh,
    a: &oabvh::BuildOptions,
    b: &oabvh::BuildOptions,
    rounds: usize,
) -> ((f64, f64, f64), oabvh::Bvh, oabvh::Bvh) {
    let timed = |o: &oabvh::BuildOptions| {
        let t = Instant::now();
        let built = oabvh::build(mesh, o).unwrap();
        (t.elapsed().as_secs_f64(), built)
    };
    let mut ratios = Vec::new();
    let mut last = None;
    for _ in 0..rounds.max(1) {
        let (t0, x0) = timed(a);
        let (t1, x1) = timed(b);
        ratios.push(t1 / t0);
        last = Some((x0, x1));
    }
    let (x0, x1) = last.expect("at least one round");
    (quartiles(ratios), x0, x1)
}

/// The mesh at `path`, or the library's corrugated roof for `roof`.
pub fn mesh_or_roof(path: &str) -> oabvh::Mesh {
    if path == "roof" {
        oabvh::mesh::corrugated_roof(Default::default())
    } else {
        oabvh::Mesh::load(path).unwrap_or_else(|e| panic!("{e}"))
    }
}

/// The default wide forms of two hierarchies.
pub fn wide_forms(a: &oabvh::Bvh, b: &oabvh::Bvh) -> (WideBvh, WideBvh) {
    (
        WideBvh::new(a, &Default::default()).unwrap(),
        WideBvh::new(b, &Default::default()).unwrap(),
    )
}

/// Prints [`speed_ratio`] of `b` against `a` for the `primary` and `diffuse` sets at
/// 256×256 (made from `bvh`), labelled `what` ("with / without").
pub fn print_speeds(
    mesh: &oabvh::Mesh,
    bvh: &oabvh::Bvh,
    (a, b): (&WideBvh, &WideBvh),
    rounds: usize,
    what: &str,
) {
    for set in ["primary", "diffuse"] {
        let rays = oabvh::rays::standard_rays(set, mesh, bvh, 256).unwrap();
        let (m, q1, q3) = speed_ratio(a, b, &rays, rounds);
        println!("  {set}: speed {what} {m:.3} (quartiles {q1:.3}–{q3:.3})");
    }
}
