//! Save a built hierarchy to an `.oabvh` file and load it back, so a program can skip the
//! build next time.
//!
//! `cargo run --release -p oabvh --example save_and_load` (on the embedded Utah teapot;
//! add `-- MESH` for an `.obj` or `.ply` file).
//!
//! Loading validates the file (links, and every hull holding its triangles) before
//! anything is traced: the example shows a damaged file refused, checks that the loaded
//! hierarchy answers as the built one does, and removes the file.

use oabvh::glam::Vec3;
use oabvh::rays::random_rays;
use oabvh::{io, BuildOptions, Mesh, WideBvh};

fn main() -> Result<(), oabvh::Error> {
    let mesh = match std::env::args().nth(1) {
        Some(path) => Mesh::load(path)?,
        None => Mesh::embedded(),
    };
    let built = oabvh::build(&mesh, &BuildOptions::balanced())?;

    let path = std::env::temp_dir().join(format!("oabvh-example-{}.oabvh", std::process::id()));
    io::save(&built, &path)?;
    let loaded = io::load(&path);
    let size = std::fs::metadata(&path).map_or(0, |m| m.len());
    std::fs::remove_file(&path).ok();
    let loaded = loaded?;
    println!(
        "{}: saved {} nodes to {} ({} KiB), loaded and validated",
        mesh.name,
        built.nodes.len(),
        path.display(),
        size / 1024
    );

    // Saving the loaded hierarchy gives the same bytes: nothing was lost.
    assert_eq!(io::to_bytes(&loaded), io::to_bytes(&built));

    // The same answers, from the binary hierarchies and from wide forms made of each.
    let rays = random_rays(&mesh, 10_000, 1);
    let (wide_built, wide_loaded) = (WideBvh::from_bvh(&built)?, WideBvh::from_bvh(&loaded)?);
    let mut hits = 0;
    for ray in &rays {
        let hit = built.intersect(ray);
        assert_eq!(loaded.intersect(ray), hit);
        assert_eq!(wide_loaded.intersect(ray), wide_built.intersect(ray));
        assert_eq!(wide_loaded.intersect(ray), hit);
        hits += usize::from(hit.is_some());
    }
    println!(
        "{} random rays, {hits} hits: the same answers before and after",
        rays.len()
    );

    // A file cut short, or one whose hulls no longer hold its triangles, is refused.
    let bytes = io::to_bytes(&built);
    let short = io::from_bytes("cut.oabvh", &bytes[..bytes.len() - 4]);
    println!(
        "a file cut short: {}",
        short.expect_err("a short file is refused")
    );
    let mut moved = built.clone();
    moved.triangles[0] = [Vec3::splat(1e6); 3];
    let moved = io::from_bytes("moved.oabvh", &io::to_bytes(&moved));
    println!(
        "a triangle moved out of its hulls: {}",
        moved.expect_err("refused")
    );
    Ok(())
}
