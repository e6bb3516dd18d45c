//! The 8-wide tracing form's shape in the figures Embree's verbose mode prints for its
//! own builds (`bench/peers --embree-stats`): inner nodes, leaf blocks of four triangles
//! and how full they are, and the SAH cost in Embree's convention — each inner node
//! costs its box's area, each leaf its box's area times its blocks, all over the root's
//! area (a node's box is the union of its children's boxes, in its frame).
//!
//! `cargo run --release -p oabvh --example wide_stats -- MESH BUILDER HULL`
use glam::Vec3;
use oabvh::wide::LANES;
use oabvh::*;

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let mesh = Mesh::load(&a[0]).unwrap_or_else(|e| panic!("{e}"));
    let opts = BuildOptions::new(a[1].parse().unwrap(), a[2].parse().unwrap());
    let bvh = build(&mesh, &opts).unwrap();
    let w = WideBvh::from_bvh(&bvh).unwrap();
    let area = |lo: Vec3, hi: Vec3| {
        let d = (hi - lo).max(Vec3::ZERO);
        (d.x * d.y + d.y * d.z + d.z * d.x) as f64
    };
    let (mut inner, mut leaves, mut blocks, mut tris) = (0.0, 0.0, 0usize, 0usize);
    let mut root = 0.0;
    for (i, n) in w.nodes.iter().enumerate() {
        let mut lo = Vec3::INFINITY;
        let mut hi = Vec3::NEG_INFINITY;
        for c in 0..n.len as usize {
            let (l, h) = n.child_bounds(c);
            lo = lo.min(l);
            hi = hi.max(h);
            if let Err((_, count)) = n.child(c) {
                let b = count.div_ceil(LANES as u32) as usize;
                leaves += area(l, h) * b as f64;
                blocks += b;
                tris += count as usize;
            }
        }
        if i == 0 {
            root = area(lo, hi);
        }
        inner += area(lo, hi);
    }
    let stats = w.stats();
    println!(
        "{} {}+{}: {} inner nodes ({:.1} children each, {} rotated), {blocks} leaf blocks \
         ({:.1} % filled); SAH (Embree's convention) {:.3} = inner {:.3} + leaves {:.3}",
        a[0],
        a[1],
        a[2],
        w.nodes.len(),
        stats.mean_children,
        stats.rotated_nodes,
        100.0 * tris as f64 / (LANES * blocks) as f64,
        (inner + leaves) / root,
        inner / root,
        leaves / root
    );
}
