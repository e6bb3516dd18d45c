//! PLOC (Meister and Bittner 2018): clusters start in Morton order of their centroids and
//! each looks for its partner among the `radius` clusters on either side; the order is
//! kept as clusters merge, so the search stays local and every step runs in parallel.

use super::cluster::{cluster, Search};
use super::fit::Fitter;
use super::tree::BuildTree;
use super::BuildOptions;
use glam::Vec3;
use rayon::prelude::*;

pub(crate) fn build<F: Fitter>(
    f: &F,
    tris: &[[Vec3; 3]],
    opts: &BuildOptions,
) -> BuildTree<F::Hull> {
    let mut centroids: Vec<Vec3> = crate::memory::huge_vec(tris.len());
    tris.par_iter()
        .map(|t| (t[0] + t[1] + t[2]) / 3.0)
        .collect_into_vec(&mut centroids);
    let order = super::morton::sorted_order(&centroids);
    cluster(
        f,
        tris,
        order,
        Search::Window(opts.ploc.radius.max(1)),
        opts,
    )
}
