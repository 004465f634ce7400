//! Property tests of the f64 reference decode (SPEC §6): a single return anywhere in the
//! unambiguous window decodes back to its own path, and no finite frames (however large,
//! small or inconsistent) give a NaN path.

use beatnote_sensor::decode::{PixelHistogram, decode, frames, unwrap};
use beatnote_sensor::frames::FrameTable;
use beatnote_sensor::phase::PATH_QUANTUM_M;
use beatnote_sensor::{SensorConfig, Waveform};
use proptest::prelude::*;

const BIN_WIDTH_M: f32 = 1e-3;

/// The frame tables of a homodyne camera at `frequencies_hz` whose window starts at
/// path 2·`range_min_m` (coarsest first, as `SensorConfig::measurements` orders them).
fn tables(waveform: Waveform, frequencies_hz: &[f64], range_min_m: f64) -> Vec<FrameTable> {
    let mut cfg = SensorConfig::homodyne(waveform, frequencies_hz[0]);
    cfg.frequencies_hz = frequencies_hz.to_vec();
    cfg.range_min_m = range_min_m;
    // One harmonic: a square wave's 3rd and 5th alias into a 4-bucket decode.
    cfg.harmonics = 1;
    cfg.measurements()
        .unwrap()
        .iter()
        .map(|m| m.frame_table())
        .collect()
}

/// A histogram with all its weight `w` at path `path_m` (origin ~1 cm below it).
fn single_path(path_m: f64, w: f32, bins: &mut Vec<[f32; 2]>) -> PixelHistogram<'_> {
    let origin_quanta = ((path_m - 0.0105).max(0.0) / PATH_QUANTUM_M) as u32;
    let rel = path_m - origin_quanta as f64 * PATH_QUANTUM_M;
    let b = (rel / BIN_WIDTH_M as f64) as usize;
    bins.clear();
    bins.resize(33, [0.0; 2]);
    bins[b] = [w, (w as f64 * (rel - b as f64 * BIN_WIDTH_M as f64)) as f32];
    PixelHistogram {
        origin_quanta,
        bin_width_m: BIN_WIDTH_M,
        bins,
    }
}

fn waveform() -> impl Strategy<Value = Waveform> {
    prop_oneof![Just(Waveform::Sine), Just(Waveform::Square)]
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 4096,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// One frequency: any path in [2·range_min, 2·range_min + λ) decodes to itself.
    #[test]
    fn a_single_path_in_the_window_decodes_to_itself(
        waveform in waveform(),
        frequency_hz in 1e6f64..2e9,
        range_min_m in 0.0f64..500.0,
        position in 1e-6f64..(1.0 - 1e-6),
        weight in 1e-6f32..1e3,
    ) {
        let tables = tables(waveform, &[frequency_hz], range_min_m);
        let table = &tables[0];
        let lambda = table.wavelength_m();
        let path = 2.0 * range_min_m + position * lambda;
        let mut bins = Vec::new();
        let h = single_path(path, weight, &mut bins);
        let d = decode(table, &frames(table, &h));
        // The f32 first moment places the path to ~1e-10 m; the window edges by phase.
        let tolerance = 1e-7 + 1e-9 * path;
        prop_assert!(d.has_return);
        prop_assert!(
            (d.path_m - path).abs() <= tolerance,
            "path {path} decoded to {} (λ = {lambda}, window start {})",
            d.path_m,
            2.0 * range_min_m
        );
        prop_assert!((d.amplitude - weight as f64).abs() <= 1e-5 * weight as f64);
        let u = unwrap(&tables, &[d], Default::default());
        prop_assert!((u.path_m - path).abs() <= tolerance);
    }

    /// Two or three frequencies unwrapped coarse-to-fine: a path in the coarsest window
    /// comes back, and every refinement agrees.
    #[test]
    fn a_single_path_unwraps_across_frequencies(
        coarse_hz in 5e6f64..20e6,
        ratios in prop::collection::vec(1.5f64..4.0, 1..3),
        position in 1e-3f64..(1.0 - 1e-3),
    ) {
        let mut freqs = vec![coarse_hz];
        for r in &ratios {
            freqs.push(freqs.last().unwrap() * r);
        }
        let tables = tables(Waveform::Sine, &freqs, 0.0);
        let path = position * tables[0].wavelength_m();
        let mut bins = Vec::new();
        let h = single_path(path, 1.0, &mut bins);
        let decoded: Vec<_> = tables.iter().map(|t| decode(t, &frames(t, &h))).collect();
        let u = unwrap(&tables, &decoded, Default::default());
        prop_assert!(u.consistent, "inconsistent unwrap of {path}: {u:?}");
        prop_assert!((u.path_m - path).abs() <= 1e-7 + 1e-9 * path, "{path} → {}", u.path_m);
    }

    /// Whatever finite frames a pixel records, the decoded path and phase are never NaN
    /// (a pixel with no usable signal is "no return", not NaN).
    #[test]
    fn finite_frames_never_decode_to_nan(
        waveform in waveform(),
        frequency_hz in 1e6f64..2e9,
        range_min_m in 0.0f64..500.0,
        exponent in -300i32..300,
        mantissas in prop::collection::vec(-1.0f64..1.0, 4),
    ) {
        let tables = tables(waveform, &[frequency_hz], range_min_m);
        let table = &tables[0];
        let scale = 10f64.powi(exponent);
        let frames: Vec<f64> = mantissas.iter().map(|m| m * scale).collect();
        prop_assume!(frames.iter().all(|f| f.is_finite()));
        let d = decode(table, &frames);
        prop_assert!(!d.path_m.is_nan(), "frames {frames:?} → {d:?}");
        prop_assert!(!d.phase_cycles.is_nan(), "frames {frames:?} → {d:?}");
        prop_assert!((0.0..1.0).contains(&d.phase_cycles), "{d:?}");
        let u = unwrap(&tables, &[d], Default::default());
        prop_assert!(!u.path_m.is_nan());
    }

    /// The same at the extremes of f64: huge, tiny and mixed-sign frames.
    #[test]
    fn extreme_finite_frames_never_decode_to_nan(
        frames in prop::collection::vec(
            prop_oneof![
                Just(f64::MAX), Just(-f64::MAX), Just(f64::MIN_POSITIVE), Just(0.0), Just(-0.0),
                Just(5e-324), -1e300f64..1e300,
            ],
            4,
        ),
    ) {
        let tables = tables(Waveform::Sine, &[30e6], 0.0);
        let d = decode(&tables[0], &frames);
        prop_assert!(!d.path_m.is_nan(), "frames {frames:?} → {d:?}");
        prop_assert!(!d.phase_cycles.is_nan(), "frames {frames:?} → {d:?}");
    }
}
