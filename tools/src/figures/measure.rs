//! What the figures measure in a decoded depth map: depth error statistics, the key's
//! cross-section and the chart's element heights.

use beatnote_scene::Scene;
use glam::DVec3;

use crate::chart::ChartSidecar;
use crate::key::KeySidecar;
use crate::render::Rendered;

/// The scene's pinhole camera in f64: pixel-centre rays and projections.
pub struct Pinhole {
    pub eye: DVec3,
    pub fwd: DVec3,
    pub right: DVec3,
    pub up: DVec3,
    pub half_w: f64,
    pub half_h: f64,
    pub width: usize,
    pub height: usize,
}

impl Pinhole {
    /// The same frame as `beatnote_transport::CameraBasis` (pixel centres).
    pub fn new(scene: &Scene) -> Self {
        let c = &scene.camera;
        let fwd = (c.look_at_m - c.position_m).normalize();
        let right = fwd.cross(c.up).normalize();
        let up = right.cross(fwd);
        let half_w = (c.fov_deg.to_radians() / 2.0).tan();
        Self {
            eye: c.position_m,
            fwd,
            right,
            up,
            half_w,
            half_h: half_w * c.height_px as f64 / c.width_px as f64,
            width: c.width_px as usize,
            height: c.height_px as usize,
        }
    }

    /// Direction (not normalised) of the ray through the centre of pixel (x, y).
    pub fn dir(&self, x: usize, y: usize) -> DVec3 {
        let ndc_x = 2.0 * (x as f64 + 0.5) / self.width as f64 - 1.0;
        let ndc_y = 1.0 - 2.0 * (y as f64 + 0.5) / self.height as f64;
        self.fwd + ndc_x * self.half_w * self.right + ndc_y * self.half_h * self.up
    }

    /// Where the pixel-centre ray meets the plane z = `z` (world), if it does.
    pub fn hit_z(&self, x: usize, y: usize, z: f64) -> Option<DVec3> {
        let d = self.dir(x, y);
        let t = (z - self.eye.z) / d.z;
        (t > 0.0 && t.is_finite()).then(|| self.eye + t * d)
    }

    /// Continuous pixel coordinates (x, y; pixel centres at +0.5) of a world point.
    pub fn project(&self, p: DVec3) -> (f64, f64) {
        let d = p - self.eye;
        let z = d.dot(self.fwd);
        let ndc_x = d.dot(self.right) / (z * self.half_w);
        let ndc_y = d.dot(self.up) / (z * self.half_h);
        (
            (ndc_x + 1.0) / 2.0 * self.width as f64,
            (1.0 - ndc_y) / 2.0 * self.height as f64,
        )
    }

    /// Planar depth of a world point.
    pub fn planar_depth(&self, p: DVec3) -> f64 {
        (p - self.eye).dot(self.fwd)
    }

    /// Lateral size of one pixel at planar depth `z`.
    pub fn pixel_size_at(&self, z: f64) -> f64 {
        2.0 * self.half_w * z / self.width as f64
    }
}

/// Median of `v` (sorted in place); NaN when empty.
pub fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_unstable_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Z − Z_truth over the pixels that are valid and hit something.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthError {
    pub pixels: usize,
    pub rms_m: f64,
    /// 1.4826 × median |e − median e|: the noise σ, blind to outliers.
    pub robust_sigma_m: f64,
    pub median_m: f64,
    /// Fraction of pixels off by more than a quarter of the unambiguous depth range
    /// (wrapped phase), and the rms without them.
    pub wrapped_fraction: f64,
    pub rms_unwrapped_m: f64,
}

/// Error statistics of a render; `window_m` is the unambiguous *depth* range (half the
/// path window), used to count wrapped pixels.
pub fn depth_error(r: &Rendered, window_m: f64) -> DepthError {
    let z = r.channel("Z");
    let t = r.channel("Z_truth");
    let v = r.channel("valid");
    let mut e: Vec<f64> = (0..z.len())
        .filter(|&i| v[i] > 0.5 && t[i] > 0.0)
        .map(|i| f64::from(z[i]) - f64::from(t[i]))
        .collect();
    let n = e.len();
    if n == 0 {
        return DepthError {
            pixels: 0,
            rms_m: f64::NAN,
            robust_sigma_m: f64::NAN,
            median_m: f64::NAN,
            wrapped_fraction: 0.0,
            rms_unwrapped_m: f64::NAN,
        };
    }
    let rms = (e.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
    let wrapped: Vec<f64> = e
        .iter()
        .copied()
        .filter(|x| x.abs() <= window_m / 4.0)
        .collect();
    let rms_unwrapped =
        (wrapped.iter().map(|x| x * x).sum::<f64>() / wrapped.len().max(1) as f64).sqrt();
    let wrapped_fraction = 1.0 - wrapped.len() as f64 / n as f64;
    let med = median(&mut e);
    let mut dev: Vec<f64> = e.iter().map(|x| (x - med).abs()).collect();
    DepthError {
        pixels: n,
        rms_m: rms,
        robust_sigma_m: 1.4826 * median(&mut dev),
        median_m: med,
        wrapped_fraction,
        rms_unwrapped_m: rms_unwrapped,
    }
}

/// Smallest world-space vertex of the scene (to place a sidecar's mesh frame).
pub fn world_min(scene: &Scene) -> DVec3 {
    scene
        .geometry
        .world_triangles()
        .flatten()
        .fold(DVec3::splat(f64::INFINITY), |m, v| m.min(v))
}

/// The key's cross-section: one image column across the blade.
#[derive(Debug, Clone)]
pub struct KeyProfile {
    /// The image column.
    pub column: usize,
    /// Distance of that column from the key's shoulder, metres (key frame).
    pub x_key_m: f64,
    /// Per image row, top to bottom: height across the blade (key frame y, metres),
    /// true and decoded surface height relative to the front face (metres, positive
    /// towards the camera; NaN where the pixel is invalid or misses).
    pub y_key_m: Vec<f64>,
    pub truth_m: Vec<f64>,
    pub decoded_m: Vec<f64>,
}

impl KeyProfile {
    /// RMS of decoded − truth over the profile's valid pixels (and their count).
    pub fn rms(&self) -> (f64, usize) {
        let e: Vec<f64> = self
            .truth_m
            .iter()
            .zip(&self.decoded_m)
            .filter(|(t, d)| t.is_finite() && d.is_finite())
            .map(|(t, d)| d - t)
            .collect();
        (
            (e.iter().map(|x| x * x).sum::<f64>() / e.len().max(1) as f64).sqrt(),
            e.len(),
        )
    }
}

/// The image column through the key's blade at `x_key_m` from the shoulder (key frame),
/// read from a render of a key scene (camera looking along −z at the front face).
pub fn key_profile(scene: &Scene, key: &KeySidecar, r: &Rendered, x_key_m: f64) -> KeyProfile {
    let cam = Pinhole::new(scene);
    // The scene file moves the mesh; the sidecar's bounds give the offset.
    let offset = world_min(scene) - DVec3::from_array(key.bounds_min_m);
    let front_z = key.front_z_m + offset.z;
    let y_mid = 0.5 * (key.blade_top_y_m + key.blade_bottom_y_m) + offset.y;
    let (px, _) = cam.project(DVec3::new(x_key_m + offset.x, y_mid, front_z));
    let column = (px.floor().max(0.0) as usize).min(cam.width - 1);
    let (x_col, _) = {
        let p = cam
            .hit_z(column, cam.height / 2, front_z)
            .unwrap_or(DVec3::ZERO);
        (p.x - offset.x, p.y)
    };
    let front_depth = cam.planar_depth(DVec3::new(0.0, 0.0, front_z));
    let (z, t, v) = (r.channel("Z"), r.channel("Z_truth"), r.channel("valid"));
    let mut profile = KeyProfile {
        column,
        x_key_m: x_col,
        y_key_m: Vec::new(),
        truth_m: Vec::new(),
        decoded_m: Vec::new(),
    };
    for row in 0..cam.height {
        let i = row * cam.width + column;
        let y = cam
            .hit_z(column, row, front_z)
            .map_or(f64::NAN, |p| p.y - offset.y);
        let hit = t[i] > 0.0;
        profile.y_key_m.push(y);
        profile.truth_m.push(if hit {
            front_depth - f64::from(t[i])
        } else {
            f64::NAN
        });
        profile.decoded_m.push(if hit && v[i] > 0.5 {
            front_depth - f64::from(z[i])
        } else {
            f64::NAN
        });
    }
    profile
}

/// One chart element measured in a decoded depth map.
#[derive(Debug, Clone, PartialEq)]
pub struct ElementHeight {
    pub id: usize,
    pub size_m: f64,
    pub height_m: f64,
    /// Valid pixels whose centre ray lands on the element's top, and on the plate ring.
    pub top_pixels: usize,
    pub ring_pixels: usize,
    /// Plate (median over the ring) minus top (median over the element), metres.
    pub measured_m: f64,
    /// 100 · (measured − height) / height.
    pub error_percent: f64,
}

/// Measures every element of the chart (its scene places the mesh untransformed): the
/// median decoded depth of the plate in a ring around the element minus the median over
/// the element's pixels (those whose centre ray lands on its top). An element no pixel
/// centre lands on is read at the pixel nearest its centre, as a user reading the map
/// there would: it shows the plate, i.e. −100 %.
pub fn chart_heights(scene: &Scene, chart: &ChartSidecar, r: &Rendered) -> Vec<ElementHeight> {
    let cam = Pinhole::new(scene);
    let (z, t, v) = (r.channel("Z"), r.channel("Z_truth"), r.channel("valid"));
    let front = chart.plate_front_z_m;
    let pixel = cam.pixel_size_at(cam.planar_depth(DVec3::new(0.0, 0.0, front)));
    // Clear space between elements is 3 mm; keep the ring off both walls.
    let ring_in = (1.5 * pixel).max(0.4e-3);
    let ring_out = ring_in + (2.5 * pixel).max(0.8e-3);
    let ok = |i: usize| v[i] > 0.5 && t[i] > 0.0;
    chart
        .elements
        .iter()
        .map(|e| {
            let (cx, cy, half) = (e.center_m[0], e.center_m[1], e.size_m / 2.0);
            let (px, py) = cam.project(DVec3::new(cx, cy, e.top_z_m));
            let reach = ((half + ring_out) / pixel).ceil() as isize + 2;
            let (x0, y0) = (px.floor() as isize, py.floor() as isize);
            let mut top = Vec::new();
            let mut ring = Vec::new();
            let mut nearest: Option<(f64, usize)> = None;
            for yy in (y0 - reach).max(0)..(y0 + reach + 1).min(cam.height as isize) {
                for xx in (x0 - reach).max(0)..(x0 + reach + 1).min(cam.width as isize) {
                    let (x, y) = (xx as usize, yy as usize);
                    let i = y * cam.width + x;
                    if let Some(p) = cam.hit_z(x, y, e.top_z_m) {
                        let d = (p.x - cx).abs().max((p.y - cy).abs());
                        if d < half && ok(i) {
                            top.push(f64::from(z[i]));
                        }
                        let r2 = (p.x - cx).powi(2) + (p.y - cy).powi(2);
                        if ok(i) && nearest.is_none_or(|(b, _)| r2 < b) {
                            nearest = Some((r2, i));
                        }
                    }
                    if let Some(p) = cam.hit_z(x, y, front) {
                        let d = (p.x - cx).abs().max((p.y - cy).abs()) - half;
                        if (ring_in..ring_out).contains(&d) && ok(i) {
                            ring.push(f64::from(z[i]));
                        }
                    }
                }
            }
            let top_pixels = top.len();
            if top.is_empty()
                && let Some((_, i)) = nearest
            {
                top.push(f64::from(z[i]));
            }
            let ring_pixels = ring.len();
            let measured = median(&mut ring) - median(&mut top);
            ElementHeight {
                id: e.id,
                size_m: e.size_m,
                height_m: e.height_m,
                top_pixels,
                ring_pixels,
                measured_m: measured,
                error_percent: 100.0 * (measured - e.height_m) / e.height_m,
            }
        })
        .collect()
}
