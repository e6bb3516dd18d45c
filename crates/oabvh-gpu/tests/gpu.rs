//! The GPU renderer against the CPU renderer, on lavapipe in CI. Without an adapter (or,
//! for those that read them, the shared meshes) the tests are reported as ignored, unless
//! `OABVH_REQUIRE_GPU=1` (`OABVH_REQUIRE_MESHES=1`), when they run and fail.

#[path = "../../oabvh/tests/common/mod.rs"]
mod common;
mod harness;

use common::{repo_mesh, shared_mesh};
use harness::{trial, Need, GPU};
use oabvh::glam::Vec3;
use oabvh::layout::{Hulls, Node};
use oabvh::mesh::{corrugated_roof, RoofParams};
use oabvh::rays::Camera;
use oabvh::{build, Aabb, BuildOptions, Builder, Bvh, HullKind, Mesh};
use oabvh_gpu::{render_gpu, shade_gpu, Gpu, GpuError, GpuScene};
use oabvh_render::{render_cpu, shade_with, Frame, Mode, RenderOptions, Scene, ShadeParams};
use std::process::ExitCode;

/// The shared meshes' folder.
static MESHES: Need = Need::new(
    "../shared/meshes (set OABVH_MESHES)",
    "OABVH_REQUIRE_MESHES",
    || {
        let dir = common::meshes_dir();
        if dir.is_dir() {
            Ok(())
        } else {
            Err(format!("{} is not a folder", dir.display()))
        }
    },
);

fn main() -> ExitCode {
    harness::run(vec![
        trial!(gpu_agrees_with_cpu_on_bunny, GPU, MESHES),
        trial!(gpu_agrees_with_cpu_on_sponza, GPU, MESHES),
        trial!(gpu_agrees_with_cpu_on_the_roof, GPU),
        trial!(every_mode_agrees_and_shades_alike, GPU),
        trial!(too_deep_for_the_gpu_stack_is_an_error, GPU),
        trial!(a_scene_beyond_the_buffer_limit_is_a_clear_error, GPU),
        trial!(gpu_totals_match_the_records, GPU),
    ])
}

fn gpu() -> Gpu {
    Gpu::new().unwrap_or_else(|e| panic!("{e}"))
}

fn scene(mesh: &Mesh, builder: Builder, hull: HullKind) -> Scene {
    Scene::new(
        mesh,
        build(mesh, &BuildOptions::new(builder, hull)).unwrap(),
    )
}

/// Fraction of pixels whose records agree by `same`.
fn agreement(a: &Frame, b: &Frame, same: impl Fn(usize) -> bool) -> f64 {
    assert_eq!(a.records.len(), b.records.len());
    let n = a.records.len();
    (0..n).filter(|&i| same(i)).count() as f64 / n as f64
}

fn both(g: &Gpu, s: &Scene, opts: &RenderOptions) -> (Frame, Frame) {
    let gs = GpuScene::upload(g, s, &s.bvh.hull_kind().to_string()).unwrap();
    let gpu = render_gpu(g, &gs, s, opts).unwrap();
    let cpu = render_cpu(s, opts, None).unwrap();
    (cpu, gpu)
}

fn check_normals(g: &Gpu, mesh: &Mesh, what: &str) {
    for hull in [HullKind::Obb, HullKind::Aabb] {
        let s = scene(mesh, Builder::Ploc, hull);
        let b = s.bvh.bounds;
        for cam in [Camera::primary(&b), Camera::inside(&b)] {
            let mut opts = RenderOptions::new(&s, 256, 256, Mode::Normals);
            opts.camera = cam;
            let (cpu, gpu) = both(g, &s, &opts);
            let hits = cpu.records.iter().filter(|r| r.prim != u32::MAX).count();
            assert!(
                hits > 256 * 256 / 20,
                "{what} {hull}: only {hits} pixels hit"
            );
            let same = agreement(&cpu, &gpu, |i| cpu.records[i].prim == gpu.records[i].prim);
            eprintln!(
                "{what} {hull} {:?}: {:.4} % of pixels agree",
                cam.eye,
                same * 100.0
            );
            assert!(
                same >= 0.999,
                "{what} {hull}: only {:.4} % agree",
                same * 100.0
            );
            // Where they agree, distances agree to rounding and the work exactly or nearly.
            for (c, q) in cpu.records.iter().zip(&gpu.records) {
                if c.prim == q.prim && c.prim != u32::MAX {
                    assert!(
                        (c.t - q.t).abs() <= 1e-4 * c.t.abs().max(1.0),
                        "{} vs {}",
                        c.t,
                        q.t
                    );
                }
            }
        }
    }
}

fn gpu_agrees_with_cpu_on_bunny() {
    let (g, m) = (gpu(), shared_mesh("bunny.obj"));
    check_normals(&g, &m, "bunny");
}

fn gpu_agrees_with_cpu_on_sponza() {
    let (g, m) = (gpu(), shared_mesh("sponza.obj"));
    check_normals(&g, &m, "sponza");
}

fn gpu_agrees_with_cpu_on_the_roof() {
    let g = gpu();
    check_normals(&g, &corrugated_roof(RoofParams::default()), "roof");
}

/// Every mode and option gives the CPU's records on the GPU, and the GPU's shade pass
/// gives the CPU's colours for the same records.
fn every_mode_agrees_and_shades_alike() {
    let g = gpu();
    let m = repo_mesh("bunny-small.obj");
    for hull in [HullKind::Obb, HullKind::Aabb] {
        let s = scene(&m, Builder::Sah, hull);
        let base = RenderOptions::new(&s, 160, 120, Mode::Normals);
        let mut cases = Vec::new();
        for mode in Mode::ALL {
            let mut o = base;
            o.mode = mode;
            cases.push(o);
        }
        let mut o = base;
        o.mode = Mode::Cost;
        o.climb_out = true;
        o.trace.push_to_origin = true;
        o.camera = Camera::inside(&s.bvh.bounds);
        cases.push(o);
        let mut o = base;
        o.mode = Mode::Boxes;
        o.depth = Some(4);
        cases.push(o);
        let mut o = base;
        o.mode = Mode::Brute;
        o.brute_triangles = 300;
        cases.push(o);
        let mut o = base;
        o.trace.root = s.bvh.node_at_path("10").unwrap();
        cases.push(o);
        for opts in cases {
            let gs = GpuScene::upload(&g, &s, "bunny-small").unwrap();
            let (gimg, gframe) = shade_gpu(&g, &gs, &s, &opts).unwrap();
            let cframe = render_cpu(&s, &opts, None).unwrap();
            let label = format!("{hull} {:?}", opts.mode);
            let same = agreement(&cframe, &gframe, |i| {
                let (c, q) = (&cframe.records[i], &gframe.records[i]);
                c.prim == q.prim
                    && c.node_tests == q.node_tests
                    && c.tri_tests == q.tri_tests
                    && c.node_after == q.node_after
                    && c.hulls == q.hulls
                    && (opts.mode != Mode::Boxes || c.face == q.face)
            });
            assert!(
                same >= 0.995,
                "{label} {opts:?}: {:.3} % agree",
                same * 100.0
            );
            let params = ShadeParams::for_frame(&opts, &gframe);
            let cimg = shade_with(&s, &opts, &gframe, &params);
            let close = cimg
                .pixels()
                .zip(gimg.pixels())
                .filter(|(a, b)| (0..4).all(|k| a.0[k].abs_diff(b.0[k]) <= 1))
                .count();
            let frac = close as f64 / (opts.width * opts.height) as f64;
            assert!(
                frac >= 0.999,
                "{label}: shading agrees on {:.3} %",
                frac * 100.0
            );
        }
    }
}

/// A chain 300 deep, traced from its far end so that every level pushes: deeper than
/// the GPU stack, so the GPU must say so rather than return a wrong image.
fn too_deep_for_the_gpu_stack_is_an_error() {
    let g = gpu();
    let n = 300u32;
    let tris: Vec<[Vec3; 3]> = (0..n)
        .map(|i| {
            let x = i as f32;
            [
                Vec3::new(x, -1.0, -1.0),
                Vec3::new(x, 1.0, -1.0),
                Vec3::new(x, 0.0, 1.0),
            ]
        })
        .collect();
    let boxed = |k: u32, last: u32| Aabb {
        min: Vec3::new(k as f32, -1.0, -1.0),
        max: Vec3::new(last as f32, 1.0, 1.0),
    };
    // Inner node k (number 2k) holds leaf k (2k + 1) and the rest of the chain (2k + 2).
    let mut nodes = vec![Node::default(); (2 * n - 1) as usize];
    let mut hulls = vec![Aabb::EMPTY; nodes.len()];
    for k in 0..n - 1 {
        nodes[(2 * k) as usize] = Node {
            first: 2 * k + 1,
            count: 0,
        };
        hulls[(2 * k) as usize] = boxed(k, n - 1);
        nodes[(2 * k + 1) as usize] = Node { first: k, count: 1 };
        hulls[(2 * k + 1) as usize] = boxed(k, k);
    }
    nodes[(2 * n - 2) as usize] = Node {
        first: n - 1,
        count: 1,
    };
    hulls[(2 * n - 2) as usize] = boxed(n - 1, n - 1);
    let bvh = Bvh {
        nodes,
        hulls: Hulls::Aabb(hulls),
        prim_ids: (0..n).collect(),
        triangles: tris.clone(),
        bounds: boxed(0, n - 1),
        pieces: Vec::new(),
    };
    bvh.validate_self().unwrap();
    let s = Scene::from_bvh(bvh);
    let mut opts = RenderOptions::new(&s, 8, 8, Mode::Normals);
    opts.camera = Camera::look_at(Vec3::new(n as f32 + 5.0, 0.0, 0.0), Vec3::ZERO);
    opts.camera.vfov_degrees = 1.0;
    let cpu = render_cpu(&s, &opts, None).unwrap();
    assert!(cpu.records.iter().all(|r| r.prim == n - 1));
    let gs = GpuScene::upload(&g, &s, "chain").unwrap();
    match render_gpu(&g, &gs, &s, &opts) {
        Err(GpuError::TooLarge(m)) => assert!(m.contains("stack"), "{m}"),
        other => panic!(
            "expected a stack error, got {:?}",
            other.map(|f| f.records[0])
        ),
    }
}

fn a_scene_beyond_the_buffer_limit_is_a_clear_error() {
    let g = Gpu::with_storage_limit(64 << 10).unwrap();
    let m = repo_mesh("bunny-small.obj");
    let s = scene(&m, Builder::Ploc, HullKind::Obb);
    match GpuScene::upload(&g, &s, "bunny-small.obj") {
        Err(e @ GpuError::TooLarge(_)) => {
            let msg = e.to_string();
            assert!(
                msg.contains("bunny-small.obj") && msg.contains("bytes"),
                "{msg}"
            );
        }
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("{} nodes fit in 64 KiB?", s.bvh.nodes.len()),
    }
}

/// The totals the trace pass sums on the GPU equal the sums and maxima of its records.
fn gpu_totals_match_the_records() {
    let g = gpu();
    let m = repo_mesh("teapot.obj");
    let s = scene(&m, Builder::Ploc, HullKind::Obb);
    for mode in [Mode::Cost, Mode::Boxes, Mode::Brute] {
        let opts = RenderOptions::new(&s, 100, 70, mode);
        let gs = GpuScene::upload(&g, &s, "teapot").unwrap();
        let mut t = oabvh_gpu::Tracer::new(&g, &gs).unwrap();
        let f = t.render(&g, &gs, &s, &opts).unwrap();
        let tot = t.read_totals(&g).unwrap();
        let r = &f.records;
        assert_eq!(tot.node_tests, f.stats.node_tests, "{mode}");
        assert_eq!(tot.tri_tests, f.stats.tri_tests, "{mode}");
        assert_eq!(
            tot.max_all,
            r.iter().map(|x| x.node_tests + x.tri_tests).max().unwrap()
        );
        assert_eq!(tot.max_hulls, r.iter().map(|x| x.hulls).max().unwrap());
        assert_eq!(
            tot.hits as usize,
            r.iter().filter(|x| x.prim != u32::MAX).count()
        );
        assert_eq!(tot.overflowed, 0);
        let p = ShadeParams::for_frame(&opts, &f);
        assert_eq!(tot.heat_max(mode, opts.metric), p.scale_max.max(1));
    }
}
