//! BVH hits equal brute-force hits on generated meshes, for every builder and hull.

mod common;
use common::*;
use oabvh::glam::Vec3;
use oabvh::mesh::{
    box_forest, city, corrugated_roof, machine_parts, random_soup, uv_sphere, RoofParams,
};
use oabvh::rays::{random_rays, Camera};

fn rays_for(mesh: &oabvh::Mesh, n: usize) -> Vec<oabvh::Ray> {
    let mut rays = random_rays(mesh, n, 7);
    let b = mesh.bounds();
    rays.extend(Camera::primary(&b).rays(64, 64));
    rays.extend(Camera::inside(&b).rays(64, 64));
    rays
}

#[test]
fn sphere_matches_brute_force() {
    let m = uv_sphere(40, 60, 2.0, Vec3::new(1.0, -3.0, 0.5));
    check_against_brute(&m, &rays_for(&m, 100_000), &ALL_CONFIGS);
}

#[test]
fn random_soup_matches_brute_force() {
    let m = random_soup(3000, 11, 10.0, 1.5);
    check_against_brute(&m, &rays_for(&m, 100_000), &ALL_CONFIGS);
}

#[test]
fn corrugated_roof_matches_brute_force() {
    let m = corrugated_roof(RoofParams::default());
    check_against_brute(&m, &rays_for(&m, 100_000), &ALL_CONFIGS);
}

#[test]
fn city_matches_brute_force() {
    let m = city(400, 3);
    check_against_brute(&m, &rays_for(&m, 60_000), &ALL_CONFIGS);
}

#[test]
fn box_forest_matches_brute_force() {
    let m = box_forest(1500, 4);
    check_against_brute(&m, &rays_for(&m, 60_000), &ALL_CONFIGS);
}

#[test]
fn machine_parts_match_brute_force() {
    let m = machine_parts(40, 5);
    check_against_brute(&m, &rays_for(&m, 60_000), &ALL_CONFIGS);
}

/// The city holds every building asked for, 10 to 40 triangles apiece on average, over a
/// ground of four triangles that reach past every building; the other scenes hold what their
/// documents say. All are the same for the same seed and differ for another.
#[test]
fn generated_scenes_hold_what_they_promise() {
    let c = city(1000, 9);
    assert_eq!(c.name, "<city 1000>");
    let buildings = c.len() - 4;
    assert!(
        (10 * 1000..=40 * 1000).contains(&buildings),
        "{buildings} building triangles"
    );
    let ground: f32 = (0..4)
        .map(|i| {
            let [a, b, c] = c.triangle(i);
            (b - a).cross(c - a).length() / 2.0
        })
        .sum();
    let b = c.bounds();
    let footprint = (b.max.x - b.min.x) * (b.max.z - b.min.z);
    assert!(
        (ground - footprint).abs() < 1e-3 * footprint,
        "{ground} {footprint}"
    );
    assert_eq!(box_forest(100, 1).len(), 1200);
    let parts = machine_parts(50, 2);
    assert!(
        (50 * 100..=50 * 300).contains(&parts.len()),
        "{}",
        parts.len()
    );
    for (a, b, other) in [
        (city(300, 1), city(300, 1), city(300, 2)),
        (box_forest(300, 1), box_forest(300, 1), box_forest(300, 2)),
        (
            machine_parts(20, 1),
            machine_parts(20, 1),
            machine_parts(20, 2),
        ),
    ] {
        assert_eq!(a.positions, b.positions);
        assert_eq!(a.triangles, b.triangles);
        assert_ne!(a.positions, other.positions);
    }
}

/// A mesh written as OBJ reads back as the same positions and triangles, bit for bit.
#[test]
fn written_obj_reads_back_exactly() {
    let m = city(200, 6);
    let mut bytes = Vec::new();
    m.write_obj(&mut bytes).unwrap();
    let back = oabvh::Mesh::from_obj_bytes("city.obj", &bytes).unwrap();
    assert_eq!(back.positions, m.positions);
    assert_eq!(back.triangles, m.triangles);
}

/// PLOC with its top split at other fractions than the default (0: clustering to the
/// root; 1: the split over single triangles) on both hulls.
#[test]
fn ploc_top_split_fractions_match_brute_force() {
    let opts: Vec<oabvh::BuildOptions> = [0.0, 0.05, 1.0]
        .into_iter()
        .flat_map(|f| {
            [oabvh::HullKind::Obb, oabvh::HullKind::Aabb].map(|h| {
                let mut o = oabvh::BuildOptions::new(oabvh::Builder::Ploc, h);
                o.top_split.fraction = f;
                o
            })
        })
        .collect();
    for m in [
        corrugated_roof(RoofParams::default()),
        random_soup(3000, 13, 10.0, 1.5),
    ] {
        check_options_against_brute(&m, &rays_for(&m, 30_000), &opts);
    }
}

/// Tracing a subtree answers exactly as brute force over that subtree's triangles, and the
/// climb-out counts never exceed the totals (and are zero for rays that miss).
#[test]
fn subtree_trace_matches_brute_force_over_its_triangles() {
    use oabvh::{build, BuildOptions, Counters, TraceOptions};
    let m = random_soup(1500, 5, 10.0, 1.5);
    let rays = rays_for(&m, 20_000);
    for (builder, hull) in ALL_CONFIGS {
        let bvh = build(&m, &BuildOptions::new(builder, hull)).unwrap();
        let split = !bvh.pieces.is_empty();
        assert!(
            !split || builder == oabvh::Builder::Sbvh,
            "{builder} {hull}"
        );
        for path in ["", "0", "1", "10", "011", "1101"] {
            let root = bvh.node_at_path(path).unwrap();
            let prims = bvh.subtree_prims(root);
            assert!(!prims.is_empty());
            let all = m.prepared_triangles();
            let tris: Vec<_> = prims.iter().map(|&p| all[p as usize]).collect();
            for (i, r) in rays.iter().enumerate() {
                let mut c = Counters::default();
                let opts = TraceOptions {
                    root,
                    push_to_origin: i % 2 == 0,
                };
                let got = bvh.intersect_with(r, opts, &mut c);
                let want = oabvh::brute::brute_force_intersect(&tris, r, &mut Counters::default())
                    .map(|h| oabvh::Hit {
                        prim: prims[h.prim as usize],
                        t: h.t,
                    });
                // Brute force numbers the subset 0..; ties go to the smaller mesh number.
                match (got, want) {
                    // Where triangles were split, a subtree holds pieces of some: it
                    // finds their hits inside its hulls, none nearer than all of theirs.
                    (Some(g), Some(w)) if split && !path.is_empty() => {
                        assert!(g.t >= w.t, "{builder} {hull} {path} ray {i}");
                        assert!(prims.contains(&g.prim), "{builder} {hull} {path} ray {i}");
                    }
                    (None, Some(_)) if split && !path.is_empty() => {}
                    (Some(g), Some(w)) => assert_eq!(g.t, w.t, "{builder} {hull} {path} ray {i}"),
                    (g, w) => assert_eq!(g, w, "{builder} {hull} {path} ray {i}"),
                }
                assert!(c.node_tests_after_hit <= c.node_tests);
                assert!(c.tri_tests_after_hit <= c.tri_tests);
                if got.is_none() {
                    assert_eq!((c.node_tests_after_hit, c.tri_tests_after_hit), (0, 0));
                }
            }
        }
    }
}

/// A path into a leaf and past it is an error naming the leaf; bad characters too.
#[test]
fn node_paths_are_checked() {
    use oabvh::{build, BuildOptions, Builder, HullKind};
    let m = random_soup(10, 5, 10.0, 1.5);
    let bvh = build(&m, &BuildOptions::new(Builder::Ploc, HullKind::Obb)).unwrap();
    let deep = "0".repeat(40);
    assert!(bvh
        .node_at_path(&deep)
        .unwrap_err()
        .to_string()
        .contains("is a leaf"));
    assert!(bvh
        .node_at_path("2")
        .unwrap_err()
        .to_string()
        .contains("not 0 or 1"));
    assert_eq!(bvh.subtree_prims(0).len(), 10);
    assert!(bvh.subtree_prims(u32::MAX).is_empty());
}
