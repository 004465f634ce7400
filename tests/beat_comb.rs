//! SPEC §12 beat-comb decode on the GPU: several lines of one cascade capture decoded
//! from the same frames and unwrapped coarse to fine, against the f64 twin
//! (`SensorModel::decode_pixel`) and the truth, across the whole coarse window, on a
//! rendered tilted plane, and under shot noise against the Gaussian-tail prediction of
//! mis-unwrapped pixels.

mod common;

use beatnote_gpu::layout::{DecodedPixel, FLAG_RETURN, FLAG_UNWRAP_DISAGREE};
use beatnote_gpu::{RenderOptions, modulate_and_decode};
use beatnote_scene::{Material, PixelSampling};
use beatnote_sensor::config::{NoiseConfig, SensorConfig, Unwrap};
use beatnote_sensor::decode::{PixelHistogram, frames};
use beatnote_sensor::frames::SensorModel;
use beatnote_transport::TransportSetup;
use beatnote_transport::reference::Transient;
use glam::Vec3;

/// SPEC §12's example comb: 1 GHz and 0.9 GHz, δ = 10 and 25 Hz, F = 280 Hz, N = 56;
/// lines at 0.1, 0.9, 1 and 1.9 GHz, unambiguous over 3 m of path from 2·range_min_m.
fn comb(range_min_m: f64) -> SensorConfig {
    let mut cfg = SensorConfig::mz_cascade(&[1e9, 0.9e9], &[10.0, 25.0], 280.0, 56);
    cfg.unwrap = Unwrap::BeatComb;
    cfg.range_min_m = range_min_m;
    cfg
}

fn run(model: &SensorModel, tr: &Transient) -> Vec<DecodedPixel> {
    let n = tr.headers.len() as u32;
    let scene = common::plane_scene(1.0, n, 1, 1, PixelSampling::Center);
    modulate_and_decode(&common::gpu(), &TransportSetup::new(&scene), tr, model)
        .unwrap()
        .0
}

/// The GPU's path in f64 from its wraps and phase (the f32 path cannot hold µm at m).
fn gpu_path(model: &SensorModel, p: &DecodedPixel) -> f64 {
    (p.wraps as f64 + p.phase_cycles as f64) * model.finest().wavelength_m()
}

/// The f64 twin's path of pixel `i` of `tr`.
fn twin_path(model: &SensorModel, tr: &Transient, i: usize) -> (f64, bool) {
    let h = PixelHistogram {
        origin_quanta: tr.headers[i].origin_quanta,
        bin_width_m: tr.bin_width_m,
        bins: tr.pixel_bins(i),
    };
    let record: Vec<f64> = model.tables.iter().flat_map(|t| frames(t, &h)).collect();
    let (_, u) = model.decode_pixel(&record);
    (u.path_m, u.consistent)
}

#[test]
fn the_comb_decodes_the_whole_coarse_window_on_the_gpu_as_its_twin() {
    let model = comb(0.25).model().unwrap();
    let coarse = model.steps[0].table.wavelength_m();
    let fine = model.finest().wavelength_m();
    assert_eq!(model.steps.len(), 4);
    // 19 fine wavelengths over the window [0.5, 3.5) m of path.
    let paths: Vec<f64> = (0..384)
        .map(|i| 0.5 + coarse * (i as f64 + 0.5) / 384.0)
        .collect();
    let tr = common::single_paths(&paths);
    let pixels = run(&model, &tr);
    for (i, (p, &l)) in pixels.iter().zip(&paths).enumerate() {
        assert_eq!(p.flags & FLAG_RETURN, FLAG_RETURN, "path {l}");
        assert_eq!(
            p.flags & FLAG_UNWRAP_DISAGREE,
            0,
            "path {l}: steps disagree"
        );
        let (twin, consistent) = twin_path(&model, &tr, i);
        assert!(consistent);
        let got = gpu_path(&model, p);
        // The f32 lock-in: ~1e-6 of a cycle of the finest line.
        assert!(
            (got - twin).abs() < 1e-5 * fine,
            "path {l}: GPU {got} vs f64 {twin}"
        );
        assert!((twin - l).abs() < 1e-6, "path {l}: f64 {twin}");
    }
    // The all-plus line alone (the paper's decode) wraps every 15.8 cm.
    let mut single = comb(0.25);
    single.unwrap = Unwrap::CoarseToFine;
    let alone = single.model().unwrap();
    let wrapped = run(&alone, &tr)
        .iter()
        .zip(&paths)
        .filter(|(p, l)| (gpu_path(&alone, p) - **l).abs() > fine / 4.0)
        .count();
    assert!(wrapped > 300, "{wrapped} of 384 wrap with one line");
}

#[test]
fn a_tilted_plane_deeper_than_ten_fine_wavelengths_renders_unwrapped() {
    // Depth 0.76 → 1.47 m across the image: paths 1.5 → 3.4 m (radial), 12 fine
    // wavelengths, inside the comb's window [0.6, 3.6) m.
    let mut scene = beatnote_transport::test_scenes::base_scene(48, 6, 1);
    scene.camera.sampling = PixelSampling::Center;
    let z = |x: f32| -1.0 - 0.55 * x;
    let (x0, x1) = (-1.5f32, 3.0f32);
    beatnote_transport::test_scenes::add_mesh(
        &mut scene,
        beatnote_transport::test_scenes::quad(
            Vec3::new(x0, -2.0, z(x0)),
            Vec3::new(x1, -2.0, z(x1)),
            Vec3::new(x1, 2.0, z(x1)),
            Vec3::new(x0, 2.0, z(x0)),
        ),
        Material::lambertian(0.6),
    );
    scene.sensor = comb(0.3);
    let out = common::render_with(&scene, &RenderOptions::default()).unwrap();
    let model = scene.sensor.model().unwrap();
    let fine = model.finest().wavelength_m();
    let (mut lo, mut hi) = (f64::MAX, 0.0f64);
    for p in &out.pixels {
        let path = p.path_m as f64;
        assert_eq!(p.flags & FLAG_RETURN, FLAG_RETURN);
        assert_eq!(p.flags & FLAG_UNWRAP_DISAGREE, 0);
        let truth = p.truth_depth_m as f64;
        lo = lo.min(path);
        hi = hi.max(path);
        // The pixel-centre ray's own path, decoded: f32 rounding only.
        assert!(
            (p.depth_m as f64 - truth).abs() < 2e-5,
            "depth {} vs truth {truth}",
            p.depth_m
        );
    }
    assert!(
        2.0 * (hi - lo) > 10.0 * fine,
        "the plane spans {lo}..{hi} m"
    );
}

#[test]
fn mis_unwrapped_pixels_follow_the_gaussian_tail_of_the_coarse_steps() {
    // Identical pixels, one return of weight 1 at 2.1 m; shot noise at three photon
    // budgets. The coarse 100 MHz line is the weak, long step (σ_L = σ_φ · 0.48 m).
    let n = 4096;
    let path = 2.1;
    let tr = common::single_paths(&vec![path; n]);
    for per_unit in [4e5, 7e5, 1.3e6] {
        let mut cfg = comb(0.25);
        cfg.photon = Some(common::photon(per_unit));
        cfg.noise = Some(NoiseConfig {
            shot: true,
            ..Default::default()
        });
        let model = cfg.model().unwrap();
        let sigmas = model.path_sigmas_m(1.0, path).unwrap();
        let fail = model.unwrap_failure_probabilities(&sigmas);
        let predicted = 1.0 - fail.iter().map(|p| 1.0 - p).product::<f64>();
        let pixels = run(&model, &tr);
        let fine = model.finest().wavelength_m();
        let wrong = pixels
            .iter()
            .filter(|p| (gpu_path(&model, p) - path).abs() > fine / 2.0)
            .count() as f64
            / n as f64;
        // 4 Monte-Carlo standard errors of a fraction. (Measured: 0.0222, 0.0957, 0.2095
        // against 0.0189, 0.0849, 0.1928 predicted, 1.5 to 2.7 standard errors above: at
        // σ_φ ≈ 0.27 rad the noisy phase has slightly heavier tails than a Gaussian.)
        let tolerance = 4.0 * (predicted * (1.0 - predicted) / n as f64).sqrt();
        assert!(
            (wrong - predicted).abs() < tolerance,
            "{per_unit:e} e⁻ per unit: {wrong:.4} mis-unwrapped, predicted {predicted:.4} (σ_L {sigmas:?}, per step {fail:?})"
        );
        assert!(
            predicted > 0.005 && predicted < 0.5,
            "{predicted}: pick other budgets"
        );
    }
}
