//! oabvh-lab: measurements that do not belong in the library. `ab` compares two build
//! settings on one mesh, alternating them in one process so that the machine's drift
//! falls on both alike.

mod settings;

use clap::{Args, Parser, Subcommand};
use oabvh::mesh::{corrugated_roof, RoofParams};
use oabvh::rays::{standard_rays, RAY_SETS};
use oabvh::{Bvh, Counters, Mesh, Ray, WideBvh};
use rayon::prelude::*;
use settings::Settings;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser)]
#[command(name = "oabvh-lab", about = "Measurements of oabvh build settings")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Compare settings A and B on one mesh: same answers, then build time, tracing
    /// speed, tests per ray, SAH cost and memory, alternated over rounds.
    Ab(AbArgs),
}

#[derive(Args)]
struct AbArgs {
    /// A mesh file (.obj or .ply), `roof` (the generated corrugated roof) or `teapot`
    /// (the embedded Utah teapot).
    mesh: String,
    /// Settings A, e.g. `preset=fast,hull=aabb` (keys: preset, builder, hull,
    /// ploc_radius, cluster_by, top_split, reinsert, split_budget, max_leaf, tri_cost,
    /// rotation_cost).
    #[arg(long, value_parser = settings::parse)]
    a: Settings,
    /// Settings B, as A.
    #[arg(long, value_parser = settings::parse)]
    b: Settings,
    /// Alternated rounds; the figures reported are their medians.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..))]
    rounds: u32,
    /// The ray set's image size (res×res per camera).
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..=4096))]
    res: u32,
    /// The standard ray set traced.
    #[arg(long, default_value = "diffuse", value_parser = RAY_SETS)]
    set: String,
}

/// One side's measurements: per round, and those that do not vary.
#[derive(Default)]
struct Side {
    build_ms: Vec<f64>,
    collapse_ms: Vec<f64>,
    mrays: Vec<f64>,
    counters: Counters,
    sah_cost: f64,
    wide_bytes: usize,
}

fn main() -> ExitCode {
    let Command::Ab(args) = Cli::parse().command;
    match ab(&args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("oabvh-lab: {e}");
            ExitCode::FAILURE
        }
    }
}

fn load_mesh(name: &str) -> Result<Mesh, oabvh::Error> {
    match name {
        "teapot" => Ok(Mesh::embedded()),
        "roof" => Ok(corrugated_roof(RoofParams::default())),
        path => Mesh::load(path),
    }
}

fn ab(args: &AbArgs) -> Result<ExitCode, oabvh::Error> {
    let mesh = load_mesh(&args.mesh)?;
    let (a, b) = (build(&mesh, &args.a)?, build(&mesh, &args.b)?);
    let rays = standard_rays(&args.set, &mesh, &a.bvh, args.res).expect("a known set");
    println!(
        "{}: {} triangles; {} {} rays at {}×{}; builds on {} threads, traces on 1",
        mesh.name,
        mesh.len(),
        rays.len(),
        args.set,
        args.res,
        args.res,
        rayon::current_num_threads()
    );
    println!("A: {}\n   {}", args.a.text, args.a.describe());
    println!("B: {}\n   {}", args.b.text, args.b.describe());
    if !same_hits(&rays, &a.wide, &b.wide, &b.bvh) {
        return Ok(ExitCode::FAILURE);
    }
    let mut sides = [
        static_figures(&a.bvh, &a.wide, &rays),
        static_figures(&b.bvh, &b.wide, &rays),
    ];
    for round in 1..=args.rounds {
        for (side, (name, settings)) in sides.iter_mut().zip([("A", &args.a), ("B", &args.b)]) {
            time_round(
                &mesh,
                settings,
                &rays,
                side,
                &format!("round {round} {name}"),
            )?;
        }
    }
    report(&sides);
    Ok(ExitCode::SUCCESS)
}

/// Builds and traces once with `settings`, adding the times to `side` and printing them.
fn time_round(
    mesh: &Mesh,
    settings: &Settings,
    rays: &[Ray],
    side: &mut Side,
    label: &str,
) -> Result<(), oabvh::Error> {
    let built = build(mesh, settings)?;
    let mrays = trace_mrays(&built.wide, rays);
    println!(
        "{label}: build {:8.2} ms  collapse {:7.2} ms  trace {mrays:6.2} Mrays/s",
        built.build_ms, built.collapse_ms
    );
    side.build_ms.push(built.build_ms);
    side.collapse_ms.push(built.collapse_ms);
    side.mrays.push(mrays);
    Ok(())
}

/// A hierarchy, its wide form and how long each took to make, in ms.
struct Built {
    build_ms: f64,
    collapse_ms: f64,
    bvh: Bvh,
    wide: WideBvh,
}

/// Builds on all threads and collapses, timing each.
fn build(mesh: &Mesh, s: &Settings) -> Result<Built, oabvh::Error> {
    let t = Instant::now();
    let bvh = oabvh::build(mesh, &s.build)?;
    let build_ms = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    let wide = WideBvh::new(&bvh, &s.wide)?;
    let collapse_ms = t.elapsed().as_secs_f64() * 1e3;
    Ok(Built {
        build_ms,
        collapse_ms,
        bvh,
        wide,
    })
}

/// Whether A and B (wide forms) and B's binary hierarchy give the same closest hit for
/// every ray; prints the mismatches' count and first one where not.
fn same_hits(rays: &[Ray], a: &WideBvh, b: &WideBvh, b_binary: &Bvh) -> bool {
    let answers: Vec<_> = rays
        .par_iter()
        .map(|r| (a.intersect(r), b.intersect(r), b_binary.intersect(r)))
        .collect();
    let bad: Vec<usize> = (0..rays.len())
        .filter(|&i| answers[i].0 != answers[i].1 || answers[i].1 != answers[i].2)
        .collect();
    let hits = answers.iter().filter(|h| h.0.is_some()).count();
    match bad.first() {
        None => println!(
            "closest hits: the same on all {} rays ({hits} hits)",
            rays.len()
        ),
        Some(&i) => {
            let (wa, wb, bb) = answers[i];
            println!(
                "MISMATCH on {} of {} rays; first, ray {i} {:?}: A {wa:?}, B {wb:?}, B binary {bb:?}",
                bad.len(),
                rays.len(),
                rays[i]
            );
        }
    }
    bad.is_empty()
}

/// The figures that do not change between rounds: the counted pass, SAH cost, memory.
fn static_figures(bvh: &Bvh, wide: &WideBvh, rays: &[Ray]) -> Side {
    let mut counters = Counters::default();
    for r in rays {
        wide.intersect_with(r, &mut counters);
    }
    Side {
        counters,
        sah_cost: bvh.stats().sah_cost,
        wide_bytes: wide.stats().bytes,
        ..Side::default()
    }
}

/// One uncounted closest-hit pass on this thread, in millions of rays per second.
fn trace_mrays(wide: &WideBvh, rays: &[Ray]) -> f64 {
    let t = Instant::now();
    let hits = rays.iter().filter(|r| wide.intersect(r).is_some()).count();
    std::hint::black_box(hits);
    rays.len() as f64 / t.elapsed().as_secs_f64() / 1e6
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// A line of the report: its label and the figure it shows of a side.
type Row = (&'static str, fn(&Side) -> f64);

fn report([a, b]: &[Side; 2]) {
    let rows: [Row; 8] = [
        ("build ms (median)", |s| median(&s.build_ms)),
        ("collapse ms (median)", |s| median(&s.collapse_ms)),
        ("Mrays/s (median)", |s| median(&s.mrays)),
        ("node tests / ray", |s| s.counters.node_tests_per_ray()),
        ("triangle tests / ray", |s| s.counters.tri_tests_per_ray()),
        ("node + triangle / ray", |s| {
            s.counters.node_tests_per_ray() + s.counters.tri_tests_per_ray()
        }),
        ("SAH cost", |s| s.sah_cost),
        ("wide form KiB", |s| s.wide_bytes as f64 / 1024.0),
    ];
    println!("\n{:<22} {:>12} {:>12} {:>8}", "", "A", "B", "B/A");
    for (label, f) in rows {
        let (x, y) = (f(a), f(b));
        println!("{label:<22} {x:>12.3} {y:>12.3} {:>8.3}", y / x);
    }
}
