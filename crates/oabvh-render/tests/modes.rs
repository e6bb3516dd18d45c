//! Each mode's image shows what it must: checked on generated geometry with known answers
//! and on the repository's meshes.

#[path = "../../oabvh/tests/common/mod.rs"]
mod common;

use common::repo_mesh;
use oabvh::glam::Vec3;
use oabvh::rays::Camera;
use oabvh::{build, BuildOptions, Builder, HullKind, Mesh};
use oabvh_render::{
    colormap_lut, legend_for, render_cpu, shade, Frame, Mode, PixelRecord, RenderOptions, Scene,
    ShadeParams, BACKGROUND, MISS,
};

fn scene(mesh: &Mesh, builder: Builder, hull: HullKind) -> Scene {
    Scene::new(
        mesh,
        build(mesh, &BuildOptions::new(builder, hull)).unwrap(),
    )
}

fn render(s: &Scene, opts: &RenderOptions) -> Frame {
    render_cpu(s, opts, None).unwrap()
}

/// A unit square in the z = 0 plane, split into a grid of `n`×`n` quads (2 triangles each).
fn plane(n: usize) -> Mesh {
    let mut positions = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            positions.push(Vec3::new(
                i as f32 / n as f32 - 0.5,
                j as f32 / n as f32 - 0.5,
                0.0,
            ));
        }
    }
    let mut triangles = Vec::new();
    let idx = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    for j in 0..n {
        for i in 0..n {
            triangles.push([idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)]);
            triangles.push([idx(i, j), idx(i + 1, j + 1), idx(i, j + 1)]);
        }
    }
    Mesh {
        positions,
        triangles,
        name: "plane".into(),
    }
}

#[test]
fn a_plane_facing_the_camera_has_one_colour() {
    let m = plane(8);
    for hull in [HullKind::Obb, HullKind::Aabb] {
        let s = scene(&m, Builder::Ploc, hull);
        let mut opts = RenderOptions::new(&s, 96, 64, Mode::Normals);
        opts.camera = Camera::look_at(Vec3::new(0.0, 0.0, 1.5), Vec3::ZERO);
        let frame = render(&s, &opts);
        let img = shade(&s, &opts, &frame);
        let hit: Vec<_> = img.pixels().filter(|p| p.0 != BACKGROUND).collect();
        // The square spans 1/tan(30°)/1.5 ≈ 58 % of the view height: 36×36 pixels.
        assert!(hit.len() > 1200, "{hull}: only {} pixels hit", hit.len());
        assert!(
            hit.iter().all(|p| p.0 == hit[0].0),
            "{hull}: more than one colour"
        );
        // The normal +Z faces the camera: (0.5, 0.5, 1) as RGB.
        assert_eq!(hit[0].0, [128, 128, 255, 255]);
        // The corners of the view miss it.
        assert_eq!(img.get_pixel(0, 0).0, BACKGROUND);
        // From behind, the normal is turned to face the viewer, −Z: again one colour.
        opts.camera = Camera::look_at(Vec3::new(0.0, 0.0, -1.5), Vec3::ZERO);
        let back = shade(&s, &opts, &render(&s, &opts));
        let seen: Vec<_> = back.pixels().filter(|p| p.0 != BACKGROUND).collect();
        assert_eq!(seen.len(), hit.len());
        assert!(seen.iter().all(|p| p.0 == [128, 128, 0, 255]));
    }
}

#[test]
fn cost_legend_spans_the_image_values() {
    let m = repo_mesh("bunny-small.obj");
    let s = scene(&m, Builder::Ploc, HullKind::Obb);
    let opts = RenderOptions::new(&s, 200, 160, Mode::Cost);
    let frame = render(&s, &opts);
    let values: Vec<u32> = frame
        .records
        .iter()
        .map(|r| r.node_tests + r.tri_tests)
        .collect();
    let max = *values.iter().max().unwrap();
    let min = *values.iter().min().unwrap();
    assert!(min >= 1 && max > min, "cost values {min}..{max}");
    let p = ShadeParams::for_frame(&opts, &frame);
    let legend = legend_for(&p).expect("cost images have a legend");
    assert_eq!(legend.max, max);
    assert_eq!(p.scale_max, max);
    let img = shade(&s, &opts, &frame);
    // The bar runs from the map's first colour to its last.
    let (x, y, w, h, _) = oabvh_render::legend_layout(img.width(), img.height());
    let lut = colormap_lut();
    assert_eq!(img.get_pixel(x, y + h / 2).0, lut[0]);
    assert_eq!(img.get_pixel(x + w - 1, y + h / 2).0, lut[255]);
    // The most expensive pixel (outside the legend panel) has the brightest colour.
    let (mx, my) = (0..frame.height)
        .flat_map(|y| (0..frame.width).map(move |x| (x, y)))
        .filter(|&(_, py)| py < y.saturating_sub(20))
        .max_by_key(|&(px, py)| values[(py * frame.width + px) as usize])
        .unwrap();
    let v = values[(my * frame.width + mx) as usize];
    if v == max {
        assert_eq!(img.get_pixel(mx, my).0, lut[255]);
    }
    // A fixed scale saturates above it.
    let mut fixed = opts;
    fixed.scale_max = Some(5.0);
    let pf = ShadeParams::for_frame(&fixed, &frame);
    assert_eq!(legend_for(&pf).unwrap().max, 5);
}

#[test]
fn climb_out_tests_are_counted_and_tinted() {
    let m = repo_mesh("teapot.obj");
    let s = scene(&m, Builder::Ploc, HullKind::Obb);
    let mut opts = RenderOptions::new(&s, 128, 128, Mode::Cost);
    opts.climb_out = true;
    let frame = render(&s, &opts);
    let mut tinted = 0;
    let img = shade(&s, &opts, &frame);
    let plain = {
        let mut o = opts;
        o.climb_out = false;
        shade(&s, &o, &frame)
    };
    for (i, r) in frame.records.iter().enumerate() {
        assert!(r.node_after <= r.node_tests && r.tri_after <= r.tri_tests);
        if r.prim == MISS {
            assert_eq!((r.node_after, r.tri_after), (0, 0));
        }
        let (x, y) = (i as u32 % 128, i as u32 / 128);
        if r.node_after + r.tri_after > 0 && y < 100 {
            tinted += 1;
            // Redder than the untinted pixel.
            assert!(img.get_pixel(x, y).0[0] >= plain.get_pixel(x, y).0[0]);
        }
    }
    assert!(tinted > 100, "only {tinted} pixels climbed out");
}

#[test]
fn boxes_are_non_empty_and_independent_of_triangles() {
    let m = repo_mesh("bunny-small.obj");
    for hull in [HullKind::Obb, HullKind::Aabb] {
        let s = scene(&m, Builder::Sah, hull);
        for depth in [None, Some(3)] {
            let mut opts = RenderOptions::new(&s, 120, 100, Mode::Boxes);
            opts.depth = depth;
            let frame = render(&s, &opts);
            let shown = frame.records.iter().filter(|r| r.hulls > 0).count();
            assert!(shown > 120 * 100 / 10, "{hull} {depth:?}: {shown} pixels");
            // Every record names a node at the chosen depth.
            for r in frame.records.iter().filter(|r| r.prim != MISS) {
                if let Some(d) = depth {
                    assert_eq!(s.depths[r.prim as usize], d);
                }
                assert!(r.face < 3 && r.tri_tests == 0);
            }
            // Move every triangle far away: the hulls, not the triangles, make the image.
            let mut moved = s.clone();
            for t in moved
                .bvh
                .triangles
                .iter_mut()
                .chain(moved.mesh_triangles.iter_mut())
            {
                *t = [Vec3::splat(1e6); 3];
            }
            assert_eq!(render(&moved, &opts).records, frame.records);
            let img = shade(&s, &opts, &frame);
            assert!(img.pixels().any(|p| p.0 != BACKGROUND));
        }
    }
}

#[test]
fn root_of_a_leaf_shows_one_triangle() {
    let m = repo_mesh("teapot.obj");
    for hull in [HullKind::Obb, HullKind::Aabb] {
        let s = scene(&m, Builder::Ploc, hull);
        let opts = RenderOptions::new(&s, 96, 96, Mode::Normals);
        let frame = render(&s, &opts);
        let centre = frame.at(48, 40).prim;
        assert_ne!(centre, MISS);
        let leaf = (0..s.bvh.nodes.len() as u32)
            .find(|&i| {
                let n = s.bvh.nodes[i as usize];
                n.is_leaf() && s.bvh.prim_ids[n.first as usize] == centre
            })
            .unwrap();
        let mut sub = opts;
        sub.trace.root = leaf;
        let f = render(&s, &sub);
        let prims: std::collections::HashSet<u32> = f
            .records
            .iter()
            .map(|r| r.prim)
            .filter(|&p| p != MISS)
            .collect();
        assert_eq!(
            prims.into_iter().collect::<Vec<_>>(),
            vec![centre],
            "{hull}"
        );
        // An inner subtree shows exactly its own triangles, no others.
        let inner = s.bvh.node_at_path("01").unwrap();
        let own: std::collections::HashSet<u32> = s.bvh.subtree_prims(inner).into_iter().collect();
        sub.trace.root = inner;
        let f = render(&s, &sub);
        assert!(f.records.iter().any(|r| r.prim != MISS));
        assert!(f
            .records
            .iter()
            .all(|r| r.prim == MISS || own.contains(&r.prim)));
    }
}

#[test]
fn brute_force_equals_the_hierarchy_and_honours_its_count() {
    let m = repo_mesh("bunny-small.obj");
    let s = scene(&m, Builder::Ploc, HullKind::Obb);
    for cam in [
        Camera::primary(&s.bvh.bounds),
        Camera::inside(&s.bvh.bounds),
    ] {
        let mut opts = RenderOptions::new(&s, 80, 80, Mode::Normals);
        opts.camera = cam;
        let bvh = render(&s, &opts);
        opts.mode = Mode::Brute;
        let brute = render(&s, &opts);
        let pairs = bvh.records.iter().zip(&brute.records);
        for (a, b) in pairs {
            assert_eq!((a.prim, a.t), (b.prim, b.t));
            assert_eq!(b.tri_tests as usize, m.triangles.len());
        }
        opts.brute_triangles = 100;
        let few = render(&s, &opts);
        assert!(few.records.iter().all(|r| r.prim == MISS || r.prim < 100));
        assert!(few.records.iter().all(|r| r.tri_tests == 100));
    }
}

#[test]
fn push_to_origin_and_hull_kind_change_the_cost_not_the_hits() {
    let m = repo_mesh("bunny-small.obj");
    let mut reference: Option<Vec<u32>> = None;
    for hull in [HullKind::Obb, HullKind::Aabb] {
        let s = scene(&m, Builder::Ploc, hull);
        for push in [false, true] {
            let mut opts = RenderOptions::new(&s, 64, 64, Mode::Normals);
            opts.camera = Camera::inside(&s.bvh.bounds);
            opts.trace.push_to_origin = push;
            let prims: Vec<u32> = render(&s, &opts).records.iter().map(|r| r.prim).collect();
            match &reference {
                None => reference = Some(prims),
                Some(r) => assert_eq!(r, &prims, "{hull} push {push}"),
            }
        }
    }
}

#[test]
fn tiles_cover_odd_sizes_exactly() {
    let m = repo_mesh("teapot.obj");
    let s = scene(&m, Builder::Sah, HullKind::Obb);
    let opts = RenderOptions::new(&s, 77, 45, Mode::Cost);
    let frame = render(&s, &opts);
    assert_eq!(frame.records.len(), 77 * 45);
    for y in 0..45 {
        for x in 0..77 {
            let ray = opts.camera.ray(x, y, 77, 45);
            let mut c = oabvh::Counters::default();
            let hit = s.bvh.intersect_with(&ray, Default::default(), &mut c);
            let r: &PixelRecord = frame.at(x, y);
            assert_eq!(r.prim, hit.map_or(MISS, |h| h.prim));
            assert_eq!(r.node_tests as u64, c.node_tests);
        }
    }
    assert_eq!(
        frame.stats.node_tests,
        frame
            .records
            .iter()
            .map(|r| r.node_tests as u64)
            .sum::<u64>()
    );
}

#[test]
fn bad_options_are_errors() {
    let m = repo_mesh("teapot.obj");
    let s = scene(&m, Builder::Ploc, HullKind::Obb);
    let mut opts = RenderOptions::new(&s, 16, 16, Mode::Normals);
    opts.trace.root = s.bvh.nodes.len() as u32;
    let e = render_cpu(&s, &opts, None).unwrap_err().to_string();
    assert!(e.contains("does not exist"), "{e}");
    let mut opts = RenderOptions::new(&s, 0, 16, Mode::Normals);
    assert!(render_cpu(&s, &opts, None).is_err());
    opts.width = 16;
    opts.camera.vfov_degrees = 190.0;
    assert!(render_cpu(&s, &opts, None)
        .unwrap_err()
        .to_string()
        .contains("field of view"));
}
