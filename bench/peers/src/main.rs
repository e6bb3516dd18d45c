//! oabvh against Embree 3 and obvhs on the same meshes and the same rays.
//!
//! `cargo run --release -- [--res N] [--builds B] [--chart FILE.png] MESH…` (in
//! `bench/peers`; see its README for the packages it needs). For each mesh: the standard
//! ray sets (`primary`, `inside`, `diffuse`) at N×N; every tracer builds B times (all
//! threads, timed, the median reported; default 3; in B rounds, each building every
//! tracer once) and traces every
//! ray closest-hit on one thread (timed: the fastest pass of five rounds, each round timing
//! every tracer in turn, so the machine's drift reaches them alike); every
//! tracer's hits are checked against oabvh's, which equal brute force exactly; each
//! tracer's memory beyond the mesh is reported beside its build time. One Markdown table
//! on stdout, and a bar chart of the `diffuse` rates as PNG.

use oabvh::rays::{standard_rays, RAY_SETS};
use oabvh::{build, BuildOptions, Builder, HullKind, Mesh, Ray};
use std::sync::atomic::{AtomicIsize, Ordering};
use std::time::{Duration, Instant};

/// A built tracer: answers closest-hit queries as (triangle, t).
trait Tracer {
    fn closest(&self, ray: &Ray) -> Option<(u32, f32)>;
    /// Bytes it holds beyond the mesh: its hierarchy and the triangle data it traces.
    fn bytes(&self) -> usize;
}

struct Oabvh(oabvh::WideBvh);

impl Tracer for Oabvh {
    fn closest(&self, r: &Ray) -> Option<(u32, f32)> {
        self.0.intersect(r).map(|h| (h.prim, h.t))
    }
    fn bytes(&self) -> usize {
        self.0.stats().bytes
    }
}

/// Bytes Embree has allocated and not yet freed, as its device's memory monitor reports
/// them (set in `main`).
static EMBREE_LIVE: AtomicIsize = AtomicIsize::new(0);

struct Embree {
    scene: embree3::Scene<'static>,
    /// What its scene's commit (the build) allocated and kept: the hierarchy and its leaf
    /// triangles, the geometry's buffers (the mesh) excluded.
    bytes: usize,
}

impl Tracer for Embree {
    fn closest(&self, r: &Ray) -> Option<(u32, f32)> {
        let mut ctx = embree3::IntersectContext::coherent();
        let mut rh = embree3::RayHit::from(embree3::Ray::segment(
            r.origin.to_array(),
            r.dir.to_array(),
            r.tmin,
            r.tmax,
        ));
        self.scene.intersect(&mut ctx, &mut rh);
        rh.hit.is_valid().then_some((rh.hit.primID, rh.ray.tfar))
    }
    fn bytes(&self) -> usize {
        self.bytes
    }
}

/// An Embree scene of `mesh` at build quality `quality`; `robust` sets the scene's robust
/// flag, with which Embree traces with its watertight (Plücker) triangle test, as oabvh
/// always does, instead of the Möller test.
fn embree(
    device: &embree3::Device,
    mesh: &Mesh,
    quality: embree3::BuildQuality,
    robust: bool,
) -> Embree {
    let mut scene = device.create_scene().expect("embree scene");
    scene.set_build_quality(quality);
    if robust {
        let flags = scene.get_flags();
        scene.set_flags(flags | embree3::SceneFlags::ROBUST);
    }
    let mut g = device
        .create_geometry(embree3::GeometryKind::TRIANGLE)
        .expect("embree geometry");
    let nv = mesh.positions.len();
    g.set_new_buffer::<[f32; 3]>(
        embree3::BufferUsage::VERTEX,
        0,
        embree3::Format::FLOAT3,
        12,
        nv,
    )
    .expect("vertex buffer")
    .copy_from_slice(
        &mesh
            .positions
            .iter()
            .map(|p| p.to_array())
            .collect::<Vec<_>>(),
    );
    g.set_new_buffer::<[u32; 3]>(
        embree3::BufferUsage::INDEX,
        0,
        embree3::Format::UINT3,
        12,
        mesh.triangles.len(),
    )
    .expect("index buffer")
    .copy_from_slice(&mesh.triangles);
    g.set_build_quality(quality);
    let g = g.commit();
    scene.attach_geometry(&g);
    // Builds run one at a time, so what the commit leaves allocated is this scene's.
    let before = EMBREE_LIVE.load(Ordering::SeqCst);
    scene.commit();
    let bytes = (EMBREE_LIVE.load(Ordering::SeqCst) - before).max(0) as usize;
    Embree { scene, bytes }
}

struct Obvhs {
    tris: Vec<obvhs::triangle::Triangle>,
    kind: ObvhsKind,
}

enum ObvhsKind {
    Bvh2(obvhs::bvh2::Bvh2),
    Cw(obvhs::cwbvh::CwBvh),
}

impl Tracer for Obvhs {
    fn closest(&self, r: &Ray) -> Option<(u32, f32)> {
        let v = |x: oabvh::glam::Vec3| glam34::Vec3A::new(x.x, x.y, x.z);
        let ray = obvhs::ray::Ray::new(v(r.origin), v(r.dir), r.tmin, r.tmax);
        let mut hit = obvhs::ray::RayHit::none();
        let found = match &self.kind {
            ObvhsKind::Bvh2(b) => b.ray_traverse(ray, &mut hit, |ray, id| {
                self.tris[b.primitive_indices[id] as usize].intersect(ray)
            }),
            ObvhsKind::Cw(b) => b.ray_traverse(ray, &mut hit, |ray, id| {
                self.tris[b.primitive_indices[id] as usize].intersect(ray)
            }),
        };
        if !found {
            return None;
        }
        // The hit names a slot of primitive_indices, as the callback's id does.
        let prim = match &self.kind {
            ObvhsKind::Bvh2(b) => b.primitive_indices[hit.primitive_id as usize],
            ObvhsKind::Cw(b) => b.primitive_indices[hit.primitive_id as usize],
        };
        Some((prim, hit.t))
    }
    fn bytes(&self) -> usize {
        use std::mem::size_of_val;
        let bvh = match &self.kind {
            ObvhsKind::Bvh2(b) => size_of_val(&b.nodes[..]) + size_of_val(&b.primitive_indices[..]),
            ObvhsKind::Cw(b) => size_of_val(&b.nodes[..]) + size_of_val(&b.primitive_indices[..]),
        };
        bvh + size_of_val(&self.tris[..])
    }
}

fn obvhs_tris(mesh: &Mesh) -> Vec<obvhs::triangle::Triangle> {
    let v = |x: oabvh::glam::Vec3| glam34::Vec3A::new(x.x, x.y, x.z);
    (0..mesh.triangles.len())
        .map(|i| {
            let [a, b, c] = mesh.triangle(i);
            obvhs::triangle::Triangle {
                v0: v(a),
                v1: v(b),
                v2: v(c),
            }
        })
        .collect()
}

/// Timing rounds: each round times every tracer on every ray set in turn, so that a
/// drift of the machine's speed while a mesh is measured reaches all tracers alike
/// instead of the few timed during it; the fastest pass of all rounds is reported.
const ROUNDS: usize = 5;

/// Within a round, a tracer's passes over one ray set fill this long (at least one).
const ROUND_FILL: Duration = Duration::from_millis(50);

/// Seconds of the fastest of single-thread passes over `rays`: as many as fill
/// [`ROUND_FILL`], or exactly one where `once` (for profilers, which then see the same
/// work for every tracer).
fn fastest_pass(t: &dyn Tracer, rays: &[Ray], once: bool) -> f64 {
    let start = Instant::now();
    let mut best = f64::INFINITY;
    loop {
        let s = Instant::now();
        let mut hits = 0u32;
        for r in rays {
            hits += t.closest(r).is_some() as u32;
        }
        std::hint::black_box(hits);
        best = best.min(s.elapsed().as_secs_f64());
        if once || start.elapsed() > ROUND_FILL {
            return best;
        }
    }
}

/// Share of rays where a tracer agrees with oabvh: same triangle, or (ties at shared
/// edges, several triangles at one distance) a distance within 1e-4 relative.
fn agreement(t: &dyn Tracer, truth: &[Option<(u32, f32)>], rays: &[Ray]) -> f64 {
    let same = rays
        .iter()
        .zip(truth)
        .filter(|(r, want)| match (t.closest(r), want) {
            (None, None) => true,
            (Some((p, a)), Some((q, b))) => p == *q || (a - b).abs() <= 1e-4 * b.abs().max(1e-6),
            _ => false,
        })
        .count();
    same as f64 / rays.len().max(1) as f64
}

struct Row {
    mesh: String,
    tracer: String,
    mrays: Vec<f64>,
}

fn chart(rows: &[Row], path: &str) -> Result<(), String> {
    use plotters::prelude::*;
    let font = ["/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"]
        .iter()
        .find_map(|p| std::fs::read(p).ok())
        .ok_or("no DejaVuSans.ttf (install fonts-dejavu-core) for the chart's text")?;
    plotters::style::register_font(
        "sans-serif",
        FontStyle::Normal,
        Box::leak(font.into_boxed_slice()),
    )
    .map_err(|_| "the chart's font does not load".to_string())?;
    let meshes: Vec<&str> = {
        let mut v: Vec<&str> = rows.iter().map(|r| r.mesh.as_str()).collect();
        v.dedup();
        v
    };
    let tracers: Vec<&str> = {
        let mut v: Vec<&str> = Vec::new();
        for r in rows {
            if !v.contains(&r.tracer.as_str()) {
                v.push(&r.tracer);
            }
        }
        v
    };
    let diffuse = RAY_SETS.iter().position(|s| *s == "diffuse").unwrap();
    let top = rows.iter().map(|r| r.mrays[diffuse]).fold(0.0, f64::max) * 1.15;
    // The legend in a column of its own, right of the plot, so it never hides a bar.
    let root = BitMapBackend::new(path, (1440, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (plot, legend) = root.split_horizontally(1200);
    let n = tracers.len() as f64;
    let mut c = ChartBuilder::on(&plot)
        .caption(
            "diffuse rays, Mrays/s on one thread (higher is better)",
            ("sans-serif", 24),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(-0.5..meshes.len() as f64 - 0.5, 0.0..top)
        .map_err(|e| e.to_string())?;
    c.configure_mesh()
        .disable_x_mesh()
        .x_labels(meshes.len())
        .x_label_formatter(&|x| {
            let i = x.round();
            if (x - i).abs() > 0.01 || i < 0.0 {
                return String::new();
            }
            meshes
                .get(i as usize)
                .map(|m| m.to_string())
                .unwrap_or_default()
        })
        .y_desc("Mrays/s")
        .label_style(("sans-serif", 16))
        .draw()
        .map_err(|e| e.to_string())?;
    for (k, t) in tracers.iter().enumerate() {
        let colour = Palette99::pick(k).to_rgba();
        let bars: Vec<Rectangle<(f64, f64)>> = meshes
            .iter()
            .enumerate()
            .filter_map(|(i, m)| {
                let r = rows.iter().find(|r| r.mesh == *m && r.tracer == *t)?;
                let x0 = i as f64 - 0.45 + 0.9 * k as f64 / n;
                let x1 = x0 + 0.9 / n * 0.9;
                Some(Rectangle::new(
                    [(x0, 0.0), (x1, r.mrays[diffuse])],
                    colour.filled(),
                ))
            })
            .collect();
        c.draw_series(bars).map_err(|e| e.to_string())?;
        let y = 50 + 22 * k as i32;
        legend
            .draw(&Rectangle::new([(8, y), (22, y + 12)], colour.filled()))
            .map_err(|e| e.to_string())?;
        legend
            .draw(&Text::new(t.to_string(), (30, y - 1), ("sans-serif", 15)))
            .map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())
}

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut take = |flag: &str| -> Option<String> {
        let i = args.iter().position(|a| a == flag)?;
        let v = args.get(i + 1).cloned();
        args.drain(i..(i + 2).min(args.len()));
        v
    };
    const USAGE: &str = "usage: oabvh-peers [--res N] [--builds B] [--chart FILE.png] \
                         [--only TEXT] [--passes N] [--embree-stats] [--turn AX,AY,AZ] MESH…";
    let fail = |msg: String| -> ! {
        eprintln!("oabvh-peers: {msg}\n{USAGE}");
        std::process::exit(2)
    };
    let res: u32 = match take("--res").map(|s| s.parse::<u32>()) {
        None => 512,
        Some(Ok(r)) if (1..=8192).contains(&r) => r,
        Some(_) => fail("--res takes a resolution from 1 to 8192".into()),
    };
    let builds: usize = match take("--builds").map(|s| s.parse::<usize>()) {
        None => 3,
        Some(Ok(b)) if (1..=100).contains(&b) => b,
        Some(_) => fail("--builds takes a count from 1 to 100".into()),
    };
    let chart_path = take("--chart").unwrap_or_else(|| "peers.png".into());
    // Only the tracer labelled exactly this, or where none is, those whose label
    // contains it (for profiling one of them: "embree high" alone, not its robust row).
    let only = take("--only");
    let passes: Option<usize> = match take("--passes").map(|s| s.parse::<usize>()) {
        None => None,
        Some(Ok(p)) if (1..=1000).contains(&p) => Some(p),
        Some(_) => fail("--passes takes a count from 1 to 1000".into()),
    };
    // Every mesh turned by these Euler angles (radians, XYZ) before anything is built.
    let turn: Option<oabvh::glam::Quat> = match take("--turn") {
        None => None,
        Some(t) => {
            let a: Vec<f32> = t.split(',').filter_map(|x| x.trim().parse().ok()).collect();
            if a.len() != 3 || a.iter().any(|x| !x.is_finite()) {
                fail("--turn takes three angles in radians, as AX,AY,AZ".into());
            }
            Some(oabvh::glam::Quat::from_euler(
                oabvh::glam::EulerRot::XYZ,
                a[0],
                a[1],
                a[2],
            ))
        }
    };
    let embree_stats = match args.iter().position(|a| a == "--embree-stats") {
        Some(i) => {
            args.remove(i);
            true
        }
        None => false,
    };
    if args.iter().any(|a| a == "--help" || a == "-h") {
        println!("{USAGE}");
        return;
    }
    if let Some(flag) = args.iter().find(|a| a.starts_with('-')) {
        fail(format!("unknown option {flag}"));
    }
    if args.is_empty() {
        fail("no mesh given".into());
    }
    // Embree's verbose mode prints each build's statistics (SAH cost, nodes, leaf fill).
    let device = if embree_stats {
        embree3::Device::debug()
    } else {
        embree3::Device::new()
    }
    .expect("embree device");
    device.set_memory_monitor_function(|bytes, _| {
        EMBREE_LIVE.fetch_add(bytes, Ordering::SeqCst);
        true
    });
    let mut rows = Vec::new();
    let mut failed = false;
    println!(
        "Standard ray sets at {res}x{res}; builds on all {} threads (median of {builds}); tracing on one thread.\n",
        rayon::current_num_threads()
    );
    println!("| mesh | tracer | build ms | memory MB | primary Mrays/s | inside Mrays/s | diffuse Mrays/s | hits agreeing |");
    println!("|---|---|---:|---:|---:|---:|---:|---:|");
    for path in &args {
        let mut mesh = Mesh::load(path).unwrap_or_else(|e| fail(e.to_string()));
        let mut name = std::path::Path::new(path)
            .file_stem()
            .unwrap()
            .to_string_lossy()
            .to_string();
        if let Some(q) = turn {
            for p in &mut mesh.positions {
                *p = q * *p;
            }
            name += " turned";
        }
        let base = build(&mesh, &BuildOptions::new(Builder::Ploc, HullKind::Obb)).unwrap();
        let sets: Vec<Vec<Ray>> = RAY_SETS
            .iter()
            .map(|s| standard_rays(s, &mesh, &base, res).unwrap())
            .collect();
        let all: Vec<Ray> = sets.iter().flatten().copied().collect();
        let truth: Vec<Option<(u32, f32)>> = all
            .iter()
            .map(|r| base.intersect(r).map(|h| (h.prim, h.t)))
            .collect();
        type Make<'a> = Box<dyn Fn() -> Box<dyn Tracer> + 'a>;
        let with = |opts: BuildOptions| -> Make {
            let m = &mesh;
            Box::new(move || {
                let bvh = build(m, &opts).unwrap();
                Box::new(Oabvh(oabvh::WideBvh::from_bvh(&bvh).unwrap()))
            })
        };
        let oab = |b: Builder, h: HullKind| with(BuildOptions::new(b, h));
        let emb = |q: embree3::BuildQuality, robust: bool| -> Make {
            let (m, d) = (&mesh, &device);
            Box::new(move || Box::new(embree(d, m, q, robust)))
        };
        let obv = |cw: bool, p: obvhs::BvhBuildParams| -> Make {
            let m = &mesh;
            Box::new(move || {
                let tris = obvhs_tris(m);
                let mut t = Duration::ZERO;
                let kind = if cw {
                    ObvhsKind::Cw(obvhs::cwbvh::builder::build_cwbvh_from_tris(
                        &tris, p, &mut t,
                    ))
                } else {
                    ObvhsKind::Bvh2(obvhs::bvh2::builder::build_bvh2_from_tris(&tris, p, &mut t))
                };
                Box::new(Obvhs { tris, kind })
            })
        };
        let tracers: Vec<(&str, Make)> = vec![
            // The balanced preset, the default.
            ("oabvh ploc+obb", oab(Builder::Ploc, HullKind::Obb)),
            ("oabvh ploc+aabb", oab(Builder::Ploc, HullKind::Aabb)),
            // The fast preset: PLOC at radius 2 to the root, clustered by axis aligned boxes.
            ("oabvh fast+obb", with(BuildOptions::fast())),
            (
                "oabvh fast+aabb",
                with(BuildOptions::fast().with_hull(HullKind::Aabb)),
            ),
            // The fastest build of all: Morton order split at the highest differing bit.
            ("oabvh lbvh+aabb", oab(Builder::Lbvh, HullKind::Aabb)),
            ("oabvh lbvh+obb", oab(Builder::Lbvh, HullKind::Obb)),
            ("oabvh sah+aabb", oab(Builder::Sah, HullKind::Aabb)),
            ("oabvh sah+obb", oab(Builder::Sah, HullKind::Obb)),
            // The high-quality preset: binned SAH with spatial splits.
            ("oabvh sbvh+obb", with(BuildOptions::high_quality())),
            ("oabvh sbvh+aabb", oab(Builder::Sbvh, HullKind::Aabb)),
            ("embree low", emb(embree3::BuildQuality::LOW, false)),
            ("embree medium", emb(embree3::BuildQuality::MEDIUM, false)),
            ("embree high", emb(embree3::BuildQuality::HIGH, false)),
            // Embree with a watertight triangle test, like for like with oabvh's.
            ("embree high robust", emb(embree3::BuildQuality::HIGH, true)),
            (
                "obvhs bvh2 fast",
                obv(false, obvhs::BvhBuildParams::fast_build()),
            ),
            (
                "obvhs cwbvh fast",
                obv(true, obvhs::BvhBuildParams::fast_build()),
            ),
            (
                "obvhs cwbvh medium",
                obv(true, obvhs::BvhBuildParams::medium_build()),
            ),
        ];
        // Every tracer is built and checked first, then timed in rounds (see ROUNDS). The
        // builds too go in rounds, each building every tracer once, so that this
        // machine's drift (a build's time swings by tens of per cent here, the first in a
        // process most, its pages new) reaches them alike; each tracer's median counts.
        let exact = only
            .as_ref()
            .is_some_and(|o| tracers.iter().any(|(label, _)| label == o));
        let chosen: Vec<(&str, Make)> = tracers
            .into_iter()
            .filter(|(label, _)| {
                only.as_ref().is_none_or(|o| {
                    if exact {
                        label == o
                    } else {
                        label.contains(o.as_str())
                    }
                })
            })
            .collect();
        let mut times = vec![Vec::with_capacity(builds); chosen.len()];
        let mut made: Vec<Option<Box<dyn Tracer>>> = chosen.iter().map(|_| None).collect();
        for _ in 0..builds {
            for (i, (_, make)) in chosen.iter().enumerate() {
                drop(made[i].take());
                let t = Instant::now();
                made[i] = Some(make());
                times[i].push(t.elapsed().as_secs_f64() * 1e3);
            }
        }
        let mut built = Vec::new();
        for (((label, _), mut times), tracer) in chosen.into_iter().zip(times).zip(made) {
            times.sort_by(f64::total_cmp);
            let build_ms = times[times.len() / 2];
            let tracer = tracer.expect("at least one build");
            let agree = agreement(tracer.as_ref(), &truth, &all);
            failed |= agree < 0.999;
            built.push((label, build_ms, tracer, agree));
        }
        let mut fastest = vec![[f64::INFINITY; RAY_SETS.len()]; built.len()];
        for _ in 0..passes.unwrap_or(ROUNDS) {
            for ((_, _, tracer, _), best) in built.iter().zip(&mut fastest) {
                for (b, s) in best.iter_mut().zip(&sets) {
                    *b = b.min(fastest_pass(tracer.as_ref(), s, passes.is_some()));
                }
            }
        }
        for ((label, build_ms, tracer, agree), best) in built.iter().zip(&fastest) {
            let mrays: Vec<f64> = best
                .iter()
                .zip(&sets)
                .map(|(t, s)| s.len() as f64 / t / 1e6)
                .collect();
            println!(
                "| {name} | {label} | {build_ms:.1} | {:.1} | {:.2} | {:.2} | {:.2} | {:.3} % |",
                tracer.bytes() as f64 / 1e6,
                mrays[0],
                mrays[1],
                mrays[2],
                agree * 100.0
            );
            rows.push(Row {
                mesh: name.clone(),
                tracer: label.to_string(),
                mrays,
            });
        }
    }
    match chart(&rows, &chart_path) {
        Ok(()) => eprintln!("chart: {chart_path}"),
        Err(e) => eprintln!("no chart: {e}"),
    }
    if failed {
        eprintln!("some tracer agrees with oabvh (= brute force) on fewer than 99.9 % of rays");
        std::process::exit(1);
    }
}
