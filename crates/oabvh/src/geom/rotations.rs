//! The fixed set of rotations oriented boxes are fitted in: the identity plus rotations
//! spread evenly over rotation space.
//!
//! A box looks the same under the 24 rotations of the cube, so only the space of
//! rotations modulo that group needs covering. The set is chosen once, deterministically:
//! 4096 low-discrepancy candidate rotations, then greedy farthest-point selection under
//! the angle distance modulo the cube group, starting from the identity.

use glam::{Quat, Vec3};
use std::sync::OnceLock;

/// Number of fixed rotations, the identity first.
pub const FIXED_ROTATIONS: usize = 16;

/// A frame: three orthonormal axes (rows of a world→frame rotation).
pub type Frame = [Vec3; 3];

/// The identity frame.
pub const IDENTITY: Frame = [Vec3::X, Vec3::Y, Vec3::Z];

fn radical_inverse(mut i: u32, base: u32) -> f32 {
    let mut inv = 1.0 / base as f64;
    let mut r = 0.0f64;
    while i > 0 {
        r += (i % base) as f64 * inv;
        i /= base;
        inv /= base as f64;
    }
    r as f32
}

/// |cos(θ/2)| of the smallest rotation taking `a` to `b` modulo the cube group, i.e. the
/// largest |⟨q, g⟩| over the 48 unit quaternions g of the binary octahedral group, where
/// q = a⁻¹b. Larger means closer.
fn closeness(a: Quat, b: Quat) -> f32 {
    let q = a.inverse() * b;
    let mut c = [q.x.abs(), q.y.abs(), q.z.abs(), q.w.abs()];
    c.sort_by(|x, y| y.total_cmp(x));
    let single = c[0];
    let pair = (c[0] + c[1]) * std::f32::consts::FRAC_1_SQRT_2;
    let all = (c[0] + c[1] + c[2] + c[3]) * 0.5;
    single.max(pair).max(all)
}

/// Converts a rotation to a frame (the rotated basis vectors).
pub fn frame_from_quat(q: Quat) -> Frame {
    [q * Vec3::X, q * Vec3::Y, q * Vec3::Z]
}

/// The fixed rotations as frames; element 0 is the identity.
pub fn fixed_frames() -> &'static [Frame; FIXED_ROTATIONS] {
    static FRAMES: OnceLock<[Frame; FIXED_ROTATIONS]> = OnceLock::new();
    FRAMES.get_or_init(|| {
        // Shoemake's uniform mapping of three Halton coordinates to a unit quaternion.
        let candidates: Vec<Quat> = (1..=4096u32)
            .map(|i| {
                let (u1, u2, u3) = (
                    radical_inverse(i, 2),
                    radical_inverse(i, 3),
                    radical_inverse(i, 5),
                );
                let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
                let (t2, t3) = (std::f32::consts::TAU * u2, std::f32::consts::TAU * u3);
                Quat::from_xyzw(a * t2.sin(), a * t2.cos(), b * t3.sin(), b * t3.cos()).normalize()
            })
            .collect();
        let mut chosen = vec![Quat::IDENTITY];
        // nearest[c]: closeness of candidate c to the chosen set.
        let mut nearest: Vec<f32> = candidates
            .iter()
            .map(|&c| closeness(Quat::IDENTITY, c))
            .collect();
        while chosen.len() < FIXED_ROTATIONS {
            let (best, _) = nearest
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(b.1))
                .expect("candidates");
            let q = candidates[best];
            chosen.push(q);
            for (n, &c) in nearest.iter_mut().zip(&candidates) {
                *n = n.max(closeness(q, c));
            }
        }
        let mut out = [IDENTITY; FIXED_ROTATIONS];
        for (o, q) in out.iter_mut().zip(&chosen).skip(1) {
            *o = frame_from_quat(*q);
        }
        out
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_orthonormal_and_distinct() {
        let f = fixed_frames();
        assert_eq!(f[0], IDENTITY);
        for fr in f.iter() {
            for i in 0..3 {
                assert!((fr[i].length() - 1.0).abs() < 1e-5);
                assert!(fr[i].dot(fr[(i + 1) % 3]).abs() < 1e-5);
            }
            assert!((fr[0].cross(fr[1]) - fr[2]).length() < 1e-5, "right handed");
        }
        // No two frames are the same box orientation (closeness 1 means equal mod cube).
        let qs: Vec<Quat> = f
            .iter()
            .map(|fr| Quat::from_mat3(&glam::Mat3::from_cols(fr[0], fr[1], fr[2])))
            .collect();
        for i in 0..qs.len() {
            for j in 0..i {
                assert!(
                    closeness(qs[i], qs[j]) < 0.99,
                    "frames {i} and {j} nearly coincide"
                );
            }
        }
    }
}
