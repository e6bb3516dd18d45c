//! Times builds of a mesh: `cargo run --release --example build_time -- MESH [RUNS]`.
//! Prints the median build time of each builder × hull over RUNS runs (default 3).

use oabvh::{build, BuildOptions, Builder, HullKind, Mesh};
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args.next().expect("usage: build_time MESH [RUNS]");
    let runs: usize = args
        .next()
        .map_or(3, |r| r.parse().expect("RUNS is a number"));
    let t = Instant::now();
    let mesh = Mesh::load(&path).unwrap_or_else(|e| panic!("{e}"));
    println!(
        "{}: {} triangles, loaded in {:.0} ms, {} threads",
        path,
        mesh.len(),
        t.elapsed().as_secs_f64() * 1e3,
        rayon::current_num_threads()
    );
    for (b, h) in [
        (Builder::Ploc, HullKind::Aabb),
        (Builder::Ploc, HullKind::Obb),
        (Builder::Sah, HullKind::Aabb),
        (Builder::Sah, HullKind::Obb),
        (Builder::Sbvh, HullKind::Aabb),
        (Builder::Sbvh, HullKind::Obb),
        (Builder::Lbvh, HullKind::Aabb),
        (Builder::Lbvh, HullKind::Obb),
    ] {
        let mut times: Vec<f64> = (0..runs)
            .map(|_| {
                let t = Instant::now();
                let bvh = build(&mesh, &BuildOptions::new(b, h)).unwrap();
                let ms = t.elapsed().as_secs_f64() * 1e3;
                std::hint::black_box(bvh);
                ms
            })
            .collect();
        times.sort_by(f64::total_cmp);
        let bvh = build(&mesh, &BuildOptions::new(b, h)).unwrap();
        let s = bvh.stats();
        println!(
            "{b:>9}+{h:<4} median {:8.1} ms  sah {:8.2}  depth {}",
            times[runs / 2],
            s.sah_cost,
            s.depth
        );
    }
}
