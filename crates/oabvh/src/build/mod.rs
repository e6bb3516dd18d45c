//! Builders. All produce the same flat [`Bvh`]: one triangle per leaf, nodes
//! depth first, hulls of the requested kind.

mod binned;
mod block_split;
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

pub use options::{BuildOptions, Builder, ClusterBy, Progress};

use crate::bvh::{Bvh, HullKind, Hulls};
use crate::mesh::Mesh;
use fit::{AabbFitter, Fitter, ObbFitter};
use glam::Vec3;
use std::fmt;

/// Why a build was refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BuildError(pub String);

impl fmt::Display for BuildError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BuildError {}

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
        Builder::Ploc => block_split::ploc_tree(f, tris, opts).flatten(tris, None, wrap),
        Builder::Reference => reference::build(f, tris, opts).flatten(tris, None, wrap),
        Builder::Sah => sah::build(f, tris, opts, wrap),
        Builder::Lbvh => lbvh::build(f, tris, opts, wrap),
    };
    opts.report(1.0);
    bvh
}

/// Builds a hierarchy over `mesh` with `opts`. Runs on the current rayon thread pool.
pub fn build(mesh: &Mesh, opts: &BuildOptions) -> Result<Bvh, BuildError> {
    if mesh.is_empty() {
        return Err(BuildError(format!(
            "{}: the mesh has no triangles",
            mesh.name
        )));
    }
    if opts.builder == Builder::Reference && mesh.len() > opts.reference_max_triangles {
        return Err(BuildError(format!(
            "{}: the reference builder is quadratic per round and accepts at most {} triangles; this mesh has {} (use --builder ploc)",
            mesh.name,
            opts.reference_max_triangles,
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
            if opts.ploc_cluster == ClusterBy::Aabb
                && matches!(opts.builder, Builder::Ploc | Builder::Reference) =>
        {
            // Clustered by axis aligned boxes, then every hull fitted as an oriented box.
            let tree = match opts.builder {
                Builder::Reference => reference::build(&AabbFitter, &tris, opts),
                _ => block_split::ploc_tree(&AabbFitter, &tris, opts),
            };
            let oriented = tree.refit(&ObbFitter::for_mesh(&tris, opts.obb_keep_aabb_ratio), &tris);
            opts.report(1.0);
            oriented.flatten(&tris, None, Hulls::Obb)
        }
        HullKind::Obb => run(
            &ObbFitter::for_mesh(&tris, opts.obb_keep_aabb_ratio),
            &tris,
            opts,
            Hulls::Obb,
        ),
    })
}
