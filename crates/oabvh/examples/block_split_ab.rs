//! The default PLOC build with and without the block split of small subtrees, alternated
//! in one process (this machine's speed drifts too much for separate runs to compare):
//! `cargo run --release -p oabvh --example block_split_ab -- MESH|roof [ROUNDS [A B]]` prints
//! the SAH costs, the median ratio of build times (and its quartiles) over ROUNDS
//! (default 7) alternated builds, and for the `primary` and `diffuse` sets at 256×256
//! the median ratio of tracing speeds of the two wide forms over ROUNDS passes, each
//! timed between two passes of the other. "Without" and "with" are the block split sizes
//! A and B where given (else 0 and 16). `roof` is the library's corrugated roof.
mod common;
use oabvh::BuildOptions;

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let path = a
        .first()
        .expect("usage: block_split_ab MESH|roof [ROUNDS [A B]]");
    let rounds: usize = a
        .get(1)
        .map_or(7, |r| r.parse().expect("ROUNDS is a number"));
    let mesh = common::mesh_or_roof(path);
    let size = |i: usize, or: usize| {
        a.get(i)
            .map_or(or, |x| x.parse().expect("A and B are triangle counts"))
    };
    let with = BuildOptions {
        block_split: size(3, 16),
        ..BuildOptions::default()
    };
    let without = BuildOptions {
        block_split: size(2, 0),
        ..with.clone()
    };
    let ((m, q1, q3), b0, b1) = common::build_ratio(&mesh, &without, &with, rounds);
    let (w0, w1) = common::wide_forms(&b0, &b1);
    println!(
        "{path}: block split {} vs {}: SAH cost {:.2} vs {:.2}; build time with / without {m:.3} (quartiles {q1:.3}–{q3:.3})",
        without.block_split,
        with.block_split,
        b0.sah_cost(),
        b1.sah_cost(),
    );
    common::print_speeds(&mesh, &b0, (&w0, &w1), rounds, "with / without");
}
