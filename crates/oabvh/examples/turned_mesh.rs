//! Tests per ray of a hierarchy of a mesh turned by a rotation (away from the axes, where
//! architecture's walls and floors are no longer axis aligned):
//! `cargo run --release -p oabvh --example turned_mesh -- MESH AX AY AZ [BUILDER HULL]`
//! (Euler angles in radians, XYZ; the default build unless BUILDER and HULL are given).
//! Prints the SAH cost, the build time, the rotated nodes of the 8-wide form and its node
//! and triangle tests per ray of the SPEC.md `primary` and `diffuse` sets at 64×64.
use oabvh::glam::{EulerRot, Quat};
use oabvh::rays::standard_rays;
use oabvh::{build, BuildOptions, Counters, Mesh, WideBvh};

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    assert!(a.len() >= 4, "usage: turned_mesh MESH AX AY AZ [BUILDER HULL]");
    let mut mesh = Mesh::load(&a[0]).unwrap_or_else(|e| panic!("{e}"));
    let angle = |i: usize| -> f32 { a[i].parse().expect("angles are numbers") };
    let q = Quat::from_euler(EulerRot::XYZ, angle(1), angle(2), angle(3));
    for p in &mut mesh.positions {
        *p = q * *p;
    }
    let opts = match (a.get(4), a.get(5)) {
        (Some(b), Some(h)) => BuildOptions::new(b.parse().unwrap(), h.parse().unwrap()),
        _ => BuildOptions::default(),
    };
    let t = std::time::Instant::now();
    let bvh = build(&mesh, &opts).unwrap();
    let ms = t.elapsed().as_secs_f64() * 1e3;
    let wide = WideBvh::new(&bvh, &Default::default()).unwrap();
    print!(
        "sah {:.2}, build {ms:.0} ms, {} rotated nodes",
        bvh.sah_cost(),
        wide.stats().rotated_nodes
    );
    for set in ["primary", "diffuse"] {
        let rays = standard_rays(set, &mesh, &bvh, 64).unwrap();
        let mut c = Counters::default();
        for r in &rays {
            wide.intersect_with(r, &mut c);
        }
        print!(
            "; {set}: {:.2} node + {:.2} triangle tests",
            c.node_tests_per_ray(),
            c.tri_tests_per_ray()
        );
    }
    println!();
}
