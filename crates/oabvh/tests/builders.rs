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

/// The reference builder clusters to the root whatever `ploc_top_split` says (it is the
/// exact agglomerative clustering the PLOC results are judged by).
#[test]
fn reference_ignores_the_top_split() {
    let m = random_soup(400, 9, 5.0, 0.8);
    let tree = |f: f32| {
        build(
            &m,
            &BuildOptions {
                ploc_top_split: f,
                ..BuildOptions::new(Builder::Reference, HullKind::Obb)
            },
        )
        .unwrap()
    };
    let (a, b) = (tree(0.0), tree(0.5));
    assert_eq!(a.nodes, b.nodes);
    assert_eq!(a.prim_ids, b.prim_ids);
    assert_eq!(a.sah_cost(), b.sah_cost());
}

/// Why the default splits PLOC's top: on the small bunny's and the corrugated roof's
/// diffuse rays its hierarchy needs fewer node and triangle tests than clustering to the
/// root, for both hulls (the figures are deterministic; the README has the comparison on
/// the shared meshes).
#[test]
fn top_split_needs_fewer_tests_than_clustering_to_the_root() {
    use oabvh::rays::standard_rays;
    use oabvh::{Counters, WideBvh};
    let bunny = Mesh::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/bunny-small.obj"
    )))
    .unwrap();
    let roof = corrugated_roof(RoofParams::default());
    for (m, hull) in [&bunny, &roof]
        .into_iter()
        .flat_map(|m| [(m, HullKind::Obb), (m, HullKind::Aabb)])
    {
        let tests = |f: f32| {
            let opts = BuildOptions {
                ploc_top_split: f,
                ..BuildOptions::new(Builder::Ploc, hull)
            };
            let bvh = build(m, &opts).unwrap();
            let rays = standard_rays("diffuse", m, &bvh, 64).unwrap();
            let w = WideBvh::from_bvh(&bvh).unwrap();
            let mut c = Counters::default();
            for r in &rays {
                w.intersect_with(r, &mut c);
            }
            (c.node_tests + c.tri_tests) as f64 / c.rays as f64
        };
        let (split, clustered) = (tests(BuildOptions::default().ploc_top_split), tests(0.0));
        let said = format!(
            "{} {hull}: {split:.1} tests per ray with the top split, {clustered:.1} without",
            m.name
        );
        assert!(split < clustered, "{said}");
        eprintln!("{said}");
    }
}
