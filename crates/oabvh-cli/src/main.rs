//! The `oabvh` command line (SPEC.md): build, trace, render, view and bench hierarchies.

mod bench;
mod render;

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use oabvh::traverse::{Counters, TraceOptions};
use oabvh::{build, BuildOptions, Builder, Bvh, ClusterBy, HullKind, Mesh};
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
        hull: a.common.hull,
        builder: a.common.builder,
        frames: a.frames,
        screenshot: a.screenshot,
        script: a.script,
        size: (a.width.clamp(64, 16384), a.height.clamp(64, 16384)),
        resolution: a.resolution,
    })
}

#[derive(Args)]
pub(crate) struct Common {
    /// Hull type: obb or aabb
    #[arg(long, default_value = "obb")]
    pub(crate) hull: HullKind,
    /// Builder: ploc, reference (exact clustering, small meshes), sah, sbvh (SAH with
    /// spatial splits) or lbvh (Morton order, fastest build)
    #[arg(long, default_value = "ploc")]
    pub(crate) builder: Builder,
    /// Worker threads (default: all cores)
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub(crate) threads: Option<u32>,
}

/// Settings of the build itself, for the subcommands that build (not `view`).
#[derive(Args, Clone, Copy)]
pub(crate) struct Tuning {
    /// PLOC: how many clusters on each side, in Morton order, a cluster searches for its
    /// partner. Smaller builds faster, larger finds better partners, slower (README,
    /// Performance)
    #[arg(long, default_value_t = BuildOptions::default().ploc_radius as u32,
          value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub(crate) ploc_radius: u32,
    /// PLOC: the fraction of the triangle count left as clusters when clustering stops
    /// and the tree above them is split top-down by binned SAH (0 to 1; 0 clusters to the
    /// root). The default measured fastest to trace (README, How it works)
    #[arg(long, default_value_t = BuildOptions::default().ploc_top_split,
          value_parser = parse_fraction)]
    pub(crate) ploc_top_split: f32,
    /// PLOC: at most this fraction of the top split's nodes (0 to 1) are reinserted
    /// where they add the least area (0: none; README, How it works)
    #[arg(long, default_value_t = BuildOptions::default().reinsert,
          value_parser = parse_fraction)]
    pub(crate) reinsert: f32,
    /// PLOC and reference: pair clusters by their merged hull (hull) or by merged axis
    /// aligned boxes, fitting the hulls afterwards (aabb: faster oriented builds; README,
    /// How it works)
    #[arg(long, default_value = "hull")]
    pub(crate) ploc_cluster: ClusterBy,
    /// PLOC: every subtree of at most this many triangles (up to 64) is rebuilt top-down
    /// by a SAH that counts triangles in blocks of four, for full leaf blocks in the
    /// wide form (below 3: none; 16 traces faster, builds slower; README, How it works)
    #[arg(long, default_value_t = BuildOptions::default().block_split as u32,
          value_parser = clap::value_parser!(u32).range(0..=64))]
    pub(crate) block_split: u32,
    /// SBVH: at most how many more pieces, as a fraction of the triangle count (0 to 4),
    /// spatial splits may cut triangles into (README, How it works)
    #[arg(long, default_value_t = BuildOptions::default().spatial_splits,
          value_parser = parse_budget)]
    pub(crate) spatial_splits: f32,
}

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
    /// `opts` with these settings.
    pub(crate) fn apply(self, opts: BuildOptions) -> BuildOptions {
        BuildOptions {
            ploc_radius: self.ploc_radius as usize,
            ploc_top_split: self.ploc_top_split,
            reinsert: self.reinsert,
            ploc_cluster: self.ploc_cluster,
            block_split: self.block_split as usize,
            spatial_splits: self.spatial_splits,
            ..opts
        }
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
    /// how it was built, so --builder, --hull, --ploc-radius, --ploc-top-split,
    /// --reinsert, --ploc-cluster, --block-split and --spatial-splits are refused beside it)
    #[arg(long, conflicts_with_all = ["builder", "hull", "ploc_radius", "ploc_top_split", "reinsert", "ploc_cluster", "block_split", "spatial_splits"])]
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
pub(crate) fn build_with_progress(
    mesh: &Mesh,
    common: &Common,
    tuning: Tuning,
) -> Result<(Bvh, f64), String> {
    let bar = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {percent}% {elapsed}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message(format!("building {}+{}", common.builder, common.hull));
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
    let opts = BuildOptions {
        progress: Some(progress),
        ..tuning.apply(BuildOptions::new(common.builder, common.hull))
    };
    let t = Instant::now();
    let bvh = build(mesh, &opts).map_err(|e| e.to_string())?;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    bar.finish_and_clear();
    Ok((bvh, ms))
}

fn cmd_build(a: BuildArgs) -> Result<(), String> {
    let threads = set_threads(a.common.threads)?;
    let mesh = load_mesh(&a.mesh)?;
    let (bvh, build_ms) = build_with_progress(&mesh, &a.common, a.tuning)?;
    bvh.validate(&mesh).map_err(|e| {
        format!(
            "{}: internal error, invalid hierarchy: {e}",
            a.mesh.display()
        )
    })?;
    let s = bvh.stats();
    if let Some(out) = &a.output {
        oabvh::io::save(&bvh, out).map_err(|e| e.to_string())?;
    }
    if a.json {
        let v = json!({
            "mesh": a.mesh.display().to_string(),
            "triangles": s.triangles,
            "references": s.references,
            "nodes": s.nodes,
            "leaves": s.leaves,
            "depth": s.depth,
            "build_ms": build_ms,
            "sah_cost": s.sah_cost,
            "hull": a.common.hull.name(),
            "builder": a.common.builder.name(),
            "ploc_radius": a.tuning.ploc_radius,
            "ploc_top_split": decimal(a.tuning.ploc_top_split),
            "reinsert": decimal(a.tuning.reinsert),
            "ploc_cluster": a.tuning.ploc_cluster.name(),
            "block_split": a.tuning.block_split,
            "spatial_splits": decimal(a.tuning.spatial_splits),
            "threads": threads,
        });
        println!("{v}");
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
            "hierarchy  {}+{}: {} nodes, {} leaves, depth {}",
            a.common.builder, a.common.hull, s.nodes, s.leaves, s.depth
        );
        println!("SAH cost   {:.3}", s.sah_cost);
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
        oabvh::rays::parse_rays(&a.rays.display().to_string(), &text).map_err(|e| e.to_string())?;
    let mesh = load_mesh(&a.mesh)?;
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
        None => build_with_progress(&mesh, &a.common, a.tuning)?,
    };
    let opts = TraceOptions {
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
    let t = Instant::now();
    let results: Vec<(Option<oabvh::Hit>, Counters)> = rays
        .par_iter()
        .map(|r| {
            let mut c = Counters::default();
            let hit = match &wide {
                Some(w) => w.intersect_with(r, &mut c),
                None => bvh.intersect_with(r, opts, &mut c),
            };
            (hit, c)
        })
        .collect();
    let trace_ms = t.elapsed().as_secs_f64() * 1e3;
    let mut total = Counters::default();
    results.iter().for_each(|(_, c)| total.add(c));
    let mut out: Box<dyn Write> = match &a.output {
        Some(p) => Box::new(std::fs::File::create(p).map_err(|e| format!("{}: {e}", p.display()))?),
        None => Box::new(std::io::stdout().lock()),
    };
    let mut w = std::io::BufWriter::new(&mut out);
    for (h, _) in &results {
        writeln!(w, "{}", oabvh::rays::format_hit(*h)).map_err(|e| format!("writing hits: {e}"))?;
    }
    w.flush().map_err(|e| format!("writing hits: {e}"))?;
    if a.stats {
        let traced = match wide {
            Some(_) => bench::Traversal::Wide,
            None => bench::Traversal::Binary,
        };
        let hits = results.iter().filter(|r| r.0.is_some()).count();
        let v = json!({
            "rays": rays.len(),
            "hits": hits,
            "node_tests_per_ray": total.node_tests_per_ray(),
            "tri_tests_per_ray": total.tri_tests_per_ray(),
            "origin_tests_per_ray": total.origin_tests as f64 / total.rays.max(1) as f64,
            "build_ms": build_ms,
            "trace_ms": trace_ms,
            "mrays_per_s": rays.len() as f64 / (trace_ms * 1e3).max(1e-9),
            "threads": threads,
            "hull": bvh.hull_kind().name(),
            "builder": if a.bvh.is_some() { "file" } else { a.common.builder.name() },
            "traversal": traced.json_name(),
        });
        eprintln!("{v}");
    }
    Ok(())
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
        None => cmd_view(ViewArgs {
            mesh: None,
            common: Common {
                hull: HullKind::Obb,
                builder: Builder::Ploc,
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
