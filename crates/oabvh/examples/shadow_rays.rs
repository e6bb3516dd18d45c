//! Shadow rays on all threads: trace the standard `primary` camera's rays through the
//! wide form, then from every hit point ask, with an occlusion query, whether a point
//! light is visible.
//!
//! `cargo run --release -p oabvh --example shadow_rays` (on the embedded Utah teapot;
//! add `-- MESH` for an `.obj` or `.ply` file).
//!
//! An occlusion query stops at the first hit it finds; the example checks that it
//! answers as a closest-hit query would.

use oabvh::glam::Vec3;
use oabvh::rays::Camera;
use oabvh::{BuildOptions, Mesh, Ray, WideBvh};
use rayon::prelude::*;
use std::time::Instant;

const RES: u32 = 512;

fn main() -> Result<(), oabvh::Error> {
    let mesh = match std::env::args().nth(1) {
        Some(path) => Mesh::load(path)?,
        None => Mesh::embedded(),
    };
    let bvh = oabvh::build(&mesh, &BuildOptions::balanced())?;
    let wide = WideBvh::from_bvh(&bvh)?;
    let bounds = mesh.bounds();
    let size = bounds.extent().length();
    let light = bounds.center() + size * Vec3::new(-0.4, 1.0, 0.6);

    // A shadow ray from each point the camera sees, lifted off its triangle.
    let shadow: Vec<Ray> = Camera::primary(&bounds)
        .rays(RES, RES)
        .par_iter()
        .filter_map(|ray| {
            let h = wide.intersect(ray)?;
            let [a, b, c] = mesh.triangle(h.prim as usize);
            let n = (b - a).cross(c - a).normalize_or_zero();
            let n = if n.dot(ray.dir) > 0.0 { -n } else { n };
            let origin = ray.at(h.t) + n * (1e-4 * size);
            // The light is at t = 1: anything before it casts a shadow.
            let mut shadow_ray = Ray::new(origin, light - origin);
            shadow_ray.tmax = 1.0;
            Some(shadow_ray)
        })
        .collect();

    let start = Instant::now();
    let lit = shadow.par_iter().filter(|r| !wide.occluded(r)).count();
    let seconds = start.elapsed().as_secs_f64();

    println!(
        "{}: {} of {} camera rays hit; {lit} of those points are lit ({:.1} %)",
        mesh.name,
        shadow.len(),
        RES * RES,
        100.0 * lit as f64 / shadow.len().max(1) as f64,
    );
    println!(
        "{:.1} million shadow rays per second on {} threads",
        shadow.len() as f64 / seconds / 1e6,
        rayon::current_num_threads()
    );

    let agree = shadow.par_iter().all(|r| {
        wide.occluded(r) == wide.intersect(r).is_some() && wide.occluded(r) == bvh.occluded(r)
    });
    assert!(agree, "occlusion and closest-hit queries disagree");
    println!("occlusion answers agree with closest-hit queries and the binary hierarchy");
    Ok(())
}
