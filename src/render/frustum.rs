//! Culling: a chunk is drawn only where its box meets the view frustum.

use glam::{Mat4, Vec3, Vec4};

/// The five finite planes of a view frustum (camera-relative; the far plane is at infinity).
pub struct Frustum {
    planes: [Vec4; 5],
}

impl Frustum {
    pub fn new(view_proj: Mat4) -> Self {
        let r = |i| view_proj.row(i);
        // Left, right, bottom, top, near (reverse-Z: near is w - z >= 0; the far plane is at infinity).
        Self { planes: [r(3) + r(0), r(3) - r(0), r(3) + r(1), r(3) - r(1), r(3) - r(2)] }
    }

    pub fn intersects_box(&self, min: Vec3, max: Vec3) -> bool {
        self.planes.iter().all(|p| {
            let corner = Vec3::select(p.truncate().cmpge(Vec3::ZERO), max, min);
            p.truncate().dot(corner) + p.w >= 0.0
        })
    }
}

#[cfg(test)]
mod tests {
    use super::Frustum;
    use crate::render::Camera;
    use glam::Vec3;

    #[test]
    fn frustum_keeps_what_is_ahead_and_culls_what_is_behind() {
        let cam = Camera { pitch: 0.0, ..Camera::default() };
        let f = Frustum::new(cam.view_proj(1.0));
        assert!(f.intersects_box(Vec3::new(-1.0, -1.0, -20.0), Vec3::new(1.0, 1.0, -18.0)));
        assert!(!f.intersects_box(Vec3::new(-1.0, -1.0, 18.0), Vec3::new(1.0, 1.0, 20.0)));
        assert!(!f.intersects_box(Vec3::new(100.0, -1.0, -20.0), Vec3::new(102.0, 1.0, -18.0)));
    }
}
