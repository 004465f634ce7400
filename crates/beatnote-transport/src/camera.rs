//! Pinhole camera: pixel → ray direction, in f32 exactly as the shaders compute it.

use beatnote_scene::Camera;
use glam::{DVec3, Vec3};

/// Camera frame as uploaded: `right`/`up` are scaled so that a pixel's direction is
/// normalize(fwd + ndc_x·right + ndc_y·up), ndc in [−1, 1] across the image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraBasis {
    pub position: Vec3,
    pub forward: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    pub width: u32,
    pub height: u32,
}

impl CameraBasis {
    pub fn new(camera: &Camera) -> Self {
        let fwd: DVec3 = (camera.look_at_m - camera.position_m).normalize();
        let right = fwd.cross(camera.up).normalize();
        let up = right.cross(fwd);
        let half_w = (camera.fov_deg.to_radians() / 2.0).tan();
        let half_h = half_w * camera.height_px as f64 / camera.width_px as f64;
        Self {
            position: camera.position_m.as_vec3(),
            forward: fwd.as_vec3(),
            right: (right * half_w).as_vec3(),
            up: (up * half_h).as_vec3(),
            width: camera.width_px,
            height: camera.height_px,
        }
    }

    /// Direction through `offset` ∈ [0,1)² inside `pixel` (row-major, top row first).
    /// Twin of `pixel_ray_dir` in shaders/trace.wgsl.
    pub fn ray_dir(&self, pixel: u32, offset: [f32; 2]) -> Vec3 {
        let px = (pixel % self.width) as f32 + offset[0];
        let py = (pixel / self.width) as f32 + offset[1];
        let ndc_x = 2.0 * px / self.width as f32 - 1.0;
        let ndc_y = 1.0 - 2.0 * py / self.height as f32;
        (self.forward + ndc_x * self.right + ndc_y * self.up).normalize()
    }

    /// Same direction in f64, for analytic checks.
    pub fn ray_dir_f64(&self, pixel: u32, offset: [f64; 2]) -> DVec3 {
        let px = (pixel % self.width) as f64 + offset[0];
        let py = (pixel / self.width) as f64 + offset[1];
        let ndc_x = 2.0 * px / self.width as f64 - 1.0;
        let ndc_y = 1.0 - 2.0 * py / self.height as f64;
        (self.forward.as_dvec3() + ndc_x * self.right.as_dvec3() + ndc_y * self.up.as_dvec3())
            .normalize()
    }
}
