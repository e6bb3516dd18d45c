//! `oabvh render`: one image of a mesh's hierarchy, on the CPU or the GPU, as PNG.

use crate::{build_with_progress, load_mesh, set_threads, Common, Tuning};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use oabvh::glam::Vec3;
use oabvh::rays::Camera;
use oabvh::Mesh;
use oabvh_render::{render_cpu, save_png, shade, CostMetric, Frame, Mode, RenderOptions, Scene};
use serde_json::json;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Arguments of `oabvh render`.
#[derive(Args)]
pub struct RenderArgs {
    /// Mesh file (.obj or .ply); the embedded teapot when omitted
    mesh: Option<PathBuf>,
    /// PNG file to write
    #[arg(short = 'o', long = "output")]
    output: PathBuf,
    /// What pixels show
    #[arg(long, default_value = "normals")]
    mode: Mode,
    /// Image width
    #[arg(long, default_value_t = 1024)]
    width: u32,
    /// Image height
    #[arg(long, default_value_t = 1024)]
    height: u32,
    /// Camera preset (docs/formats.md) for the traced subtree's bounds: primary or inside;
    /// --eye/--target override it
    #[arg(long, default_value = "primary")]
    camera: String,
    /// Eye position X,Y,Z
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    eye: Option<Vec3>,
    /// Point looked at X,Y,Z
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    target: Option<Vec3>,
    /// Up direction X,Y,Z (default +Y, or +Z looking straight up or down)
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    up: Option<Vec3>,
    /// Vertical field of view in degrees
    #[arg(long, default_value_t = 60.0)]
    fov: f32,
    /// Trace only the subtree of this node (nodes are numbered depth first, root 0)
    #[arg(long, conflicts_with = "root_path")]
    root: Option<u32>,
    /// Trace only the subtree reached by this path of child choices from the root, e.g. 0110
    #[arg(long)]
    root_path: Option<String>,
    /// Boxes mode: only hulls this many levels below the traced root
    #[arg(long)]
    depth: Option<u32>,
    /// Cost mode: count all tests, nodes or triangles
    #[arg(long, default_value = "all")]
    metric: CostMetric,
    /// Cost mode: tint tests made after the closest hit was found red
    #[arg(long)]
    climb_out: bool,
    /// Fixed top of the colour scale (default: the image's largest value)
    #[arg(long)]
    scale_max: Option<f32>,
    /// No legend in cost and boxes images
    #[arg(long)]
    no_legend: bool,
    /// Brute mode: trace the first N triangles (default all)
    #[arg(long)]
    triangles: Option<u32>,
    /// Begin each ray with the descent to the node holding its origin
    #[arg(long)]
    push_to_origin: bool,
    /// Trace on the GPU (wgpu; Vulkan, Metal or DX12)
    #[arg(long)]
    gpu: bool,
    /// Use a hierarchy saved by `oabvh build -o` instead of building one (the file says
    /// how it was built, so --preset, --builder, --hull and the stage settings are
    /// refused beside it)
    #[arg(long, conflicts_with_all = crate::BUILD_FLAGS)]
    bvh: Option<PathBuf>,
    /// Print one JSON line of figures instead of the summary
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    common: Common,
    #[command(flatten)]
    tuning: Tuning,
}

fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 3 {
        return Err(format!("'{s}' is not X,Y,Z"));
    }
    let mut v = [0f32; 3];
    for (o, p) in v.iter_mut().zip(&parts) {
        *o = p
            .trim()
            .parse::<f32>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("'{p}' in '{s}' is not a finite number"))?;
    }
    Ok(Vec3::from(v))
}

/// The camera: a preset (framing the traced subtree's triangles, so a subtree fills the view)
/// unless --eye / --target say otherwise.
fn camera(a: &RenderArgs, scene: &Scene, root: u32) -> Result<Camera, String> {
    let framed = scene.subtree_bounds(root);
    let b = &framed;
    let preset = match a.camera.as_str() {
        "primary" => Camera::primary(b),
        "inside" => Camera::inside(b),
        other => {
            return Err(format!(
                "unknown camera '{other}' (expected primary or inside)"
            ))
        }
    };
    let eye = a.eye.unwrap_or(preset.eye);
    let target = a
        .target
        .unwrap_or(if a.eye.is_some() && a.target.is_none() {
            b.center()
        } else {
            preset.target
        });
    let mut cam = Camera::look_at(eye, target);
    if let Some(up) = a.up {
        cam.up = up;
    }
    cam.vfov_degrees = a.fov;
    Ok(cam)
}

/// Renders with a progress bar on stderr once a render has run a second.
fn cpu_with_progress(scene: &Scene, opts: &RenderOptions) -> Result<Frame, String> {
    let bar = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template("rendering [{bar:40}] {percent}% {elapsed}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let start = Instant::now();
    let shown = AtomicBool::new(false);
    let progress = |f: f32| {
        if !shown.load(Ordering::Relaxed) && start.elapsed() > Duration::from_secs(1) {
            shown.store(true, Ordering::Relaxed);
            bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        bar.set_position((f * 1000.0) as u64);
    };
    let frame = render_cpu(scene, opts, Some(&progress)).map_err(|e| e.to_string())?;
    bar.finish_and_clear();
    Ok(frame)
}

/// Runs `oabvh render`.
pub fn cmd_render(a: RenderArgs) -> Result<(), String> {
    let threads = set_threads(a.common.threads)?;
    if a.output
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        != Some("png".into())
    {
        return Err(format!(
            "{}: the output must be a .png file",
            a.output.display()
        ));
    }
    let (mesh, name) = match &a.mesh {
        Some(p) => (load_mesh(p)?, p.display().to_string()),
        None => (Mesh::embedded(), "embedded teapot".to_string()),
    };
    let (bvh, build_ms) = match &a.bvh {
        Some(path) => {
            let bvh = oabvh::io::load(path).map_err(|e| e.to_string())?;
            bvh.validate(&mesh)
                .map_err(|e| format!("{}: does not belong to {name}: {e}", path.display()))?;
            (bvh, 0.0)
        }
        None => build_with_progress(&mesh, a.tuning.options(a.common.builder, a.common.hull))?,
    };
    let scene = Scene::new(&mesh, bvh);
    let mut opts = RenderOptions::new(&scene, a.width, a.height, a.mode);
    opts.metric = a.metric;
    opts.climb_out = a.climb_out;
    opts.depth = a.depth;
    opts.scale_max = a.scale_max;
    opts.legend = !a.no_legend;
    opts.trace.push_to_origin = a.push_to_origin;
    if let Some(n) = a.triangles {
        if n as usize > scene.mesh_triangles.len() {
            return Err(format!(
                "--triangles {n}: {name} has only {} triangles",
                scene.mesh_triangles.len()
            ));
        }
        opts.brute_triangles = n;
    }
    opts.trace.root = match (&a.root, &a.root_path) {
        (Some(r), _) => *r,
        (None, Some(p)) => scene.bvh.node_at_path(p).map_err(|e| e.to_string())?,
        (None, None) => 0,
    };
    if opts.trace.root as usize >= scene.bvh.nodes.len() {
        opts.check(&scene).map_err(|e| e.to_string())?;
    }
    opts.camera = camera(&a, &scene, opts.trace.root)?;
    opts.check(&scene).map_err(|e| e.to_string())?;
    let (frame, device) = if a.gpu {
        let gpu = oabvh_gpu::Gpu::new()
            .map_err(|e| format!("{e}; render without --gpu to use the CPU"))?;
        let gscene = oabvh_gpu::GpuScene::upload(&gpu, &scene, &name).map_err(|e| e.to_string())?;
        let mut tracer = oabvh_gpu::Tracer::new(&gpu, &gscene).map_err(|e| e.to_string())?;
        // Drivers may compile shaders at their first dispatch (lavapipe without its disk
        // cache takes about a second): a tiny warm-up frame keeps that out of the time.
        let mut warm = opts;
        (warm.width, warm.height) = (8, 8);
        let gpu_err = |e: oabvh_gpu::GpuError| e.to_string();
        tracer
            .render(&gpu, &gscene, &scene, &warm)
            .map_err(gpu_err)?;
        let frame = tracer
            .render(&gpu, &gscene, &scene, &opts)
            .map_err(gpu_err)?;
        (frame, format!("gpu: {}", gpu.describe()))
    } else {
        (
            cpu_with_progress(&scene, &opts)?,
            format!("cpu: {threads} threads"),
        )
    };
    let image = shade(&scene, &opts, &frame);
    save_png(&image, &a.output).map_err(|e| e.to_string())?;
    let s = frame.stats;
    let depth = scene
        .depths
        .get(opts.trace.root as usize)
        .copied()
        .unwrap_or(0);
    let builder_name = match &a.bvh {
        Some(_) => "file",
        None => a
            .tuning
            .options(a.common.builder, a.common.hull)
            .builder
            .name(),
    };
    if a.json {
        let v = json!({
            "output": a.output.display().to_string(),
            "mesh": name,
            "width": a.width,
            "height": a.height,
            "mode": a.mode.name(),
            "hull": scene.bvh.hull_kind().name(),
            "builder": builder_name,
            "root": opts.trace.root,
            "root_depth": depth,
            "device": device,
            "build_ms": build_ms,
            "render_ms": s.elapsed.as_secs_f64() * 1e3,
            "mrays_per_s": s.mrays_per_s(),
            "node_tests_per_ray": s.node_tests as f64 / s.rays.max(1) as f64,
            "tri_tests_per_ray": s.tri_tests as f64 / s.rays.max(1) as f64,
            "threads": threads,
        });
        println!("{v}");
    } else {
        println!(
            "{}: {}x{} {} of {name} ({}+{}, root {} at depth {depth}) on {device}: {:.1} ms, {:.2} Mrays/s, {:.1} tests/ray",
            a.output.display(),
            a.width,
            a.height,
            a.mode,
            builder_name,
            scene.bvh.hull_kind(),
            opts.trace.root,
            s.elapsed.as_secs_f64() * 1e3,
            s.mrays_per_s(),
            s.tests_per_ray()
        );
    }
    Ok(())
}
