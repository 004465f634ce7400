//! The GPU modulation + decode stages against the f64 reference for the sensors of
//! SPEC §4–§6: Mach–Zehnder cascades with harmonics (cyclic error), multi cascades
//! (K = 2, 3) and multi-frequency unwrapping.

mod common;

use beatnote_gpu::layout::{DecodedPixel, FLAG_RETURN, FLAG_UNWRAP_DISAGREE};
use beatnote_gpu::modulate_and_decode;
use beatnote_scene::PixelSampling;
use beatnote_sensor::config::{SensorConfig, Unwrap, Waveform};
use beatnote_sensor::decode::frames;
use beatnote_sensor::model::SensorModel;
use beatnote_sensor::phase::C_M_PER_S;
use beatnote_transport::TransportSetup;
use beatnote_transport::reference::Transient;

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
        let r = common::reference_unwrap(&model, &tr, i);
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

/// The modulation stage accumulates several lines per pass over a histogram
/// (modulate.wgsl, LINE_GROUP); every line of a measurement with more lines than one pass
/// holds, and not a multiple of it, must reach the frames with its own coefficients.
#[test]
fn every_line_of_a_wide_measurement_reaches_the_frames() {
    let mut cfg = SensorConfig::mz_cascade(&[1.0e9, 1.5e9, 2.5e9], &[1.0, 2.0, 4.0], 32.0, 32);
    cfg.harmonics = 2;
    cfg.range_min_m = 0.2;
    let model = cfg.model().unwrap();
    let lines: Vec<usize> = model.tables.iter().map(|t| t.lines()).collect();
    assert!(
        lines.iter().any(|&l| l > 4 && l % 4 != 0),
        "lines per measurement {lines:?}"
    );
    // Several returns per pixel at different weights and sub-bin positions.
    let paths = [0.45, 0.8, 1.3, 1.75, 2.2];
    let mut tr = common::single_paths(&paths);
    let stride = tr.bins as usize + 1;
    for (i, bins) in tr.histogram.chunks_mut(stride).enumerate() {
        for (b, bin) in bins.iter_mut().enumerate().skip(5).step_by(3) {
            let w = 0.1 + 0.07 * (b + i) as f32;
            *bin = [w, w * 1e-4 * ((b * 7 + i) % 10) as f32];
        }
    }
    let ctx = common::gpu();
    let scene = common::plane_scene(1.0, paths.len() as u32, 1, 1, PixelSampling::Center);
    let setup = TransportSetup::new(&scene);
    let (_, got) = modulate_and_decode(&ctx, &setup, &tr, &model).unwrap();
    let per_pixel = model.frames_per_pixel();
    for i in 0..paths.len() {
        let h = common::histogram(&tr, i);
        let mut offset = 0;
        for (m, table) in model.tables.iter().enumerate() {
            let want = frames(table, &h);
            let scale = want.iter().fold(0.0f64, |s, x| s.max(x.abs()));
            for (k, &w) in want.iter().enumerate() {
                let g = got[i * per_pixel + offset + k] as f64;
                assert!(
                    (g - w).abs() <= 2e-6 * scale,
                    "pixel {i}, measurement {m}, frame {k}: GPU {g} vs f64 {w}"
                );
            }
            offset += table.frames;
        }
    }
}
