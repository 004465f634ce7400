//! Plain-Rust twin of shaders/trace.wgsl: the same rays, the same random numbers, the
//! same f32 arithmetic in the same order, the same histogram layout and accumulation.
//! GPU tests compare against it; it is not meant to be fast.
//!
//! The estimator (both twins): unidirectional path tracing. At every vertex but a
//! mirror's, next-event estimation to every point/spot light and to one emissive triangle
//! chosen by power (MIS, power heuristic, against BSDF sampling, which also finds
//! emitters). A path has at most `max_bounces` reflections; Russian roulette (survival
//! probability = throughput) from `rr_start_bounce` reflections on. Path length is kept
//! relative to the pixel's histogram origin L₀ (SPEC §3): ((t₀ + ℓ_last) − L₀) + Σ middle
//! segments, t₀ the camera segment and ℓ_last the one to the light, so the large parts
//! cancel before the middle of an indirect path is added, and a direct path is computed
//! exactly as the direct-light tracer did.

use beatnote_bvh::SceneBvh;
use glam::Vec3;

use crate::random::{DIM_LENS, DIM_PIXEL_ROTATION, R2, dim_bsdf, dim_light, random2, random4};
use crate::sampling::{
    self, KIND_MIRROR, basis, power_heuristic, to_local, to_world, triangle_barycentrics,
};
use crate::{
    Emitter, NO_BIN, NO_ORIGIN, PixelHeader, TraceState, TransportSetup, origin_quanta_below,
    quanta_to_m,
};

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

/// What the reference tracer returns besides the histograms.
#[derive(Debug, Clone, PartialEq)]
pub struct Traced {
    pub transient: Transient,
    /// Per pixel: the sum of every weight, accumulated apart from the bins (Kahan).
    pub steady: Vec<f32>,
    /// Rays traced (camera, continuation, shadow and the centre ray of each pixel).
    pub rays: u64,
}

struct SurfaceHit {
    t: f32,
    point: Vec3,
    normal: Vec3,
    material: u32,
}

fn closest(bvh: &SceneBvh, origin: Vec3, dir: Vec3) -> Option<SurfaceHit> {
    let h = bvh.closest_hit(origin, dir, 0.0, 3.0e38)?;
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

/// Lift off a surface, relative to the coordinates' magnitude (scale-invariant).
pub fn surface_offset(p: Vec3) -> f32 {
    p.abs().max_element().max(1e-30) * 3.0e-6
}

fn kahan_add(sum: &mut f32, comp: &mut f32, x: f32) {
    let y = x - *comp;
    let t = *sum + y;
    *comp = (t - *sum) - y;
    *sum = t;
}

/// Index of the emitter whose CDF interval holds `u` (binary search, as the shader).
pub fn pick_emitter(emitters: &[Emitter], u: f32) -> usize {
    let (mut lo, mut hi) = (0usize, emitters.len() - 1);
    while lo < hi {
        let mid = (lo + hi) / 2;
        if u < emitters[mid].cdf {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    lo
}

/// One pixel's accumulators (twin of the shader's `header`/`state` and its histogram).
struct Pixel<'a> {
    header: PixelHeader,
    state: TraceState,
    hist: &'a mut [[f32; 2]],
    bins: u32,
    bin_width_m: f32,
}

impl Pixel<'_> {
    fn flush_slot(&mut self, k: usize) {
        let st = &mut self.state;
        if st.pending_bin[k] != NO_BIN {
            let h = &mut self.hist[st.pending_bin[k] as usize];
            h[0] += st.pending_w[k] - st.pending_c[k];
            h[1] += st.pending_m[k];
        }
        st.pending_bin[k] = NO_BIN;
        st.pending_w[k] = 0.0;
        st.pending_c[k] = 0.0;
        st.pending_m[k] = 0.0;
    }

    fn flush(&mut self) {
        self.flush_slot(0);
        self.flush_slot(1);
    }

    /// Adds `weight` at path length t0 + tail + last (see the module docs).
    fn contribute(&mut self, t0: f32, tail: f32, last: f32, weight: f32) {
        if self.header.origin_quanta == NO_ORIGIN {
            self.header.origin_quanta =
                origin_quanta_below((t0 + last) + tail - 2.0 * self.bin_width_m);
        }
        let rel = ((t0 + last) - quanta_to_m(self.header.origin_quanta)) + tail;
        let bin = if rel > 0.0 {
            (rel / self.bin_width_m).floor().min(self.bins as f32) as u32
        } else {
            0
        };
        let moment = rel - bin as f32 * self.bin_width_m;
        let k = (bin & 1) as usize;
        if bin != self.state.pending_bin[k] {
            self.flush_slot(k);
            self.state.pending_bin[k] = bin;
        }
        let st = &mut self.state;
        kahan_add(&mut st.pending_w[k], &mut st.pending_c[k], weight);
        st.pending_m[k] += weight * moment;
        kahan_add(&mut st.steady_w, &mut st.steady_c, weight);
        if bin == self.bins {
            self.header.overflow_samples += 1;
        }
        self.header.lit_samples += 1;
    }
}

/// Traces pixels `first_pixel .. first_pixel + count` with all their samples.
pub fn trace(bvh: &SceneBvh, setup: &TransportSetup, first_pixel: u32, count: u32) -> Traced {
    let stride = setup.bins as usize + 1;
    let mut headers = Vec::with_capacity(count as usize);
    let mut steady = Vec::with_capacity(count as usize);
    let mut histogram = vec![[0.0f32; 2]; stride * count as usize];
    let mut rays = 0u64;
    for (local, hist) in histogram.chunks_mut(stride).enumerate() {
        let pixel = first_pixel + local as u32;
        let mut px = Pixel {
            header: PixelHeader {
                origin_quanta: NO_ORIGIN,
                truth_depth_m: -1.0,
                overflow_samples: 0,
                lit_samples: 0,
            },
            state: TraceState {
                pending_bin: [NO_BIN; 2],
                ..Default::default()
            },
            hist,
            bins: setup.bins,
            bin_width_m: setup.bin_width_m,
        };
        init_pixel(bvh, setup, pixel, &mut px);
        for s in setup.first_sample..setup.first_sample + setup.spp {
            trace_sample(bvh, setup, pixel, s, &mut px);
        }
        px.flush();
        rays += px.state.rays as u64;
        steady.push(px.state.steady_w - px.state.steady_c);
        headers.push(px.header);
    }
    Traced {
        transient: Transient {
            first_pixel,
            headers,
            histogram,
            bins: setup.bins,
            bin_width_m: setup.bin_width_m,
        },
        steady,
        rays,
    }
}

/// Direct light only (one reflection), whatever `setup.max_bounces` says.
pub fn trace_direct(
    bvh: &SceneBvh,
    setup: &TransportSetup,
    first_pixel: u32,
    count: u32,
) -> Transient {
    let direct = TransportSetup {
        max_bounces: 1,
        ..setup.clone()
    };
    trace(bvh, &direct, first_pixel, count).transient
}

/// Truth depth from the pixel-centre ray; the histogram origin two bins below the
/// shortest direct path of the centre ray and, with jittered sampling, of the four
/// corner rays (twin of the shader's `init_pixel`).
fn init_pixel(bvh: &SceneBvh, setup: &TransportSetup, pixel: u32, px: &mut Pixel) {
    let cam = &setup.camera;
    let first_hit = setup.fixed_origin_quanta.is_none();
    let probes = if first_hit && !setup.center_sampling {
        5
    } else {
        1
    };
    let mut shortest = 3.0e38f32;
    for k in 0..probes {
        let offset = if k == 0 {
            [0.5, 0.5]
        } else {
            [((k - 1) & 1) as f32, ((k - 1) >> 1) as f32]
        };
        px.state.rays += 1;
        let dir = cam.ray_dir(pixel, offset);
        let Some(c) = closest(bvh, cam.position, dir) else {
            continue;
        };
        if k == 0 {
            px.header.truth_depth_m = c.t * dir.dot(cam.forward);
        }
        for l in &setup.lights {
            shortest = shortest.min(c.t + l.position().distance(c.point));
        }
        if setup.has_emitters() && setup.materials[c.material as usize].emission_w_m2_sr > 0.0 {
            shortest = shortest.min(c.t);
        }
    }
    match setup.fixed_origin_quanta {
        Some(q) => px.header.origin_quanta = q,
        None if shortest < 3.0e38 => {
            px.header.origin_quanta = origin_quanta_below(shortest - 2.0 * setup.bin_width_m);
        }
        None => {}
    }
}

/// Sample `s` of `pixel`'s camera ray: its sub-pixel offset (the pixel's rotated R2
/// sequence, or the centre) and, with a thin lens, its lens position.
fn camera_sample(setup: &TransportSetup, pixel: u32, s: u32) -> crate::CameraRay {
    let cam = &setup.camera;
    let offset = if setup.center_sampling {
        [0.5, 0.5]
    } else {
        let r = random2(setup.seed, pixel, 0, DIM_PIXEL_ROTATION);
        let f = |x: f32| x - x.floor();
        [f(r[0] + s as f32 * R2[0]), f(r[1] + s as f32 * R2[1])]
    };
    let lens_u = if cam.thin_lens {
        let u = random4(setup.seed, pixel, s, DIM_LENS);
        [u[0], u[1]]
    } else {
        [0.0, 0.0]
    };
    cam.ray(pixel, offset, lens_u)
}

/// Where a path is: the optical path so far (`t0` to its first hit, `tail` past it)
/// and its throughput `beta`, with what the estimator weights the next emitter hit by.
struct PathState {
    t0: f32,
    tail: f32,
    beta: f32,
    prev_pdf: f32,
    prev_specular: bool,
    /// 1 / spp: every contribution is a sample's share of the pixel.
    inv_spp: f32,
}

/// A path vertex as the estimator shades it: the hit, its material, its shading frame
/// and the offset that lifts rays leaving it off the surface.
struct Vertex {
    hit: SurfaceHit,
    mat: crate::SurfaceMaterial,
    bt: Vec3,
    bb: Vec3,
    wo: Vec3,
    lift: Vec3,
}

/// Next-event estimation to every point and spot light from vertex `v` (number `v` of
/// the path).
fn sample_delta_lights(
    bvh: &SceneBvh,
    setup: &TransportSetup,
    x: &Vertex,
    v: u32,
    path: &PathState,
    px: &mut Pixel,
) {
    let n = x.hit.normal;
    for (l, light) in setup.lights.iter().enumerate() {
        let to_light = light.position() - x.hit.point;
        let dist = to_light.length();
        let wi = to_light / dist;
        let cos_i = n.dot(wi);
        if cos_i <= 0.0 {
            continue;
        }
        let mut fall = 1.0f32;
        if light.is_spot() {
            fall = light.falloff(-wi);
            if fall <= 0.0 {
                continue;
            }
        }
        // Light 0 at a pinhole camera sees the camera ray's hit by construction.
        let seen = v == 0 && l == 0 && setup.light0_at_camera();
        if !seen {
            px.state.rays += 1;
            if bvh.occluded(x.hit.point + x.lift, wi, 0.0, dist * (1.0 - 1.0e-6)) {
                continue;
            }
        }
        let (f, _) = sampling::eval(&x.mat, x.wo, to_local(wi, x.bt, x.bb, n));
        let mut weight = f * light.intensity_w_sr * cos_i / (dist * dist);
        if light.is_spot() {
            weight *= fall;
        }
        px.contribute(
            path.t0,
            path.tail,
            dist,
            weight * (path.beta * path.inv_spp),
        );
    }
}

/// Next-event estimation to one emissive triangle (picked by power, a uniform point on
/// it), weighted by MIS against BSDF sampling.
fn sample_emitter(
    bvh: &SceneBvh,
    setup: &TransportSetup,
    x: &Vertex,
    (pixel, s, v): (u32, u32, u32),
    path: &PathState,
    px: &mut Pixel,
) {
    let n = x.hit.normal;
    let u = random4(setup.seed, pixel, s, dim_light(v));
    let e = &setup.emitters[pick_emitter(&setup.emitters, u[0])];
    let [b0, b1] = triangle_barycentrics([u[1], u[2]]);
    let (v0, v1, v2) = (Vec3::from(e.v0), Vec3::from(e.v1), Vec3::from(e.v2));
    let y = b0 * v0 + b1 * v1 + (1.0 - b0 - b1) * v2;
    let to = y - x.hit.point;
    let dist2 = to.dot(to);
    let dist = dist2.sqrt();
    let wi = to / dist;
    let cos_i = n.dot(wi);
    let cos_l = (v1 - v0).cross(v2 - v0).normalize().dot(wi).abs();
    if cos_i > 0.0 && cos_l > 0.0 {
        let (f, bsdf_pdf) = sampling::eval(&x.mat, x.wo, to_local(wi, x.bt, x.bb, n));
        let t_max = dist * (1.0 - 1.0e-6) - surface_offset(y) / cos_l;
        if f > 0.0 && t_max > 0.0 {
            px.state.rays += 1;
            if !bvh.occluded(x.hit.point + x.lift, wi, 0.0, t_max) {
                let light_pdf = e.radiance_w_m2_sr / setup.emitter_power * dist2 / cos_l;
                let w = f * cos_i * e.radiance_w_m2_sr / light_pdf
                    * power_heuristic(light_pdf, bsdf_pdf);
                px.contribute(path.t0, path.tail, dist, w * (path.beta * path.inv_spp));
            }
        }
    }
}

/// An emitter the path hit: its radiance, MIS-weighted against the light sample of the
/// vertex before unless that vertex was specular (or the camera).
fn add_emission(setup: &TransportSetup, x: &Vertex, dir: Vec3, path: &PathState, px: &mut Pixel) {
    let mut w = path.beta * x.mat.emission_w_m2_sr;
    if !path.prev_specular {
        let cos_l = -x.hit.normal.dot(dir);
        let light_pdf = x.mat.emission_w_m2_sr / setup.emitter_power * (x.hit.t * x.hit.t) / cos_l;
        w *= power_heuristic(path.prev_pdf, light_pdf);
    }
    px.contribute(path.t0, path.tail, 0.0, w * path.inv_spp);
}

/// Samples the BSDF at `x` for the path's next direction, with Russian roulette past
/// `rr_start_bounce`; None ends the path.
fn continue_path(
    setup: &TransportSetup,
    x: &Vertex,
    (pixel, s, v): (u32, u32, u32),
    path: &mut PathState,
) -> Option<Vec3> {
    let u = random4(setup.seed, pixel, s, dim_bsdf(v));
    let bs = sampling::sample(&x.mat, x.wo, [u[0], u[1]])?;
    path.beta *= bs.weight;
    if path.beta.is_nan() || path.beta <= 0.0 {
        return None;
    }
    path.prev_pdf = bs.pdf;
    path.prev_specular = x.mat.kind == KIND_MIRROR;
    if v + 1 >= setup.rr_start_bounce && v + 1 < setup.max_bounces {
        let q = path.beta.min(1.0);
        if u[2] >= q {
            return None;
        }
        path.beta /= q;
    }
    Some(to_world(bs.wi, x.bt, x.bb, x.hit.normal).normalize())
}

/// One path of `pixel`'s sample `s`: at every vertex, emission hit, light samples, then
/// the next direction.
fn trace_sample(bvh: &SceneBvh, setup: &TransportSetup, pixel: u32, s: u32, px: &mut Pixel) {
    let ray = camera_sample(setup, pixel, s);
    let has_emitters = setup.has_emitters();
    let mut origin = ray.origin;
    let mut dir = ray.dir;
    let mut path = PathState {
        t0: 0.0,
        tail: 0.0,
        beta: 1.0,
        prev_pdf: 0.0,
        prev_specular: true,
        inv_spp: 1.0 / setup.spp as f32,
    };
    for v in 0..=setup.max_bounces {
        px.state.rays += 1;
        let Some(hit) = closest(bvh, origin, dir) else {
            break;
        };
        if v == 0 {
            path.t0 = hit.t + ray.path_offset_m;
        } else {
            path.tail += hit.t;
        }
        let mat = setup.materials[hit.material as usize];
        let n = hit.normal;
        let (bt, bb) = basis(n);
        let x = Vertex {
            wo: to_local(-dir, bt, bb, n),
            lift: n * surface_offset(hit.point),
            hit,
            mat,
            bt,
            bb,
        };
        if has_emitters && mat.emission_w_m2_sr > 0.0 {
            add_emission(setup, &x, dir, &path, px);
        }
        if v == setup.max_bounces {
            break;
        }
        if mat.kind != KIND_MIRROR {
            sample_delta_lights(bvh, setup, &x, v, &path, px);
            if has_emitters {
                sample_emitter(bvh, setup, &x, (pixel, s, v), &path, px);
            }
        }
        if v + 1 == setup.max_bounces && !has_emitters {
            break;
        }
        let Some(next) = continue_path(setup, &x, (pixel, s, v), &mut path) else {
            break;
        };
        dir = next;
        origin = x.hit.point + x.lift;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn emitters(cdf: &[f32]) -> Vec<Emitter> {
        cdf.iter()
            .map(|&c| Emitter {
                cdf: c,
                ..Default::default()
            })
            .collect()
    }

    #[test]
    fn emitter_choice_follows_the_cdf() {
        let e = emitters(&[0.25, 0.5, 0.5, 1.0]);
        assert_eq!(pick_emitter(&e, 0.0), 0);
        assert_eq!(pick_emitter(&e, 0.249), 0);
        assert_eq!(pick_emitter(&e, 0.25), 1);
        // An empty interval (a zero-power emitter) is never chosen.
        assert_eq!(pick_emitter(&e, 0.5), 3);
        assert_eq!(pick_emitter(&e, 0.999_999), 3);
        assert_eq!(pick_emitter(&emitters(&[1.0]), 0.7), 0);
    }

    #[test]
    fn kahan_sum_of_a_million_equal_weights_is_exact_to_f32() {
        let (mut s, mut c) = (0.0f32, 0.0f32);
        let mut naive = 0.0f32;
        let x = 1.0f32 / 3.0;
        for _ in 0..1_000_000 {
            kahan_add(&mut s, &mut c, x);
            naive += x;
        }
        let exact = 1e6 * x as f64;
        assert!(((s - c) as f64 - exact).abs() <= 1e-7 * exact);
        // Why it is needed: the plain f32 sum is far off.
        assert!((naive as f64 - exact).abs() > 1e-5 * exact);
    }
}
