//! The default OBB build (clustering by merged oriented boxes) against clustering by
//! axis aligned boxes with the oriented hulls fitted afterwards
//! ([`ClusterBy::Aabb`](oabvh::ClusterBy::Aabb)), alternated in one process:
//! `cargo run --release -p oabvh --example cluster_ab -- MESH|roof [ROUNDS]` prints both
//! SAH costs, the median ratio of build times over ROUNDS (default 7) alternated builds,
//! and for the `primary` and `diffuse` sets at 256×256 the median ratio (and quartiles)
//! of tracing speeds of the two wide forms, each pass timed between two of the other.
//! `roof` is the library's corrugated roof.
mod common;
use oabvh::{BuildOptions, ClusterBy};

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let path = a.first().expect("usage: cluster_ab MESH|roof [ROUNDS]");
    let rounds: usize = a
        .get(1)
        .map_or(7, |r| r.parse().expect("ROUNDS is a number"));
    let mesh = common::mesh_or_roof(path);
    let by_hull = BuildOptions::default();
    let by_aabb = BuildOptions {
        ploc_cluster: ClusterBy::Aabb,
        ..by_hull.clone()
    };
    let ((m, q1, q3), b0, b1) = common::build_ratio(&mesh, &by_hull, &by_aabb, rounds);
    let (w0, w1) = common::wide_forms(&b0, &b1);
    println!(
        "{path}: SAH cost {:.2} by hull, {:.2} by aabb; build time aabb / hull {m:.3} (quartiles {q1:.3}–{q3:.3}); wide forms rotated: {} / {}",
        b0.sah_cost(),
        b1.sah_cost(),
        w0.rotated(),
        w1.rotated()
    );
    common::print_speeds(&mesh, &b0, (&w0, &w1), rounds, "aabb / hull");
}
