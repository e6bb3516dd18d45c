//! Sets `cfg(no_shared_meshes)` when the shared third-party meshes are absent, so that
//! the integration tests that read them are reported as ignored (with the reason) by
//! `#[cfg_attr(no_shared_meshes, ignore = "…")]` rather than passing without testing.
//! `OABVH_REQUIRE_MESHES=1` never sets it: those tests then run, and fail where the
//! meshes are missing. The library itself reads no cfg from here.
//!
//! The folder is `$OABVH_MESHES`, else `../shared/meshes` beside the repository, the
//! same one the tests' `meshes_dir` reads (a relative `$OABVH_MESHES` is taken from this
//! crate's folder, where cargo runs both this script and the tests).

use std::path::{Path, PathBuf};

fn main() {
    println!("cargo::rustc-check-cfg=cfg(no_shared_meshes)");
    println!("cargo::rerun-if-changed=build.rs");
    println!("cargo::rerun-if-env-changed=OABVH_MESHES");
    println!("cargo::rerun-if-env-changed=OABVH_REQUIRE_MESHES");
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap());
    let dir = match std::env::var_os("OABVH_MESHES") {
        Some(p) => manifest.join(p),
        None => manifest.join("../../../shared/meshes"),
    };
    if dir.is_dir() {
        // Cargo scans a watched folder recursively and reruns this script when the folder
        // goes (a missing path is always stale).
        println!("cargo::rerun-if-changed={}", dir.display());
        return;
    }
    // Watching the missing folder itself would rerun this script, and so rebuild every
    // crate, on every build. Its parent's scan sees the folder appear; a parent that is the
    // root or holds this crate (and so the target folder) changes all the time and is not
    // watched: there the folder's appearance needs OABVH_MESHES set anew or this file
    // touched.
    if let Some(parent) = dir.parent().filter(|p| watchable(p, &manifest)) {
        println!("cargo::rerun-if-changed={}", parent.display());
    }
    if std::env::var("OABVH_REQUIRE_MESHES").as_deref() != Ok("1") {
        println!("cargo::rustc-cfg=no_shared_meshes");
    }
}

fn watchable(parent: &Path, manifest: &Path) -> bool {
    let (Ok(parent), Ok(manifest)) = (parent.canonicalize(), manifest.canonicalize()) else {
        return false;
    };
    parent.parent().is_some() && !manifest.starts_with(&parent)
}
