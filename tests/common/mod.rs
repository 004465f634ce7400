//! Shared test fixtures: the GPU (a missing adapter is a failure, never a skip) and
//! analytic scenes built in code.
#![allow(dead_code)]

use beatnote_gpu::GpuContext;
use beatnote_scene::*;
use beatnote_sensor::config::PhotonConfig;
use beatnote_sensor::noise::HC_J_M;
use glam::Vec3;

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

/// SPEC §10.2: fronto-parallel Lambertian plane at distance `d`, light at the camera
/// (the transport crate's base scene: 60° pinhole at the origin, 1 W point light, 64 bins
/// of 1 mm, 30 MHz homodyne sine).
pub fn plane_scene(d: f64, width: u32, height: u32, spp: u32, sampling: PixelSampling) -> Scene {
    let mut scene = beatnote_transport::test_scenes::base_scene(width, height, spp);
    scene.camera.sampling = sampling;
    scene.output.name = "plane".into();
    beatnote_transport::test_scenes::add_mesh(
        &mut scene,
        square(-d as f32, 8.0 * d as f32),
        Material::lambertian(0.5),
    );
    scene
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

/// A photon budget giving `per_unit` electrons per frame unit.
pub fn photon(per_unit: f64) -> PhotonConfig {
    let (qe, wavelength) = (0.5, 850e-9);
    PhotonConfig {
        wavelength_m: wavelength,
        quantum_efficiency: qe,
        pixel_pitch_m: None,
        f_number: None,
        collection_factor_m2_sr: Some(per_unit * HC_J_M / (qe * wavelength)),
        attenuation_db: 0.0,
    }
}

/// Renders `scene` on the test GPU with `options` (BVH, setup and sensor model from the
/// scene).
pub fn render_with(
    scene: &Scene,
    options: &beatnote_gpu::RenderOptions,
) -> Result<beatnote_gpu::RenderResult, beatnote_gpu::GpuError> {
    let bvh =
        beatnote_bvh::SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index)
            .unwrap();
    beatnote_gpu::run_stages(
        &gpu(),
        &beatnote_transport::TransportSetup::new(scene),
        &bvh,
        &scene.sensor.model().unwrap(),
        options,
        &mut |_| {},
    )
}

/// The f64 phasor of a [`plane_scene`] pixel at `frequency_hz`: Σ over the very jittered
/// sub-pixel samples the renderer draws (CPU twin of its sampler) of cos/r² ·
/// e^{−ik(2r − `path_offset_m`)}, r the sample ray's distance to the plane at `d`, light
/// at the camera. An offset near the pixel's path keeps the phase small at long range.
pub fn plane_pixel_phasor(
    setup: &beatnote_transport::TransportSetup,
    pixel: u32,
    d: f64,
    frequency_hz: f64,
    path_offset_m: f64,
) -> beatnote_sensor::Complex64 {
    let k = std::f64::consts::TAU * frequency_hz / beatnote_sensor::phase::C_M_PER_S;
    (0..setup.spp)
        .map(|s| {
            let o = beatnote_transport::random::jittered_offset(setup.seed, pixel, s);
            let dir = setup.camera.ray_dir_f64(pixel, [o[0] as f64, o[1] as f64]);
            let cos = -dir.z;
            let r = d / cos;
            beatnote_sensor::Complex64::from_polar(cos / (r * r), -k * (2.0 * r - path_offset_m))
        })
        .sum()
}

/// [`beatnote_gpu::run_stages`] with the default options and no progress callback; panics on
/// an error.
pub fn render_defaults(
    ctx: &GpuContext,
    setup: &beatnote_transport::TransportSetup,
    bvh: &beatnote_bvh::SceneBvh,
    sensor: &beatnote_sensor::model::SensorModel,
) -> beatnote_gpu::RenderResult {
    beatnote_gpu::run_stages(
        ctx,
        setup,
        bvh,
        sensor,
        &beatnote_gpu::RenderOptions::default(),
        &mut |_| {},
    )
    .unwrap()
}

/// Pixel `i` of `tr` as the sensor crate's decode reads it.
pub fn histogram(
    tr: &beatnote_transport::reference::Transient,
    i: usize,
) -> beatnote_sensor::decode::PixelHistogram<'_> {
    beatnote_sensor::decode::PixelHistogram {
        origin_quanta: tr.headers[i].origin_quanta,
        bin_width_m: tr.bin_width_m,
        bins: tr.pixel_bins(i),
    }
}

/// The f64 twin's decode of pixel `i` of `tr`: its frames, each table's phasor, unwrapped.
pub fn reference_unwrap(
    model: &beatnote_sensor::model::SensorModel,
    tr: &beatnote_transport::reference::Transient,
    i: usize,
) -> beatnote_sensor::decode::Unwrapped {
    use beatnote_sensor::decode::{decode, frames, unwrap};
    let h = histogram(tr, i);
    let decoded: Vec<_> = model
        .tables
        .iter()
        .map(|t| decode(t, &frames(t, &h)))
        .collect();
    unwrap(&model.tables, &decoded, model.unwrap)
}

/// A xorshift64 generator from `seed`: each call, the next number in [0, 1) (24 bits).
pub fn xorshift(seed: u64) -> impl FnMut() -> f32 {
    let mut state = seed;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// The committed scene file `name` (relative to the scenes directory), its meshes made
/// first where they are missing.
pub fn scene_file(name: &str) -> Scene {
    let scenes = beatnote_tools::default_scenes_dir();
    beatnote_tools::ensure(&scenes).expect("scene meshes");
    beatnote_tools::render::load(&scenes.join(name)).unwrap_or_else(|e| panic!("{name}: {e:#}"))
}
