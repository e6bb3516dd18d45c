//! Hierarchy quality: SAH cost and node and triangle tests per ray of each builder × hull
//! on the SPEC.md ray sets, as a Markdown table.
//!
//! `cargo run --release -p oabvh --example quality -- [RES] [MESH…]` (default 256 and
//! sponza, curtains, bunny from ../shared/meshes plus the generated corrugated roof).
//! With `OABVH_PUSH_TO_ORIGIN=1` the traversal starts with the push-to-origin phase and
//! its point-in-hull tests are added to the node tests.

use oabvh::mesh::{corrugated_roof, RoofParams};
use oabvh::rays::{standard_rays, RAY_SETS};
use oabvh::traverse::{Counters, TraceOptions};
use oabvh::{build, BuildOptions, Builder, HullKind, Mesh};
use rayon::prelude::*;
use std::time::Instant;

const CONFIGS: [(Builder, HullKind); 10] = [
    (Builder::Ploc, HullKind::Obb),
    (Builder::Ploc, HullKind::Aabb),
    (Builder::Reference, HullKind::Obb),
    (Builder::Reference, HullKind::Aabb),
    (Builder::Sah, HullKind::Aabb),
    (Builder::Sah, HullKind::Obb),
    (Builder::Sbvh, HullKind::Aabb),
    (Builder::Sbvh, HullKind::Obb),
    (Builder::Lbvh, HullKind::Aabb),
    (Builder::Lbvh, HullKind::Obb),
];

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let res: u32 = match args.first().and_then(|a| a.parse().ok()) {
        Some(r) => {
            args.remove(0);
            r
        }
        None => 256,
    };
    let meshes: Vec<Mesh> = if args.is_empty() {
        let dir = std::env::var("OABVH_MESHES").unwrap_or_else(|_| "../shared/meshes".into());
        let mut v: Vec<Mesh> = ["sponza.obj", "curtains.obj", "bunny.obj", "bunny-small.obj"]
            .iter()
            .filter_map(|m| {
                Mesh::load(format!("{dir}/{m}"))
                    .map_err(|e| eprintln!("skipped: {e}"))
                    .ok()
            })
            .collect();
        v.push(corrugated_roof(RoofParams::default()));
        v
    } else {
        args.iter()
            .map(|p| Mesh::load(p).unwrap_or_else(|e| panic!("{e}")))
            .collect()
    };
    println!("Rays: SPEC.md sets at {res}x{res}; tests per ray = node tests + triangle tests (node / triangle).\n");
    println!(
        "| mesh | triangles | builder+hull | build ms | SAH cost | primary | inside | diffuse |"
    );
    println!("|---|---:|---|---:|---:|---:|---:|---:|");
    for mesh in &meshes {
        let base = build(mesh, &BuildOptions::new(Builder::Ploc, HullKind::Obb)).unwrap();
        let sets: Vec<(&str, Vec<oabvh::Ray>)> = RAY_SETS
            .iter()
            .map(|&s| (s, standard_rays(s, mesh, &base, res).expect("known set")))
            .collect();
        let name = mesh
            .name
            .rsplit('/')
            .next()
            .unwrap_or(&mesh.name)
            .to_string();
        for (b, h) in CONFIGS {
            let opts = BuildOptions::new(b, h);
            if b == Builder::Reference && mesh.len() > opts.reference_max_triangles {
                continue;
            }
            let t = Instant::now();
            let bvh = build(mesh, &opts).unwrap();
            let ms = t.elapsed().as_secs_f64() * 1e3;
            let topts = TraceOptions {
                push_to_origin: std::env::var("OABVH_PUSH_TO_ORIGIN").as_deref() == Ok("1"),
                ..Default::default()
            };
            let mut cells = Vec::new();
            for (_, rays) in &sets {
                let c = rays
                    .par_iter()
                    .fold(Counters::default, |mut c, r| {
                        bvh.intersect_with(r, topts, &mut c);
                        c
                    })
                    .reduce(Counters::default, |mut a, b| {
                        a.add(&b);
                        a
                    });
                let node = (c.node_tests + c.origin_tests) as f64 / c.rays.max(1) as f64;
                cells.push(format!(
                    "{:.1} ({:.1} / {:.1})",
                    node + c.tri_tests_per_ray(),
                    node,
                    c.tri_tests_per_ray()
                ));
            }
            // A split hierarchy's pieces, beside the triangle count.
            let refs = bvh.stats().references;
            let count = match refs > mesh.len() {
                true => format!("{} ({refs} pieces)", mesh.len()),
                false => mesh.len().to_string(),
            };
            println!(
                "| {name} | {count} | {b}+{h} | {ms:.0} | {:.1} | {} |",
                bvh.sah_cost(),
                cells.join(" | ")
            );
        }
    }
}
