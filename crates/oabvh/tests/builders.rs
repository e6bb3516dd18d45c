//! Builder options and refusals.

use oabvh::build::ClusterBy;
use oabvh::mesh::{corrugated_roof, random_soup, RoofParams};
use oabvh::{build, BuildOptions, Builder, HullKind, Mesh};
use std::sync::{Arc, Mutex};

mod common;
use common::room;

#[test]
fn reference_refuses_large_meshes_clearly() {
    let m = random_soup(100, 1, 1.0, 0.1);
    let opts = {
        let mut o = BuildOptions::new(Builder::Reference, HullKind::Obb);
        o.reference.max_triangles = 50;
        o
    };
    let e = build(&m, &opts).unwrap_err();
    assert!(matches!(e, oabvh::Error::Unsupported(_)), "{e:?}");
    let e = e.to_string();
    assert!(
        e.contains("at most 50") && e.contains("100") && !e.contains("--"),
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
    for b in Builder::ALL {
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
    for b in Builder::ALL {
        let bvh = build(&m, &BuildOptions::new(b, HullKind::Obb)).unwrap();
        bvh.validate(&m).unwrap();
        let depth = bvh.stats().depth;
        assert!(depth <= 64, "{b}: depth {depth}");
    }
}

#[test]
fn progress_is_reported_in_order_and_ends_at_one() {
    let m = corrugated_roof(RoofParams::default());
    for b in Builder::ALL {
        let seen = Arc::new(Mutex::new(Vec::new()));
        let s = seen.clone();
        let opts = BuildOptions::new(b, HullKind::Aabb)
            .with_progress(Arc::new(move |f| s.lock().unwrap().push(f)));
        build(&m, &opts).unwrap();
        let v = seen.lock().unwrap();
        assert_eq!(v.last(), Some(&1.0), "{b}");
        if b == Builder::Ploc || b == Builder::Reference {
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
        build(&m, &{
            let mut o = BuildOptions::new(Builder::Reference, HullKind::Obb);
            o.top_split.fraction = f;
            o
        })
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
            let opts = {
                let mut o = BuildOptions::new(Builder::Ploc, hull);
                o.top_split.fraction = f;
                o
            };
            diffuse_tests(m, &opts)
        };
        let (split, clustered) = (
            tests(BuildOptions::default().top_split.fraction),
            tests(0.0),
        );
        let said = format!(
            "{} {hull}: {split:.1} tests per ray with the top split, {clustered:.1} without",
            m.name
        );
        assert!(split < clustered, "{said}");
        eprintln!("{said}");
    }
}

/// Diffuse node + triangle tests per ray of the wide form built with `opts`.
fn diffuse_tests(m: &Mesh, opts: &BuildOptions) -> f64 {
    use oabvh::rays::standard_rays;
    use oabvh::{Counters, WideBvh};
    let bvh = build(m, opts).unwrap();
    let rays = standard_rays("diffuse", m, &bvh, 64).unwrap();
    let w = WideBvh::from_bvh(&bvh).unwrap();
    let mut c = Counters::default();
    for r in &rays {
        w.intersect_with(r, &mut c);
    }
    (c.node_tests + c.tri_tests) as f64 / c.rays as f64
}

/// Spatial splits cut the room's large triangles, within the budget, and then need fewer
/// tests per ray than the same build without them, for both hulls; on the roof, whose
/// long slanted strips its hulls already fit, they cut nothing.
#[test]
fn spatial_splits_need_fewer_tests_within_their_budget() {
    let room = room();
    for hull in [HullKind::Obb, HullKind::Aabb] {
        let opts = BuildOptions::new(Builder::Sbvh, hull);
        let bvh = build(&room, &opts).unwrap();
        bvh.validate(&room).unwrap();
        let s = bvh.stats();
        assert_eq!(s.triangles, room.len());
        let budget = (room.len() as f32 * opts.sbvh.split_budget) as usize;
        assert!(
            s.references > s.triangles && s.references <= s.triangles + budget,
            "{hull}: {} pieces of {} triangles",
            s.references,
            s.triangles
        );
        let none = {
            let mut o = opts.clone();
            o.sbvh.split_budget = 0.0;
            o
        };
        assert!(build(&room, &none).unwrap().pieces.is_empty());
        let (split, whole) = (diffuse_tests(&room, &opts), diffuse_tests(&room, &none));
        let said = format!(
            "room {hull}: {split:.1} tests per ray with spatial splits, {whole:.1} without"
        );
        assert!(split < whole, "{said}");
        eprintln!("{said}");
        let roof = corrugated_roof(RoofParams::default());
        assert!(
            build(&roof, &opts).unwrap().pieces.is_empty(),
            "roof {hull}"
        );
        // The wide form tests each triangle once per leaf, however many of its pieces
        // the leaf's box bounds.
        let w = oabvh::WideBvh::from_bvh(&bvh).unwrap();
        w.validate().unwrap();
        let mut leaves = 0;
        for n in &w.nodes {
            for lane in 0..n.len as usize {
                if let Err((first, count)) = n.child(lane) {
                    let start = first as usize * 4;
                    let ids = &w.prim_ids[start..start + count as usize];
                    let once = ids.iter().enumerate().all(|(k, p)| !ids[..k].contains(p));
                    assert!(once, "{hull}: a leaf repeats a triangle: {ids:?}");
                    leaves += 1;
                }
            }
        }
        assert!(leaves > 0);
    }
}

/// Validation catches pieces that leave their triangle, that no longer cover it, and a
/// split hierarchy that lost its pieces.
#[test]
fn broken_pieces_fail_validation() {
    let room = room();
    let bvh = build(&room, &BuildOptions::new(Builder::Sbvh, HullKind::Aabb)).unwrap();
    bvh.validate(&room).unwrap();
    bvh.validate_self().unwrap();
    let prims = &bvh.prim_ids;
    // Two slots holding pieces of one triangle.
    let (a, b) = (0..prims.len())
        .find_map(|a| {
            (a + 1..prims.len())
                .find(|&b| prims[b] == prims[a])
                .map(|b| (a, b))
        })
        .expect("a cut triangle");
    let fails = |broken: &oabvh::Bvh, with_mesh: &str, alone: &str| {
        let e = broken.validate(&room).expect_err(with_mesh).to_string();
        assert!(e.contains(with_mesh), "{e}");
        let e = broken.validate_self().expect_err(alone).to_string();
        assert!(e.contains(alone), "{e}");
    };
    let mut off = bvh.clone();
    let t = off.triangles[a];
    let normal = (t[1] - t[0]).cross(t[2] - t[0]).normalize();
    off.pieces[a][0] += normal;
    fails(&off, "is not on triangle", "is not on triangle");
    let mut twice = bvh.clone();
    twice.pieces[b] = twice.pieces[a];
    fails(&twice, "cover area", "cover area");
    let mut lost = bvh.clone();
    lost.pieces.clear();
    fails(&lost, "triangles stored, mesh has", "repeated");
}

/// `opts` without reinsertion in PLOC's top.
fn no_reinsertion(opts: &BuildOptions) -> BuildOptions {
    let mut o = opts.clone();
    o.top_split.reinsert = 0.0;
    o
}

/// Reinsertion in PLOC's top: valid hierarchies, and with axis aligned boxes never a
/// higher SAH cost (each move lowers the boxes' area or keeps it) on the in-repo meshes.
#[test]
fn reinsertion_lowers_the_cost() {
    let none = no_reinsertion;
    let bunny = common::repo_mesh("bunny-small.obj");
    for m in [&bunny, &room(), &corrugated_roof(RoofParams::default())] {
        for hull in [HullKind::Aabb, HullKind::Obb] {
            let opts = BuildOptions::new(Builder::Ploc, hull);
            assert!(opts.top_split.reinsert > 0.0);
            let with = build(m, &opts).unwrap();
            with.validate(m).unwrap();
            let without = build(m, &none(&opts)).unwrap();
            let (a, b) = (with.sah_cost(), without.sah_cost());
            eprintln!(
                "{} {hull}: SAH cost {a:.2} with reinsertion, {b:.2} without",
                m.name
            );
            if hull == HullKind::Aabb {
                assert!(a <= b * (1.0 + 1e-5), "{} {hull}: {a} > {b}", m.name);
            }
        }
    }
}

/// Reinsertion in PLOC's top on sponza, whose large floor and wall triangles the top
/// places badly: a lower SAH cost and fewer tests per diffuse ray for both hulls.
#[test]
#[cfg_attr(no_shared_meshes, ignore = "needs ../shared/meshes (set OABVH_MESHES)")]
fn reinsertion_lowers_the_cost_on_sponza() {
    let none = no_reinsertion;
    let sponza = common::shared_mesh("sponza.obj");
    for hull in [HullKind::Aabb, HullKind::Obb] {
        let opts = BuildOptions::new(Builder::Ploc, hull);
        let with = build(&sponza, &opts).unwrap();
        with.validate(&sponza).unwrap();
        let without = build(&sponza, &none(&opts)).unwrap();
        let (a, b) = (with.sah_cost(), without.sah_cost());
        assert!(
            a < 0.95 * b,
            "sponza {hull}: SAH cost {a} with, {b} without"
        );
        let (ta, tb) = (
            diffuse_tests(&sponza, &opts),
            diffuse_tests(&sponza, &none(&opts)),
        );
        let said = format!("sponza {hull}: SAH {a:.2} / {b:.2}, {ta:.1} / {tb:.1} tests per diffuse ray with / without reinsertion");
        assert!(ta < tb, "{said}");
        eprintln!("{said}");
    }
}

/// Clustering by axis aligned boxes (`ClusterBy::Aabb`) builds the axis aligned build's
/// tree node for node, with oriented hulls fitted to it: valid (each hull holds its
/// subtree), oriented where that pays (on the roof's thin slanted strips a far lower
/// SAH cost than the boxes'), and another tree than the default's clustering by
/// oriented boxes; PLOC and the reference builder alike.
#[test]
fn clustering_by_boxes_fits_oriented_hulls_to_the_box_tree() {
    let roof = corrugated_roof(RoofParams::default());
    for m in [&Mesh::embedded(), &roof] {
        for builder in [Builder::Ploc, Builder::Reference] {
            let boxes = build(m, &BuildOptions::new(builder, HullKind::Aabb)).unwrap();
            let by_hull = BuildOptions::new(builder, HullKind::Obb);
            let opts = {
                let mut o = by_hull.clone();
                o.ploc.cluster_by = ClusterBy::Aabb;
                o
            };
            let mixed = build(m, &opts).unwrap();
            mixed.validate(m).unwrap();
            let what = format!("{} {builder}", m.name);
            assert_eq!(mixed.hull_kind(), HullKind::Obb, "{what}");
            assert!(mixed.nodes == boxes.nodes, "{what}: another topology");
            assert!(
                mixed.prim_ids == boxes.prim_ids,
                "{what}: another leaf order"
            );
            let oriented = build(m, &by_hull).unwrap();
            assert!(mixed.nodes != oriented.nodes, "{what}: the default's tree");
            let (a, b) = (mixed.sah_cost(), boxes.sah_cost());
            eprintln!("{what}: SAH cost {a:.2} oriented, {b:.2} boxes");
            assert!(a < b, "{what}: {a} ≥ {b}");
            if m.name == roof.name {
                assert!(a < 0.5 * b, "{what}: {a} against {b}");
            }
        }
    }
}

/// A hierarchy's bytes: with one triangle per leaf and no split triangles, 2n − 1 nodes
/// (8 bytes each) with as many hulls, and n triangle numbers and triangles (4 + 36
/// bytes); the wide form's at least the corners and number of every triangle.
#[test]
fn stats_count_the_bytes_of_every_array() {
    use std::mem::size_of;
    let m = random_soup(500, 3, 1.0, 0.2);
    for (hull, hull_bytes) in [
        (HullKind::Aabb, size_of::<oabvh::Aabb>()),
        (HullKind::Obb, size_of::<oabvh::Obb>()),
    ] {
        let bvh = build(&m, &BuildOptions::new(Builder::Sah, hull)).unwrap();
        let s = bvh.stats();
        assert_eq!((s.triangles, s.nodes), (500, 999));
        assert_eq!(s.bytes, 999 * (8 + hull_bytes) + 500 * (4 + 36), "{hull}");
        let w = oabvh::WideBvh::from_bvh(&bvh).unwrap().stats();
        assert!(w.bytes >= 500 * 40, "{hull}: {} bytes", w.bytes);
    }
}
