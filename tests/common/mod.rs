//! Shared test fixtures: the GPU (a missing adapter is a failure, never a skip) and
//! analytic scenes built in code.
#![allow(dead_code)]

use std::path::PathBuf;

use beatnote_gpu::GpuContext;
use beatnote_scene::*;
use beatnote_sensor::{SensorConfig, Waveform};
use glam::{DVec3, Vec3};

/// The test GPU. Fails loudly when there is no Vulkan adapter: GPU tests are never
/// skipped (CI installs lavapipe; so does the README's test command).
pub fn gpu() -> GpuContext {
    match GpuContext::new(std::env::var("BEATNOTE_ADAPTER").ok().as_deref()) {
        Ok(ctx) => ctx,
        Err(e) => panic!("GPU tests need a Vulkan adapter: {e}"),
    }
}

/// A square of side `size` centred on (0, 0, z), facing +z, as two triangles.
pub fn square(z: f32, size: f32) -> Vec<[Vec3; 3]> {
    let h = size / 2.0;
    let p = |x: f32, y: f32| Vec3::new(x, y, z);
    vec![
        [p(-h, -h), p(h, -h), p(h, h)],
        [p(-h, -h), p(h, h), p(-h, h)],
    ]
}

/// SPEC §10.2: fronto-parallel Lambertian plane at distance `d`, light at the camera.
pub fn plane_scene(d: f64, width: u32, height: u32, spp: u32, sampling: PixelSampling) -> Scene {
    let triangles = square(-d as f32, 8.0 * d as f32);
    Scene {
        source: None,
        seed: 1,
        camera: Camera {
            position_m: DVec3::ZERO,
            look_at_m: DVec3::new(0.0, 0.0, -1.0),
            up: DVec3::Y,
            fov_deg: 60.0,
            width_px: width,
            height_px: height,
            spp,
            sampling,
            lens: Lens::Pinhole,
        },
        integrator: Integrator::default(),
        lights: vec![Light::Point {
            position_m: DVec3::ZERO,
            power_w: 1.0,
        }],
        geometry: Geometry {
            material_index: vec![0; triangles.len()],
            triangles,
            skipped_degenerate: 0,
            skipped_non_finite: 0,
        },
        materials: vec![Material::lambertian(0.5)],
        film: Film {
            bin_width_opl_m: 1e-3,
            temporal_bins: 64,
            origin: FilmOrigin::FirstHit,
        },
        sensor: SensorConfig::homodyne(Waveform::Sine, 30e6),
        output: OutputPaths {
            directory: PathBuf::from("out"),
            name: "plane".into(),
        },
    }
}

/// One pixel per path: a single return of weight 1 placed exactly (origin 2 mm below),
/// in 16 bins of 1 mm — input for the modulation and decode stages alone.
pub fn single_paths(paths: &[f64]) -> beatnote_transport::reference::Transient {
    use beatnote_sensor::phase::PATH_QUANTUM_M;
    use beatnote_transport::{PixelHeader, origin_quanta_below};
    let bins = 16u32;
    let stride = bins as usize + 1;
    let mut headers = Vec::new();
    let mut histogram = vec![[0.0f32; 2]; stride * paths.len()];
    for (i, &l) in paths.iter().enumerate() {
        let origin_quanta = origin_quanta_below((l - 2e-3) as f32);
        let rel = l - origin_quanta as f64 * PATH_QUANTUM_M;
        let b = (rel / 1e-3) as usize;
        histogram[i * stride + b] = [1.0, (rel - b as f64 * 1e-3f32 as f64) as f32];
        headers.push(PixelHeader {
            origin_quanta,
            truth_depth_m: -1.0,
            overflow_samples: 0,
            lit_samples: 1,
        });
    }
    beatnote_transport::reference::Transient {
        first_pixel: 0,
        headers,
        histogram,
        bins,
        bin_width_m: 1e-3,
    }
}
