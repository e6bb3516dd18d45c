//! The exact agglomerative builder (after Walter et al. 2008), the quality reference for
//! PLOC's greedy clustering: every loose cluster picks, among all others, the partner
//! whose merged hull has the least surface area; mutual pairs merge; repeat until one
//! root is left. Quadratic per round.

use super::cluster::{cluster, Search};
use super::fit::Fitter;
use super::tree::BuildTree;
use super::BuildOptions;
use glam::Vec3;

pub(crate) fn build<F: Fitter>(
    f: &F,
    tris: &[[Vec3; 3]],
    opts: &BuildOptions,
) -> BuildTree<F::Hull> {
    cluster(f, tris, (0..tris.len() as u32).collect(), Search::All, opts)
}
