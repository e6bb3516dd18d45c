//! # oabvh
//!
//! Bounding volume hierarchies for ray tracing triangle meshes, built bottom-up by
//! agglomerative clustering (PLOC), with oriented bounding boxes (or axis aligned ones) as
//! hulls. Every answer is exact: the closest hit is the brute-force closest hit, the same
//! triangle at the same distance.
//!
//! ```
//! use oabvh::glam::Vec3;
//! use oabvh::{BuildOptions, Mesh, Ray, WideBvh};
//!
//! let mesh = Mesh::embedded(); // the Utah teapot
//! let bvh = oabvh::build(&mesh, &BuildOptions::balanced())?;
//! let wide = WideBvh::from_bvh(&bvh)?; // the 8-wide form the CPU traces fastest
//!
//! let ray = Ray::new(mesh.bounds().center() + Vec3::new(0.0, 0.0, 20.0), Vec3::NEG_Z);
//! let hit = wide.intersect(&ray).expect("the ray meets the teapot");
//! assert_eq!(Some(hit), bvh.intersect(&ray)); // both forms give the same answer
//! println!("triangle {} at t = {}", hit.prim, hit.t);
//! # Ok::<(), oabvh::Error>(())
//! ```
//!
//! - [`Mesh`] loads `.obj` and `.ply` files ([`Mesh::load`]) or takes arrays
//!   ([`Mesh::new`]).
//! - [`build()`] makes a binary [`Bvh`] from [`BuildOptions`]: a preset
//!   ([`BuildOptions::fast`], [`BuildOptions::balanced`], [`BuildOptions::high_quality`]),
//!   a [`HullKind`] and, for experiments, the stage settings in [`build`](mod@build).
//! - [`WideBvh`] is the 8-wide tracing form; both answer [`Bvh::intersect`] and
//!   [`Bvh::occluded`] alike.
//! - [`io`] saves and loads hierarchies and reads ray files; [`rays`] makes the standard
//!   cameras and ray sets.
//! - Every fallible function returns [`Error`].

#![warn(missing_docs)]

pub mod brute;
pub mod build;
mod bvh;
mod cpu;
mod error;
mod geom;
pub mod io;
pub mod layout;
mod memory;
pub mod mesh;
pub mod rays;
mod rng;
#[cfg(feature = "testing")]
pub mod testing;
mod traverse;
mod wide;

pub use build::{build, BuildOptions, Builder, Preset};
pub use bvh::{Bvh, BvhStats, HullKind};
pub use error::{Error, InputError, Location, Result};
pub use geom::{Aabb, Hit, Obb, Ray};
pub use glam;
pub use mesh::Mesh;
pub use traverse::{Counters, TraceOptions};
pub use wide::{WideBvh, WideOptions, WideStats};
