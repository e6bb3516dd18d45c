//! The 8-wide tracing form: exact hits under every collapse setting, boxes that validation
//! checks (and that it rejects when shrunk), small and refused inputs.
//! (Every real-mesh and generated-mesh test in `real_meshes.rs` and `generated.rs` also
//! checks the default wide form against brute force.)

mod common;
use common::*;
use oabvh::glam::Vec3;
use oabvh::layout::MAX_LEAF;
use oabvh::mesh::{corrugated_roof, random_soup, RoofParams};
use oabvh::rays::{random_rays, Camera};
use oabvh::{build, BuildOptions, Builder, Counters, HullKind, Mesh, WideBvh, WideOptions};

fn rays_for(mesh: &Mesh) -> Vec<oabvh::Ray> {
    let mut rays = random_rays(mesh, 30_000, 9);
    rays.extend(Camera::primary(&mesh.bounds()).rays(48, 48));
    rays.extend(Camera::inside(&mesh.bounds()).rays(48, 48));
    rays
}

/// Hits equal brute force for leaf limits 1 to 16 and cheap or dear triangles, on thin
/// slanted geometry and on a soup, with both hulls.
#[test]
fn every_collapse_setting_is_exact() {
    let meshes = [
        corrugated_roof(RoofParams::default()),
        random_soup(2000, 3, 10.0, 1.5),
        repo_mesh("teapot.obj"),
    ];
    for mesh in &meshes {
        let rays = rays_for(mesh);
        let truth = brute_hits(mesh, &rays);
        assert!(truth.iter().any(|h| h.is_some()) && truth.iter().any(|h| h.is_none()));
        for hull in [HullKind::Obb, HullKind::Aabb] {
            let bvh = build(mesh, &BuildOptions::new(Builder::Ploc, hull)).unwrap();
            for (max_leaf, tri_cost) in [(1, 1.0), (4, 0.5), (4, 2.0), (MAX_LEAF, 0.25)] {
                // Rotation cost 0 keeps every chosen frame, so the rotated traversal is
                // what the OBB hierarchies test here (the default's choice: below).
                let opts = {
                    let mut o = WideOptions::default();
                    o.max_leaf = max_leaf;
                    o.tri_cost = tri_cost;
                    o.rotation_cost = 0.0;
                    o
                };
                let w = WideBvh::new(&bvh, &opts).unwrap();
                w.validate().unwrap();
                let s = w.stats();
                assert!(
                    s.mean_leaf <= max_leaf as f64
                        && s.mean_children <= oabvh::layout::WIDTH as f64
                );
                if max_leaf == 1 {
                    assert_eq!(s.leaves, mesh.len(), "one triangle per leaf");
                }
                assert_eq!(hull == HullKind::Obb, s.rotated_nodes > 0, "{hull}");
                let mut c = Counters::default();
                for (i, (r, want)) in rays.iter().zip(&truth).enumerate() {
                    let got = w.intersect_with(r, &mut c);
                    assert_eq!(
                        got, *want,
                        "{} {hull} leaf ≤ {max_leaf}: ray {i} {r:?}",
                        mesh.name
                    );
                    assert_eq!(w.occluded(r), want.is_some());
                    // The uncounted path (compiled without the counters) agrees too.
                    assert_eq!(w.intersect(r), *want, "uncounted, ray {i}");
                }
                assert_eq!(c.rays, rays.len() as u64);
                assert!(c.node_tests >= c.rays && c.tri_tests > 0);
            }
        }
    }
}

/// Bigger leaves trade node tests for triangle tests, as the SAH intends.
#[test]
fn bigger_leaves_mean_fewer_node_tests() {
    let mesh = repo_mesh("bunny-small.obj");
    let bvh = build(&mesh, &BuildOptions::new(Builder::Sah, HullKind::Aabb)).unwrap();
    let rays = rays_for(&mesh);
    let count = |max_leaf| {
        let w = WideBvh::new(&bvh, &{
            let mut o = WideOptions::default();
            o.max_leaf = max_leaf;
            o.tri_cost = 0.25;
            o
        })
        .unwrap();
        let mut c = Counters::default();
        rays.iter().for_each(|r| {
            w.intersect_with(r, &mut c);
        });
        (c.node_tests, c.tri_tests, w.stats().nodes)
    };
    let (n1, t1, nodes1) = count(1);
    let (n8, t8, nodes8) = count(8);
    assert!(nodes8 < nodes1, "{nodes8} vs {nodes1} nodes");
    assert!(n8 < n1 && t8 > t1, "nodes {n1}→{n8}, triangles {t1}→{t8}");
}

/// Validation is not a formality: a child box shrunk by a little fails it.
#[test]
fn validation_catches_a_shrunk_box() {
    let mesh = repo_mesh("teapot.obj");
    for hull in [HullKind::Obb, HullKind::Aabb] {
        let bvh = build(&mesh, &BuildOptions::new(Builder::Ploc, hull)).unwrap();
        let w = WideBvh::from_bvh(&bvh).unwrap();
        w.validate().unwrap();
        let mut p = w.into_parts();
        let (lo, hi) = p.nodes[3].child_bounds(0);
        assert!(lo.cmple(hi).all());
        let shrunk = p.nodes[3].plane(4, 0) - 0.01 * (hi.y - lo.y).max(1e-3);
        p.nodes[3].set_plane(4, 0, shrunk);
        let e = WideBvh::from_parts(p).unwrap_err().to_string();
        assert!(e.contains("wide node 3: child 0's box"), "{e}");
    }
}

/// The AVX2 node test skips a node's unused lanes by their NaN planes alone, so
/// validation refuses a node whose unused lane holds a box; and a ray that would hit such
/// a box (had it been a child) is still answered right by the valid hierarchy.
#[test]
fn validation_catches_a_box_in_an_unused_lane() {
    let mesh = repo_mesh("teapot.obj");
    let bvh = build(&mesh, &BuildOptions::new(Builder::Ploc, HullKind::Aabb)).unwrap();
    let w = WideBvh::from_bvh(&bvh).unwrap();
    w.validate().unwrap();
    let mut p = w.into_parts();
    let (i, n) = p
        .nodes
        .iter()
        .enumerate()
        .find(|(_, n)| n.len < oabvh::layout::WIDTH as u32)
        .expect("some node has fewer than eight children");
    let lane = n.len as usize;
    for q in 0..6 {
        assert!(n.plane(q, lane).is_nan(), "node {i} lane {lane} plane {q}");
    }
    for q in 0..6 {
        p.nodes[i].set_plane(q, lane, 0.0);
    }
    let e = WideBvh::from_parts(p).unwrap_err().to_string();
    assert!(
        e.contains(&format!("wide node {i}: unused lane {lane}")),
        "{e}"
    );
}

/// A rotated hierarchy keeps one rotation per node, apart from the nodes; validation
/// refuses a missing one, and an axis aligned hierarchy has none.
#[test]
fn validation_catches_missing_frames() {
    let roof = corrugated_roof(RoofParams::default());
    let bvh = build(&roof, &BuildOptions::new(Builder::Ploc, HullKind::Obb)).unwrap();
    let w = WideBvh::from_bvh(&bvh).unwrap();
    assert!(w.rotated() && w.frames.len() == w.nodes.len());
    let mut short = w.clone().into_parts();
    short.frames.pop();
    let e = WideBvh::from_parts(short).unwrap_err().to_string();
    assert!(e.contains("node frames for"), "{e}");
    let teapot = repo_mesh("teapot.obj");
    let bvh = build(&teapot, &BuildOptions::new(Builder::Ploc, HullKind::Aabb)).unwrap();
    let w = WideBvh::from_bvh(&bvh).unwrap();
    assert!(!w.rotated() && w.frames.is_empty());
}

/// Validation checks the triangle blocks too: a triangle number lost from its lane, or
/// copied into a lane beyond its leaf, fails it.
#[test]
fn validation_catches_broken_blocks() {
    let mesh = repo_mesh("teapot.obj");
    let bvh = build(&mesh, &BuildOptions::new(Builder::Ploc, HullKind::Obb)).unwrap();
    let w = WideBvh::from_bvh(&bvh).unwrap();
    w.validate().unwrap();
    let mut lost = w.clone().into_parts();
    lost.prim_ids[0] = 1 << 30;
    let e = WideBvh::from_parts(lost).unwrap_err().to_string();
    assert!(e.contains("lane 0 has triangle number"), "{e}");
    let empty = w.prim_ids.iter().position(|&p| p == u32::MAX);
    let empty = empty.expect("some leaf leaves lanes of its last block empty");
    let mut copied = w.clone().into_parts();
    copied.prim_ids[empty] = w.prim_ids[0];
    let e = WideBvh::from_parts(copied).unwrap_err().to_string();
    assert!(e.contains("beyond its leaf but is not empty"), "{e}");
}

/// One, two and three triangles: the root's whole subtree is one leaf.
#[test]
fn tiny_meshes() {
    for n in 1..=3usize {
        let positions: Vec<Vec3> = (0..n)
            .flat_map(|i| {
                let z = i as f32;
                [
                    Vec3::new(0.0, 0.0, z),
                    Vec3::new(1.0, 0.0, z),
                    Vec3::new(0.0, 1.0, z),
                ]
            })
            .collect();
        let tris = (0..n as u32)
            .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
            .collect();
        let mesh = Mesh::new("tiny", positions, tris).unwrap();
        for hull in [HullKind::Obb, HullKind::Aabb] {
            let bvh = build(&mesh, &BuildOptions::new(Builder::Ploc, hull)).unwrap();
            let w = WideBvh::from_bvh(&bvh).unwrap();
            w.validate().unwrap();
            let r = oabvh::Ray::new(Vec3::new(0.2, 0.2, -1.0), Vec3::Z);
            let hit = w.intersect(&r).expect("the first triangle is in the way");
            assert_eq!((hit.prim, hit.t), (0, 1.0));
            let miss = oabvh::Ray::new(Vec3::new(2.0, 2.0, -1.0), Vec3::Z);
            assert_eq!(w.intersect(&miss), None);
        }
    }
}

/// Settings and hierarchies it cannot represent are refused with a reason.
#[test]
fn refusals() {
    let mesh = repo_mesh("teapot.obj");
    let bvh = build(&mesh, &BuildOptions::new(Builder::Ploc, HullKind::Aabb)).unwrap();
    for max_leaf in [0, MAX_LEAF + 1] {
        let e = WideBvh::new(&bvh, &{
            let mut o = WideOptions::default();
            o.max_leaf = max_leaf;
            o.tri_cost = 1.0;
            o
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("at most"), "{e}");
    }
    for (tri_cost, rotation_cost, what) in [
        (-1.0, 0.2, "triangle block cost"),
        (f32::NAN, 0.2, "triangle block cost"),
        (1.0, -1.0, "rotation cost"),
        (1.0, f32::INFINITY, "rotation cost"),
    ] {
        let opts = {
            let mut o = WideOptions::default();
            o.tri_cost = tri_cost;
            o.rotation_cost = rotation_cost;
            o
        };
        let e = WideBvh::new(&bvh, &opts).unwrap_err().to_string();
        assert!(e.contains(what), "{e}");
    }
    // A binary hierarchy with one leaf of all 992 triangles.
    let big_leaf = oabvh::Bvh {
        nodes: vec![oabvh::layout::Node {
            first: 0,
            count: bvh.triangles.len() as u32,
        }],
        hulls: oabvh::layout::Hulls::Aabb(vec![bvh.bounds]),
        ..bvh.clone()
    };
    big_leaf.validate(&mesh).unwrap();
    let e = WideBvh::from_bvh(&big_leaf).unwrap_err().to_string();
    assert!(e.contains("binary leaf 0 holds 992 triangles"), "{e}");
    // A valid binary hierarchy whose leaves hold their triangles out of leaf order: the
    // collapse, which relies on that order, refuses it instead of fitting wrong boxes.
    let pair = Mesh::new(
        "two triangles",
        vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(5.0, 5.0, 1.0)],
        vec![[0, 1, 2], [1, 3, 2]],
    )
    .unwrap();
    for hull in [HullKind::Aabb, HullKind::Obb] {
        let mut b = build(&pair, &BuildOptions::new(Builder::Ploc, hull)).unwrap();
        assert_eq!(b.nodes.len(), 3);
        b.nodes.swap(1, 2);
        match &mut b.hulls {
            oabvh::layout::Hulls::Aabb(h) => h.swap(1, 2),
            oabvh::layout::Hulls::Obb(h) => h.swap(1, 2),
        }
        b.validate(&pair).unwrap();
        let e = WideBvh::from_bvh(&b).unwrap_err().to_string();
        assert!(e.contains("not stored in one run"), "{hull:?}: {e}");
    }
}

/// The AVX2 node test and the SSE baseline give the same hits and shadow answers and all
/// but the same counts (on a CPU without AVX2 both runs take the baseline).
#[test]
fn avx_and_baseline_traversals_agree() {
    let mesh = repo_mesh("bunny-small.obj");
    let rays = rays_for(&mesh);
    for hull in [HullKind::Obb, HullKind::Aabb] {
        let bvh = build(&mesh, &BuildOptions::new(Builder::Ploc, hull)).unwrap();
        // Every chosen frame kept (rotation cost 0), so the rotated paths are compared.
        let opts = {
            let mut o = WideOptions::default();
            o.rotation_cost = 0.0;
            o
        };
        let w = WideBvh::new(&bvh, &opts).unwrap();
        assert_eq!(w.rotated(), hull == HullKind::Obb);
        let run = |avx: bool| {
            oabvh::testing::set_avx(avx);
            let mut c = Counters::default();
            let hits: Vec<_> = rays.iter().map(|r| w.intersect_with(r, &mut c)).collect();
            let shadows: Vec<bool> = rays.iter().map(|r| w.occluded(r)).collect();
            oabvh::testing::set_avx(true);
            (hits, shadows, c)
        };
        let (base, avx) = (run(false), run(true));
        assert!(base.0.iter().filter(|h| h.is_some()).count() > rays.len() / 4);
        assert_eq!(base.0, avx.0, "{hull:?}: closest hits differ");
        assert_eq!(base.1, avx.1, "{hull:?}: shadow answers differ");
        // The AVX2 path rounds its slab distances differently (fused multiply-adds), so a
        // grazing ray may enter a box one path skips; the work done is all but the same.
        let close = |a: u64, b: u64| a.abs_diff(b) as f64 <= 1e-3 * a.max(b) as f64;
        assert_eq!(base.2.rays, avx.2.rays);
        assert!(
            close(base.2.node_tests, avx.2.node_tests) && close(base.2.tri_tests, avx.2.tri_tests),
            "{hull:?}: counts differ: {:?} vs {:?}",
            base.2,
            avx.2
        );
    }
}

/// A ray that hits none of the root's child boxes ends after that one node test: no
/// triangle is tested, nothing is hit, and the count is the root's children — on both
/// paths, axis aligned and rotated, closest and any hit; a ray next to it that enters the
/// mesh still finds brute force's hit.
#[test]
fn a_ray_missing_the_root_ends_there() {
    let mesh = repo_mesh("teapot.obj");
    let b = mesh.bounds();
    let above = b.max + (b.max - b.min);
    let away = oabvh::Ray::new(above, b.max - b.min);
    let into = oabvh::Ray::new(above, b.center() - above);
    let truth = brute_hits(&mesh, &[away, into]);
    assert_eq!(truth[0], None);
    assert!(truth[1].is_some(), "the second ray should hit the teapot");
    for rotation_cost in [0.0, 1e6] {
        let bvh = build(&mesh, &BuildOptions::new(Builder::Ploc, HullKind::Obb)).unwrap();
        let opts = {
            let mut o = WideOptions::default();
            o.rotation_cost = rotation_cost;
            o
        };
        let w = WideBvh::new(&bvh, &opts).unwrap();
        assert_eq!(w.rotated(), rotation_cost == 0.0);
        for avx in [true, false] {
            oabvh::testing::set_avx(avx);
            let mut c = Counters::default();
            assert_eq!(w.intersect_with(&away, &mut c), None);
            assert!(!w.occluded(&away));
            assert_eq!(c.rays, 1);
            assert_eq!(c.node_tests, w.nodes[0].len as u64, "avx {avx}");
            assert_eq!(c.tri_tests, 0);
            let mut c = Counters::default();
            assert_eq!(w.intersect_with(&into, &mut c), truth[1], "avx {avx}");
            assert!(w.occluded(&into));
            assert!(c.node_tests > w.nodes[0].len as u64 && c.tri_tests > 0);
        }
        oabvh::testing::set_avx(true);
    }
}

/// Rays from very far away (beyond the reach of the fused slab test, whose products would
/// overflow, so they take the baseline test) still find exactly the brute-force hits, in
/// both hulls; so do rays just inside that reach; and so do axis-parallel rays over a
/// mesh billions of units wide, where the fused test's `o/TINY` would overflow.
#[test]
fn far_origins_hit_exactly() {
    let mut meshes = vec![repo_mesh("bunny-small.obj")];
    // A tilted, folded sheet 4·10⁹ units wide.
    let s = 2e9f32;
    meshes.push(
        Mesh::new(
            "huge sheet",
            vec![
                Vec3::new(-s, -s, 0.0),
                Vec3::new(s, -s, 1e8),
                Vec3::new(s, s, 0.0),
                Vec3::new(-s, s, -1e8),
                Vec3::new(0.0, 0.0, 3e8),
            ],
            vec![[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]],
        )
        .unwrap(),
    );
    for mesh in &meshes {
        check_far_rays(mesh);
    }
}

fn check_far_rays(mesh: &Mesh) {
    let b = mesh.bounds();
    let mut rays = Vec::new();
    let mut rng = oabvh::testing::Rng::new(5);
    for dist in [5e7f32, 2e8, 1e12] {
        for _ in 0..300 {
            // Aimed at a random point of the box from `dist` away along a random direction.
            let target = b.min + (b.max - b.min) * Vec3::new(rng.f32(), rng.f32(), rng.f32());
            let u = Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5).normalize();
            rays.push(oabvh::Ray::new(target + u * dist, -u));
            // Straight down from above the target: two direction components exactly zero.
            rays.push(oabvh::Ray::new(target + Vec3::Z * dist, Vec3::NEG_Z));
        }
    }
    let truth = brute_hits(mesh, &rays);
    let hits = truth.iter().filter(|h| h.is_some()).count();
    assert!(hits > 50, "{}: too few hits ({hits}) to test", mesh.name);
    // Oriented with every chosen frame kept (rotation cost 0), with the default choice,
    // and axis aligned.
    for (hull, rotation_cost) in [
        (HullKind::Obb, 0.0),
        (HullKind::Obb, 0.2),
        (HullKind::Aabb, 0.2),
    ] {
        let bvh = build(mesh, &BuildOptions::new(Builder::Ploc, hull)).unwrap();
        let opts = {
            let mut o = WideOptions::default();
            o.rotation_cost = rotation_cost;
            o
        };
        let w = WideBvh::new(&bvh, &opts).unwrap();
        for (i, (r, t)) in rays.iter().zip(&truth).enumerate() {
            assert_eq!(
                w.intersect(r),
                *t,
                "{} {hull:?}: ray {i} from {}",
                mesh.name,
                r.origin
            );
            assert_eq!(
                w.occluded(r),
                t.is_some(),
                "{} {hull:?}: ray {i} shadow",
                mesh.name
            );
        }
    }
}

/// A hand-made chain of wide nodes, each with seven one-triangle leaves and the next node,
/// whose triangles lie nearer the ray the deeper they are: the traversal takes the inner
/// child first every time and pushes seven leaves per level, more than its fixed stack
/// holds, so it must finish with the unbounded one — with brute force's hit, the
/// occlusion answer, and every node's tests counted once.
#[test]
fn a_ray_that_fills_the_fixed_stack_is_traced_again() {
    use oabvh::layout::{TriBlock, WideNode, WideParts};
    const DEPTH: u32 = 30;
    let tri_at = |z: f32| {
        [
            Vec3::new(-1.0, -1.0, z),
            Vec3::new(3.0, -1.0, z),
            Vec3::new(-1.0, 3.0, z),
        ]
    };
    // Level `l`, lane `j`: the plane z = 1000 − (8l + j); the deepest node has eight leaves.
    let mut tris = Vec::new();
    for l in 0..DEPTH {
        let leaves = if l + 1 == DEPTH { 8 } else { 7 };
        for j in 0..leaves {
            tris.push(tri_at(1000.0 - (8 * l + j) as f32));
        }
    }
    let positions: Vec<Vec3> = tris.iter().flatten().copied().collect();
    let faces = (0..tris.len() as u32)
        .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
        .collect();
    let mesh = Mesh::new("fixed stack chain", positions, faces).unwrap();
    let bounds = mesh.bounds();
    let origin = bounds.center();
    let mut nodes = Vec::new();
    let mut blocks = Vec::new();
    let mut prim_ids = Vec::new();
    let mut prim = 0u32;
    for l in 0..DEPTH {
        let mut n = WideNode {
            planes: [[[0.0; 4]; 2]; 6],
            child: [0; 8],
            len: 8,
        };
        let leaves = if l + 1 == DEPTH { 8 } else { 7 };
        for j in 0..8 {
            // A box half a unit around its triangle or, for the inner child, everything
            // below it (all coordinates are small integers, so exact in f32).
            let (lo, hi) = if j < leaves {
                let z = 1000.0 - (8 * l + j) as f32;
                (Vec3::new(-1.0, -1.0, z), Vec3::new(3.0, 3.0, z))
            } else {
                let deepest = 1000.0 - (8 * DEPTH - 1) as f32;
                let top = 1000.0 - (8 * (l + 1)) as f32;
                (Vec3::new(-1.0, -1.0, deepest), Vec3::new(3.0, 3.0, top))
            };
            let (lo, hi) = (
                lo - origin - Vec3::splat(0.5),
                hi - origin + Vec3::splat(0.5),
            );
            for a in 0..3 {
                n.set_plane(a, j as usize, lo[a]);
                n.set_plane(3 + a, j as usize, hi[a]);
            }
            n.child[j as usize] = if j < leaves {
                let mut b = TriBlock::EMPTY;
                b.set(0, &mesh.triangle(prim as usize));
                blocks.push(b);
                prim_ids.extend([prim, u32::MAX, u32::MAX, u32::MAX]);
                prim += 1;
                // A leaf of one triangle (SPEC: LEAF | (count − 1) << 27 | first block).
                1 << 31 | (blocks.len() as u32 - 1)
            } else {
                l + 1
            };
        }
        nodes.push(n);
    }
    let w = WideBvh::from_parts(WideParts {
        nodes,
        prim_ids,
        blocks,
        bounds,
        origin,
        frames: Vec::new(),
        hull: HullKind::Aabb,
        pieces: Vec::new(),
    })
    .unwrap();
    let ray = oabvh::Ray::new(Vec3::new(0.0, 0.0, 0.0), Vec3::Z);
    let truth = brute_hits(&mesh, &[ray])[0].expect("the ray crosses every plane");
    assert_eq!(truth.prim, prim - 1, "the deepest triangle is the nearest");
    for avx in [true, false] {
        oabvh::testing::set_avx(avx);
        let mut c = Counters::default();
        assert_eq!(w.intersect_with(&ray, &mut c), Some(truth), "avx {avx}");
        assert!(w.occluded(&ray));
        assert_eq!(c.rays, 1);
        assert_eq!(
            c.node_tests,
            8 * DEPTH as u64,
            "avx {avx}: counted once per node"
        );
    }
    oabvh::testing::set_avx(true);
}

/// Oriented frames are kept where they pay for the rotation: on the corrugated roof
/// (thin slanted strips) the default keeps them, and forcing axis aligned frames there
/// costs far more tests; on the teapot they would save under 10 % of the box area and
/// the default makes every node axis aligned. Rotation cost 0 keeps every chosen frame.
/// Every choice returns brute force's hits.
#[test]
fn oriented_frames_only_where_they_pay() {
    let roof = corrugated_roof(RoofParams::default());
    let teapot = repo_mesh("teapot.obj");
    // Whether the hierarchy stays rotated at rotation cost 0, the default 0.2, and 10⁶.
    for (mesh, expect) in [
        (&roof, [true, true, false]),
        (&teapot, [true, false, false]),
    ] {
        let bvh = build(mesh, &BuildOptions::new(Builder::Ploc, HullKind::Obb)).unwrap();
        let rays = rays_for(mesh);
        let truth = brute_hits(mesh, &rays);
        let mut tests = Vec::new();
        for (rotation_cost, rotated) in [0.0, 0.2, 1e6].into_iter().zip(expect) {
            let opts = {
                let mut o = WideOptions::default();
                o.rotation_cost = rotation_cost;
                o
            };
            let w = WideBvh::new(&bvh, &opts).unwrap();
            w.validate().unwrap();
            assert_eq!(
                w.rotated(),
                rotated,
                "{}, rotation cost {rotation_cost}",
                mesh.name
            );
            assert_eq!(w.stats().rotated_nodes > 0, rotated);
            let mut c = Counters::default();
            for (r, t) in rays.iter().zip(&truth) {
                assert_eq!(w.intersect_with(r, &mut c), *t, "{}", mesh.name);
            }
            tests.push(c.node_tests_per_ray() + c.tri_tests_per_ray());
        }
        if mesh.name.contains("roof") {
            assert!(tests[2] > 1.5 * tests[1], "roof: {tests:?}");
        }
    }
}
