//! The CPU renderer: tiles of 32×32 pixels traced in parallel with rayon.

use crate::boxes::trace_boxes;
use crate::mode::{Mode, RenderOptions};
use crate::record::{Frame, PixelRecord, MISS};
use crate::scene::Scene;
use crate::RenderError;
use oabvh::brute::brute_force_intersect;
use oabvh::{Counters, Ray};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

const TILE: u32 = 32;

/// Traces one pixel's ray in the options' mode.
pub fn trace_pixel(scene: &Scene, opts: &RenderOptions, ray: &Ray) -> PixelRecord {
    match opts.mode {
        Mode::Normals | Mode::Cost => {
            let mut c = Counters::default();
            let hit = scene.bvh.intersect_with(ray, opts.trace, &mut c);
            PixelRecord {
                prim: hit.map_or(MISS, |h| h.prim),
                t: hit.map_or(f32::INFINITY, |h| h.t),
                node_tests: c.node_tests as u32,
                tri_tests: c.tri_tests as u32,
                node_after: c.node_tests_after_hit as u32,
                tri_after: c.tri_tests_after_hit as u32,
                hulls: 0,
                face: 0,
            }
        }
        Mode::Boxes => trace_boxes(&scene.bvh, opts.trace.root, opts.depth, ray),
        Mode::Brute => {
            let n = (opts.brute_triangles as usize).min(scene.mesh_triangles.len());
            let mut c = Counters::default();
            let hit = brute_force_intersect(&scene.mesh_triangles[..n], ray, &mut c);
            PixelRecord {
                prim: hit.map_or(MISS, |h| h.prim),
                t: hit.map_or(f32::INFINITY, |h| h.t),
                tri_tests: c.tri_tests as u32,
                ..PixelRecord::EMPTY
            }
        }
    }
}

/// Traces every pixel of the options' image on the CPU, on rayon's threads, calling
/// `progress` with the fraction done (from any thread) as tiles finish.
pub fn render_cpu(
    scene: &Scene,
    opts: &RenderOptions,
    progress: Option<&(dyn Fn(f32) + Sync)>,
) -> Result<Frame, RenderError> {
    opts.check(scene)?;
    let (w, h) = (opts.width, opts.height);
    let tiles_x = w.div_ceil(TILE);
    let tiles = (tiles_x * h.div_ceil(TILE)) as usize;
    let done = AtomicUsize::new(0);
    let start = Instant::now();
    let traced: Vec<(u32, Vec<PixelRecord>)> = (0..tiles as u32)
        .into_par_iter()
        .map(|t| {
            let (x0, y0) = ((t % tiles_x) * TILE, (t / tiles_x) * TILE);
            let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
            let mut out = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
            for y in y0..y1 {
                for x in x0..x1 {
                    out.push(trace_pixel(scene, opts, &opts.camera.ray(x, y, w, h)));
                }
            }
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(p) = progress {
                p(d as f32 / tiles as f32);
            }
            (t, out)
        })
        .collect();
    let elapsed = start.elapsed();
    let mut records = vec![PixelRecord::EMPTY; (w * h) as usize];
    for (t, out) in traced {
        let (x0, y0) = ((t % tiles_x) * TILE, (t / tiles_x) * TILE);
        let tw = (x0 + TILE).min(w) - x0;
        for (k, rec) in out.into_iter().enumerate() {
            let (x, y) = (x0 + k as u32 % tw, y0 + k as u32 / tw);
            records[(y * w + x) as usize] = rec;
        }
    }
    Ok(Frame::from_records(w, h, records, elapsed))
}
