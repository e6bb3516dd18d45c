//! Micro-benchmarks of the hot kernels: the AABB and OBB slab tests, the watertight
//! triangle test, and whole traversals (closest hit, wide and binary) on the bunny and the
//! roof.
//!
//! `cargo bench -p oabvh --bench kernels` (the shared meshes from `$OABVH_MESHES`, default
//! `../shared/meshes`; the teapot and the generated roof always).

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use oabvh::layout::Hulls;
use oabvh::mesh::{corrugated_roof, RoofParams};
use oabvh::rays::{random_rays, standard_rays};
use oabvh::testing::{intersect_triangle, PreparedRay};
use oabvh::{build, BuildOptions, Builder, HullKind, Mesh, WideBvh};
use std::hint::black_box;

/// A few thousand rays and hulls or triangles of a real hierarchy, paired up.
fn sample(mesh: &Mesh, hull: HullKind) -> (oabvh::Bvh, Vec<PreparedRay>) {
    let bvh = build(mesh, &BuildOptions::new(Builder::Sah, hull)).unwrap();
    let rays = random_rays(mesh, 4096, 3)
        .iter()
        .map(|r| PreparedRay::new(r).padded_for(&bvh.bounds))
        .collect();
    (bvh, rays)
}

fn hull_tests(c: &mut Criterion) {
    let mesh = Mesh::embedded();
    let mut g = c.benchmark_group("hull test");
    g.throughput(Throughput::Elements(4096));
    for hull in [HullKind::Aabb, HullKind::Obb] {
        let (bvh, rays) = sample(&mesh, hull);
        // Ray i meets a scattered hull; the pairs are fixed up front so that only the
        // tests are timed.
        let n = bvh.nodes.len();
        let pairs: Vec<(usize, usize)> = (0..rays.len()).map(|i| (i, (i * 7919) % n)).collect();
        match &bvh.hulls {
            Hulls::Aabb(h) => g.bench_function(hull.name(), |b| {
                b.iter(|| {
                    let mut hits = 0u32;
                    for &(i, k) in &pairs {
                        hits += h[k].intersect(&rays[i], f32::INFINITY).is_some() as u32;
                    }
                    black_box(hits)
                })
            }),
            Hulls::Obb(h) => g.bench_function(hull.name(), |b| {
                b.iter(|| {
                    let mut hits = 0u32;
                    for &(i, k) in &pairs {
                        hits += h[k].intersect(&rays[i], f32::INFINITY).is_some() as u32;
                    }
                    black_box(hits)
                })
            }),
        };
    }
    g.finish();
}

fn triangle_test(c: &mut Criterion) {
    let mesh = Mesh::embedded();
    let (bvh, rays) = sample(&mesh, HullKind::Aabb);
    let tris = &bvh.triangles;
    let mut g = c.benchmark_group("triangle test");
    g.throughput(Throughput::Elements(rays.len() as u64));
    let pairs: Vec<(usize, usize)> = (0..rays.len())
        .map(|i| (i, (i * 7919) % tris.len()))
        .collect();
    g.bench_function("watertight", |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for &(i, k) in &pairs {
                hits += intersect_triangle(&rays[i], &tris[k], f32::INFINITY).is_some() as u32;
            }
            black_box(hits)
        })
    });
    // The same pairs, four triangles per SIMD test (the wide form's leaves).
    let blocks: Vec<(usize, oabvh::layout::TriBlock)> = pairs
        .chunks(4)
        .map(|c| {
            let mut b = oabvh::layout::TriBlock::EMPTY;
            for (lane, &(_, k)) in c.iter().enumerate() {
                b.set(lane, &tris[k]);
            }
            (c[0].0, b)
        })
        .collect();
    g.bench_function("watertight, four per SIMD test", |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for (i, blk) in &blocks {
                hits += blk.intersect(&rays[*i], f32::INFINITY).0.count_ones();
            }
            black_box(hits)
        })
    });
    g.finish();
}

fn traversal(c: &mut Criterion) {
    let dir = std::env::var("OABVH_MESHES").unwrap_or_else(|_| "../../../shared/meshes".into());
    let mut meshes = vec![("roof", corrugated_roof(RoofParams::default()))];
    match Mesh::load(format!("{dir}/bunny.obj")) {
        Ok(m) => meshes.push(("bunny", m)),
        Err(e) => eprintln!("skipped the bunny: {e}"),
    }
    let mut g = c.benchmark_group("closest hit, 64x64 primary + diffuse rays");
    g.sample_size(20);
    for (name, mesh) in &meshes {
        for (builder, hull) in [
            (Builder::Ploc, HullKind::Obb),
            (Builder::Sah, HullKind::Aabb),
            (Builder::Sah, HullKind::Obb),
        ] {
            let bvh = build(mesh, &BuildOptions::new(builder, hull)).unwrap();
            let mut rays = standard_rays("primary", mesh, &bvh, 64).unwrap();
            rays.extend(standard_rays("diffuse", mesh, &bvh, 64).unwrap());
            g.throughput(Throughput::Elements(rays.len() as u64));
            let wide = WideBvh::from_bvh(&bvh).unwrap();
            g.bench_function(format!("{name} {builder}+{hull} wide"), |b| {
                b.iter(|| {
                    let mut hits = 0u32;
                    for r in &rays {
                        hits += wide.intersect(r).is_some() as u32;
                    }
                    black_box(hits)
                })
            });
            g.bench_function(format!("{name} {builder}+{hull} binary"), |b| {
                b.iter_batched(
                    || (),
                    |_| {
                        let mut hits = 0u32;
                        for r in &rays {
                            hits += bvh.intersect(r).is_some() as u32;
                        }
                        black_box(hits)
                    },
                    BatchSize::SmallInput,
                )
            });
        }
    }
    g.finish();
}

criterion_group!(benches, hull_tests, triangle_test, traversal);
criterion_main!(benches);
