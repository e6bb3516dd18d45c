//! The `oabvh` command line: build, trace, render, view and bench hierarchies (its files
//! and JSON output: docs/formats.md).

mod bench;
mod render;

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use oabvh::build::ClusterBy;
use oabvh::{build, BuildOptions, Builder, Bvh, HullKind, Mesh, Preset};
use oabvh::{Counters, TraceOptions};
use rayon::prelude::*;
use serde_json::json;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[derive(Parser)]
#[command(
    name = "oabvh",
    version,
    about = "Agglomerative OBB/AABB bounding volume hierarchies for ray tracing triangle meshes"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Build a hierarchy and print its summary
    Build(BuildArgs),
    /// Trace rays from a file and write the closest hits
    Trace(TraceArgs),
    /// Render an image of the hierarchy (normals, cost, boxes, brute) to PNG
    Render(render::RenderArgs),
    /// Open the interactive viewer (the default with no subcommand)
    View(ViewArgs),
    /// Every builder × hull on each mesh: build time, SAH cost, tests and Mrays/s
    Bench(bench::BenchArgs),
    /// Write a generated scene (a city, a box forest, machine parts, a roof) as an .obj file
    Generate(GenerateArgs),
}

/// The generated scenes: parts standing at many angles.
#[derive(Clone, Copy, clap::ValueEnum)]
enum Scene {
    /// Buildings of 10–40 triangles in districts at their own yaw, on a huge ground
    City,
    /// Boxes at random rotations
    Forest,
    /// Plates with bosses and ribs, each part at a random rotation
    Parts,
    /// The corrugated roof of thin slanted strips (no count or seed)
    Roof,
}

#[derive(Args)]
struct GenerateArgs {
    /// Which scene
    scene: Scene,
    /// Number of buildings, boxes or parts (default: 8000, 20000, 600; at most 1,000,000,
    /// 2,000,000, 100,000, about 25 million triangles each)
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    count: Option<u32>,
    /// Seed of the random choices
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output .obj file
    #[arg(short, long)]
    out: PathBuf,
}

fn cmd_generate(a: GenerateArgs) -> Result<(), String> {
    // (default, most): the most keeps a scene to about 25 million triangles.
    let count = |(default, most): (u32, u32)| match a.count.unwrap_or(default) {
        n if n <= most => Ok(n as usize),
        n => Err(format!("--count {n}: this scene takes at most {most}")),
    };
    let mesh = match a.scene {
        Scene::City => oabvh::mesh::city(count((8000, 1_000_000))?, a.seed),
        Scene::Forest => oabvh::mesh::box_forest(count((20_000, 2_000_000))?, a.seed),
        Scene::Parts => oabvh::mesh::machine_parts(count((600, 100_000))?, a.seed),
        Scene::Roof => oabvh::mesh::corrugated_roof(oabvh::mesh::RoofParams::default()),
    };
    let fail = |e: std::io::Error| format!("{}: {e}", a.out.display());
    let file = std::fs::File::create(&a.out).map_err(fail)?;
    let mut out = std::io::BufWriter::new(file);
    mesh.write_obj(&mut out).map_err(fail)?;
    out.flush().map_err(fail)?;
    eprintln!("{}: {} triangles", a.out.display(), mesh.len());
    Ok(())
}

#[derive(Args)]
struct ViewArgs {
    /// Mesh file (.obj or .ply); the embedded teapot when omitted
    mesh: Option<PathBuf>,
    #[command(flatten)]
    common: Common,
    /// Render this many frames once the mesh is ready, write --screenshot, and exit
    #[arg(long)]
    frames: Option<u32>,
    /// Screenshot file (F12 writes it; with --frames, written at the end)
    #[arg(long)]
    screenshot: Option<PathBuf>,
    /// Scripted input, one command per line (frames, wait, key, press, drop, open, set,
    /// screenshot, quit)
    #[arg(long)]
    script: Option<PathBuf>,
    /// Window width in logical pixels
    #[arg(long, default_value_t = 1280)]
    width: u32,
    /// Window height in logical pixels
    #[arg(long, default_value_t = 720)]
    height: u32,
    /// Traced pixels per window pixel (default 1; 0.5 on a software GPU such as lavapipe)
    #[arg(long)]
    resolution: Option<f32>,
}

fn cmd_view(a: ViewArgs) -> Result<(), String> {
    set_threads(a.common.threads)?;
    if let Some(p) = &a.screenshot {
        if p.extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            != Some("png".into())
        {
            return Err(format!(
                "{}: the screenshot must be a .png file",
                p.display()
            ));
        }
    }
    oabvh_viewer::run(oabvh_viewer::ViewerOptions {
        mesh: a.mesh,
        hull: a.common.hull.unwrap_or(HullKind::Obb),
        builder: a.common.builder.unwrap_or(Builder::Ploc),
        frames: a.frames,
        screenshot: a.screenshot,
        script: a.script,
        size: (a.width.clamp(64, 16384), a.height.clamp(64, 16384)),
        resolution: a.resolution,
    })
}

#[derive(Args)]
pub(crate) struct Common {
    /// Hull type: obb or aabb (default: the preset's, obb)
    #[arg(long)]
    pub(crate) hull: Option<HullKind>,
    /// Builder: ploc, reference (exact clustering, small meshes), sah, sbvh (SAH with
    /// spatial splits) or lbvh (Morton order, fastest build) (default: the preset's)
    #[arg(long)]
    pub(crate) builder: Option<Builder>,
    /// Worker threads (default: all cores)
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub(crate) threads: Option<u32>,
}

/// The build's preset and, for experiments, its stage settings (the subcommands that
/// build, not `view`). A setting left out keeps the preset's value.
#[derive(Args, Clone, Copy)]
pub(crate) struct Tuning {
    /// Build preset: fast, balanced (ploc+obb) or high-quality (sbvh+obb)
    #[arg(long, default_value = "balanced")]
    pub(crate) preset: Preset,
    /// PLOC: how many clusters on each side, in Morton order, a cluster searches for its
    /// partner
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub(crate) ploc_radius: Option<u32>,
    /// PLOC: the fraction of the triangle count left as clusters when clustering stops
    /// and the tree above them is split top-down by binned SAH (0 to 1; 0 clusters to the
    /// root)
    #[arg(long, value_parser = parse_fraction)]
    pub(crate) ploc_top_split: Option<f32>,
    /// PLOC: at most this fraction of the top split's nodes (0 to 1) are reinserted
    /// where they add the least area (0: none)
    #[arg(long, value_parser = parse_fraction)]
    pub(crate) reinsert: Option<f32>,
    /// PLOC and reference: pair clusters by their merged hull (hull) or by merged axis
    /// aligned boxes, fitting the hulls afterwards (aabb)
    #[arg(long)]
    pub(crate) ploc_cluster: Option<ClusterBy>,
    /// SBVH: at most how many more pieces, as a fraction of the triangle count (0 to 4),
    /// spatial splits may cut triangles into
    #[arg(long, value_parser = parse_budget)]
    pub(crate) spatial_splits: Option<f32>,
}

/// The flags `--bvh` refuses: a saved hierarchy says how it was built.
pub(crate) const BUILD_FLAGS: [&str; 8] = [
    "builder",
    "hull",
    "preset",
    "ploc_radius",
    "ploc_top_split",
    "reinsert",
    "ploc_cluster",
    "spatial_splits",
];

/// `x` as the f64 its shortest decimal spells (0.3, not 0.30000001192092896), for JSON.
pub(crate) fn decimal(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(x as f64)
}

/// A number from 0 to 4.
fn parse_budget(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(f) if (0.0..=4.0).contains(&f) => Ok(f),
        _ => Err(format!("'{s}' is not a number from 0 to 4")),
    }
}

/// A number from 0 to 1.
fn parse_fraction(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(f) if (0.0..=1.0).contains(&f) => Ok(f),
        _ => Err(format!("'{s}' is not a number from 0 to 1")),
    }
}

impl Tuning {
    /// The preset's options with `builder` and `hull` where given, and these settings.
    pub(crate) fn options(&self, builder: Option<Builder>, hull: Option<HullKind>) -> BuildOptions {
        let mut o = self.preset.options();
        if let Some(b) = builder {
            o.builder = b;
        }
        if let Some(h) = hull {
            o.hull = h;
        }
        if let Some(r) = self.ploc_radius {
            o.ploc.radius = r as usize;
        }
        if let Some(c) = self.ploc_cluster {
            o.ploc.cluster_by = c;
        }
        if let Some(f) = self.ploc_top_split {
            o.top_split.fraction = f;
        }
        if let Some(f) = self.reinsert {
            o.top_split.reinsert = f;
        }
        if let Some(f) = self.spatial_splits {
            o.sbvh.split_budget = f;
        }
        o
    }
}

/// The settings of `opts` as JSON keys, beside a build's figures.
pub(crate) fn settings_json(
    preset: Preset,
    opts: &BuildOptions,
) -> serde_json::Map<String, serde_json::Value> {
    let v = json!({
        "preset": preset.name(),
        "builder": opts.builder.name(),
        "hull": opts.hull.name(),
        "ploc_radius": opts.ploc.radius,
        "ploc_top_split": decimal(opts.top_split.fraction),
        "reinsert": decimal(opts.top_split.reinsert),
        "ploc_cluster": opts.ploc.cluster_by.name(),
        "spatial_splits": decimal(opts.sbvh.split_budget),
    });
    match v {
        serde_json::Value::Object(m) => m,
        _ => unreachable!("a JSON object literal"),
    }
}

#[derive(Args)]
struct BuildArgs {
    /// Mesh file (.obj or .ply)
    mesh: PathBuf,
    #[command(flatten)]
    common: Common,
    #[command(flatten)]
    tuning: Tuning,
    /// Print one JSON object instead of the summary
    #[arg(long)]
    json: bool,
    /// Save the hierarchy to an .oabvh file
    #[arg(short = 'o', long = "output")]
    output: Option<PathBuf>,
}

#[derive(Args)]
struct TraceArgs {
    /// Mesh file (.obj or .ply)
    mesh: PathBuf,
    /// Ray file: `ox oy oz dx dy dz [tmin tmax]` per line
    #[arg(long)]
    rays: PathBuf,
    #[command(flatten)]
    common: Common,
    #[command(flatten)]
    tuning: Tuning,
    /// Use a hierarchy saved by `oabvh build -o` instead of building one (the file says
    /// how it was built, so --preset, --builder, --hull and the stage settings are
    /// refused beside it)
    #[arg(long, conflicts_with_all = BUILD_FLAGS)]
    bvh: Option<PathBuf>,
    /// Write hits here instead of stdout
    #[arg(short = 'o', long = "output")]
    output: Option<PathBuf>,
    /// Print a JSON line of statistics to stderr
    #[arg(long)]
    stats: bool,
    /// Begin each ray with the descent to the node holding its origin (a phase of the
    /// binary traversal: implies --traversal binary)
    #[arg(long)]
    push_to_origin: bool,
    /// What is traced: the 8-wide hierarchy made from the build (the fast default), or
    /// the binary hierarchy itself
    #[arg(long, default_value = "wide")]
    traversal: bench::Traversal,
}

pub(crate) fn set_threads(threads: Option<u32>) -> Result<usize, String> {
    if let Some(n) = threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n as usize)
            .build_global()
            .map_err(|e| format!("cannot start {n} threads: {e}"))?;
    }
    Ok(rayon::current_num_threads())
}

pub(crate) fn load_mesh(path: &PathBuf) -> Result<Mesh, String> {
    Mesh::load(path).map_err(|e| e.to_string())
}

/// Builds with a progress bar on stderr that appears only once a build has run a second.
pub(crate) fn build_with_progress(mesh: &Mesh, opts: BuildOptions) -> Result<(Bvh, f64), String> {
    let bar = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {percent}% {elapsed}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message(format!("building {}+{}", opts.builder, opts.hull));
    let start = Instant::now();
    let shown = Arc::new(AtomicBool::new(false));
    let progress = {
        let bar = bar.clone();
        let shown = shown.clone();
        Arc::new(move |f: f32| {
            if !shown.load(Ordering::Relaxed) && start.elapsed() > Duration::from_secs(1) {
                shown.store(true, Ordering::Relaxed);
                bar.set_draw_target(ProgressDrawTarget::stderr());
            }
            bar.set_position((f * 1000.0) as u64);
        })
    };
    let opts = opts.with_progress(progress);
    let t = Instant::now();
    let bvh = build(mesh, &opts).map_err(|e| e.to_string())?;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    bar.finish_and_clear();
    Ok((bvh, ms))
}

fn cmd_build(a: BuildArgs) -> Result<(), String> {
    let threads = set_threads(a.common.threads)?;
    let mesh = load_mesh(&a.mesh)?;
    let opts = a.tuning.options(a.common.builder, a.common.hull);
    let (bvh, build_ms) = build_with_progress(&mesh, opts.clone())?;
    bvh.validate(&mesh).map_err(|e| {
        format!(
            "{}: internal error, invalid hierarchy: {e}",
            a.mesh.display()
        )
    })?;
    let s = bvh.stats();
    // The tracing form, described beside the binary hierarchy. A hierarchy it cannot take
    // (beyond its triangle limit) is still built and saved, with the reason reported.
    let t = Instant::now();
    let wide = oabvh::WideBvh::from_bvh(&bvh).map(|w| (w.stats(), t.elapsed().as_secs_f64() * 1e3));
    if let Some(out) = &a.output {
        oabvh::io::save(&bvh, out).map_err(|e| e.to_string())?;
    }
    if a.json {
        let mut v = settings_json(a.tuning.preset, &opts);
        for (k, x) in [
            ("mesh", json!(a.mesh.display().to_string())),
            ("triangles", json!(s.triangles)),
            ("references", json!(s.references)),
            ("nodes", json!(s.nodes)),
            ("leaves", json!(s.leaves)),
            ("depth", json!(s.depth)),
            ("build_ms", json!(build_ms)),
            ("sah_cost", json!(s.sah_cost)),
            ("memory_bytes", json!(s.bytes)),
            ("threads", json!(threads)),
            (
                "wide",
                match &wide {
                    Ok((w, collapse_ms)) => json!({
                        "nodes": w.nodes,
                        "rotated_nodes": w.rotated_nodes,
                        "leaves": w.leaves,
                        "mean_leaf": w.mean_leaf,
                        "mean_children": w.mean_children,
                        "memory_bytes": w.bytes,
                        "collapse_ms": collapse_ms,
                    }),
                    Err(e) => json!({ "error": e.to_string() }),
                },
            ),
        ] {
            v.insert(k.into(), x);
        }
        println!("{}", serde_json::Value::Object(v));
    } else {
        println!("mesh       {}", a.mesh.display());
        if s.references == s.triangles {
            println!("triangles  {}", s.triangles);
        } else {
            println!(
                "triangles  {} (in {} pieces: spatial splits)",
                s.triangles, s.references
            );
        }
        println!(
            "hierarchy  {}+{} ({} preset): {} nodes, {} leaves, depth {}",
            opts.builder, opts.hull, a.tuning.preset, s.nodes, s.leaves, s.depth
        );
        println!("SAH cost   {:.3}", s.sah_cost);
        match &wide {
            Ok((w, _)) => println!(
                "wide form  {} nodes ({} rotated), {} leaves of {:.1} triangles on average, {:.1} MB",
                w.nodes,
                w.rotated_nodes,
                w.leaves,
                w.mean_leaf,
                w.bytes as f64 / 1e6
            ),
            Err(e) => println!("wide form  not made: {e}"),
        }
        println!("build      {:.1} ms on {} threads", build_ms, threads);
        if let Some(out) = &a.output {
            println!("saved      {}", out.display());
        }
    }
    Ok(())
}

fn cmd_trace(a: TraceArgs) -> Result<(), String> {
    let threads = set_threads(a.common.threads)?;
    let text =
        std::fs::read_to_string(&a.rays).map_err(|e| format!("{}: {e}", a.rays.display()))?;
    let rays =
        oabvh::io::parse_rays(&a.rays.display().to_string(), &text).map_err(|e| e.to_string())?;
    let mesh = load_mesh(&a.mesh)?;
    let opts = a.tuning.options(a.common.builder, a.common.hull);
    let (bvh, build_ms) = match &a.bvh {
        Some(path) => {
            let bvh = oabvh::io::load(path).map_err(|e| e.to_string())?;
            bvh.validate(&mesh).map_err(|e| {
                format!(
                    "{}: does not belong to {}: {e}",
                    path.display(),
                    a.mesh.display()
                )
            })?;
            (bvh, 0.0)
        }
        None => build_with_progress(&mesh, opts.clone())?,
    };
    let trace = TraceOptions {
        push_to_origin: a.push_to_origin,
        ..Default::default()
    };
    // Collapsing into the wide form is part of the build, timed with it.
    let t = Instant::now();
    let wide = if a.traversal == bench::Traversal::Wide && !a.push_to_origin {
        Some(oabvh::WideBvh::from_bvh(&bvh).map_err(|e| format!("{}: {e}", a.mesh.display()))?)
    } else {
        None
    };
    let build_ms = build_ms + t.elapsed().as_secs_f64() * 1e3;
    // Timed as a user traces (no counters); the counters come from a pass of their own.
    let t = Instant::now();
    let hits: Vec<Option<oabvh::Hit>> = rays
        .par_iter()
        .map(|r| match &wide {
            Some(w) => w.intersect(r),
            None => bvh.intersect_with(r, trace, &mut Counters::default()),
        })
        .collect();
    let trace_ms = t.elapsed().as_secs_f64() * 1e3;
    write_hits(a.output.as_ref(), &hits)?;
    if a.stats {
        let total = rays
            .par_iter()
            .map(|r| {
                let mut c = Counters::default();
                match &wide {
                    Some(w) => w.intersect_with(r, &mut c),
                    None => bvh.intersect_with(r, trace, &mut c),
                };
                c
            })
            .reduce(Counters::default, |mut a, b| {
                a.add(&b);
                a
            });
        let traced = match wide {
            Some(_) => bench::Traversal::Wide,
            None => bench::Traversal::Binary,
        };
        let v = json!({
            "rays": rays.len(),
            "hits": hits.iter().filter(|h| h.is_some()).count(),
            "node_tests_per_ray": total.node_tests_per_ray(),
            "tri_tests_per_ray": total.tri_tests_per_ray(),
            "origin_tests_per_ray": total.origin_tests as f64 / total.rays.max(1) as f64,
            "build_ms": build_ms,
            "trace_ms": trace_ms,
            "mrays_per_s": rays.len() as f64 / (trace_ms * 1e3).max(1e-9),
            "threads": threads,
            "hull": bvh.hull_kind().name(),
            "builder": if a.bvh.is_some() { "file" } else { opts.builder.name() },
            "traversal": traced.json_name(),
        });
        eprintln!("{v}");
    }
    Ok(())
}

/// Writes a hit file to `path`, or to stdout.
fn write_hits(path: Option<&PathBuf>, hits: &[Option<oabvh::Hit>]) -> Result<(), String> {
    let mut out: Box<dyn Write> = match path {
        Some(p) => Box::new(std::fs::File::create(p).map_err(|e| format!("{}: {e}", p.display()))?),
        None => Box::new(std::io::stdout().lock()),
    };
    let mut w = std::io::BufWriter::new(&mut out);
    for h in hits {
        writeln!(w, "{}", oabvh::io::format_hit(*h)).map_err(|e| format!("writing hits: {e}"))?;
    }
    w.flush().map_err(|e| format!("writing hits: {e}"))
}

fn main() -> ExitCode {
    // A reader that stops early (`oabvh bench … | head`) ends the process quietly, as it
    // does other Unix tools, instead of making the next `println!` panic on the closed
    // pipe (Rust ignores SIGPIPE by default).
    #[cfg(unix)]
    // SAFETY: restores the default disposition of one signal before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Build(a)) => cmd_build(a),
        Some(Command::Trace(a)) => cmd_trace(a),
        Some(Command::Render(a)) => render::cmd_render(a),
        Some(Command::View(a)) => cmd_view(a),
        Some(Command::Bench(a)) => bench::cmd_bench(a),
        Some(Command::Generate(a)) => cmd_generate(a),
        None => cmd_view(ViewArgs {
            mesh: None,
            common: Common {
                hull: None,
                builder: None,
                threads: None,
            },
            frames: None,
            screenshot: None,
            script: None,
            width: 1280,
            height: 720,
            resolution: None,
        }),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("oabvh: {}", e.replace('\n', " "));
            ExitCode::from(1)
        }
    }
}
