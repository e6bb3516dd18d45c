//! Render a hierarchy to images on the CPU with `oabvh-render`: a normals image (what the
//! mesh looks like) and a cost image (a heat map of the tests each ray made), written as
//! PNG files to the temporary directory.
//!
//! `cargo run --release -p oabvh --example render_image` (on the embedded Utah teapot;
//! add `-- MESH` for an `.obj` or `.ply` file).
//!
//! Each pixel's record holds the closest hit the renderer found: the example checks it
//! against tracing the pixel's ray itself.

use oabvh::{BuildOptions, Mesh};
use oabvh_render::{render_cpu, save_png, shade, Mode, RenderOptions, Scene, MISS};

const SIZE: u32 = 384;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mesh = match std::env::args().nth(1) {
        Some(path) => Mesh::load(path)?,
        None => Mesh::embedded(),
    };
    let bvh = oabvh::build(&mesh, &BuildOptions::balanced())?;
    let scene = Scene::new(&mesh, bvh);

    for mode in [Mode::Normals, Mode::Cost] {
        // The standard `primary` camera, the whole hierarchy, a legend on the cost image.
        let opts = RenderOptions::new(&scene, SIZE, SIZE, mode);
        let frame = render_cpu(&scene, &opts, None)?;
        let image = shade(&scene, &opts, &frame);
        let path = std::env::temp_dir().join(format!("oabvh-example-{mode}.png"));
        save_png(&image, &path)?;

        let mut hits = 0;
        for y in 0..SIZE {
            for x in 0..SIZE {
                let rec = frame.at(x, y);
                let hit = scene.bvh.intersect(&opts.camera.ray(x, y, SIZE, SIZE));
                assert_eq!(rec.prim, hit.map_or(MISS, |h| h.prim), "pixel ({x}, {y})");
                hits += usize::from(hit.is_some());
            }
        }
        println!(
            "{:>7}: {} ({SIZE}×{SIZE}, {:.1} % of pixels on the mesh, {:.1} tests per ray, {:.1} ms)",
            mode.name(),
            path.display(),
            100.0 * hits as f64 / (SIZE * SIZE) as f64,
            frame.stats.tests_per_ray(),
            frame.stats.elapsed.as_secs_f64() * 1e3
        );
    }
    Ok(())
}
