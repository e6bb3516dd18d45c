//! Helpers shared by the integration tests.
#![allow(dead_code)]

use oabvh::brute::brute_force_intersect;
use oabvh::{build, BuildOptions, Builder, Hit, HullKind, Mesh, Ray, WideBvh};
use oabvh::{Counters, TraceOptions};
use rayon::prelude::*;
use std::path::PathBuf;

/// The folder of shared third-party meshes: `$OABVH_MESHES`, else `../shared/meshes`
/// beside the repository.
pub fn meshes_dir() -> PathBuf {
    match std::env::var_os("OABVH_MESHES") {
        Some(p) => PathBuf::from(p),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/meshes"),
    }
}

/// Loads a shared mesh; panics when it is missing. Tests that call this are ignored
/// where the folder is absent: by `#[cfg_attr(no_shared_meshes, ignore = "…")]` (the
/// library crate's build script sets the cfg) or by a harness that looks at run time.
pub fn shared_mesh(name: &str) -> Mesh {
    let path = meshes_dir().join(name);
    if !path.exists() {
        panic!("{} is missing (set OABVH_MESHES)", path.display());
    }
    Mesh::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// A tiny mesh kept in the repository (in the library crate's `assets`; this file is
/// shared by the other crates' tests too).
pub fn repo_mesh(name: &str) -> Mesh {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../oabvh/assets")
        .join(name);
    Mesh::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

pub const ALL_CONFIGS: [(Builder, HullKind); 10] = [
    (Builder::Ploc, HullKind::Obb),
    (Builder::Ploc, HullKind::Aabb),
    (Builder::Sah, HullKind::Aabb),
    (Builder::Sah, HullKind::Obb),
    (Builder::Sbvh, HullKind::Obb),
    (Builder::Sbvh, HullKind::Aabb),
    (Builder::Lbvh, HullKind::Obb),
    (Builder::Lbvh, HullKind::Aabb),
    (Builder::Reference, HullKind::Obb),
    (Builder::Reference, HullKind::Aabb),
];

pub fn brute_hits(mesh: &Mesh, rays: &[Ray]) -> Vec<Option<Hit>> {
    let tris = mesh.prepared_triangles();
    rays.par_iter()
        .map(|r| brute_force_intersect(&tris, r, &mut Counters::default()))
        .collect()
}

/// Builds with every config that applies, validates, and checks closest and any hits of
/// every ray against brute force. Returns how many rays hit.
pub fn check_against_brute(mesh: &Mesh, rays: &[Ray], configs: &[(Builder, HullKind)]) -> usize {
    let opts: Vec<BuildOptions> = configs
        .iter()
        .map(|&(b, h)| BuildOptions::new(b, h))
        .collect();
    check_options_against_brute(mesh, rays, &opts)
}

/// [`check_against_brute`] with full build options.
pub fn check_options_against_brute(mesh: &Mesh, rays: &[Ray], options: &[BuildOptions]) -> usize {
    let truth = brute_hits(mesh, rays);
    let hits = truth.iter().filter(|h| h.is_some()).count();
    assert!(
        hits > rays.len() / 20,
        "{}: too few rays hit ({hits}) for a meaningful test",
        mesh.name
    );
    assert!(
        hits < rays.len(),
        "{}: every ray hit: the misses go untested",
        mesh.name
    );
    for opts in options {
        let (builder, hull) = (opts.builder, opts.hull);
        if builder == Builder::Reference && mesh.len() > opts.reference.max_triangles {
            continue;
        }
        let bvh = build(mesh, opts).unwrap();
        bvh.validate(mesh)
            .unwrap_or_else(|e| panic!("{} {builder}+{hull}: {e}", mesh.name));
        let wide = WideBvh::from_bvh(&bvh).unwrap();
        wide.validate()
            .unwrap_or_else(|e| panic!("{} {builder}+{hull} wide: {e}", mesh.name));
        let bad: Vec<String> = rays
            .par_iter()
            .zip(&truth)
            .enumerate()
            .filter_map(|(i, (r, want))| {
                let mut c = Counters::default();
                let opts = TraceOptions {
                    push_to_origin: i % 2 == 1,
                    ..Default::default()
                };
                let got = bvh.intersect_with(r, opts, &mut c);
                if got != *want {
                    return Some(format!("ray {i} {r:?}: bvh {got:?}, brute {want:?}"));
                }
                let wide_hit = wide.intersect_with(r, &mut c);
                if wide_hit != *want {
                    return Some(format!("ray {i} {r:?}: wide {wide_hit:?}, brute {want:?}"));
                }
                if wide.intersect(r) != *want {
                    return Some(format!("ray {i}: wide uncounted disagrees with {want:?}"));
                }
                if wide.occluded(r) != want.is_some() {
                    return Some(format!("ray {i}: wide occluded disagrees with {want:?}"));
                }
                let any = bvh.any_hit_with(r, opts, &mut c);
                if any.is_some() != want.is_some() {
                    return Some(format!("ray {i}: any-hit {any:?} but closest {want:?}"));
                }
                if let (Some(a), Some(w)) = (any, want) {
                    if !(a.t >= w.t && a.t > r.tmin && a.t < r.tmax) {
                        return Some(format!(
                            "ray {i}: any-hit {a:?} outside ({}, {}) or nearer than {w:?}",
                            r.tmin, r.tmax
                        ));
                    }
                    // Nothing lies strictly before the closest hit.
                    let shadow = Ray { tmax: w.t, ..*r };
                    if bvh.occluded(&shadow) || wide.occluded(&shadow) {
                        return Some(format!("ray {i}: occluded before the closest hit {w:?}"));
                    }
                }
                None
            })
            .collect();
        assert!(
            bad.is_empty(),
            "{} {builder}+{hull} (top split {}): {} of {} rays differ from brute force, first: {}",
            mesh.name,
            opts.top_split.fraction,
            bad.len(),
            rays.len(),
            bad[0]
        );
        eprintln!(
            "{} {builder}+{hull} (top split {}): {} rays ({hits} hits) agree with brute force",
            mesh.name,
            opts.top_split.fraction,
            rays.len()
        );
    }
    hits
}

/// A room of clutter under large walls ([`oabvh::mesh::clutter_room`]): the large
/// triangles over small geometry that spatial splits are for.
pub fn room() -> Mesh {
    oabvh::mesh::clutter_room(3000, 21)
}
