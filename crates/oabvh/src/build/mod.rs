//! Builders. All produce the same flat [`Bvh`]: one triangle per leaf, nodes
//! depth first, hulls of the requested kind.

mod binned;
mod box_cluster;
mod box_search;
mod cluster;
mod fit;
mod lbvh;
mod morton;
mod options;
mod ploc;
mod reference;
mod reinsert;
mod sah;
mod sbvh;
mod top_down;
mod top_split;
mod tree;

pub use options::{
    BuildOptions, Builder, ClusterBy, PlocConfig, Preset, Progress, ReferenceConfig, SbvhConfig,
    TopSplitConfig,
};

use crate::bvh::{Bvh, HullKind, Hulls};
use crate::error::Error;
use crate::mesh::Mesh;
use fit::{AabbFitter, Fitter, ObbFitter};
use glam::Vec3;

/// An oriented node keeps the axis aligned frame unless an oriented one has at most this
/// fraction of its surface area: a rotated box costs a rotation to test, so it must be
/// clearly smaller (AMD's rule keeps an OBB only where it beats the AABB by about 10 %).
const KEEP_AABB_RATIO: f32 = 0.9;

fn run<F: Fitter>(
    f: &F,
    tris: &[[Vec3; 3]],
    opts: &BuildOptions,
    wrap: fn(Vec<F::Hull>) -> Hulls,
) -> Bvh {
    let bvh = match opts.builder {
        Builder::Sbvh => {
            let (tree, pieces, prims) = sbvh::build(f, tris, opts);
            tree.flatten(tris, Some((&pieces, &prims)), wrap)
        }
        Builder::Ploc => ploc::build(f, tris, opts).flatten(tris, None, wrap),
        Builder::Reference => reference::build(f, tris, opts).flatten(tris, None, wrap),
        Builder::Sah => sah::build(f, tris, opts, wrap),
        Builder::Lbvh => lbvh::build(f, tris, opts, wrap),
    };
    opts.report(1.0);
    bvh
}

/// Builds a hierarchy over `mesh` with `opts`, on the current rayon thread pool. The
/// same mesh and options give the same hierarchy on any number of threads.
///
/// Fails with [`Error::Unsupported`] for an empty mesh, or for the reference builder on
/// a mesh above [`ReferenceConfig::max_triangles`].
pub fn build(mesh: &Mesh, opts: &BuildOptions) -> Result<Bvh, Error> {
    if mesh.is_empty() {
        return Err(Error::Unsupported(format!(
            "{}: the mesh has no triangles",
            mesh.name
        )));
    }
    if opts.builder == Builder::Reference && mesh.len() > opts.reference.max_triangles {
        return Err(Error::Unsupported(format!(
            "{}: the reference builder is quadratic per round and accepts at most {} triangles; this mesh has {} (the PLOC builder has no such limit)",
            mesh.name,
            opts.reference.max_triangles,
            mesh.len()
        )));
    }
    use rayon::prelude::*;
    let mut tris: Vec<[Vec3; 3]> = crate::memory::huge_vec(mesh.len());
    (0..mesh.len())
        .into_par_iter()
        .map(|i| mesh.triangle(i))
        .collect_into_vec(&mut tris);
    Ok(match opts.hull {
        HullKind::Aabb => run(&AabbFitter, &tris, opts, Hulls::Aabb),
        HullKind::Obb
            if opts.ploc.cluster_by == ClusterBy::Aabb
                && matches!(opts.builder, Builder::Ploc | Builder::Reference) =>
        {
            // Clustered by axis aligned boxes, then every hull fitted as an oriented box.
            let tree = match opts.builder {
                Builder::Reference => reference::build(&AabbFitter, &tris, opts),
                _ => ploc::build(&AabbFitter, &tris, opts),
            };
            let oriented = tree.refit(&ObbFitter::for_mesh(&tris, KEEP_AABB_RATIO), &tris);
            opts.report(1.0);
            oriented.flatten(&tris, None, Hulls::Obb)
        }
        HullKind::Obb => run(
            &ObbFitter::for_mesh(&tris, KEEP_AABB_RATIO),
            &tris,
            opts,
            Hulls::Obb,
        ),
    })
}
