//! # oabvh-gpu
//!
//! The hierarchy traced on the GPU: a validated [`oabvh::Bvh`] uploaded to storage buffers
//! ([`GpuScene`]), one WGSL compute thread per pixel running the library's traversal
//! (`shaders/trace.wgsl`), and a shade pass (`shaders/shade.wgsl`) that turns the pixels'
//! records into colours exactly as `oabvh-render` does on the CPU.
//!
//! ```no_run
//! use oabvh::{build, BuildOptions, Builder, HullKind, Mesh};
//! use oabvh_render::{shade, Mode, RenderOptions, Scene};
//!
//! let mesh = Mesh::embedded();
//! let scene = Scene::new(&mesh, build(&mesh, &BuildOptions::new(Builder::Ploc, HullKind::Obb)).unwrap());
//! let gpu = oabvh_gpu::Gpu::new().expect("a GPU adapter");
//! let gscene = oabvh_gpu::GpuScene::upload(&gpu, &scene, "teapot").unwrap();
//! let opts = RenderOptions::new(&scene, 256, 256, Mode::Normals);
//! let frame = oabvh_gpu::render_gpu(&gpu, &gscene, &scene, &opts).unwrap();
//! shade(&scene, &opts, &frame).save("teapot.png").unwrap();
//! ```

#![warn(missing_docs)]

mod context;
mod layout;
mod tracer;

pub use context::{Gpu, GpuError};
pub use layout::{GpuScene, AABB_NODE_BYTES, MAX_STACK, OBB_NODE_BYTES};
pub use tracer::{render_gpu, shade_gpu, FrameTotals, Tracer};
