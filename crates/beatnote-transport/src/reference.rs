//! Plain-Rust twin of shaders/trace.wgsl: the same rays, the same f32 arithmetic, the
//! same histogram layout. GPU tests compare against it; it is not meant to be fast.

use beatnote_bvh::SceneBvh;
use glam::Vec3;

use crate::random::jittered_offset;
use crate::{NO_ORIGIN, PixelHeader, TransportSetup, origin_quanta_below, quanta_to_m};

/// Histograms of a range of pixels: `bins + 1` entries each (the last is overflow).
#[derive(Debug, Clone, PartialEq)]
pub struct Transient {
    pub first_pixel: u32,
    pub headers: Vec<PixelHeader>,
    pub histogram: Vec<[f32; 2]>,
    pub bins: u32,
    pub bin_width_m: f32,
}

impl Transient {
    pub fn pixel_bins(&self, local: usize) -> &[[f32; 2]] {
        let stride = self.bins as usize + 1;
        &self.histogram[local * stride..(local + 1) * stride]
    }
}

struct SurfaceHit {
    t: f32,
    point: Vec3,
    normal: Vec3,
    material: u32,
}

fn first_hit(bvh: &SceneBvh, setup: &TransportSetup, dir: Vec3) -> Option<SurfaceHit> {
    let h = bvh.closest_hit(setup.camera.position, dir, 0.0, 3.0e38)?;
    let tri = &bvh.triangles[h.triangle as usize];
    let [v0, v1, v2] = tri.vertices();
    let point = (1.0 - h.u - h.v) * v0 + h.u * v1 + h.v * v2;
    let n = (v1 - v0).cross(v2 - v0).normalize();
    let normal = if n.dot(dir) > 0.0 { -n } else { n };
    Some(SurfaceHit {
        t: h.t,
        point,
        normal,
        material: tri.material,
    })
}

fn surface_offset(p: Vec3) -> f32 {
    p.abs().max_element().max(1e-30) * 3.0e-6
}

/// Traces pixels `first_pixel .. first_pixel + count` with all their samples.
pub fn trace_direct(
    bvh: &SceneBvh,
    setup: &TransportSetup,
    first_pixel: u32,
    count: u32,
) -> Transient {
    let stride = setup.bins as usize + 1;
    let mut headers = Vec::with_capacity(count as usize);
    let mut histogram = vec![[0.0f32; 2]; stride * count as usize];
    let cam = &setup.camera;
    for local in 0..count as usize {
        let pixel = first_pixel + local as u32;
        let hist = &mut histogram[local * stride..(local + 1) * stride];
        let mut header = PixelHeader {
            origin_quanta: NO_ORIGIN,
            truth_depth_m: -1.0,
            overflow_samples: 0,
            lit_samples: 0,
        };
        let centre_dir = cam.ray_dir(pixel, [0.5, 0.5]);
        let centre = first_hit(bvh, setup, centre_dir);
        if let Some(c) = &centre {
            header.truth_depth_m = c.t * centre_dir.dot(cam.forward);
        }
        match setup.fixed_origin_quanta {
            Some(q) => header.origin_quanta = q,
            None => {
                if let (Some(c), false) = (&centre, setup.lights.is_empty()) {
                    let shortest = setup
                        .lights
                        .iter()
                        .map(|l| c.t + l.position.distance(c.point))
                        .fold(f32::MAX, f32::min);
                    header.origin_quanta = origin_quanta_below(shortest - 2.0 * setup.bin_width_m);
                }
            }
        }
        let inv_spp = 1.0 / setup.spp as f32;
        for s in 0..setup.spp {
            let offset = if setup.center_sampling {
                [0.5, 0.5]
            } else {
                jittered_offset(setup.seed, pixel, s)
            };
            let dir = cam.ray_dir(pixel, offset);
            let Some(hit) = first_hit(bvh, setup, dir) else {
                continue;
            };
            let lift = hit.normal * surface_offset(hit.point);
            for light in &setup.lights {
                let to_light = light.position - hit.point;
                let dist = to_light.length();
                let wi = to_light / dist;
                let cos_i = hit.normal.dot(wi);
                if cos_i <= 0.0 || bvh.occluded(hit.point + lift, wi, 0.0, dist * (1.0 - 1.0e-6)) {
                    continue;
                }
                let weight = setup.albedo[hit.material as usize]
                    * std::f32::consts::FRAC_1_PI
                    * light.intensity_w_sr
                    * cos_i
                    / (dist * dist)
                    * inv_spp;
                let path_m = hit.t + dist;
                if header.origin_quanta == NO_ORIGIN {
                    header.origin_quanta = origin_quanta_below(path_m - 2.0 * setup.bin_width_m);
                }
                let rel = path_m - quanta_to_m(header.origin_quanta);
                let bin = if rel > 0.0 {
                    (rel / setup.bin_width_m).floor().min(setup.bins as f32) as u32
                } else {
                    0
                };
                let moment = rel - bin as f32 * setup.bin_width_m;
                hist[bin as usize][0] += weight;
                hist[bin as usize][1] += weight * moment;
                if bin == setup.bins {
                    header.overflow_samples += 1;
                }
                header.lit_samples += 1;
            }
        }
        headers.push(header);
    }
    Transient {
        first_pixel,
        headers,
        histogram,
        bins: setup.bins,
        bin_width_m: setup.bin_width_m,
    }
}
