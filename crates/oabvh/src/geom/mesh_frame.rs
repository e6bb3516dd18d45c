//! A mesh's own frame: the orientation its right-angled triangles share most, by area.
//!
//! Architecture is built of rectangles, each split into two right triangles whose legs
//! run along the building's axes. Where the building is turned away from the world axes,
//! none of the fixed rotations ([`super::rotations`]) fits its walls, and oriented boxes
//! fitted in them are loose; the building's own frame, found here, is offered to the
//! oriented fitter beside them.

use super::rotations::Frame;
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use std::collections::HashMap;

/// A right triangle's frame: x along the longer of the two edges at its right angle
/// (|cos| below 1e-4), y along the other, z along its normal; `None` for a triangle
/// without a right angle or of zero area.
pub(crate) fn right_triangle_frame(t: &[Vec3; 3]) -> Option<Frame> {
    let e = [t[1] - t[0], t[2] - t[1], t[0] - t[2]];
    let len2 = e.map(|v| v.length_squared());
    // Edges p and q meet at a corner (q starts where p ends).
    (0..3).find_map(|p| {
        let q = (p + 1) % 3;
        let c = e[p].dot(e[q]);
        if c * c >= 1e-8 * len2[p] * len2[q] {
            return None;
        }
        let x = if len2[p] >= len2[q] { e[p] } else { e[q] }.try_normalize()?;
        let z = e[p].cross(e[q]).try_normalize()?;
        let y = z.cross(x).try_normalize()?;
        Some([x, y, x.cross(y)])
    })
}

/// The frame among the 24 that describe the same box orientation (axes permuted and
/// flipped, right handed) closest to the identity: x the axis most along world x, turned
/// to point along it; y the remaining axis most along world y, likewise.
fn canonical(f: &Frame) -> Frame {
    let most = |c: usize, among: &mut dyn Iterator<Item = usize>| {
        among
            .max_by(|&a, &b| f[a][c].abs().total_cmp(&f[b][c].abs()))
            .expect("candidates")
    };
    let toward = |v: Vec3, c: usize| if v[c] < 0.0 { -v } else { v };
    let i = most(0, &mut (0..3));
    let j = most(1, &mut (0..3).filter(|&k| k != i));
    let (x, y) = (toward(f[i], 0), toward(f[j], 1));
    [x, y, x.cross(y)]
}

/// Triangles per task of the two passes; the tasks' sums are added in order, so the
/// frame found does not depend on how the threads took them.
const CHUNK: usize = 1 << 14;

/// Share of the mesh's area its own frame's triangles must cover to be offered.
const MIN_SHARE: f64 = 0.1;

/// Share of the frame's area the second most faced of its axes must have.
const MIN_FACING: f64 = 0.1;

/// Buckets of canonical frames: x and y axes rounded to this (about 0.6°).
const BUCKET: f32 = 0.01;

/// Frames within this angle (cosine of each axis) of the winning bucket are averaged.
const SAME_COS: f32 = 0.9994; // 2°

/// The orientation shared by the largest area of right triangles, if they cover at least
/// a tenth of the mesh's area, face at least two of its axes (a tenth of that area the
/// second) and it is not the identity's (to 1°): their canonical frames, bucketed by
/// rounded axes, the heaviest bucket's neighbourhood averaged (area weighted) and made
/// orthonormal again. Two parallel passes over the triangles, keeping nothing per
/// triangle, so it adds little to a build.
pub(crate) fn mesh_frame(tris: &[[Vec3; 3]]) -> Option<Frame> {
    let key = |f: &Frame| {
        let q = |v: f32| (v / BUCKET).round() as i32;
        [
            q(f[0].x),
            q(f[0].y),
            q(f[0].z),
            q(f[1].x),
            q(f[1].y),
            q(f[1].z),
        ]
    };
    let area_of = |t: &[Vec3; 3]| 0.5 * ((t[1] - t[0]).cross(t[2] - t[0])).length() as f64;
    // A right triangle's canonical frame, its own frame and its area (computed here
    // unless known).
    let right = |t: &[Vec3; 3], area: Option<f64>| {
        let f = right_triangle_frame(t)?;
        let area = area.unwrap_or_else(|| area_of(t));
        area.is_finite().then(|| (canonical(&f), f, area))
    };
    // First pass: the mesh's area, and each bucket's area with its first frame.
    type Buckets = HashMap<[i32; 6], (f64, Frame)>;
    let parts: Vec<(f64, f64, Buckets)> = tris
        .par_chunks(CHUNK)
        .map(|chunk| {
            let (mut total, mut right_area) = (0f64, 0f64);
            let mut buckets = Buckets::new();
            for t in chunk {
                let area = area_of(t);
                if area.is_finite() {
                    total += area;
                }
                if let Some((c, _, a)) = right(t, Some(area)) {
                    right_area += a;
                    buckets.entry(key(&c)).or_insert((0.0, c)).0 += a;
                }
            }
            (total, right_area, buckets)
        })
        .collect();
    let (mut total, mut right_area) = (0f64, 0f64);
    let mut buckets = Buckets::new();
    for (t, r, part) in parts {
        total += t;
        right_area += r;
        for (k, (a, f)) in part {
            buckets.entry(k).or_insert((0.0, f)).0 += a;
        }
    }
    // Too few right triangles (scanned or organic meshes) to give a frame: no second pass.
    if right_area < MIN_SHARE * total {
        return None;
    }
    // The heaviest bucket; ties to the smaller key, so the answer does not depend on the
    // map's order.
    let (_, &(_, rep)) = buckets
        .iter()
        .max_by(|a, b| a.1 .0.total_cmp(&b.1 .0).then_with(|| b.0.cmp(a.0)))?;
    // Second pass: the frames near it, area weighted, and the area by the frame's axis
    // the triangles face along.
    type Near = (DVec3, DVec3, f64, [f64; 3]);
    let parts: Vec<Near> = tris
        .par_chunks(CHUNK)
        .map(|chunk| {
            let (mut x, mut y, mut weight, mut facing) =
                (DVec3::ZERO, DVec3::ZERO, 0f64, [0f64; 3]);
            for (c, f, a) in chunk.iter().filter_map(|t| right(t, None)) {
                if c[0].dot(rep[0]) >= SAME_COS && c[1].dot(rep[1]) >= SAME_COS {
                    x += c[0].as_dvec3() * a;
                    y += c[1].as_dvec3() * a;
                    weight += a;
                    let n = f[2];
                    let axis = (0..3)
                        .max_by(|&i, &j| n.dot(rep[i]).abs().total_cmp(&n.dot(rep[j]).abs()))
                        .unwrap_or(0);
                    facing[axis] += a;
                }
            }
            (x, y, weight, facing)
        })
        .collect();
    let (mut x, mut y, mut weight, mut facing) = (DVec3::ZERO, DVec3::ZERO, 0f64, [0f64; 3]);
    for (px, py, pw, pf) in parts {
        x += px;
        y += py;
        weight += pw;
        for (a, b) in facing.iter_mut().zip(pf) {
            *a += b;
        }
    }
    if weight <= 0.0 || weight < MIN_SHARE * total {
        return None;
    }
    // Planes facing one way alone (the corrugated roof's strips of one slant) are served
    // by the triangles' own frames, and offering theirs makes such meshes need more tests
    // per ray: a frame is a building's where its triangles face two of its axes.
    facing.sort_by(f64::total_cmp);
    if facing[1] < MIN_FACING * weight {
        return None;
    }
    let x = x.normalize();
    let y = (y - x * x.dot(y)).normalize();
    let frame = [x.as_vec3(), y.as_vec3(), x.cross(y).as_vec3()];
    // The identity is already the first fixed frame.
    let near_identity = frame[0].x >= 0.99985 && frame[1].y >= 0.99985;
    (!near_identity && frame.iter().all(|a| a.is_finite())).then_some(frame)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{EulerRot, Quat};

    /// A grid of unit squares (two right triangles each) in three walls of a box.
    fn walls(q: Quat) -> Vec<[Vec3; 3]> {
        let mut out = Vec::new();
        for (u, v, w) in [
            (Vec3::X, Vec3::Y, Vec3::Z),
            (Vec3::Y, Vec3::Z, Vec3::X),
            (Vec3::Z, Vec3::X, Vec3::Y),
        ] {
            for i in 0..4 {
                for j in 0..4 {
                    let p =
                        |a: f32, b: f32| q * (u * (i as f32 + a) + v * (j as f32 + b) + w * 0.5);
                    out.push([p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0)]);
                    out.push([p(0.0, 0.0), p(1.0, 1.0), p(0.0, 1.0)]);
                }
            }
        }
        out
    }

    /// The frame of turned walls is found (up to the cube's symmetry, to rounding); of
    /// unturned walls, and of a mesh without right angles, none is offered.
    #[test]
    fn finds_the_frame_of_turned_walls() {
        let q = Quat::from_euler(EulerRot::XYZ, 0.5, 0.7, 0.3);
        let f = mesh_frame(&walls(q)).expect("a frame");
        let want = [q * Vec3::X, q * Vec3::Y, q * Vec3::Z];
        for axis in f {
            assert!(
                want.iter().any(|w| w.dot(axis).abs() > 0.99999),
                "{axis} is not an axis of {want:?}"
            );
        }
        assert_eq!(mesh_frame(&walls(Quat::IDENTITY)), None);
        let acute = [[
            Vec3::ZERO,
            Vec3::new(1.0, 0.1, 0.0),
            Vec3::new(0.4, 0.9, 0.2),
        ]; 10];
        assert_eq!(mesh_frame(&acute), None);
        assert_eq!(mesh_frame(&[]), None);
    }

    #[test]
    fn right_triangles_run_along_their_legs() {
        let t = [
            Vec3::ZERO,
            Vec3::new(3.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let f = right_triangle_frame(&t).unwrap();
        assert!(
            (f[0] - Vec3::X).length() < 1e-6 && (f[2] - Vec3::Z).length() < 1e-6,
            "{f:?}"
        );
        let t = [
            Vec3::ZERO,
            Vec3::new(1.0, 0.1, 0.0),
            Vec3::new(0.4, 0.9, 0.2),
        ];
        assert_eq!(right_triangle_frame(&t), None);
    }
}
