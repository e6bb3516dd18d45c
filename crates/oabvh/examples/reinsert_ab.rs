//! The default PLOC build with and without reinsertion, alternated in one process (this
//! machine's speed drifts too much for separate runs to compare):
//! `cargo run --release -p oabvh --example reinsert_ab -- MESH|roof [ROUNDS [A B]]` prints the
//! SAH costs, the median ratio of build times (and its quartiles) over ROUNDS (default
//! 7) alternated builds, and for the `primary` and `diffuse` sets at 256×256 the median
//! ratio of tracing speeds of the two wide forms over ROUNDS passes, each timed between
//! two passes of the other. "Without" and "with" are the reinsertion fractions A and B
//! where given (else 0 and the default).
mod common;
use oabvh::BuildOptions;

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let path = a
        .first()
        .expect("usage: reinsert_ab MESH|roof [ROUNDS [A B]]");
    let rounds: usize = a
        .get(1)
        .map_or(7, |r| r.parse().expect("ROUNDS is a number"));
    let mesh = common::mesh_or_roof(path);
    let fraction = |i: usize, or: f32| {
        a.get(i)
            .map_or(or, |x| x.parse().expect("A and B are fractions"))
    };
    let with = BuildOptions {
        reinsert: fraction(3, BuildOptions::default().reinsert),
        ..BuildOptions::default()
    };
    let without = BuildOptions {
        reinsert: fraction(2, 0.0),
        ..with.clone()
    };
    let ((m, q1, q3), b0, b1) = common::build_ratio(&mesh, &without, &with, rounds);
    println!(
        "{path}: SAH cost {:.2} without, {:.2} with reinsertion; build time with / without {m:.3} (quartiles {q1:.3}–{q3:.3})",
        b0.sah_cost(),
        b1.sah_cost()
    );
    let (w0, w1) = common::wide_forms(&b0, &b1);
    common::print_speeds(&mesh, &b0, (&w0, &w1), rounds, "with / without");
}
