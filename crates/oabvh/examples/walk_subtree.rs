//! Pick one subtree of a hierarchy by its path from the root, list its triangles, and
//! trace rays through that subtree alone, counting the tests they make.
//!
//! `cargo run --release -p oabvh --example walk_subtree` (on the embedded Utah teapot;
//! add `-- MESH` for an `.obj` or `.ply` file, and `-- MESH PATH` for another subtree).
//!
//! A path is a string of child choices, `0` the first child and `1` the second: the
//! default, `01`, is the root's first child's second child.

use oabvh::brute::brute_force_intersect;
use oabvh::rays::Camera;
use oabvh::{BuildOptions, Counters, Mesh, TraceOptions};

fn main() -> Result<(), oabvh::Error> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mesh = match args.first() {
        Some(path) => Mesh::load(path)?,
        None => Mesh::embedded(),
    };
    let path = args.get(1).map_or("01", String::as_str);
    let bvh = oabvh::build(&mesh, &BuildOptions::balanced())?;

    let root = bvh.node_at_path(path)?;
    let mut prims = bvh.subtree_prims(root);
    prims.sort_unstable();
    println!(
        "{}: path '{path}' is node {root}, {} of {} triangles: {:?}…",
        mesh.name,
        prims.len(),
        mesh.len(),
        &prims[..prims.len().min(8)],
    );

    // The standard camera's rays, through the whole hierarchy and the subtree alone.
    let rays = Camera::primary(&mesh.bounds()).rays(128, 128);
    let (mut whole, mut sub) = (Counters::default(), Counters::default());
    let subtree = TraceOptions {
        root,
        ..TraceOptions::default()
    };
    let all = mesh.prepared_triangles();
    let own: Vec<_> = prims.iter().map(|&p| all[p as usize]).collect();
    let (mut mesh_hits, mut sub_hits) = (0, 0);
    for ray in &rays {
        let whole_hit = bvh.intersect_with(ray, TraceOptions::default(), &mut whole);
        let hit = bvh.intersect_with(ray, subtree, &mut sub);
        // Brute force over the subtree's triangles, in triangle order (ties alike).
        let brute = brute_force_intersect(&own, ray, &mut Counters::default());
        assert_eq!(
            hit.map(|h| (h.prim, h.t)),
            brute.map(|h| (prims[h.prim as usize], h.t))
        );
        mesh_hits += usize::from(whole_hit.is_some());
        sub_hits += usize::from(hit.is_some());
    }
    for (what, c) in [("whole hierarchy", whole), ("subtree only", sub)] {
        println!(
            "{what:>15}: {:5.2} node and {:4.2} triangle tests per ray, {:.1} % after the closest hit",
            c.node_tests_per_ray(),
            c.tri_tests_per_ray(),
            100.0 * (c.node_tests_after_hit + c.tri_tests_after_hit) as f64
                / (c.node_tests + c.tri_tests).max(1) as f64
        );
    }
    println!(
        "of {} rays, {mesh_hits} hit the mesh and {sub_hits} the subtree, as brute force over its triangles does",
        rays.len()
    );
    Ok(())
}
