//! `.oabvh` files round-trip, and corrupt ones are refused with a clear error.

use oabvh::io::{from_bytes, to_bytes};
use oabvh::rays::random_rays;
use oabvh::{build, BuildOptions, Builder, HullKind, Mesh};

mod common;

#[test]
fn round_trip_gives_the_same_hits() {
    for (mesh, builder, hull) in [
        (Mesh::embedded(), Builder::Ploc, HullKind::Obb),
        (Mesh::embedded(), Builder::Ploc, HullKind::Aabb),
        (common::room(), Builder::Sbvh, HullKind::Obb),
    ] {
        let bvh = build(&mesh, &BuildOptions::new(builder, hull)).unwrap();
        assert_eq!(bvh.pieces.is_empty(), builder == Builder::Ploc);
        let bytes = to_bytes(&bvh);
        assert_eq!(
            bytes[6],
            if bvh.pieces.is_empty() { 1 } else { 2 },
            "version"
        );
        let back = from_bytes("t.oabvh", &bytes).unwrap();
        back.validate(&mesh).unwrap();
        assert_eq!(back.nodes, bvh.nodes);
        assert_eq!(back.pieces, bvh.pieces);
        for r in random_rays(&mesh, 2000, 5) {
            assert_eq!(back.intersect(&r), bvh.intersect(&r));
        }
    }
}

#[test]
fn corrupt_files_are_refused() {
    let mesh = Mesh::embedded();
    let bvh = build(&mesh, &BuildOptions::new(Builder::Ploc, HullKind::Obb)).unwrap();
    let good = to_bytes(&bvh);
    let e = from_bytes("t.oabvh", &good[..good.len() - 1]).unwrap_err();
    assert!(e.to_string().contains("do not fit"), "{e}");
    let e = from_bytes("t.oabvh", b"hello").unwrap_err();
    assert!(e.to_string().contains("bad magic"), "{e}");
    // A node count of 2^60 must not be believed.
    let mut huge = good.clone();
    huge[10..18].copy_from_slice(&(1u64 << 60).to_le_bytes());
    assert!(from_bytes("t.oabvh", &huge).is_err());
    // Point the root's first child past the end.
    let mut bad_child = good.clone();
    bad_child[26..30].copy_from_slice(&u32::MAX.to_le_bytes());
    let e = from_bytes("t.oabvh", &bad_child).unwrap_err();
    assert!(e.to_string().contains("invalid hierarchy"), "{e}");
    // Shrink the root's hull: it no longer contains its triangles.
    let mut shrunk = good.clone();
    let hull0 = 26 + 8 * bvh.nodes.len() + 12 * 4; // root's half extents
    shrunk[hull0..hull0 + 4].copy_from_slice(&0.001f32.to_le_bytes());
    let e = from_bytes("t.oabvh", &shrunk).unwrap_err();
    assert!(e.to_string().contains("does not contain"), "{e}");
}
