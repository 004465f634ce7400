//! SPEC §10 known answers for the sensor model (f64 reference path): the paper's
//! Table 1 and Fig. 11, cyclic error of square waves in closed form, the exposure
//! integral, cascades of K = 1, 2, 3 Mach–Zehnder modulators, and unwrapping.

use std::f64::consts::{PI, TAU};

use beatnote_sensor::Complex64;
use beatnote_sensor::config::{SensorConfig, Unwrap, Waveform};
use beatnote_sensor::decode::{PixelHistogram, decode, frames, unwrap};
use beatnote_sensor::frames::{FrameTable, Measurement, exposure_integral};
use beatnote_sensor::model::SensorModel;
use beatnote_sensor::phase::{C_M_PER_S, PATH_QUANTUM_M, path_per_degree_m};

/// A histogram holding one return of weight `w` at path `path_m`.
struct OnePath {
    origin_quanta: u32,
    bins: Vec<[f32; 2]>,
}

impl OnePath {
    fn new(path_m: f64, w: f32) -> Self {
        let origin_quanta = ((path_m - 0.002).max(0.0) / PATH_QUANTUM_M) as u32;
        let rel = path_m - origin_quanta as f64 * PATH_QUANTUM_M;
        let b = (rel / 1e-3) as usize;
        let mut bins = vec![[0.0f32; 2]; 8];
        bins[b] = [w, (w as f64 * (rel - b as f64 * 1e-3f32 as f64)) as f32];
        Self {
            origin_quanta,
            bins,
        }
    }
    fn hist(&self) -> PixelHistogram<'_> {
        PixelHistogram {
            origin_quanta: self.origin_quanta,
            bin_width_m: 1e-3,
            bins: &self.bins,
        }
    }
}

fn decode_path(model: &SensorModel, path_m: f64) -> (f64, f64, bool) {
    let h = OnePath::new(path_m, 1.0);
    let decoded: Vec<_> = model
        .tables
        .iter()
        .map(|t| decode(t, &frames(t, &h.hist())))
        .collect();
    let u = unwrap(&model.tables, &decoded, model.unwrap);
    (u.path_m, decoded.last().unwrap().phase_cycles, u.consistent)
}

fn wrapped(d: f64) -> f64 {
    d - d.round()
}

#[test]
fn table_1_path_per_degree() {
    for (f, want) in [
        (30e6, 27.8e-3),
        (120e6, 6.94e-3),
        (1e9, 833e-6),
        (10e9, 83.3e-6),
    ] {
        let z = path_per_degree_m(f);
        assert!((z - want).abs() / want < 2e-3, "{f} Hz: {z}");
        // And through the model: one z₁° of extra path turns the decoded phase by 1°.
        let model = SensorConfig::homodyne(Waveform::Sine, f).model().unwrap();
        let (_, c0, _) = decode_path(&model, 0.9);
        let (_, c1, _) = decode_path(&model, 0.9 + z);
        assert!((wrapped(c1 - c0) * 360.0 - 1.0).abs() < 1e-6, "{f} Hz");
    }
}

#[test]
fn fig_11_three_millimetres_at_7_ghz_is_27_3_degrees() {
    let model = SensorConfig::mz_cascade(&[7e9], &[10.0], 40.0, 4)
        .model()
        .unwrap();
    let (_, c0, _) = decode_path(&model, 0.5);
    let (_, c1, _) = decode_path(&model, 0.5 + 3.25e-3);
    let deg = wrapped(c1 - c0) * 360.0;
    assert!((deg - 27.3).abs() < 0.05, "{deg}°");
}

/// Decoded phase error of a homodyne camera as a function of the true phase.
fn cyclic_error(model: &SensorModel, f: f64, true_cycles: f64) -> f64 {
    let lambda = C_M_PER_S / f;
    let (_, c, _) = decode_path(model, (3.0 + true_cycles) * lambda);
    wrapped(c - true_cycles) * TAU
}

#[test]
fn square_wave_four_tap_wiggling_matches_its_closed_form() {
    // Square × square correlates to a triangle; four samples of a triangle decode to
    // φ̂ = qπ/2 + atan2(u, 1 − u) with u the position inside quadrant q.
    let f = 30e6;
    let mut cfg = SensorConfig::homodyne(Waveform::Square, f);
    cfg.harmonics = 63;
    let model = cfg.model().unwrap();
    let mut worst_wiggle = 0.0f64;
    for i in 0..64 {
        let phi = (i as f64 + 0.37) / 64.0 * TAU;
        let q = (phi / (PI / 2.0)).floor();
        let u = phi / (PI / 2.0) - q;
        let closed = q * PI / 2.0 + u.atan2(1.0 - u) - phi;
        let got = cyclic_error(&model, f, phi / TAU);
        // Truncation at H = 63 leaves O(1/H²) of the triangle's corners.
        assert!(
            (got - closed).abs() < 1e-3,
            "φ = {phi}: error {got} vs closed form {closed}"
        );
        worst_wiggle = worst_wiggle.max(got.abs());
    }
    assert!(
        worst_wiggle > 0.05,
        "square waves must wiggle ({worst_wiggle} rad)"
    );
}

#[test]
fn pure_sinusoids_have_no_cyclic_error() {
    for waveform in [Waveform::Sine] {
        let mut cfg = SensorConfig::homodyne(waveform, 30e6);
        cfg.harmonics = 9;
        let model = cfg.model().unwrap();
        for i in 0..50 {
            let e = cyclic_error(&model, 30e6, i as f64 / 50.0);
            assert!(e.abs() < 1e-9, "{e}");
        }
    }
    // A Mach–Zehnder cascade with H = 1 is a pure tone too.
    let model = SensorConfig::mz_cascade(&[1e9], &[1.0], 4.0, 4)
        .model()
        .unwrap();
    for i in 0..20 {
        let l = 0.3 + i as f64 * 0.0137;
        let (path, _, _) = decode_path(&model, l);
        let lambda = C_M_PER_S / 1e9;
        assert!(wrapped((path - l) / lambda).abs() < 1e-9);
    }
}

#[test]
fn exposure_integral_closed_form_and_whole_beat_period() {
    // Against a midpoint quadrature of ∫ e^{i2πΔt} dt.
    for (beat, start, t) in [(3.0, 0.1, 0.05), (-7.5, 0.0, 0.02), (0.0, 1.0, 0.3)] {
        let n = 20000;
        let q: Complex64 = (0..n)
            .map(|i| {
                Complex64::from_polar(
                    t / n as f64,
                    TAU * beat * (start + (i as f64 + 0.5) * t / n as f64),
                )
            })
            .sum();
        assert!(
            (exposure_integral(beat, start, t) - q).norm() < 1e-9,
            "{beat}"
        );
    }
    // An exposure of one whole beat period integrates the beat to zero: such frames
    // carry no phase at all.
    assert!(exposure_integral(10.0, 0.013, 0.1).norm() < 1e-15);
    let mut m = SensorConfig::mz_cascade(&[1e9], &[10.0], 40.0, 4)
        .measurements()
        .unwrap()
        .remove(0);
    for frame in &mut m.frames {
        frame.exposure_s = 0.1;
    }
    let table = m.frame_table();
    for k in 0..table.frames {
        assert!(table.coeff(k, table.target).norm() < 1e-15);
    }
}

#[test]
fn single_cascade_harmonics_cause_cyclic_error_of_the_predicted_size() {
    // MZ at quadrature, η = 1: harmonics h carry J_h(1)²-weighted lines at beats h·δ.
    // With N = 4 frames at F = 4δ the 3rd harmonic (beat 3δ) aliases onto −δ, the
    // classic 4-bucket wiggle; its size relative to the fundamental is J₃(1)²/J₁(1)²·
    // (sinc ratio) ≈ κ₂/κ₁.
    let mut cfg = SensorConfig::mz_cascade(&[1e9], &[1.0], 4.0, 4);
    cfg.harmonics = 3;
    cfg.detector_bandwidth_hz = Some(10.0);
    let model = cfg.model().unwrap();
    let table = &model.tables[0];
    let leaks = table.leakage();
    let third = leaks
        .iter()
        .find(|l| (l.emit_hz - 3e9).abs() < 1.0)
        .expect("3 GHz line reaches the decode");
    let j1 = beatnote_sensor::bessel::bessel_j(1, 1.0);
    let j3 = beatnote_sensor::bessel::bessel_j(3, 1.0);
    let sinc = |x: f64| x.sin() / x;
    // Exposure = frame period 0.25 s: fundamental beat 1 Hz, third 3 Hz.
    let predicted = (j3 * j3) / (j1 * j1) * (sinc(TAU * 3.0 * 0.125) / sinc(TAU * 0.125)).abs();
    assert!(
        (third.relative - predicted).abs() < 1e-9 * predicted.max(1.0),
        "{} vs {predicted}",
        third.relative
    );
    // And the decode really wiggles by about that much.
    let lambda = C_M_PER_S / 1e9;
    let mut worst = 0.0f64;
    for i in 0..40 {
        let l = 0.3 + i as f64 * lambda / 40.0;
        let (path, _, _) = decode_path(&model, l);
        worst = worst.max((wrapped((path - l) / lambda) * TAU).abs());
    }
    assert!(
        worst > 0.5 * predicted && worst < 1.5 * predicted,
        "wiggle {worst} rad vs ≈ {predicted}"
    );
}

#[test]
fn multi_cascades_decode_at_the_sum_of_emit_frequencies() {
    // Paper §V: K modulators per side; the all-plus line Σ Ω₁^(k) carries the depth.
    for (emit, offsets, rate, n) in [
        (vec![1.0e9, 1.5e9], vec![1.0, 3.0], 16.0, 16),
        (vec![1.0e9, 1.5e9, 2.5e9], vec![1.0, 2.0, 4.0], 32.0, 32),
    ] {
        let model = SensorConfig::mz_cascade(&emit, &offsets, rate, n)
            .model()
            .unwrap();
        let table = &model.tables[0];
        let sum: f64 = emit.iter().sum();
        assert!(
            (table.target_hz() - sum).abs() < 1e-3,
            "target line {} vs Σ {sum}",
            table.target_hz()
        );
        let lambda = C_M_PER_S / sum;
        for l in [0.2, 0.2 + 0.3 * lambda, 0.2 + 0.77 * lambda] {
            let (path, _, _) = decode_path(&model, l);
            assert!(
                wrapped((path - l) / lambda).abs() < 1e-9,
                "K = {}: {path} vs {l}",
                emit.len()
            );
        }
        // The other sign combinations reach the detector too (that is the point of
        // choosing distinct offsets): they are listed as leaks that the frame timing
        // rejects.
        assert!(table.leakage().iter().filter(|l| l.emit_hz != 0.0).count() >= 2);
        assert!(
            table.leakage().iter().all(|l| l.relative < 1e-9),
            "{:?}",
            table.leakage()
        );
    }
}

#[test]
fn synthetic_wavelength_unwraps_across_the_whole_range() {
    let mut cfg = SensorConfig::homodyne(Waveform::Sine, 100e6);
    cfg.frequencies_hz = vec![100e6, 90e6];
    cfg.unwrap = Unwrap::Synthetic;
    let model = cfg.model().unwrap();
    let range = C_M_PER_S / 10e6; // path: 29.98 m
    for i in 0..=300 {
        let l = (1e-4 + i as f64 * (range - 2e-4) / 300.0).min(range - 1e-4);
        let (path, _, ok) = decode_path(&model, l);
        assert!(ok && (path - l).abs() < 1e-7, "{l}: {path}");
    }
}

#[test]
fn kinect_v2_coarse_to_fine_unwraps_across_the_whole_range() {
    let cfg: SensorConfig =
        toml::from_str("type = \"homodyne\"\npreset = \"kinect_v2\"\n").unwrap();
    let model = cfg.model().unwrap();
    assert_eq!(model.tables.len(), 3);
    assert!(
        (model.tables[0].target_hz() - 16e6).abs() < 1.0,
        "coarsest first"
    );
    let range = C_M_PER_S / 16e6;
    let mut fails = 0;
    for i in 0..=400 {
        let l = 1e-4 + i as f64 * (range - 2e-4) / 400.0;
        let (path, _, ok) = decode_path(&model, l);
        // Square waves with H = 1 (default) are pure tones: exact.
        if !(ok && (path - l).abs() < 1e-7) {
            fails += 1;
        }
    }
    assert_eq!(fails, 0);
    // A window start moves the range.
    let mut cfg = cfg.clone();
    cfg.range_min_m = 5.0;
    let model = cfg.model().unwrap();
    let (path, _, _) = decode_path(&model, 10.0 + 0.5 * range);
    assert!((path - (10.0 + 0.5 * range)).abs() < 1e-7);
}

#[test]
fn configuration_errors_name_the_field() {
    let e = |cfg: &SensorConfig| cfg.validate().unwrap_err();
    // Beat at or above half the frame rate.
    let err = e(&SensorConfig::mz_cascade(&[1e9], &[30.0], 40.0, 4));
    assert_eq!(err.field, "frame_rate_hz", "{err}");
    // Exposure longer than a frame.
    let mut c = SensorConfig::mz_cascade(&[1e9], &[1.0], 40.0, 4);
    c.exposure_s = Some(0.05);
    assert_eq!(e(&c).field, "exposure_s");
    // Colliding beats: offsets 1 and 1 make the 2nd modulator's own line beat like the 1st.
    let err = e(&SensorConfig::mz_cascade(&[1e9, 2e9], &[1.0, -2.0], 8.0, 8));
    assert_eq!(err.field, "demod", "{err}");
    // An element above its bandwidth.
    let mut c = SensorConfig::mz_cascade(&[12e9], &[1.0], 40.0, 4);
    c.emit[0].bandwidth_hz = Some(10e9);
    assert_eq!(e(&c).field, "emit[0].frequency_hz");
    // Homodyne fields on a cascade, and the other way round.
    let mut c = SensorConfig::mz_cascade(&[1e9], &[1.0], 40.0, 4);
    c.waveform = Some(Waveform::Sine);
    assert_eq!(e(&c).field, "waveform");
    let mut c = SensorConfig::homodyne(Waveform::Sine, 30e6);
    c.frame_rate_hz = Some(30.0);
    assert_eq!(e(&c).field, "frame_rate_hz");
    let mut c = SensorConfig::homodyne(Waveform::Sine, -30e6);
    c.harmonics = 1;
    assert_eq!(e(&c).field, "frequencies_hz[0]");
}

#[test]
fn frame_table_is_the_time_average_of_the_signal() {
    // Brute force SPEC §5 from the waveforms themselves (not their series): average
    // s(t) = g_emit(t − L/c)·g_demod(t) over one modulation period (the detector keeps
    // only the DC part for homodyne) and compare with the frame table.
    let f = 30e6;
    for (waveform, harmonics, tol) in [(Waveform::Sine, 1, 1e-9), (Waveform::Square, 63, 2e-3)] {
        let mut cfg = SensorConfig::homodyne(waveform, f);
        cfg.harmonics = harmonics;
        let m: Measurement = cfg.measurements().unwrap().remove(0);
        let table: FrameTable = m.frame_table();
        let l = 0.37 * C_M_PER_S / f;
        let g = |e: &beatnote_sensor::element::Element, t: f64| {
            e.shape.value(TAU * e.frequency_hz * t + e.phase_rad)
        };
        for (k, frame) in m.frames.iter().enumerate() {
            let n = 100_000;
            let mean: f64 = (0..n)
                .map(|i| {
                    let t = (i as f64 + 0.5) / n as f64 / f;
                    g(&m.emit[0], t - l / C_M_PER_S) * g(&frame.demod[0], t)
                })
                .sum::<f64>()
                / n as f64;
            let want = mean * frame.exposure_s;
            let h = OnePath::new(l, 1.0);
            let got = frames(&table, &h.hist())[k];
            assert!(
                (got - want).abs() < tol * frame.exposure_s,
                "{waveform:?} frame {k}: {got} vs {want}"
            );
        }
    }
}
