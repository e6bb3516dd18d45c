//! Mrays/s of the CPU and GPU renderers: 1024×1024 SPEC.md `primary` rays (normals mode)
//! per mesh and hierarchy, best of three traces after a warm-up, as a Markdown table.
//!
//! `cargo run --release -p oabvh-gpu --example render_bench -- MESH…`

use oabvh::{build, BuildOptions, Builder, HullKind, Mesh};
use oabvh_gpu::{Gpu, GpuScene, Tracer};
use oabvh_render::{render_cpu, Mode, RenderOptions, Scene};
use std::time::Duration;

fn best(mut f: impl FnMut() -> Duration) -> Duration {
    f(); // warm-up: pipeline compilation, caches
    (0..3).map(|_| f()).min().unwrap()
}

fn main() {
    let paths: Vec<String> = std::env::args().skip(1).collect();
    let res: u32 = std::env::var("RES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1024);
    let gpu = Gpu::new().map_err(|e| eprintln!("GPU skipped: {e}")).ok();
    println!(
        "CPU: {} threads; GPU: {}; {res}x{res} primary rays, normals mode\n",
        rayon::current_num_threads(),
        gpu.as_ref().map_or("none".into(), |g| g.describe())
    );
    println!("| mesh | triangles | hierarchy | tests/ray | CPU Mrays/s | GPU Mrays/s |");
    println!("|---|---:|---|---:|---:|---:|");
    for path in &paths {
        let mesh = Mesh::load(path).unwrap_or_else(|e| panic!("{e}"));
        let name = std::path::Path::new(path)
            .file_name()
            .unwrap()
            .to_string_lossy();
        for (builder, hull) in [
            (Builder::Ploc, HullKind::Obb),
            (Builder::Sah, HullKind::Aabb),
            (Builder::Sah, HullKind::Obb),
        ] {
            let bvh = build(&mesh, &BuildOptions::new(builder, hull)).unwrap();
            let scene = Scene::new(&mesh, bvh);
            let opts = RenderOptions::new(&scene, res, res, Mode::Normals);
            let mut tests = 0.0;
            let cpu = best(|| {
                let f = render_cpu(&scene, &opts, None).unwrap();
                tests = f.stats.tests_per_ray();
                f.stats.elapsed
            });
            let rays = (res * res) as f64;
            let gpu_rate = gpu.as_ref().map(|g| {
                let gs = GpuScene::upload(g, &scene, path).unwrap();
                let mut t = Tracer::new(g, &gs).unwrap();
                let d = best(|| t.render(g, &gs, &scene, &opts).unwrap().stats.elapsed);
                format!("{:.2}", rays / d.as_secs_f64() / 1e6)
            });
            println!(
                "| {name} | {} | {builder}+{hull} | {tests:.1} | {:.2} | {} |",
                mesh.triangles.len(),
                rays / cpu.as_secs_f64() / 1e6,
                gpu_rate.unwrap_or_else(|| "–".into())
            );
        }
    }
}
