//! Tests per ray of a hierarchy of a mesh turned by a rotation (away from the axes, where
//! architecture's walls and floors are no longer axis aligned):
//! `cargo run --release -p oabvh --example turned_mesh -- MESH AX AY AZ [BUILDER HULL]`
//! (Euler angles in radians, XYZ; the default build unless BUILDER and HULL are given).
//! Prints the SAH cost, the build time, the rotated nodes of the 8-wide form and its node
//! and triangle tests per ray and Mrays/s (one thread, fastest of seven passes) of the
//! unturned mesh's SPEC.md `primary` and `diffuse` sets
//! at 64×64, turned with it (so an unturned hierarchy of the same quality counts the same).
use oabvh::glam::{EulerRot, Quat};
use oabvh::rays::standard_rays;
use oabvh::{build, BuildOptions, Counters, Mesh, WideBvh};

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    assert!(
        a.len() >= 4,
        "usage: turned_mesh MESH AX AY AZ [BUILDER HULL]"
    );
    let flat = Mesh::load(&a[0]).unwrap_or_else(|e| panic!("{e}"));
    let flat_bvh = build(&flat, &BuildOptions::default()).unwrap();
    let mut mesh = flat.clone();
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
        // The unturned mesh's rays, turned with it: the same rays through the same scene.
        let rays: Vec<oabvh::Ray> = standard_rays(set, &flat, &flat_bvh, 64)
            .unwrap()
            .into_iter()
            .map(|r| oabvh::Ray {
                origin: q * r.origin,
                dir: q * r.dir,
                ..r
            })
            .collect();
        let mut c = Counters::default();
        for r in &rays {
            wide.intersect_with(r, &mut c);
        }
        // One thread, the fastest of seven passes.
        let best = (0..7)
            .map(|_| {
                let t = std::time::Instant::now();
                let hits = rays.iter().filter(|r| wide.intersect(r).is_some()).count();
                std::hint::black_box(hits);
                t.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min);
        print!(
            "; {set}: {:.2} node + {:.2} triangle tests, {:.2} Mrays/s",
            c.node_tests_per_ray(),
            c.tri_tests_per_ray(),
            rays.len() as f64 / best / 1e6
        );
    }
    println!();
}
