//! The GPU modulation + decode stages against the f64 reference for the sensors of
//! SPEC §4–§6: Mach–Zehnder cascades with harmonics (cyclic error), multi cascades
//! (K = 2, 3) and multi-frequency unwrapping.

mod common;

use beatnote_gpu::layout::{DecodedPixel, FLAG_RETURN, FLAG_UNWRAP_DISAGREE};
use beatnote_gpu::modulate_and_decode;
use beatnote_scene::PixelSampling;
use beatnote_sensor::config::{SensorConfig, Unwrap, Waveform};
use beatnote_sensor::decode::{PixelHistogram, decode, frames, unwrap};
use beatnote_sensor::frames::SensorModel;
use beatnote_sensor::phase::C_M_PER_S;
use beatnote_transport::TransportSetup;
use beatnote_transport::reference::Transient;

fn reference(model: &SensorModel, tr: &Transient, i: usize) -> beatnote_sensor::decode::Unwrapped {
    let h = PixelHistogram {
        origin_quanta: tr.headers[i].origin_quanta,
        bin_width_m: tr.bin_width_m,
        bins: tr.pixel_bins(i),
    };
    let decoded: Vec<_> = model
        .tables
        .iter()
        .map(|t| decode(t, &frames(t, &h)))
        .collect();
    unwrap(&model.tables, &decoded, model.unwrap)
}

fn run(model: &SensorModel, paths: &[f64]) -> (Transient, Vec<DecodedPixel>) {
    let ctx = common::gpu();
    let n = paths.len() as u32;
    // The camera only maps path to planar depth here; one row of pixels.
    let scene = common::plane_scene(1.0, n, 1, 1, PixelSampling::Center);
    let setup = TransportSetup::new(&scene);
    let tr = common::single_paths(paths);
    let (pixels, _) = modulate_and_decode(&ctx, &setup, &tr, model).unwrap();
    (tr, pixels)
}

/// GPU path in f64, from the wrap count and the phase (the f32 path itself cannot hold
/// sub-µm at 20 m).
fn gpu_path(model: &SensorModel, p: &DecodedPixel) -> f64 {
    (p.wraps as f64 + p.phase_cycles as f64) * model.finest().wavelength_m()
}

#[test]
fn mach_zehnder_cascade_with_harmonics_matches_the_reference() {
    let mut cfg = SensorConfig::mz_cascade(&[1e9], &[1.0], 4.0, 4);
    cfg.harmonics = 3;
    cfg.detector_bandwidth_hz = Some(10.0);
    cfg.range_min_m = 0.1;
    let model = cfg.model().unwrap();
    let lambda = model.finest().wavelength_m();
    let paths: Vec<f64> = (0..64).map(|i| 0.25 + i as f64 / 64.0 * lambda).collect();
    let (tr, pixels) = run(&model, &paths);
    let mut worst_gpu = 0.0f64;
    let mut worst_wiggle = 0.0f64;
    for (i, p) in pixels.iter().enumerate() {
        assert_eq!(p.flags & FLAG_RETURN, FLAG_RETURN);
        let r = reference(&model, &tr, i);
        worst_gpu = worst_gpu.max((gpu_path(&model, p) - r.path_m).abs());
        worst_wiggle = worst_wiggle.max((r.path_m - paths[i]).abs());
    }
    // The reference wiggles by ~κ₂/κ₁·λ/2π ≈ 1e-4 m; the GPU follows it to f32 precision.
    assert!(
        worst_wiggle > 5e-5,
        "the harmonics must show ({worst_wiggle:e} m)"
    );
    assert!(
        worst_gpu < 1e-7 * lambda.max(1.0),
        "GPU vs f64: {worst_gpu:e} m"
    );
}

#[test]
fn multi_cascades_decode_on_the_gpu() {
    for (emit, offsets, rate, n) in [
        (vec![1.0e9, 1.5e9], vec![1.0, 3.0], 16.0, 16),
        (vec![1.0e9, 1.5e9, 2.5e9], vec![1.0, 2.0, 4.0], 32.0, 32),
    ] {
        let mut cfg = SensorConfig::mz_cascade(&emit, &offsets, rate, n);
        cfg.range_min_m = 0.2;
        let model = cfg.model().unwrap();
        let lambda = C_M_PER_S / emit.iter().sum::<f64>();
        let paths: Vec<f64> = (0..20)
            .map(|i| 0.4 + (i as f64 + 0.3) / 20.0 * lambda)
            .collect();
        let (_, pixels) = run(&model, &paths);
        for (p, &l) in pixels.iter().zip(&paths) {
            let got = gpu_path(&model, p);
            assert!(
                (got - l).abs() < 5e-7 * lambda,
                "K = {}: {got} vs {l}",
                emit.len()
            );
        }
    }
}

#[test]
fn multi_frequency_unwrapping_on_the_gpu_across_the_range() {
    let kinect: SensorConfig =
        toml::from_str("type = \"homodyne\"\npreset = \"kinect_v2\"\n").unwrap();
    let mut synthetic = SensorConfig::homodyne(Waveform::Sine, 100e6);
    synthetic.frequencies_hz = vec![100e6, 90e6];
    synthetic.unwrap = Unwrap::Synthetic;
    for (cfg, range) in [(kinect, C_M_PER_S / 16e6), (synthetic, C_M_PER_S / 10e6)] {
        let model = cfg.model().unwrap();
        // Both edges of the unambiguous range and everything between.
        let paths: Vec<f64> = (0..=128)
            .map(|i| 1e-3 + i as f64 / 128.0 * (range - 2e-3))
            .collect();
        let (_, pixels) = run(&model, &paths);
        for (p, &l) in pixels.iter().zip(&paths) {
            assert_eq!(
                p.flags & FLAG_UNWRAP_DISAGREE,
                0,
                "path {l}: measurements disagree"
            );
            assert!(
                (p.path_m as f64 - l).abs() < 1e-5,
                "path {l}: GPU {}",
                p.path_m
            );
        }
    }
}

// 100 GHz at 20 m of path: tests/hard_cases.rs.
