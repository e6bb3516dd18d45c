//! Helpers for the project's own tests and benchmarks (feature `testing`): not part of
//! the stable API.

pub use crate::geom::{intersect_triangle, PreparedRay};
pub use crate::rng::Rng;
pub use crate::wide::set_avx;
