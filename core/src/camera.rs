//! The fly camera: a world position in f64 (so it stays exact far from the origin) and a
//! view direction. Rendering is camera-relative: the GPU only sees offsets from `position`.

use crate::density::params::DensityParams;
use glam::{DVec3, Mat4, Vec3};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub position: DVec3,
    /// Radians; 0 looks along -Z, positive turns right (towards +X).
    pub yaw: f32,
    /// Radians; positive looks up.
    pub pitch: f32,
    /// Vertical field of view in radians.
    pub fov_y: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Self { position: DVec3::new(0.0, 40.0, 0.0), yaw: 0.0, pitch: -0.3, fov_y: 60f32.to_radians() }
    }
}

impl Camera {
    pub const NEAR: f32 = 0.1;

    pub fn forward(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        Vec3::new(sy * cp, sp, -cy * cp)
    }

    pub fn right(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        Vec3::new(cy, 0.0, sy)
    }

    /// Camera-relative view-projection (reverse-Z, infinite far plane).
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        use glam::camera::rh::{proj::directx, view};
        let view = view::look_to_mat4(Vec3::ZERO, self.forward(), Vec3::Y);
        directx::perspective_infinite_reverse(self.fov_y, aspect, Self::NEAR) * view
    }

    /// Keeps the pitch short of straight up or down, where the view basis degenerates.
    pub fn clamp_pitch(&mut self) {
        self.pitch = self.pitch.clamp(-1.55, 1.55);
    }
}

/// A camera above the surface near `(x, z)`, looking out over the terrain.
pub fn start_camera(density: &DensityParams, x: f64, z: f64) -> Camera {
    let ground = density.ground_level(x as f32, z as f32).unwrap_or(0);
    Camera { position: DVec3::new(x, f64::from(ground) + 45.0, z), yaw: 1.85, pitch: -0.2, ..Camera::default() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forward_and_right_are_orthonormal() {
        let c = Camera { yaw: 0.7, pitch: 0.0, ..Camera::default() };
        assert!((c.forward().length() - 1.0).abs() < 1e-6);
        assert!(c.forward().dot(c.right()).abs() < 1e-6);
        assert!(Camera::default().forward().z < 0.0);
    }

    #[test]
    fn a_point_ahead_projects_to_the_centre() {
        let c = Camera { pitch: 0.0, ..Camera::default() };
        let p = c.view_proj(1.5) * glam::Vec4::new(0.0, 0.0, -10.0, 1.0);
        assert!((p.x / p.w).abs() < 1e-6 && (p.y / p.w).abs() < 1e-6);
        assert!(p.z / p.w > 0.0 && p.z / p.w < 1.0);
    }
}
