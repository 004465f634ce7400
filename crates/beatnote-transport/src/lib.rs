//! Light transport: the camera model, counter-based random numbers, the histogram
//! layout the tracer writes, and the plain-Rust reference tracer (twin of
//! shaders/trace.wgsl). The GPU crate uploads [`TransportSetup`] as it is.

pub mod camera;
pub mod random;
pub mod reference;

use beatnote_scene::{FilmOrigin, Light, PixelSampling, Scene};
use bytemuck::{Pod, Zeroable};
use glam::Vec3;

pub use camera::CameraBasis;

/// Path quanta per metre (2²⁰): histogram origins are whole quanta.
/// Keep in sync with `PATH_QUANTA_PER_M` in shaders/trace.wgsl and
/// `beatnote_sensor::phase::PATH_QUANTUM_M`.
pub const PATH_QUANTA_PER_M: f32 = 1_048_576.0;

/// Origin of a pixel no sample has reached yet.
pub const NO_ORIGIN: u32 = u32::MAX;

/// Largest whole number of quanta at or below `path_m`, computed in f32 exactly as
/// the shader does (so origin·q is exact in f32 too).
pub fn origin_quanta_below(path_m: f32) -> u32 {
    (path_m.max(0.0) * PATH_QUANTA_PER_M).floor() as u32
}

pub fn quanta_to_m(quanta: u32) -> f32 {
    quanta as f32 / PATH_QUANTA_PER_M
}

/// Per-pixel record of the tracer. Keep in sync with `PixelHeader` in
/// shaders/trace.wgsl, modulate.wgsl and decode.wgsl.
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

/// A point light as the tracer sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointLight {
    pub position: Vec3,
    /// power / 4π, W/sr.
    pub intensity_w_sr: f32,
}

/// Everything the tracer needs besides the BVH, in the precision it runs at.
#[derive(Debug, Clone, PartialEq)]
pub struct TransportSetup {
    pub camera: CameraBasis,
    pub spp: u32,
    pub center_sampling: bool,
    pub seed: [u32; 2],
    pub bins: u32,
    pub bin_width_m: f32,
    /// Some(q) for a fixed origin, None for "first hit".
    pub fixed_origin_quanta: Option<u32>,
    pub lights: Vec<PointLight>,
    pub albedo: Vec<f32>,
}

impl TransportSetup {
    pub fn new(scene: &Scene) -> Self {
        Self {
            camera: CameraBasis::new(&scene.camera),
            spp: scene.camera.spp,
            center_sampling: scene.camera.sampling == PixelSampling::Center,
            seed: random::seed_words(scene.seed),
            bins: scene.film.temporal_bins,
            bin_width_m: scene.film.bin_width_opl_m as f32,
            fixed_origin_quanta: match scene.film.origin {
                FilmOrigin::FirstHit => None,
                FilmOrigin::Fixed { start_opl_m } => Some(origin_quanta_below(start_opl_m as f32)),
            },
            lights: scene
                .lights
                .iter()
                .map(|l| match l {
                    Light::Point {
                        position_m,
                        power_w,
                    } => PointLight {
                        position: position_m.as_vec3(),
                        intensity_w_sr: (*power_w / (4.0 * std::f64::consts::PI)) as f32,
                    },
                })
                .collect(),
            albedo: scene.materials.iter().map(|m| m.albedo).collect(),
        }
    }

    /// The light's offset from the camera (for radial distance from path length).
    /// With several lights the first one defines the decode geometry.
    pub fn decode_light_offset(&self) -> Vec3 {
        self.lights
            .first()
            .map_or(Vec3::ZERO, |l| l.position - self.camera.position)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_layout_matches_wgsl() {
        assert_eq!(std::mem::size_of::<PixelHeader>(), 16);
        assert_eq!(std::mem::offset_of!(PixelHeader, truth_depth_m), 4);
        assert_eq!(std::mem::offset_of!(PixelHeader, overflow_samples), 8);
        assert_eq!(std::mem::offset_of!(PixelHeader, lit_samples), 12);
    }

    #[test]
    fn origins_are_exact_in_f32() {
        for path in [0.0f32, 1e-7, 0.3, 3.999_999, 15.9, 16.1, 20.000_123, 4000.0] {
            let q = origin_quanta_below(path);
            let back = quanta_to_m(q);
            assert!(back <= path.max(0.0));
            assert_eq!(
                back as f64,
                q as f64 / PATH_QUANTA_PER_M as f64,
                "origin {path} not exact"
            );
        }
    }
}
