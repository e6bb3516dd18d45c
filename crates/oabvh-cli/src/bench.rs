//! `oabvh bench`: every builder × hull on each mesh — build time, SAH cost, and on the
//! standard ray sets the tests per ray and the rate on one thread and on all threads.

use crate::{load_mesh, set_threads};
use clap::Args;
use oabvh::rays::{standard_rays, RAY_SETS};
use oabvh::{build, Builder, Bvh, Hit, HullKind, Ray, WideBvh};
use oabvh::{Counters, TraceOptions};
use rayon::prelude::*;
use serde_json::{json, Map, Value};
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `oabvh bench`.
#[derive(Args)]
pub struct BenchArgs {
    /// Mesh files (.obj or .ply)
    #[arg(required = true)]
    meshes: Vec<PathBuf>,
    /// Print one JSON array (docs/formats.md) instead of the table
    #[arg(long)]
    json: bool,
    /// Camera resolution of the ray sets
    #[arg(long, default_value_t = 512, value_parser = clap::value_parser!(u32).range(1..=4096))]
    res: u32,
    /// Only this builder (default: ploc, sah, sbvh, lbvh, and reference where the mesh is
    /// small enough)
    #[arg(long)]
    builder: Option<Builder>,
    /// Only this hull (default: both)
    #[arg(long)]
    hull: Option<HullKind>,
    /// Builds per configuration; the median time is reported
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=50))]
    builds: u32,
    /// Worker threads for "all threads" figures and builds (default: all cores)
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    threads: Option<u32>,
    /// What is traced: the 8-wide hierarchy made from each build (its collapse is part of
    /// the build time), or the binary hierarchy itself
    #[arg(long, default_value = "wide")]
    traversal: Traversal,
    #[command(flatten)]
    tuning: crate::Tuning,
}

/// Which form of a hierarchy `bench` traces.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Traversal {
    /// 8-wide nodes sharing one frame, SIMD child tests, SAH leaves (the default).
    Wide,
    /// The binary hierarchy, one triangle per leaf.
    Binary,
}

impl Traversal {
    /// How the table's header names it.
    pub fn name(self) -> String {
        match self {
            Traversal::Wide => format!("{}-wide", oabvh::layout::WIDTH),
            Traversal::Binary => "binary".into(),
        }
    }

    /// The JSON `traversal` value: `wide8` or `binary`.
    pub fn json_name(self) -> String {
        match self {
            Traversal::Wide => format!("wide{}", oabvh::layout::WIDTH),
            Traversal::Binary => "binary".into(),
        }
    }
}

/// The structure a set is traced through.
enum Tracer<'a> {
    Binary(&'a Bvh),
    Wide(&'a WideBvh),
}

impl Tracer<'_> {
    #[inline]
    fn intersect(&self, r: &Ray) -> Option<Hit> {
        match self {
            Tracer::Binary(b) => b.intersect(r),
            Tracer::Wide(w) => w.intersect(r),
        }
    }
    fn intersect_with(&self, r: &Ray, c: &mut Counters) -> Option<Hit> {
        match self {
            Tracer::Binary(b) => b.intersect_with(r, TraceOptions::default(), c),
            Tracer::Wide(w) => w.intersect_with(r, c),
        }
    }
}

struct SetResult {
    count: usize,
    counters: Counters,
    mrays_1: f64,
    mrays_all: f64,
}

/// The best rate of repeated passes (at least one, and at least a quarter second in all),
/// so short sets on a noisy machine still give a stable figure.
fn best_rate(rays: usize, mut pass: impl FnMut()) -> f64 {
    let start = Instant::now();
    let mut best = f64::INFINITY;
    loop {
        let t = Instant::now();
        pass();
        best = best.min(t.elapsed().as_secs_f64());
        if start.elapsed().as_secs_f64() > 0.25 {
            break;
        }
    }
    rays as f64 / best.max(1e-9) / 1e6
}

fn trace_set(bvh: &Tracer, rays: &[Ray]) -> SetResult {
    // Counted once; timed without counters, as a user would trace.
    let mut counters = Counters::default();
    for r in rays {
        bvh.intersect_with(r, &mut counters);
    }
    let mrays_1 = best_rate(rays.len(), || {
        for r in rays {
            std::hint::black_box(bvh.intersect(r));
        }
    });
    let mrays_all = best_rate(rays.len(), || {
        let hits = rays
            .par_iter()
            .filter(|r| bvh.intersect(r).is_some())
            .count();
        std::hint::black_box(hits);
    });
    SetResult {
        count: rays.len(),
        counters,
        mrays_1,
        mrays_all,
    }
}

/// Runs `oabvh bench`.
pub fn cmd_bench(a: BenchArgs) -> Result<(), String> {
    let threads = set_threads(a.threads)?;
    let mut out = Vec::new();
    if !a.json {
        let o = a.tuning.options(None, None);
        println!(
            "Standard ray sets at {0}x{0}, {1} traversal, {2} preset: PLOC radius {3}, top split {4}, reinsertion {5}, clustering by {6}, SBVH split budget {7}; tests = node + triangle tests per ray; Mrays/s on 1 / {threads} threads",
            a.res,
            a.traversal.name(),
            a.tuning.preset,
            o.ploc.radius,
            o.top_split.fraction,
            o.top_split.reinsert,
            o.ploc.cluster_by,
            o.sbvh.split_budget,
        );
        println!();
        println!("| mesh | triangles | builder+hull | build ms | SAH cost | memory MB | set | rays | node tests | tri tests | Mrays/s 1 thread | Mrays/s {threads} threads |");
        println!("|---|---:|---|---:|---:|---:|---|---:|---:|---:|---:|---:|");
    }
    for path in &a.meshes {
        let mesh = load_mesh(path)?;
        let name = path.display().to_string();
        let builders: Vec<Builder> = match a.builder {
            Some(b) => vec![b],
            None => Builder::ALL.to_vec(),
        };
        let hulls: Vec<HullKind> = match a.hull {
            Some(h) => vec![h],
            None => vec![HullKind::Obb, HullKind::Aabb],
        };
        let mut sets: Option<Vec<(&str, Vec<Ray>)>> = None;
        for &builder in &builders {
            for &hull in &hulls {
                let opts = a.tuning.options(Some(builder), Some(hull));
                if builder == Builder::Reference
                    && a.builder.is_none()
                    && mesh.triangles.len() > opts.reference.max_triangles
                {
                    continue;
                }
                let mut times = Vec::new();
                let mut wide_times = Vec::new();
                let mut built = None;
                for _ in 0..a.builds {
                    let t = Instant::now();
                    let bvh = build(&mesh, &opts).map_err(|e| format!("{name}: {e}"))?;
                    let binary_ms = t.elapsed().as_secs_f64() * 1e3;
                    let wide = match a.traversal {
                        Traversal::Wide => {
                            Some(WideBvh::from_bvh(&bvh).map_err(|e| format!("{name}: {e}"))?)
                        }
                        Traversal::Binary => None,
                    };
                    times.push(t.elapsed().as_secs_f64() * 1e3);
                    wide_times.push(t.elapsed().as_secs_f64() * 1e3 - binary_ms);
                    built = Some((bvh, wide));
                }
                times.sort_by(f64::total_cmp);
                wide_times.sort_by(f64::total_cmp);
                let build_ms = times[times.len() / 2];
                let collapse_ms = wide_times[wide_times.len() / 2];
                let (bvh, wide) = built.expect("at least one build");
                let tracer = match &wide {
                    Some(w) => Tracer::Wide(w),
                    None => Tracer::Binary(&bvh),
                };
                let stats = bvh.stats();
                // What is traced holds its own copies of the triangles, so this is all
                // it needs beyond the mesh.
                let memory_bytes = match &wide {
                    Some(w) => w.stats().bytes,
                    None => stats.bytes,
                };
                // The ray sets are exact (hits equal brute force), so they are made once
                // per mesh, with the first hierarchy.
                let sets = sets.get_or_insert_with(|| {
                    RAY_SETS
                        .iter()
                        .map(|&s| (s, standard_rays(s, &mesh, &bvh, a.res).expect("known set")))
                        .collect()
                });
                let mut rays = Map::new();
                for (set, rs) in sets.iter() {
                    let r = trace_set(&tracer, rs);
                    let (nt, tt) = (
                        r.counters.node_tests_per_ray(),
                        r.counters.tri_tests_per_ray(),
                    );
                    if !a.json {
                        println!(
                            "| {name} | {} | {builder}+{hull} | {build_ms:.1} | {:.2} | {:.2} | {set} | {} | {nt:.2} | {tt:.2} | {:.2} | {:.2} |",
                            stats.triangles, stats.sah_cost, memory_bytes as f64 / 1e6, r.count, r.mrays_1, r.mrays_all
                        );
                    }
                    rays.insert(
                        set.to_string(),
                        json!({
                            "count": r.count,
                            "node_tests_per_ray": nt,
                            "tri_tests_per_ray": tt,
                            "mrays_per_s_1thread": r.mrays_1,
                            "mrays_per_s_all": r.mrays_all,
                        }),
                    );
                }
                let mut row = crate::settings_json(a.tuning.preset, &opts);
                for (k, v) in [
                    ("mesh", json!(name)),
                    ("triangles", json!(stats.triangles)),
                    ("references", json!(stats.references)),
                    ("nodes", json!(stats.nodes)),
                    ("depth", json!(stats.depth)),
                    ("build_ms", json!(build_ms)),
                    ("collapse_ms", json!(collapse_ms)),
                    ("traversal", json!(a.traversal.json_name())),
                    ("sah_cost", json!(stats.sah_cost)),
                    ("memory_bytes", json!(memory_bytes)),
                    ("threads", json!(threads)),
                    ("res", json!(a.res)),
                    ("rays", Value::Object(rays)),
                ] {
                    row.insert(k.into(), v);
                }
                out.push(Value::Object(row));
            }
        }
    }
    if a.json {
        println!("{}", Value::Array(out));
    }
    Ok(())
}
