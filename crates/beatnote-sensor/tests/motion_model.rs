//! The frame model of a moving return (SPEC §13), in f64: an exposure integrated piece
//! by piece (what a render of a scene in motion does) converges to the Doppler closed
//! form, and the 4-bucket decode of a linear phase ramp has the closed-form bias.

use std::f64::consts::PI;

use beatnote_sensor::SensorConfig;
use beatnote_sensor::config::Waveform;
use beatnote_sensor::decode::frames_from_phasors;
use beatnote_sensor::frames::{FrameTable, Measurement};
use beatnote_sensor::phase::{C_M_PER_S, cycles_f64};
use num_complex::Complex64;

fn phasors(table: &FrameTable, path_m: f64) -> Vec<Complex64> {
    table
        .line_hz
        .iter()
        .map(|&f| Complex64::from_polar(1.0, -2.0 * PI * cycles_f64(f, path_m)))
        .collect()
}

/// Frames of a unit return on path L(t) = `path_m` + `rate`·t, each exposure cut into
/// `pieces` and the return placed at each piece's middle.
fn piecewise_frames(m: &Measurement, path_m: f64, rate_m_s: f64, pieces: usize) -> Vec<f64> {
    (0..m.frames.len())
        .map(|k| {
            let f = &m.frames[k];
            let h = f.exposure_s / pieces as f64;
            (0..pieces)
                .map(|j| {
                    let start = f.start_s + j as f64 * h;
                    let t = m.exposed_window(k, start, h).frame_table();
                    frames_from_phasors(&t, &phasors(&t, path_m + rate_m_s * (start + h / 2.0)))[k]
                })
                .sum()
        })
        .collect()
}

fn closed_form_frames(m: &Measurement, path_m: f64, rate_m_s: f64) -> Vec<f64> {
    let t = m.frame_table_with_path_rate(rate_m_s);
    frames_from_phasors(&t, &phasors(&t, path_m))
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn cascade_3ghz() -> Measurement {
    // The prototype's 3 GHz cascade at 40 fps, 8 frames, beat 10 Hz.
    SensorConfig::mz_cascade(&[3e9], &[10.0], 40.0, 8)
        .measurements()
        .unwrap()
        .remove(0)
}

fn homodyne_30mhz() -> Measurement {
    let mut s = SensorConfig::homodyne(Waveform::Sine, 30e6);
    s.exposure_s = Some(1e-3);
    s.measurements().unwrap().remove(0)
}

#[test]
fn exposures_integrated_piece_by_piece_converge_to_the_doppler_closed_form() {
    for (m, rate) in [(cascade_3ghz(), 2e-3), (homodyne_30mhz(), 4.0)] {
        let path = 4.0123;
        let exact = closed_form_frames(&m, path, rate);
        let scale = exact.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let still = closed_form_frames(&m, path, 0.0);
        // The motion matters: far more than the tolerance below.
        let moved_by = max_diff(&exact, &still) / scale;
        assert!(
            moved_by > 1e-3,
            "{}: motion changes frames by only {moved_by}",
            m.describe()
        );
        let mut last = f64::INFINITY;
        for pieces in [1, 4, 16, 64] {
            let err = max_diff(&piecewise_frames(&m, path, rate, pieces), &exact) / scale;
            assert!(
                err <= last * 1.0001,
                "{}: {pieces} pieces {err} vs {last}",
                m.describe()
            );
            last = err;
        }
        assert!(
            last < 1e-5,
            "{}: 64 pieces are {last} off the closed form",
            m.describe()
        );
    }
}

#[test]
fn a_path_moving_at_v_shifts_the_cascade_beat_by_two_v_over_the_wavelength() {
    // 1 mm/s toward the camera: L̇ = −2 mm/s, the beat moves by ν·2v/c = 0.02 Hz.
    let m = cascade_3ghz();
    let v = 1e-3;
    let t = m.frame_table_with_path_rate(-2.0 * v);
    let still = m.frame_table();
    let j = t.target;
    // Frame-to-frame phase advance of the target line's coefficient, cycles per second.
    let advance = |t: &FrameTable| (t.coeff(1, j) / t.coeff(0, j)).arg() / (2.0 * PI) * 40.0;
    let shift_hz = advance(&t) - advance(&still);
    assert!(
        (shift_hz.abs() - 2.0 * v * 3e9 / C_M_PER_S).abs() < 1e-9,
        "{shift_hz} Hz"
    );
}

/// The 4-bucket decode of a return whose phase ramps by δ from tap to tap (constant
/// amplitude): φ̂ = φ_c − arg(1 − i·tan(δ/2)·e^{2iφ_c}), φ_c the phase at the middle of
/// the taps' schedule. Derived in docs/physics.md (motion).
fn four_bucket_phase(phi_c: f64, delta: f64) -> f64 {
    phi_c
        - (Complex64::new(1.0, 0.0)
            - Complex64::i() * (delta / 2.0).tan() * Complex64::from_polar(1.0, 2.0 * phi_c))
        .arg()
}

#[test]
fn four_bucket_decode_of_a_phase_ramp_has_the_closed_form_bias() {
    let mut s = SensorConfig::homodyne(Waveform::Sine, 30e6);
    s.exposure_s = Some(1e-3);
    s.range_min_m = 0.0;
    let model = s.model().unwrap();
    let m = s.measurements().unwrap().remove(0);
    let lambda = C_M_PER_S / 30e6;
    let period = 1e-3;
    for rate in [5.0, 50.0, -120.0, 400.0] {
        for path in [1.0, 2.2, 3.7, 6.1, 8.9] {
            let frames = closed_form_frames(&m, path, rate);
            let (_, u) = model.decode_pixel(&frames);
            // Middle of the taps' mid-exposure times: 1.5 periods + half an exposure.
            let t_c = 1.5 * period + 0.5e-3;
            let phi_c = 2.0 * PI * cycles_f64(30e6, path + rate * t_c);
            let delta = 2.0 * PI * 30e6 * rate * period / C_M_PER_S;
            let expect = four_bucket_phase(phi_c, delta).rem_euclid(2.0 * PI) / (2.0 * PI) * lambda;
            let got = u.path_m.rem_euclid(lambda);
            let err = ((got - expect + lambda / 2.0).rem_euclid(lambda) - lambda / 2.0).abs();
            assert!(
                err < 1e-9 * lambda,
                "rate {rate} path {path}: {got} vs {expect}"
            );
            // ... which is not the path at the middle (the bias is real).
            let mid = (path + rate * t_c).rem_euclid(lambda);
            let bias = ((got - mid + lambda / 2.0).rem_euclid(lambda) - lambda / 2.0).abs();
            if rate.abs() >= 50.0 {
                assert!(bias > 1e-6 * lambda, "rate {rate} path {path}: no bias");
            }
        }
    }
}
