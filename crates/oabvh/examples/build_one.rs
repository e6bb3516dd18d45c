//! Builds a mesh with one builder and hull, for profiling:
//! `cargo run --release --example build_one -- MESH BUILDER HULL [RUNS [BLOCK_SPLIT]]`
//! (prints the fastest of RUNS builds, default 1, and of the collapses into the wide
//! tracing form; BLOCK_SPLIT sets `BuildOptions::block_split`, else the default).
use oabvh::{build, BuildOptions, Mesh};
use std::time::Instant;

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let mesh = Mesh::load(&a[0]).unwrap_or_else(|e| panic!("{e}"));
    let mut opts = BuildOptions::new(a[1].parse().unwrap(), a[2].parse().unwrap());
    if let Some(b) = a.get(4) {
        opts.block_split = b.parse().unwrap();
    }
    let runs: usize = a.get(3).map_or(1, |r| r.parse().unwrap());
    let mut best = f64::INFINITY;
    let mut sah = 0.0;
    let mut collapse = f64::INFINITY;
    for _ in 0..runs {
        let t = Instant::now();
        let bvh = build(&mesh, &opts).unwrap();
        best = best.min(t.elapsed().as_secs_f64() * 1e3);
        sah = bvh.sah_cost();
        let t = Instant::now();
        let wide = oabvh::WideBvh::new(&bvh, &Default::default()).unwrap();
        collapse = collapse.min(t.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(wide);
    }
    println!(
        "{} {}+{}: fastest of {runs}: {best:.1} ms, sah {sah:.2}, collapse {collapse:.1} ms",
        a[0], a[1], a[2]
    );
}
