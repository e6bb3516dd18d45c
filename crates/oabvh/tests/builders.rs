//! Builder options and refusals.

use oabvh::mesh::{corrugated_roof, random_soup, RoofParams};
use oabvh::{build, BuildOptions, Builder, HullKind, Mesh};
use std::sync::{Arc, Mutex};

#[test]
fn reference_refuses_large_meshes_clearly() {
    let m = random_soup(100, 1, 1.0, 0.1);
    let opts = BuildOptions {
        reference_max_triangles: 50,
        ..BuildOptions::new(Builder::Reference, HullKind::Obb)
    };
    let e = build(&m, &opts).unwrap_err().to_string();
    assert!(
        e.contains("at most 50") && e.contains("100") && e.contains("--builder ploc"),
        "{e}"
    );
}

#[test]
fn empty_mesh_is_refused() {
    let e = build(&Mesh::default(), &BuildOptions::default()).unwrap_err();
    assert!(e.to_string().contains("no triangles"), "{e}");
}

#[test]
fn single_triangle_mesh_builds_for_every_builder() {
    let m = random_soup(1, 2, 1.0, 0.5);
    for b in [Builder::Ploc, Builder::Reference, Builder::Sah] {
        for h in [HullKind::Obb, HullKind::Aabb] {
            let bvh = build(&m, &BuildOptions::new(b, h)).unwrap();
            bvh.validate(&m).unwrap();
            assert_eq!(bvh.nodes.len(), 1);
        }
    }
}

#[test]
fn identical_triangles_build_balanced_valid_trees() {
    // All centroids coincide: Morton codes and SAH bins cannot separate them.
    let t = [
        oabvh::glam::Vec3::ZERO,
        oabvh::glam::Vec3::X,
        oabvh::glam::Vec3::Y,
    ];
    let m = Mesh::new("same", t.to_vec(), vec![[0, 1, 2]; 3000]).unwrap();
    for b in [Builder::Ploc, Builder::Sah, Builder::Reference] {
        let bvh = build(&m, &BuildOptions::new(b, HullKind::Obb)).unwrap();
        bvh.validate(&m).unwrap();
        let depth = bvh.stats().depth;
        assert!(depth <= 64, "{b}: depth {depth}");
    }
}

#[test]
fn progress_is_reported_in_order_and_ends_at_one() {
    let m = corrugated_roof(RoofParams::default());
    for b in [Builder::Ploc, Builder::Sah, Builder::Reference] {
        let seen = Arc::new(Mutex::new(Vec::new()));
        let s = seen.clone();
        let opts = BuildOptions {
            progress: Some(Arc::new(move |f| s.lock().unwrap().push(f))),
            ..BuildOptions::new(b, HullKind::Aabb)
        };
        build(&m, &opts).unwrap();
        let v = seen.lock().unwrap();
        assert_eq!(v.last(), Some(&1.0), "{b}");
        if b != Builder::Sah {
            // Clustering reports once per round, as the cluster count falls.
            assert!(
                v.len() > 3 && v.windows(2).all(|w| w[0] <= w[1]),
                "{b}: {v:?}"
            );
        }
        assert!(v.iter().all(|f| (0.0..=1.0).contains(f)));
    }
}
