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
use beatnote_sensor::decode::frames;
use beatnote_sensor::model::SensorModel;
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
    let h = common::histogram(tr, i);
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
    // Measured: 0.0222, 0.0957, 0.2095 against 0.0189, 0.0849, 0.1928 predicted, 1.5 to
    // 2.7 standard errors above: at σ_φ ≈ 0.27 rad the noisy phase has slightly heavier
    // tails than a Gaussian.
    let n = 4096;
    for per_unit in [4e5, 7e5, 1.3e6] {
        let (wrong, predicted) = mis_unwrapped(&comb(0.25), per_unit, 2.1, n);
        assert!(
            (wrong - predicted).abs() < four_sigma(predicted, n),
            "{per_unit:e} e⁻ per unit: {wrong:.4} mis-unwrapped, predicted {predicted:.4}"
        );
    }
}

/// A fine 1 GHz capture then a coarse 100 MHz one (`[[sensor.capture]]`), unwrapped
/// coarse to fine.
fn two_captures() -> SensorConfig {
    let mut cfg = SensorConfig::mz_sequence(&[(1e9, 10.0, 40.0, 4), (1e8, 5.0, 20.0, 8)]);
    cfg.range_min_m = 0.2;
    cfg
}

/// Shot noise at `per_unit` electrons per frame unit on `n` pixels of one return at
/// `path_m`: (the fraction the GPU decodes off by a wrap, the predicted fraction).
fn mis_unwrapped(cfg: &SensorConfig, per_unit: f64, path_m: f64, n: usize) -> (f64, f64) {
    let mut cfg = cfg.clone();
    cfg.photon = Some(common::photon(per_unit));
    cfg.noise = Some(NoiseConfig {
        shot: true,
        ..Default::default()
    });
    let model = cfg.model().unwrap();
    let sigmas = model.path_sigmas_m(1.0, path_m).unwrap();
    let fail = model.unwrap_failure_probabilities(&sigmas);
    let predicted = 1.0 - fail.iter().map(|p| 1.0 - p).product::<f64>();
    assert!(
        predicted > 0.005 && predicted < 0.5,
        "{per_unit:e}: predicted {predicted}, pick another budget (σ_L {sigmas:?})"
    );
    let fine = model.finest().wavelength_m();
    let wrong = run(&model, &common::single_paths(&vec![path_m; n]))
        .iter()
        .filter(|p| (gpu_path(&model, p) - path_m).abs() > fine / 2.0)
        .count() as f64
        / n as f64;
    (wrong, predicted)
}

/// 4 Monte-Carlo standard errors of a fraction `p` of `n`.
fn four_sigma(p: f64, n: usize) -> f64 {
    4.0 * (p * (1.0 - p) / n as f64).sqrt()
}

#[test]
fn sequential_captures_decode_on_the_gpu_as_their_twin() {
    let model = two_captures().model().unwrap();
    assert_eq!(model.tables.len(), 2);
    assert_eq!(model.frames_per_pixel(), 12);
    let fine = model.finest().wavelength_m();
    let paths: Vec<f64> = (0..256).map(|i| 0.45 + 2.9 * i as f64 / 256.0).collect();
    let tr = common::single_paths(&paths);
    for (i, (p, &l)) in run(&model, &tr).iter().zip(&paths).enumerate() {
        assert_eq!(p.flags & FLAG_UNWRAP_DISAGREE, 0, "path {l}");
        let (twin, _) = twin_path(&model, &tr, i);
        assert!((gpu_path(&model, p) - twin).abs() < 1e-5 * fine, "path {l}");
        assert!((twin - l).abs() < 1e-6, "path {l}: f64 {twin}");
    }
}

#[test]
fn sequential_captures_mis_unwrap_as_predicted() {
    // The coarse 100 MHz capture's σ decides. (Measured: 0.0674 against 0.0628.)
    let n = 4096;
    let (wrong, predicted) = mis_unwrapped(&two_captures(), 6e3, 1.7, n);
    assert!(
        (wrong - predicted).abs() < four_sigma(predicted, n),
        "{wrong:.4} mis-unwrapped, predicted {predicted:.4}"
    );
}

#[test]
fn a_head_sized_sphere_one_metre_away_decodes_unwrapped_from_one_capture() {
    // A sphere 22 cm across (a head) whose front is 1 m away, at the figures' photon
    // budget (1 W at the camera, 10 µm pixels at f/2, shot noise), seen by the bust's
    // comb: 1.5 + 0.4 GHz, η = 1.84, lines "0+" and "+0" of one 100 ms capture.
    let mut scene = beatnote_transport::test_scenes::base_scene(48, 48, 1);
    scene.camera.sampling = PixelSampling::Center;
    scene.camera.fov_deg = 16.0;
    beatnote_transport::test_scenes::add_mesh(
        &mut scene,
        beatnote_transport::test_scenes::icosphere(glam::DVec3::new(0.0, 0.0, -1.11), 0.11, 4),
        Material::lambertian(0.5),
    );
    let mut cfg = SensorConfig::mz_cascade(&[1.5e9, 0.4e9], &[10.0, 30.0], 560.0, 56);
    for e in cfg.emit.iter_mut().chain(cfg.demod.iter_mut()) {
        e.modulation_depth_rad = Some(1.84);
    }
    cfg.unwrap = Unwrap::BeatComb;
    cfg.comb_lines = Some(vec!["0+".into(), "+0".into()]);
    cfg.range_min_m = 0.95;
    cfg.photon = Some(beatnote_sensor::config::PhotonConfig::lens(10e-6, 2.0));
    cfg.noise = Some(NoiseConfig {
        shot: true,
        ..Default::default()
    });
    scene.sensor = cfg.clone();
    // (pixels on the sphere, of them valid, valid but off by a wrap, rms of the rest)
    let depth_errors = |scene: &beatnote_scene::Scene| -> (usize, usize, usize, f64) {
        let out = common::render_with(scene, &RenderOptions::default()).unwrap();
        let (mut seen, mut valid, mut wrapped, mut sum2) = (0, 0, 0, 0.0);
        for p in out.pixels.iter().filter(|p| p.truth_depth_m > 0.0) {
            seen += 1;
            if p.flags & FLAG_RETURN == 0 || p.flags & FLAG_UNWRAP_DISAGREE != 0 {
                continue;
            }
            valid += 1;
            let e = p.depth_m as f64 - p.truth_depth_m as f64;
            if e.abs() > 0.025 {
                wrapped += 1;
            } else {
                sum2 += e * e;
            }
        }
        (
            seen,
            valid,
            wrapped,
            (sum2 / (valid - wrapped).max(1) as f64).sqrt(),
        )
    };
    let (seen, valid, wrapped, rms) = depth_errors(&scene);
    assert!(seen > 800, "{seen} pixels see the sphere");
    // A limb pixel whose steps disagree is flagged invalid, not decoded wrong.
    assert!(valid as f64 > 0.99 * seen as f64, "{valid} of {seen} valid");
    assert_eq!(wrapped, 0, "{wrapped} of {valid} valid pixels wrapped");
    assert!(rms < 2e-3, "rms {rms} m");
    // The same capture's all-plus 1.9 GHz line alone has 7.9 cm of range: it wraps.
    let mut single = scene.clone();
    single.sensor.unwrap = Unwrap::CoarseToFine;
    single.sensor.comb_lines = None;
    let (_, _, wrapped_alone, _) = depth_errors(&single);
    assert!(wrapped_alone > seen / 10, "{wrapped_alone} of {seen}");
    eprintln!(
        "head: {valid} of {seen} pixels valid, none wrapped, rms {rms:.2e} m; the 1.9 GHz line alone: {wrapped_alone} wrapped"
    );
}
