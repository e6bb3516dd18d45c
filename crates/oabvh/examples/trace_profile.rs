//! Traces one standard ray set through the default hierarchy's wide form, for profilers:
//! `valgrind --tool=callgrind --toggle-collect='*trace_all*'
//! target/release/examples/trace_profile MESH SET RES` (MESH a file or `roof`; SET `primary`, `inside` or
//! `diffuse`; RES 64 unless given); a fourth argument, PASSES, times that many passes and
//! prints the median and best speed.
use oabvh::rays::standard_rays;
use oabvh::{build, BuildOptions, Mesh, Ray, WideBvh};

#[inline(never)]
fn trace_all(w: &WideBvh, rays: &[Ray]) -> usize {
    rays.iter().filter(|r| w.intersect(r).is_some()).count()
}

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    // "roof": the generated corrugated roof (thin slanted strips).
    let mesh = if a[0] == "roof" {
        oabvh::mesh::corrugated_roof(Default::default())
    } else {
        Mesh::load(&a[0]).unwrap_or_else(|e| panic!("{e}"))
    };
    let set = a.get(1).map_or("diffuse", |s| s.as_str());
    let res: u32 = a.get(2).map_or(64, |r| r.parse().unwrap());
    let b = build(&mesh, &BuildOptions::default()).unwrap();
    let w = WideBvh::new(&b, &Default::default()).unwrap();
    let rays = standard_rays(set, &mesh, &b, res).unwrap();
    let passes: usize = a.get(3).map_or(1, |r| r.parse().unwrap());
    let mut speeds = Vec::new();
    let mut hits = 0;
    for _ in 0..passes {
        let t = std::time::Instant::now();
        hits = trace_all(&w, &rays);
        speeds.push(rays.len() as f64 / t.elapsed().as_secs_f64() / 1e6);
    }
    speeds.sort_by(f64::total_cmp);
    println!(
        "{} rays, {hits} hits; Mrays/s median {:.3}, best {:.3}",
        rays.len(),
        speeds[speeds.len() / 2],
        speeds[speeds.len() - 1]
    );
}
