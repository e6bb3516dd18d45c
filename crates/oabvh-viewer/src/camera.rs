//! The fly camera: position, yaw and pitch, moved at a speed per second so that motion
//! does not depend on the frame rate.

use oabvh::glam::Vec3;
use oabvh::rays::Camera;
use oabvh::Aabb;

/// Which movement keys are held: each axis −1, 0 or +1.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MoveInput {
    /// Forward (+) or back (−).
    pub forward: f32,
    /// Right (+) or left (−).
    pub right: f32,
    /// Up (+) or down (−), along world +Y.
    pub up: f32,
    /// Move four times faster.
    pub fast: bool,
}

/// A first-person camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlyCamera {
    /// Eye position.
    pub pos: Vec3,
    /// Heading about +Y in radians (0 looks along +X).
    pub yaw: f32,
    /// Elevation in radians, kept within ±89°.
    pub pitch: f32,
    /// Units per second.
    pub speed: f32,
    /// Vertical field of view in degrees.
    pub fov: f32,
    home: (Vec3, f32, f32, f32),
}

const MAX_PITCH: f32 = 89.0 * std::f32::consts::PI / 180.0;

impl FlyCamera {
    /// A camera at `eye` looking at `target`, moving at `speed` units per second; this is
    /// also where [`FlyCamera::reset`] returns to.
    pub fn look_at(eye: Vec3, target: Vec3, speed: f32) -> Self {
        let d = (target - eye).normalize_or(Vec3::NEG_Z);
        let yaw = d.z.atan2(d.x);
        let pitch = d.y.clamp(-1.0, 1.0).asin().clamp(-MAX_PITCH, MAX_PITCH);
        Self {
            pos: eye,
            yaw,
            pitch,
            speed,
            fov: 60.0,
            home: (eye, yaw, pitch, speed),
        }
    }

    /// The standard `primary` view of a box (docs/formats.md), at a speed that crosses it
    /// in about 4 s.
    pub fn framing(b: &Aabb) -> Self {
        let c = Camera::primary(b);
        Self::look_at(c.eye, c.target, (b.extent().length() * 0.25).max(1e-6))
    }

    /// Unit view direction.
    pub fn forward(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        Vec3::new(cp * cy, sp, cp * sy)
    }

    /// Unit right direction (horizontal).
    pub fn right(&self) -> Vec3 {
        self.forward().cross(Vec3::Y).normalize_or(Vec3::X)
    }

    /// The pinhole camera to trace with.
    pub fn camera(&self) -> Camera {
        Camera {
            eye: self.pos,
            target: self.pos + self.forward(),
            up: Vec3::Y,
            vfov_degrees: self.fov,
        }
    }

    /// Moves for `dt` seconds with the keys held.
    pub fn advance(&mut self, input: &MoveInput, dt: f32) {
        let v = self.forward() * input.forward + self.right() * input.right + Vec3::Y * input.up;
        let boost = if input.fast { 4.0 } else { 1.0 };
        self.pos += v.normalize_or_zero() * self.speed * boost * dt.clamp(0.0, 0.5);
    }

    /// Turns by a mouse motion of (dx, dy) pixels.
    pub fn look(&mut self, dx: f32, dy: f32) {
        let k = 0.004;
        self.yaw += dx * k;
        self.pitch = (self.pitch - dy * k).clamp(-MAX_PITCH, MAX_PITCH);
    }

    /// Slides sideways and vertically by a mouse motion of (dx, dy) pixels.
    pub fn pan(&mut self, dx: f32, dy: f32) {
        let up = self.right().cross(self.forward());
        let k = self.speed * 0.003;
        self.pos += self.right() * (-dx * k) + up * (dy * k);
    }

    /// Changes the speed by wheel `steps` (each ×1.25).
    pub fn wheel(&mut self, steps: f32) {
        self.speed = (self.speed * 1.25f32.powf(steps)).clamp(1e-6, 1e9);
    }

    /// Back to where the camera started.
    pub fn reset(&mut self) {
        let (p, y, pi, s) = self.home;
        (self.pos, self.yaw, self.pitch, self.speed) = (p, y, pi, s);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn looks_where_it_was_pointed() {
        let c = FlyCamera::look_at(Vec3::ZERO, Vec3::new(3.0, 1.0, -2.0), 1.0);
        let want = Vec3::new(3.0, 1.0, -2.0).normalize();
        assert!((c.forward() - want).length() < 1e-5);
        let cam = c.camera();
        assert!(((cam.target - cam.eye).normalize() - want).length() < 1e-5);
    }

    #[test]
    fn motion_is_frame_rate_independent() {
        let input = MoveInput {
            forward: 1.0,
            right: 1.0,
            ..Default::default()
        };
        let mut a = FlyCamera::look_at(Vec3::ZERO, Vec3::X, 2.0);
        let mut b = a;
        a.advance(&input, 0.1);
        for _ in 0..100 {
            b.advance(&input, 0.001);
        }
        assert!((a.pos - b.pos).length() < 1e-4, "{} vs {}", a.pos, b.pos);
        // Diagonal motion is not faster: 2 units/s for 0.1 s.
        assert!((a.pos.length() - 0.2).abs() < 1e-5);
        let mut f = FlyCamera::look_at(Vec3::ZERO, Vec3::X, 2.0);
        f.advance(
            &MoveInput {
                fast: true,
                ..input
            },
            0.1,
        );
        assert!((f.pos.length() - 0.8).abs() < 1e-5);
    }

    #[test]
    fn pitch_is_clamped_and_reset_returns_home() {
        let mut c = FlyCamera::look_at(Vec3::ONE, Vec3::ZERO, 1.0);
        let home = c;
        c.look(0.0, -1e6);
        assert!(c.pitch <= MAX_PITCH && c.forward().y < 1.0);
        c.pan(10.0, 5.0);
        c.wheel(3.0);
        c.advance(
            &MoveInput {
                up: 1.0,
                ..Default::default()
            },
            1.0,
        );
        assert_ne!(c, home);
        c.reset();
        assert_eq!(c, home);
    }

    #[test]
    fn framing_sees_the_box() {
        let b = Aabb {
            min: Vec3::splat(-1.0),
            max: Vec3::splat(1.0),
        };
        let c = FlyCamera::framing(&b);
        let to_centre = (b.center() - c.pos).normalize();
        assert!(c.forward().dot(to_centre) > 0.999);
    }
}
