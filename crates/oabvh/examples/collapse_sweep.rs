//! Sweeps the wide collapse settings on one mesh: for each `max_leaf,tri_cost` pair (a
//! third value sets `rotation_cost`), the collapse time, node and leaf figures, tests per
//! ray of a SPEC.md set (`diffuse` unless `SET` says otherwise, 256×256) and the rate on
//! one thread (best of ten passes).
//!
//! `cargo run --release -p oabvh --example collapse_sweep -- MESH ploc obb 1,1 4,1 8,0.5`
//! (`PLOC_RADIUS=16` to change the PLOC search radius, `PASSES=3` for fewer timed passes,
//! `BUILDS=5` to report the fastest of five builds and collapses, `SET=primary` or
//! `SET=inside` for another ray set)
use oabvh::rays::standard_rays;
use oabvh::*;
use std::time::Instant;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mesh = Mesh::load(std::path::Path::new(&args[1])).unwrap();
    let builder: Builder = args[2].parse().unwrap();
    let hull: HullKind = args[3].parse().unwrap();
    let mut bopts = BuildOptions::new(builder, hull);
    if let Ok(r) = std::env::var("PLOC_RADIUS") {
        bopts.ploc_radius = r.parse().unwrap();
    }
    // Fastest of BUILDS builds (default 1), and of as many collapses below.
    let builds: usize = std::env::var("BUILDS").map_or(1, |b| b.parse().unwrap());
    let mut fastest = f64::INFINITY;
    let mut bvh = None;
    for _ in 0..builds {
        drop(bvh.take());
        let t = Instant::now();
        bvh = Some(build(&mesh, &bopts).unwrap());
        fastest = fastest.min(t.elapsed().as_secs_f64());
    }
    let bvh = bvh.unwrap();
    println!(
        "build {:.1} ms (PLOC radius {}, fastest of {builds})",
        fastest * 1e3,
        bopts.ploc_radius
    );
    let rays = standard_rays(
        &std::env::var("SET").unwrap_or("diffuse".into()),
        &mesh,
        &bvh,
        256,
    )
    .unwrap();
    for spec in &args[4..] {
        let v: Vec<f32> = spec.split(',').map(|x| x.parse().unwrap()).collect();
        let opts = WideOptions {
            max_leaf: v[0] as u32,
            tri_cost: v[1],
            rotation_cost: v
                .get(2)
                .copied()
                .unwrap_or(WideOptions::default().rotation_cost),
        };
        let mut cms = f64::INFINITY;
        let mut w = None;
        for _ in 0..builds {
            drop(w.take());
            let t = Instant::now();
            w = Some(WideBvh::new(&bvh, &opts).unwrap());
            cms = cms.min(t.elapsed().as_secs_f64() * 1e3);
        }
        let w = w.unwrap();
        let mut c = Counters::default();
        for r in &rays {
            w.intersect_with(r, &mut c);
        }
        let mut best = f64::INFINITY;
        for _ in 0..std::env::var("PASSES")
            .map(|p| p.parse().unwrap())
            .unwrap_or(10)
        {
            let t = Instant::now();
            for r in &rays {
                std::hint::black_box(w.intersect(r));
            }
            best = best.min(t.elapsed().as_secs_f64());
        }
        let s = w.stats();
        println!("{spec}: collapse {cms:.1} ms, nodes {} leaf {:.2} rot {} | nodes/ray {:.2} tris/ray {:.2} | {:.3} Mrays/s",
            s.nodes, s.mean_leaf, s.rotated_nodes, c.node_tests_per_ray(), c.tri_tests_per_ray(), rays.len() as f64 / best / 1e6);
    }
}
