//! Build a hierarchy with a preset, collapse it into the 8-wide form the CPU traces
//! fastest, and trace a few rays through it.
//!
//! `cargo run --release -p oabvh --example build_and_trace` (on the embedded Utah
//! teapot; add `-- MESH` for an `.obj` or `.ply` file).
//!
//! Every answer is exact, so the wide form, the binary hierarchy and brute force over
//! all triangles agree on every ray; the example checks that.

use oabvh::brute::brute_force_intersect;
use oabvh::rays::Camera;
use oabvh::{BuildOptions, Counters, Mesh, WideBvh};

fn main() -> Result<(), oabvh::Error> {
    let mesh = match std::env::args().nth(1) {
        Some(path) => Mesh::load(path)?,
        None => Mesh::embedded(),
    };
    let bvh = oabvh::build(&mesh, &BuildOptions::balanced())?;
    let wide = WideBvh::from_bvh(&bvh)?;

    let s = bvh.stats();
    println!(
        "{}: {} triangles; binary hierarchy: {} nodes, depth {}, SAH cost {:.1}, {} KiB",
        mesh.name,
        s.triangles,
        s.nodes,
        s.depth,
        s.sah_cost,
        s.bytes / 1024
    );
    let ws = wide.stats();
    println!(
        "wide form: {} nodes, {} leaves of {:.1} triangles on average, {} KiB",
        ws.nodes,
        ws.leaves,
        ws.mean_leaf,
        ws.bytes / 1024
    );

    // Rays through a few pixels of a 64×64 image from the standard `primary` camera:
    // the centre, points around it and a corner that looks past the mesh.
    let camera = Camera::primary(&mesh.bounds());
    let triangles = mesh.prepared_triangles();
    for (x, y) in [(32, 32), (20, 32), (44, 32), (32, 20), (32, 44), (0, 0)] {
        let ray = camera.ray(x, y, 64, 64);
        let hit = wide.intersect(&ray);
        assert_eq!(hit, bvh.intersect(&ray), "wide and binary disagree");
        let brute = brute_force_intersect(&triangles, &ray, &mut Counters::default());
        assert_eq!(hit, brute, "the hierarchy and brute force disagree");
        match hit {
            Some(h) => {
                let p = ray.at(h.t);
                println!(
                    "pixel ({x:2}, {y:2}): triangle {:4} at t = {:.4}, point ({:.3}, {:.3}, {:.3})",
                    h.prim, h.t, p.x, p.y, p.z
                );
            }
            None => println!("pixel ({x:2}, {y:2}): miss"),
        }
    }
    Ok(())
}
