//! BVH hits equal brute-force hits on generated meshes, for every builder and hull.

mod common;
use common::*;
use oabvh::glam::Vec3;
use oabvh::mesh::{corrugated_roof, random_soup, uv_sphere, RoofParams};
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
