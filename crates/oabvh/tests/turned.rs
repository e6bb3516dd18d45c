//! A building turned away from the axes costs about what the unturned one does: the
//! default oriented hierarchy finds the mesh's own frame, fits boxes in it and splits its
//! top in it, where axis aligned boxes of the turned walls are loose.

use oabvh::glam::{EulerRot, Quat, Vec3};
use oabvh::rays::standard_rays;
use oabvh::{build, BuildOptions, Builder, Counters, HullKind, Mesh, Ray, WideBvh};

mod common;
use common::{brute_hits, shared_mesh};

/// Rows of boxes of different sizes, each face split into 2 × 2 rectangles of two right
/// triangles each: a small city whose every wall is axis aligned.
fn blocks() -> Mesh {
    let mut m = Mesh::default();
    for i in 0..6 {
        for j in 0..6 {
            let lo = Vec3::new(i as f32 * 4.0, 0.0, j as f32 * 4.0);
            let size = Vec3::new(
                1.0 + (i * 7 + j) as f32 % 3.0,
                1.0 + (i + j * 5) as f32 % 7.0,
                1.0 + (i * 3 + j * 2) as f32 % 2.5,
            );
            for axis in 0..3 {
                let (u, v) = (Vec3::AXES[(axis + 1) % 3], Vec3::AXES[(axis + 2) % 3]);
                for side in [0.0, 1.0] {
                    let w = Vec3::AXES[axis] * size[axis] * side;
                    for a in 0..2 {
                        for b in 0..2 {
                            let mut corner = |da: f32, db: f32| {
                                let s = u * size.dot(u) * (a as f32 + da) * 0.5
                                    + v * size.dot(v) * (b as f32 + db) * 0.5;
                                let k = m.positions.len() as u32;
                                m.positions.push(lo + w + s);
                                k
                            };
                            let q = [
                                corner(0.0, 0.0),
                                corner(1.0, 0.0),
                                corner(1.0, 1.0),
                                corner(0.0, 1.0),
                            ];
                            m.triangles.push([q[0], q[1], q[2]]);
                            m.triangles.push([q[0], q[2], q[3]]);
                        }
                    }
                }
            }
        }
    }
    m
}

/// Node plus triangle tests per ray of `opts`' wide form over `mesh`.
fn tests_per_ray(mesh: &Mesh, opts: &BuildOptions, rays: &[Ray]) -> f64 {
    let bvh = build(mesh, opts).unwrap();
    bvh.validate(mesh).unwrap();
    let w = WideBvh::from_bvh(&bvh).unwrap();
    let mut c = Counters::default();
    for r in rays {
        w.intersect_with(r, &mut c);
    }
    c.node_tests_per_ray() + c.tri_tests_per_ray()
}

/// The unturned mesh's diffuse and primary rays, and the turned mesh with its rays turned
/// with it (the same rays through the same scene).
fn turned(mesh: &Mesh, q: Quat, res: u32) -> (Vec<Ray>, Mesh, Vec<Ray>) {
    let flat = build(mesh, &BuildOptions::default()).unwrap();
    let rays: Vec<Ray> = ["diffuse", "primary"]
        .iter()
        .flat_map(|s| standard_rays(s, mesh, &flat, res).unwrap())
        .collect();
    let mut m = mesh.clone();
    for p in &mut m.positions {
        *p = q * *p;
    }
    let turned_rays = rays
        .iter()
        .map(|r| Ray {
            origin: q * r.origin,
            dir: q * r.dir,
            ..*r
        })
        .collect();
    (rays, m, turned_rays)
}

/// Checks a mesh under several turns: the default needs at most `ratio` × the unturned
/// mesh's tests per ray, binned SAH with axis aligned boxes more than 1.3× (so the turn
/// is one that hurts), and the turned hierarchy's hits are brute force's.
fn check(name: &str, mesh: &Mesh, res: u32, ratio: f64) {
    let default = BuildOptions::default();
    let sah = BuildOptions::new(Builder::Sah, HullKind::Aabb);
    for angles in [(1.0, 0.4, 0.6), (0.3, 1.1, 0.2), (0.2, 0.1, 0.0)] {
        let q = Quat::from_euler(EulerRot::XYZ, angles.0, angles.1, angles.2);
        let (rays, m, turned_rays) = turned(mesh, q, res);
        let flat = tests_per_ray(mesh, &default, &rays);
        let got = tests_per_ray(&m, &default, &turned_rays);
        let sah_flat = tests_per_ray(mesh, &sah, &rays);
        let sah_got = tests_per_ray(&m, &sah, &turned_rays);
        eprintln!(
            "{name} turned by {angles:?}: default {got:.1} tests per ray (unturned {flat:.1}), \
             sah+aabb {sah_got:.1} (unturned {sah_flat:.1})"
        );
        assert!(
            got <= ratio * flat,
            "{name} turned by {angles:?}: {got:.1} tests per ray against {flat:.1} unturned"
        );
        assert!(
            sah_got > 1.3 * sah_flat,
            "{name} turned by {angles:?}: sah+aabb {sah_got:.1} against {sah_flat:.1}"
        );
        let w = WideBvh::from_bvh(&build(&m, &default).unwrap()).unwrap();
        let want = brute_hits(&m, &turned_rays[..turned_rays.len().min(2000)]);
        for (r, h) in turned_rays.iter().zip(&want) {
            assert_eq!(w.intersect(r), *h, "{name} turned by {angles:?}: {r:?}");
        }
    }
}

#[test]
fn turned_blocks_cost_what_unturned_ones_do() {
    check("blocks", &blocks(), 48, 1.1);
}

#[test]
#[cfg_attr(no_shared_meshes, ignore = "needs ../shared/meshes (set OABVH_MESHES)")]
fn turned_sponza_costs_what_the_unturned_one_does() {
    let m = shared_mesh("sponza.obj");
    check("sponza", &m, 48, 1.15);
}
