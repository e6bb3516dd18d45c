//! # oabvh
//!
//! Bounding volume hierarchies for ray tracing triangle meshes, built bottom-up by
//! agglomerative clustering, with oriented bounding boxes (or axis aligned ones) as hulls.
//!
//! ```
//! use oabvh::{build, BuildOptions, Builder, HullKind, Mesh, Ray};
//! use glam::Vec3;
//!
//! let mesh = Mesh::embedded(); // the Utah teapot
//! let bvh = build(&mesh, &BuildOptions::new(Builder::Ploc, HullKind::Obb)).unwrap();
//! bvh.validate(&mesh).unwrap();
//! let c = mesh.bounds().center();
//! let hit = bvh.intersect(&Ray::new(c + Vec3::new(0.0, 0.0, 20.0), Vec3::NEG_Z));
//! assert!(hit.is_some());
//! ```

#![warn(missing_docs)]

pub mod brute;
pub mod build;
pub mod bvh;
pub mod error;
pub mod geom;
pub mod io;
mod memory;
pub mod mesh;
pub mod rays;
pub mod rng;
pub mod traverse;
pub mod wide;

pub use brute::brute_force_intersect;
pub use build::{build, BuildError, BuildOptions, Builder, ClusterBy};
pub use bvh::{Bvh, BvhStats, HullKind, Hulls, Node};
pub use error::{InputError, Location};
pub use geom::{Aabb, Hit, Obb, Ray};
pub use glam;
pub use mesh::Mesh;
pub use traverse::{Counters, TraceOptions};
pub use wide::{WideBvh, WideOptions};
