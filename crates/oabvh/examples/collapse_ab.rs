//! Two wide collapse settings of the default hierarchy, alternated in one process (this
//! machine's speed drifts too much for separate runs to compare):
//! `cargo run --release -p oabvh --example collapse_ab -- MESH|roof [ROUNDS [A B]]`, A
//! and B each `max_leaf,tri_cost` (default: the default against `8,1.5`), prints each
//! wide form's node and triangle tests per `diffuse` ray and, for the `primary` and
//! `diffuse` sets at 256×256, the median ratio of B's tracing speed to A's (and its
//! quartiles) over ROUNDS (default 9) passes, each timed between two of the other.
// Only the speed comparison of what the A/B examples share.
#[allow(dead_code)]
mod common;
use oabvh::{build, BuildOptions, Counters, WideBvh, WideOptions};

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let path = a
        .first()
        .expect("usage: collapse_ab MESH|roof [ROUNDS [A B]]");
    let rounds: usize = a
        .get(1)
        .map_or(9, |r| r.parse().expect("ROUNDS is a number"));
    let setting = |i: usize, or: &str| {
        let s = a.get(i).map_or(or, |s| s.as_str());
        let (leaf, cost) = s.split_once(',').expect("a setting is max_leaf,tri_cost");
        WideOptions {
            max_leaf: leaf.parse().expect("max_leaf is a count"),
            tri_cost: cost.parse().expect("tri_cost is a number"),
            ..WideOptions::default()
        }
    };
    let d = WideOptions::default();
    let (oa, ob) = (
        setting(2, &format!("{},{}", d.max_leaf, d.tri_cost)),
        setting(3, "8,1.5"),
    );
    let mesh = common::mesh_or_roof(path);
    let bvh = build(&mesh, &BuildOptions::default()).unwrap();
    let wa = WideBvh::new(&bvh, &oa).unwrap();
    let wb = WideBvh::new(&bvh, &ob).unwrap();
    let rays = oabvh::rays::standard_rays("diffuse", &mesh, &bvh, 256).unwrap();
    for (w, o) in [(&wa, &oa), (&wb, &ob)] {
        let mut c = Counters::default();
        for r in &rays {
            w.intersect_with(r, &mut c);
        }
        println!(
            "{path} {},{}: diffuse nodes/ray {:.2}, triangles/ray {:.2}",
            o.max_leaf,
            o.tri_cost,
            c.node_tests_per_ray(),
            c.tri_tests_per_ray()
        );
    }
    common::print_speeds(&mesh, &bvh, (&wa, &wb), rounds, "B / A");
}
