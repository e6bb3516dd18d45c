//! Hull and triangle tests against exact geometry, watertightness, determinism, and the
//! properties the OBB fitting promises.

use oabvh::glam::{Quat, Vec3};
use oabvh::layout::Hulls;
use oabvh::mesh::{corrugated_roof, uv_sphere, RoofParams};
use oabvh::testing::PreparedRay;
use oabvh::testing::Rng;
use oabvh::{build, BuildOptions, Builder, HullKind, Mesh, Ray};
use oabvh::{Aabb, Obb};

fn unit_box() -> Aabb {
    Aabb {
        min: Vec3::splat(-1.0),
        max: Vec3::splat(1.0),
    }
}

#[test]
fn aabb_slab_test_and_parallel_rays() {
    let b = unit_box();
    let hit = |o: Vec3, d: Vec3| b.intersect(&PreparedRay::new(&Ray::new(o, d)), f32::INFINITY);
    assert_eq!(hit(Vec3::new(-5.0, 0.0, 0.0), Vec3::X), Some(4.0));
    assert_eq!(
        hit(Vec3::new(0.0, 0.0, 0.0), Vec3::X),
        Some(0.0),
        "origin inside: entry is tmin"
    );
    assert_eq!(
        hit(Vec3::new(-5.0, 0.0, 0.0), Vec3::NEG_X),
        None,
        "box behind the ray"
    );
    // Parallel to the y and z slabs: inside them hits, outside misses, on a face hits.
    assert!(hit(Vec3::new(-5.0, 0.5, -0.5), Vec3::X).is_some());
    assert!(hit(Vec3::new(-5.0, 1.5, 0.0), Vec3::X).is_none());
    assert!(
        hit(Vec3::new(-5.0, 1.0, 1.0), Vec3::X).is_some(),
        "along an edge"
    );
    assert!(
        hit(Vec3::new(-5.0, -1.0, 0.0), Vec3::X).is_some(),
        "along a face"
    );
    let r = Ray {
        tmax: 3.5,
        ..Ray::new(Vec3::new(-5.0, 0.0, 0.0), Vec3::X)
    };
    assert!(
        b.intersect(&PreparedRay::new(&r), r.tmax).is_none(),
        "beyond tmax"
    );
    assert_eq!(b.surface_area(), 24.0);
    assert!(b.contains_point(Vec3::ONE) && !b.contains_point(Vec3::new(1.01, 0.0, 0.0)));
}

#[test]
fn obb_matches_its_rotated_aabb() {
    // An OBB is a rotated AABB: a ray tested against the OBB must agree with the
    // inverse-rotated ray tested against the AABB, on many random rays.
    let mut rng = Rng::new(1);
    for _ in 0..50 {
        let q = Quat::from_axis_angle(rng.unit_vector(), rng.range(0.0, std::f32::consts::TAU));
        let half = Vec3::new(
            rng.range(0.01, 2.0),
            rng.range(0.01, 2.0),
            rng.range(0.0, 0.01),
        );
        let center = Vec3::new(
            rng.range(-3.0, 3.0),
            rng.range(-3.0, 3.0),
            rng.range(-3.0, 3.0),
        );
        let obb = Obb {
            center,
            axes: [q * Vec3::X, q * Vec3::Y, q * Vec3::Z],
            half,
        };
        let local = Aabb {
            min: -half,
            max: half,
        };
        assert!(
            (obb.surface_area() - local.surface_area()).abs()
                < 1e-4 * local.surface_area().max(1e-6)
        );
        for _ in 0..200 {
            let o = center + rng.unit_vector() * rng.range(0.0, 6.0);
            let d = rng.unit_vector();
            let world = obb.intersect(&PreparedRay::new(&Ray::new(o, d)), f32::INFINITY);
            let lo = q.inverse() * (o - center);
            let ld = q.inverse() * d;
            let want = local.intersect(&PreparedRay::new(&Ray::new(lo, ld)), f32::INFINITY);
            match (world, want) {
                (Some(a), Some(b)) => assert!((a - b).abs() < 1e-3, "{a} vs {b}"),
                (None, None) => {}
                // Rounding may differ only for rays grazing the box.
                (a, b) => {
                    let grazing = Aabb {
                        min: -half - 1e-3,
                        max: half + 1e-3,
                    }
                    .intersect(&PreparedRay::new(&Ray::new(lo, ld)), f32::INFINITY)
                    .is_some()
                        && Aabb {
                            min: -half + 1e-3,
                            max: half - 1e-3,
                        }
                        .intersect(&PreparedRay::new(&Ray::new(lo, ld)), f32::INFINITY)
                        .is_none();
                    assert!(grazing, "obb {a:?} vs aabb {b:?}");
                }
            }
        }
    }
}

#[test]
fn obb_fit_contains_its_points_and_is_tight() {
    let mut rng = Rng::new(2);
    for _ in 0..200 {
        let q = Quat::from_axis_angle(rng.unit_vector(), rng.range(0.0, std::f32::consts::TAU));
        let axes = [q * Vec3::X, q * Vec3::Y, q * Vec3::Z];
        let offset = Vec3::splat(rng.range(-1000.0, 1000.0));
        let pts: Vec<Vec3> = (0..20)
            .map(|_| offset + rng.unit_vector() * rng.range(0.0, 5.0))
            .collect();
        let obb = Obb::fit(axes, &pts);
        assert!(pts.iter().all(|&p| obb.contains_point(p)));
        // Tight up to the rounding padding: a few ε of the coordinates' magnitude.
        for (i, axis) in axes.iter().enumerate() {
            let a = axis.as_dvec3();
            let d: Vec<f64> = pts.iter().map(|p| a.dot(p.as_dvec3())).collect();
            let exact = (d.iter().cloned().fold(f64::MIN, f64::max)
                - d.iter().cloned().fold(f64::MAX, f64::min))
                / 2.0;
            let slack = obb.half[i] as f64 - exact;
            let scale = (obb.center.abs().element_sum() + obb.half.element_sum()) as f64;
            assert!(
                slack >= 0.0 && slack < 1e-5 * scale,
                "axis {i}: slack {slack} at scale {scale}"
            );
        }
    }
}

#[test]
fn closed_sphere_is_watertight() {
    // Every ray from inside a closed mesh hits it, including rays aimed exactly at its
    // vertices and edge midpoints, where a non-watertight test lets rays slip through.
    let m = uv_sphere(24, 36, 3.0, Vec3::new(0.3, -0.2, 0.1));
    let c = Vec3::new(0.3, -0.2, 0.1) + Vec3::new(0.01, 0.02, -0.015);
    for hull in [HullKind::Obb, HullKind::Aabb] {
        let bvh = build(&m, &BuildOptions::new(Builder::Ploc, hull)).unwrap();
        let mut targets: Vec<Vec3> = m.positions.clone();
        for t in &m.triangles {
            for e in 0..3 {
                targets.push(
                    (m.positions[t[e] as usize] + m.positions[t[(e + 1) % 3] as usize]) * 0.5,
                );
            }
        }
        for p in targets {
            let r = Ray::new(c, p - c);
            assert!(
                bvh.intersect(&r).is_some(),
                "{hull}: ray towards {p} escaped"
            );
            assert!(bvh.occluded(&r));
        }
    }
}

#[test]
fn builds_are_the_same_on_one_and_many_threads() {
    let m = corrugated_roof(RoofParams::default());
    let soup = oabvh::mesh::random_soup(5000, 3, 5.0, 0.5);
    for mesh in [&m, &soup] {
        for (b, h) in [
            (Builder::Ploc, HullKind::Obb),
            (Builder::Ploc, HullKind::Aabb),
            (Builder::Sah, HullKind::Obb),
            (Builder::Sbvh, HullKind::Obb),
            (Builder::Lbvh, HullKind::Obb),
        ] {
            let opts = BuildOptions::new(b, h);
            let run = |threads: usize| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap()
                    .install(|| build(mesh, &opts).unwrap())
            };
            let (one, many) = (run(1), run(4));
            assert_eq!(one.nodes, many.nodes, "{b}+{h}");
            assert_eq!(one.prim_ids, many.prim_ids, "{b}+{h}");
            match (&one.hulls, &many.hulls) {
                (Hulls::Obb(a), Hulls::Obb(b)) => assert_eq!(a, b),
                (Hulls::Aabb(a), Hulls::Aabb(b)) => assert_eq!(a, b),
                _ => panic!("hull kinds differ"),
            }
        }
    }
}

/// Exact AABB surface area of the vertices under each node.
fn subtree_aabb_areas(bvh: &oabvh::Bvh, mesh: &Mesh) -> Vec<f32> {
    let mut boxes = vec![Aabb::EMPTY; bvh.nodes.len()];
    for i in (0..bvh.nodes.len()).rev() {
        let n = bvh.nodes[i];
        boxes[i] = if n.is_leaf() {
            let t = mesh.triangle(bvh.prim_ids[n.first as usize] as usize);
            Aabb::from_points(&t)
        } else {
            boxes[n.first as usize].union(&boxes[n.first as usize + 1])
        };
    }
    boxes.iter().map(|b| b.surface_area()).collect()
}

#[test]
fn obb_nodes_are_never_worse_than_aabbs_and_orient_on_slanted_geometry() {
    let roof = corrugated_roof(RoofParams::default());
    let bunny = Mesh::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/bunny-small.obj"
    ))
    .unwrap();
    for mesh in [&roof, &bunny] {
        for builder in [Builder::Ploc, Builder::Sah] {
            let bvh = build(mesh, &BuildOptions::new(builder, HullKind::Obb)).unwrap();
            let Hulls::Obb(hulls) = &bvh.hulls else {
                panic!()
            };
            let aabb = subtree_aabb_areas(&bvh, mesh);
            let mut oriented = 0;
            let mut inner = 0;
            for (i, n) in bvh.nodes.iter().enumerate() {
                if n.is_leaf() {
                    continue;
                }
                inner += 1;
                let h = &hulls[i];
                // Beyond the rounding padding (ε of the coordinates, which is relatively
                // more for tiny nodes), an OBB never exceeds the AABB.
                assert!(
                    h.surface_area() <= aabb[i] * 1.01 + 1e-9,
                    "{}: node {i}",
                    mesh.name
                );
                if h.axes[0] != Vec3::X {
                    oriented += 1;
                    assert!(
                        h.surface_area() <= 0.9 * aabb[i] * 1.01,
                        "oriented without being clearly smaller"
                    );
                }
            }
            if mesh.name.contains("roof") {
                assert!(
                    oriented * 10 > inner * 9,
                    "{builder}: only {oriented} of {inner} roof nodes are oriented"
                );
            }
        }
    }
}

#[test]
fn obb_union_holds_both_boxes() {
    let mut rng = Rng::new(4);
    for _ in 0..100 {
        let make = |rng: &mut Rng| {
            let q = Quat::from_axis_angle(rng.unit_vector(), rng.range(0.0, std::f32::consts::TAU));
            let pts: Vec<Vec3> = (0..8)
                .map(|_| {
                    rng.unit_vector() * rng.range(0.0, 3.0) + Vec3::splat(rng.range(-2.0, 2.0))
                })
                .collect();
            (Obb::fit([q * Vec3::X, q * Vec3::Y, q * Vec3::Z], &pts), pts)
        };
        let (a, pa) = make(&mut rng);
        let (b, pb) = make(&mut rng);
        for frame in [a.axes, b.axes, [Vec3::X, Vec3::Y, Vec3::Z]] {
            let u = Obb::union_in(frame, &[a, b]);
            assert!(a
                .corners()
                .iter()
                .chain(&b.corners())
                .all(|&c| u.contains_point(c) || {
                    // Corners lie on the boundary; allow the rounding padding.
                    let d = c.as_dvec3() - u.center.as_dvec3();
                    (0..3).all(|i| {
                        u.axes[i].as_dvec3().dot(d).abs() <= u.half[i] as f64 * (1.0 + 1e-5)
                    })
                }));
            assert!(pa.iter().chain(&pb).all(|&p| u.contains_point(p)));
        }
    }
}
