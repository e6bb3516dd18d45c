//! Builds a mesh once with one builder and hull, for profiling:
//! `cargo run --release --example build_one -- MESH BUILDER HULL`.
use oabvh::{build, BuildOptions, Mesh};
use std::time::Instant;

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let mesh = Mesh::load(&a[0]).unwrap_or_else(|e| panic!("{e}"));
    let opts = BuildOptions::new(a[1].parse().unwrap(), a[2].parse().unwrap());
    let t = Instant::now();
    let bvh = build(&mesh, &opts).unwrap();
    println!(
        "{:.1} ms, sah {:.2}",
        t.elapsed().as_secs_f64() * 1e3,
        bvh.sah_cost()
    );
}
