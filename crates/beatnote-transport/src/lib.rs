//! Light transport: the camera model, counter-based random numbers, direction sampling
//! and BSDFs, the histogram layout the tracer writes, and the plain-Rust reference tracer
//! (twin of shaders/trace.wgsl). The GPU crate uploads [`TransportSetup`] as it is.

pub mod camera;
pub mod chi2;
pub mod random;
pub mod reference;
pub mod sampling;
pub mod test_scenes;

use beatnote_scene::{DeviceFrame, FilmOrigin, Light, MaterialKind, PixelSampling, Scene};
use bytemuck::{Pod, Zeroable};
use glam::{DVec3, Vec3};

pub use camera::{CameraBasis, CameraRay};

/// Path quanta per metre (2²⁰): histogram origins are whole quanta.
/// `PATH_QUANTA_PER_M` in shaders/trace.wgsl and `beatnote_sensor::phase::PATH_QUANTUM_M`
/// are the same number (checked by beatnote-gpu's `layout` tests and the sensor's).
pub const PATH_QUANTA_PER_M: f32 = 1_048_576.0;

/// Origin of a pixel no sample has reached yet.
pub const NO_ORIGIN: u32 = u32::MAX;

/// Largest whole number of quanta at or below `path_m`, computed in f32 exactly as
/// the shader does (so origin·q is exact in f32 too).
pub fn origin_quanta_below(path_m: f32) -> u32 {
    (path_m.clamp(0.0, MAX_ORIGIN_PATH_M) * PATH_QUANTA_PER_M).floor() as u32
}

/// Largest histogram origin, metres of path: a u32 of quanta holds 4096 m, and the top
/// value is [`NO_ORIGIN`]. Paths beyond it are binned relative to it, so they land in
/// the overflow bin (counted and reported) instead of wrapping or reading as "no
/// return". The shader's `MAX_ORIGIN_PATH_M` (shaders/trace.wgsl) is checked against it.
pub const MAX_ORIGIN_PATH_M: f32 = 4095.0;

pub fn quanta_to_m(quanta: u32) -> f32 {
    quanta as f32 / PATH_QUANTA_PER_M
}

/// Per-pixel record of the tracer: `PixelHeader` in shaders/shared/pixel.wgsl, checked
/// field by field against naga's layout by beatnote-gpu's `layout` tests.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PixelHeader {
    /// Histogram origin in quanta of 2⁻²⁰ m; [`NO_ORIGIN`] if nothing was seen.
    pub origin_quanta: u32,
    /// Planar depth of the pixel-centre ray's first hit, metres; −1 on a miss.
    pub truth_depth_m: f32,
    /// Samples that landed in the overflow bin (past the last bin).
    pub overflow_samples: u32,
    /// Sample–light pairs that contributed.
    pub lit_samples: u32,
}

/// A point or spot light as the tracer sees it: `Light` in shaders/trace/bindings.wgsl
/// (layout checked by beatnote-gpu's `layout` tests).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct DeltaLight {
    pub position: [f32; 3],
    /// On-axis radiant intensity, W/sr (power / 4π for a point light).
    pub intensity_w_sr: f32,
    /// Spot axis (unit); zero for a point light.
    pub direction: [f32; 3],
    /// Spot: cos of the cutoff half-angle (dark beyond). Point: [`NO_CONE`].
    pub cos_cutoff: f32,
    /// Spot: cos of the beam-width half-angle (full intensity within).
    pub cos_beam: f32,
    pub _pad: [u32; 3],
}

/// `cos_cutoff` of a point light: no cone.
pub const NO_CONE: f32 = -2.0;

impl DeltaLight {
    pub fn position(&self) -> Vec3 {
        self.position.into()
    }

    pub fn is_spot(&self) -> bool {
        self.cos_cutoff > -1.5
    }

    /// Spot falloff toward direction `to_surface` (unit, light → surface).
    pub fn falloff(&self, to_surface: Vec3) -> f32 {
        let cos = Vec3::from(self.direction).dot(to_surface);
        sampling::falloff_step(self.cos_cutoff, self.cos_beam, cos)
    }
}

/// A surface as the tracer sees it: `Material` in shaders/shared/sampling.wgsl (layout
/// checked by beatnote-gpu's `layout` tests).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct SurfaceMaterial {
    /// `sampling::KIND_*`.
    pub kind: u32,
    pub albedo: f32,
    /// GGX α = roughness² (at least `sampling::MIN_GGX_ALPHA`).
    pub alpha: f32,
    /// Emitted radiance (both faces), W·m⁻²·sr⁻¹.
    pub emission_w_m2_sr: f32,
}

/// An emissive triangle for light sampling: `Emitter` in shaders/trace/bindings.wgsl
/// (layout checked by beatnote-gpu's `layout` tests).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Emitter {
    pub v0: [f32; 3],
    /// Probability of choosing an emitter up to and including this one (by power).
    pub cdf: f32,
    pub v1: [f32; 3],
    pub area_m2: f32,
    pub v2: [f32; 3],
    pub radiance_w_m2_sr: f32,
}

/// Per-pixel accumulator state of the tracer, kept between sample passes so that the
/// output does not depend on how samples are batched: `TraceState` in
/// shaders/trace/bindings.wgsl (layout checked by beatnote-gpu's `layout` tests).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct TraceState {
    /// Two slots of pending (not yet written) contributions, slot = bin parity, so a
    /// pixel straddling two bins never writes before its last sample. Their bins
    /// ([`NO_BIN`] if empty):
    pub pending_bin: [u32; 2],
    /// Σ weight pending, with its Kahan compensation.
    pub pending_w: [f32; 2],
    pub pending_c: [f32; 2],
    /// Σ weight·(L − L_b) pending.
    pub pending_m: [f32; 2],
    /// Σ of every weight of the pixel (the steady-state value), Kahan-compensated.
    pub steady_w: f32,
    pub steady_c: f32,
    /// Rays traced for this pixel (camera, continuation and shadow rays).
    pub rays: u32,
    /// The next sample to trace (the GPU splits a pass where its loop budget runs out).
    pub next_sample: u32,
}

pub const NO_BIN: u32 = u32::MAX;

/// Everything the tracer needs besides the BVH, in the precision it runs at.
#[derive(Debug, Clone, PartialEq)]
pub struct TransportSetup {
    pub camera: CameraBasis,
    /// Samples traced per pixel: indices `first_sample .. first_sample + spp` of the
    /// pixel's sample sequence, each weighted 1/spp.
    pub spp: u32,
    /// 0 for a whole render; a scene in motion gives each piece of an exposure its own
    /// run of the sequence (stratified in time).
    pub first_sample: u32,
    pub center_sampling: bool,
    pub seed: [u32; 2],
    pub bins: u32,
    pub bin_width_m: f32,
    /// Some(q) for a fixed origin, None for "first hit".
    pub fixed_origin_quanta: Option<u32>,
    /// Point and spot lights: every one is sampled at every path vertex.
    pub lights: Vec<DeltaLight>,
    /// Indexed by a triangle's material.
    pub materials: Vec<SurfaceMaterial>,
    /// Emissive triangles (area lights), one sampled per vertex by power.
    pub emitters: Vec<Emitter>,
    /// Σ area · radiance over the emitters, m²·W·m⁻²·sr⁻¹ (light-selection normaliser).
    pub emitter_power: f32,
    /// Most reflections per path (1: direct light only).
    pub max_bounces: u32,
    /// Russian roulette from this many reflections on.
    pub rr_start_bounce: u32,
}

impl TransportSetup {
    pub fn new(scene: &Scene) -> Self {
        Self {
            camera: CameraBasis::new(&scene.camera, &scene.geometry.frame),
            spp: scene.camera.spp,
            first_sample: 0,
            center_sampling: scene.camera.sampling == PixelSampling::Center,
            seed: random::seed_words(scene.seed),
            bins: scene.film.temporal_bins,
            bin_width_m: scene.film.bin_width_opl_m as f32,
            fixed_origin_quanta: match scene.film.origin {
                FilmOrigin::FirstHit => None,
                FilmOrigin::Fixed { start_opl_m } => Some(origin_quanta_below(start_opl_m as f32)),
            },
            lights: (scene.lights.iter())
                .map(|l| delta_light(l, &scene.geometry.frame))
                .collect(),
            materials: scene
                .materials
                .iter()
                .map(|m| SurfaceMaterial {
                    kind: match m.kind {
                        MaterialKind::Lambertian => sampling::KIND_LAMBERTIAN,
                        MaterialKind::Mirror => sampling::KIND_MIRROR,
                        MaterialKind::Ggx => sampling::KIND_GGX,
                    },
                    albedo: m.albedo,
                    alpha: (m.roughness * m.roughness).max(sampling::MIN_GGX_ALPHA),
                    emission_w_m2_sr: m.emission_w_m2_sr,
                })
                .collect(),
            emitters: Vec::new(),
            emitter_power: 0.0,
            max_bounces: scene.integrator.max_bounces.max(1),
            rr_start_bounce: scene.integrator.rr_start_bounce.max(1),
        }
        .with_emitters(scene)
    }

    /// Collects the emissive triangles and their power CDF (f64, then f32).
    fn with_emitters(mut self, scene: &Scene) -> Self {
        let mut total = 0.0f64;
        let mut emitters = Vec::new();
        let mut cumulative = Vec::new();
        let g = &scene.geometry;
        for (tri, &m) in g.triangles.iter().zip(&g.material_index) {
            let radiance = scene.materials[m as usize].emission_w_m2_sr;
            if radiance <= 0.0 {
                continue;
            }
            let [a, b, c] = tri.map(|v| v.as_dvec3());
            let area = 0.5 * (b - a).cross(c - a).length();
            total += area * radiance as f64;
            cumulative.push(total);
            emitters.push(Emitter {
                v0: tri[0].into(),
                cdf: 0.0,
                v1: tri[1].into(),
                area_m2: area as f32,
                v2: tri[2].into(),
                radiance_w_m2_sr: radiance,
            });
        }
        for (e, c) in emitters.iter_mut().zip(cumulative) {
            e.cdf = (c / total) as f32;
        }
        if let Some(last) = emitters.last_mut() {
            last.cdf = 1.0;
        }
        self.emitters = emitters;
        self.emitter_power = total as f32;
        self
    }

    /// Light 0 sits at a pinhole camera's position: the camera ray's own hit is visible
    /// from it by construction, so that shadow ray is not traced.
    ///
    /// Why that is exact: the camera ray leaves the pinhole o and its closest hit is p, at
    /// distance t. The shadow ray from p to a light at o runs along the same segment,
    /// reversed, so anything that blocked it would cross the camera ray at some t' < t
    /// and would have been the closest hit instead: the test can only answer "visible"
    /// (a reversed ray could disagree only through rounding — its start lifted off the
    /// surface, an edge tested from the other side — which the shortcut is free of). It
    /// holds for the camera ray's hit only (a bounce's vertex is not on a ray from o), for
    /// light 0 only when it is exactly at o, and not for a thin lens, whose rays leave the
    /// whole aperture; `tests/effects.rs` renders each case against the plain path.
    pub fn light0_at_camera(&self) -> bool {
        !self.camera.thin_lens
            && self
                .lights
                .first()
                .is_some_and(|l| l.position() == self.camera.position)
    }

    /// True when some surface emits (area lights are sampled and can be hit).
    pub fn has_emitters(&self) -> bool {
        !self.emitters.is_empty()
    }

    /// Paths go past their first bounce (more than one bounce, or emitters to hit): the
    /// tracer traces paths, not packets of camera rays with their shadow rays.
    pub fn path_traces(&self) -> bool {
        self.max_bounces > 1 || self.has_emitters()
    }

    /// The light's offset from the camera (for radial distance from path length).
    /// With several lights the first one defines the decode geometry.
    pub fn decode_light_offset(&self) -> Vec3 {
        self.lights
            .first()
            .map_or(Vec3::ZERO, |l| l.position() - self.camera.position)
    }
}

/// A light in device coordinates of `frame`.
fn delta_light(light: &Light, frame: &DeviceFrame) -> DeltaLight {
    let intensity_w_sr = light.peak_intensity_w_sr() as f32;
    let position = frame.to_device(light.position_m()).as_vec3().into();
    match light {
        Light::Point { .. } => DeltaLight {
            position,
            intensity_w_sr,
            direction: [0.0; 3],
            cos_cutoff: NO_CONE,
            cos_beam: NO_CONE,
            _pad: [0; 3],
        },
        Light::Spot {
            direction,
            cutoff_angle_deg,
            beam_width_deg,
            ..
        } => {
            let d: DVec3 = frame.to_device_vector(*direction).normalize();
            DeltaLight {
                position,
                intensity_w_sr,
                direction: d.as_vec3().into(),
                cos_cutoff: cutoff_angle_deg.to_radians().cos() as f32,
                cos_beam: beam_width_deg.to_radians().cos() as f32,
                _pad: [0; 3],
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_layout_matches_wgsl() {
        // The other structs are checked against naga in beatnote-gpu's layout test.
        assert_eq!(std::mem::size_of::<DeltaLight>(), 48);
        assert_eq!(std::mem::size_of::<SurfaceMaterial>(), 16);
        assert_eq!(std::mem::size_of::<Emitter>(), 48);
        assert_eq!(std::mem::size_of::<TraceState>(), 48);
        assert_eq!(std::mem::size_of::<PixelHeader>(), 16);
        assert_eq!(std::mem::offset_of!(PixelHeader, truth_depth_m), 4);
        assert_eq!(std::mem::offset_of!(PixelHeader, overflow_samples), 8);
        assert_eq!(std::mem::offset_of!(PixelHeader, lit_samples), 12);
    }

    #[test]
    fn origins_are_exact_in_f32() {
        for path in [
            0.0f32, 1e-7, 0.3, 3.999_999, 15.9, 16.1, 20.000_123, 4000.0, 4095.0,
        ] {
            let q = origin_quanta_below(path);
            let back = quanta_to_m(q);
            assert!(back <= path.max(0.0));
            assert_eq!(
                back as f64,
                q as f64 / PATH_QUANTA_PER_M as f64,
                "origin {path} not exact"
            );
        }
        // Past 4095 m the origin stays there: never NO_ORIGIN, never wrapped.
        for path in [4095.5f32, 4096.0, 5000.0, 1e30, f32::INFINITY] {
            assert_eq!(origin_quanta_below(path), origin_quanta_below(4095.0));
            assert_ne!(origin_quanta_below(path), NO_ORIGIN);
        }
    }
}
