//! # oabvh-render
//!
//! Seeing a hierarchy: cameras, the visual modes (normals, traversal cost, hulls only,
//! brute force), colour maps with legends, and a multithreaded CPU renderer. The GPU
//! renderer (`oabvh-gpu`) writes the same [`PixelRecord`]s, so both are shaded by the
//! same code here and their images compare pixel by pixel.
//!
//! ```
//! use oabvh::{build, BuildOptions, Builder, HullKind, Mesh};
//! use oabvh_render::{render_cpu, shade, Mode, RenderOptions, Scene};
//!
//! let mesh = Mesh::embedded();
//! let bvh = build(&mesh, &BuildOptions::new(Builder::Ploc, HullKind::Obb)).unwrap();
//! let scene = Scene::new(&mesh, bvh);
//! let opts = RenderOptions::new(&scene, 64, 64, Mode::Normals);
//! let frame = render_cpu(&scene, &opts, None).unwrap();
//! let image = shade(&scene, &opts, &frame);
//! assert_eq!(image.dimensions(), (64, 64));
//! ```

#![warn(missing_docs)]

mod boxes;
mod colormap;
mod cpu;
mod legend;
mod mode;
mod record;
mod scene;
mod shade;

pub use colormap::{colormap_lut, node_colour, BACKGROUND};
pub use cpu::render_cpu;
pub use legend::{draw_legend, draw_text, legend_layout, Legend};
pub use mode::{CostMetric, Mode, RenderOptions};
pub use oabvh::rays::Camera;
pub use record::{Frame, FrameStats, PixelRecord, MISS};
pub use scene::Scene;
pub use shade::{heat_value, legend_for, shade, shade_pixel, shade_with, ShadeParams};

/// Why a render could not be made.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RenderError(pub String);

impl std::fmt::Display for RenderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for RenderError {}

/// Writes an image as PNG, with an error naming the file.
pub fn save_png(image: &image::RgbaImage, path: &std::path::Path) -> Result<(), RenderError> {
    image
        .save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| RenderError(format!("{}: cannot write PNG: {e}", path.display())))
}

pub use image;
pub use image::RgbaImage;
