//! Pinhole and thin-lens camera: pixel → ray, in f32 exactly as the shaders compute it.

use beatnote_scene::{Camera, DeviceFrame, Lens};
use glam::{DVec3, Vec3};

use crate::sampling::concentric_disk;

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
    /// Thin lens: unit right/up axes scaled by the aperture radius (zero for a pinhole).
    pub lens_right: Vec3,
    pub lens_up: Vec3,
    /// Planar distance of the plane in focus (0 for a pinhole).
    pub focus_distance_m: f32,
    pub thin_lens: bool,
}

/// A camera ray: where it starts, where it goes, and the optical path to add to its hit
/// distance so that the path is measured from the lens centre (ideal lens).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraRay {
    pub origin: Vec3,
    pub dir: Vec3,
    pub path_offset_m: f32,
}

impl CameraBasis {
    /// The camera in device coordinates of `frame` (the frame the scene's triangles are
    /// stored in): its axes are built in world space, f64, then rotated into the frame.
    pub fn new(camera: &Camera, frame: &DeviceFrame) -> Self {
        let fwd: DVec3 = (camera.look_at_m - camera.position_m).normalize();
        let right = fwd.cross(camera.up).normalize();
        let up = right.cross(fwd);
        let [fwd, right, up] = [fwd, right, up].map(|v| frame.to_device_vector(v));
        let half_w = (camera.fov_deg.to_radians() / 2.0).tan();
        let half_h = half_w * camera.height_px as f64 / camera.width_px as f64;
        let (radius, focus) = match camera.lens {
            Lens::Pinhole => (0.0, 0.0),
            Lens::ThinLens {
                aperture_diameter_m,
                focus_distance_m,
            } => (aperture_diameter_m / 2.0, focus_distance_m),
        };
        Self {
            position: frame.to_device(camera.position_m).as_vec3(),
            forward: fwd.as_vec3(),
            right: (right * half_w).as_vec3(),
            up: (up * half_h).as_vec3(),
            width: camera.width_px,
            height: camera.height_px,
            lens_right: (right * radius).as_vec3(),
            lens_up: (up * radius).as_vec3(),
            focus_distance_m: focus as f32,
            thin_lens: radius > 0.0,
        }
    }

    /// The ray of sub-pixel position `offset` and lens sample `lens_u` ∈ [0,1)² (unused
    /// for a pinhole). Twin of `camera_ray` in shaders/trace.wgsl.
    ///
    /// Thin lens: the pinhole ray through the lens centre meets the focus plane at P;
    /// the ray starts at the lens point A and aims at P. An ideal lens is isochronous,
    /// so the optical path from any point X to the sensor is |X − A| + (|P − C| − |P − A|),
    /// C the lens centre; the bracket is computed without cancellation as
    /// (2 (P−C)·(A−C) − |A−C|²) / (|P − C| + |P − A|).
    pub fn ray(&self, pixel: u32, offset: [f32; 2], lens_u: [f32; 2]) -> CameraRay {
        let pin = self.ray_dir(pixel, offset);
        if !self.thin_lens {
            return CameraRay {
                origin: self.position,
                dir: pin,
                path_offset_m: 0.0,
            };
        }
        let d = concentric_disk(lens_u);
        let a = d[0] * self.lens_right + d[1] * self.lens_up;
        let s = self.focus_distance_m / pin.dot(self.forward);
        let q = pin * s - a;
        let len_q = q.length();
        CameraRay {
            origin: self.position + a,
            dir: q / len_q,
            path_offset_m: (2.0 * s * pin.dot(a) - a.dot(a)) / (s + len_q),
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

#[cfg(test)]
mod tests {
    use super::*;
    use beatnote_scene::PixelSampling;

    fn camera(lens: Lens) -> CameraBasis {
        CameraBasis::new(
            &Camera {
                position_m: DVec3::new(0.1, 0.2, 0.3),
                look_at_m: DVec3::new(0.1, 0.2, -1.0),
                up: DVec3::Y,
                fov_deg: 50.0,
                width_px: 16,
                height_px: 12,
                spp: 1,
                sampling: PixelSampling::Jittered,
                lens,
            },
            &DeviceFrame::IDENTITY,
        )
    }

    #[test]
    fn thin_lens_rays_meet_on_the_focus_plane_with_equal_optical_paths() {
        let focus = 0.7;
        let cam = camera(Lens::ThinLens {
            aperture_diameter_m: 0.05,
            focus_distance_m: focus,
        });
        let pin = camera(Lens::Pinhole);
        for pixel in [0, 37, 191] {
            let centre = pin.ray(pixel, [0.3, 0.6], [0.0, 0.0]);
            let s = focus as f32 / centre.dir.dot(cam.forward);
            let target = centre.origin + s * centre.dir;
            for lens_u in [[0.1, 0.9], [0.5, 0.5], [0.99, 0.02], [0.3, 0.4]] {
                let r = cam.ray(pixel, [0.3, 0.6], lens_u);
                // On the lens disc, perpendicular to the view direction.
                let a = r.origin - cam.position;
                assert!(a.length() <= 0.025 * (1.0 + 1e-6));
                assert!(a.dot(cam.forward).abs() < 1e-7);
                // Aims at the pinhole ray's focus-plane point...
                let t = (target - r.origin).length();
                assert!((r.origin + t * r.dir - target).length() < 1e-6);
                // ...with the optical path of the lens-centre ray (isochronous lens).
                let opl = t + r.path_offset_m;
                assert!((opl - s).abs() < 2e-7, "{opl} vs {s}");
            }
        }
        // A pinhole ray starts at the camera with no offset.
        let r = pin.ray(5, [0.5, 0.5], [0.7, 0.1]);
        assert_eq!(r.origin, pin.position);
        assert_eq!(r.path_offset_m, 0.0);
        assert_eq!(r.dir, pin.ray_dir(5, [0.5, 0.5]));
    }
}
