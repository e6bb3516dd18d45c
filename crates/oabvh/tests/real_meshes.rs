//! BVH hits equal brute-force hits on real meshes, for every builder and hull (and the
//! oriented builds clustered by axis aligned boxes), on 100k random rays and on the rays
//! of the SPEC.md cameras.

mod common;
use common::*;
use oabvh::build::ClusterBy;
use oabvh::rays::{random_rays, Camera};
use oabvh::{BuildOptions, Builder, HullKind, Mesh};

fn rays_for(mesh: &Mesh) -> Vec<oabvh::Ray> {
    let mut rays = random_rays(mesh, 100_000, 3);
    let b = mesh.bounds();
    rays.extend(Camera::primary(&b).rays(128, 128));
    rays.extend(Camera::inside(&b).rays(128, 128));
    rays
}

const NO_REFERENCE: [(Builder, HullKind); 8] = [
    (Builder::Ploc, HullKind::Obb),
    (Builder::Ploc, HullKind::Aabb),
    (Builder::Sah, HullKind::Aabb),
    (Builder::Sah, HullKind::Obb),
    (Builder::Sbvh, HullKind::Obb),
    (Builder::Sbvh, HullKind::Aabb),
    (Builder::Lbvh, HullKind::Obb),
    (Builder::Lbvh, HullKind::Aabb),
];

/// `configs`' options, then the clustering builders' oriented builds clustered by axis
/// aligned boxes (`ClusterBy::Aabb`) where `reference` says so, else PLOC's alone.
fn with_box_clustering(configs: &[(Builder, HullKind)], reference: bool) -> Vec<BuildOptions> {
    let mut opts: Vec<BuildOptions> = configs
        .iter()
        .map(|&(b, h)| BuildOptions::new(b, h))
        .collect();
    let clustering: &[Builder] = if reference {
        &[Builder::Ploc, Builder::Reference]
    } else {
        &[Builder::Ploc]
    };
    for &b in clustering {
        opts.push({
            let mut o = BuildOptions::new(b, HullKind::Obb);
            o.ploc.cluster_by = ClusterBy::Aabb;
            o
        });
    }
    opts
}

#[test]
fn teapot_all_builders() {
    let m = repo_mesh("teapot.obj");
    assert_eq!(m.len(), 992);
    check_options_against_brute(&m, &rays_for(&m), &with_box_clustering(&ALL_CONFIGS, true));
}

#[test]
fn small_bunny_all_builders() {
    let m = repo_mesh("bunny-small.obj");
    assert_eq!(m.len(), 3674);
    check_options_against_brute(&m, &rays_for(&m), &with_box_clustering(&ALL_CONFIGS, true));
}

#[test]
#[cfg_attr(no_shared_meshes, ignore = "needs ../shared/meshes (set OABVH_MESHES)")]
fn bunny() {
    let m = shared_mesh("bunny.obj");
    assert_eq!(m.len(), 69_451);
    check_against_brute(&m, &rays_for(&m), &NO_REFERENCE);
}

#[test]
#[cfg_attr(no_shared_meshes, ignore = "needs ../shared/meshes (set OABVH_MESHES)")]
fn sponza() {
    let m = shared_mesh("sponza.obj");
    assert_eq!(m.len(), 66_454);
    check_against_brute(&m, &rays_for(&m), &NO_REFERENCE);
}

#[test]
#[cfg_attr(no_shared_meshes, ignore = "needs ../shared/meshes (set OABVH_MESHES)")]
fn curtains() {
    let m = shared_mesh("curtains.obj");
    assert_eq!(m.len(), 55_115);
    check_options_against_brute(
        &m,
        &rays_for(&m),
        &with_box_clustering(&NO_REFERENCE, false),
    );
}

/// A city whose walls stand at many angles (Sionna RT's Florence).
#[test]
#[cfg_attr(no_shared_meshes, ignore = "needs ../shared/meshes (set OABVH_MESHES)")]
fn florence() {
    let m = shared_mesh("florence.obj");
    assert_eq!(m.len(), 35_373);
    check_against_brute(&m, &rays_for(&m), &NO_REFERENCE);
}

/// The reference builder on a slice of a real architectural mesh, where thin slanted
/// polygons abound: the first 4,000 triangles of sponza.
#[test]
#[cfg_attr(no_shared_meshes, ignore = "needs ../shared/meshes (set OABVH_MESHES)")]
fn sponza_slice_reference() {
    let m = shared_mesh("sponza.obj");
    let tris = m.triangles[..4000].to_vec();
    let slice = Mesh::new("sponza[..4000]", m.positions.clone(), tris).unwrap();
    check_against_brute(
        &slice,
        &rays_for(&slice),
        &[
            (Builder::Reference, HullKind::Obb),
            (Builder::Reference, HullKind::Aabb),
        ],
    );
}
