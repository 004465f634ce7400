//! Cascades that take several captures one after the other (`[[sensor.capture]]`):
//! each capture its own chains, frame rate and frame count (defaults from `[sensor]`),
//! scheduled back to back, unwrapped together as homodyne frequencies are.

use beatnote_sensor::config::{SensorConfig, Unwrap};
use beatnote_sensor::model::SensorModel;

/// A fine 1 GHz capture (40 fps, 4 frames) then a coarse 100 MHz one (20 fps, 8 frames),
/// single Mach–Zehnder modulators a side.
const TWO_CAPTURES: &str = r#"
type = "cascade"
frame_rate_hz = 40
frames = 4
range_min_m = 0.2

[[sensor.emit]]
kind = "mach_zehnder"
frequency_hz = 1e9

[[sensor.demod]]
kind = "mach_zehnder"
frequency_hz = 1000000010

[[sensor.capture]]

[[sensor.capture]]
frame_rate_hz = 20
frames = 8
[[sensor.capture.emit]]
kind = "mach_zehnder"
frequency_hz = 1e8
[[sensor.capture.demod]]
kind = "mach_zehnder"
frequency_hz = 100000005
"#;

fn parse(text: &str) -> SensorConfig {
    // As the scene file holds it: the [sensor] table.
    let wrapped = format!("[sensor]\n{text}");
    #[derive(serde::Deserialize)]
    struct File {
        sensor: SensorConfig,
    }
    toml::from_str::<File>(&wrapped).unwrap().sensor
}

/// `n` single returns spread over paths [0.45, 3.35) m decode consistent, each within
/// `tolerance_m` of its path.
#[track_caller]
fn assert_unwraps_paths(model: &SensorModel, n: usize, tolerance_m: f64) {
    for i in 0..n {
        let path = 0.45 + 2.9 * i as f64 / n as f64;
        let (_, u) = model.decode_pixel(&model.single_return_frames(1.0, path).concat());
        assert!(
            u.consistent && (u.path_m - path).abs() < tolerance_m,
            "{path}: {}",
            u.path_m
        );
    }
}

#[test]
fn captures_run_back_to_back_and_unwrap_coarse_to_fine() {
    let cfg = parse(TWO_CAPTURES);
    let ms = cfg.measurements().unwrap();
    // Unwrapping order: the coarse 100 MHz capture first.
    assert_eq!(ms.len(), 2);
    assert_eq!(ms[0].target_emit_hz, 1e8);
    assert_eq!(ms[1].target_emit_hz, 1e9);
    // Time order: the file's. Capture 0 (1 GHz) takes 4 frames at 40 Hz from 0 s; capture
    // 1 starts when it ends, 0.1 s, and takes 8 frames of 50 ms.
    let fine: Vec<f64> = ms[1].frames.iter().map(|f| f.start_s).collect();
    let coarse: Vec<f64> = ms[0].frames.iter().map(|f| f.start_s).collect();
    for (k, t) in fine.iter().enumerate() {
        assert!((t - 0.025 * k as f64).abs() < 1e-15, "{fine:?}");
    }
    assert_eq!(coarse.len(), 8);
    for (k, t) in coarse.iter().enumerate() {
        assert!((t - (0.1 + 0.05 * k as f64)).abs() < 1e-15, "{coarse:?}");
    }
    assert!(
        ms[0]
            .frames
            .iter()
            .all(|f| (f.exposure_s - 0.05).abs() < 1e-15)
    );
    let model = cfg.model().unwrap();
    assert_eq!(model.steps.len(), 2);
    assert_unwraps_paths(&model, 500, 1e-9);
}

#[test]
fn two_captures_unwrap_synthetically() {
    // 1 GHz then 0.9 GHz: a 100 MHz synthetic wavelength (paper eq. 11) from two captures.
    let mut cfg = parse(TWO_CAPTURES);
    cfg.unwrap = Unwrap::Synthetic;
    cfg.capture[1].emit[0].frequency_hz = 0.9e9;
    cfg.capture[1].demod[0].frequency_hz = 0.9e9 + 5.0;
    let model = cfg.model().unwrap();
    assert_unwraps_paths(&model, 200, 1e-8);
}

#[test]
fn drift_sees_the_schedule() {
    // A frequency random walk: the later capture drifts further from its nominal phase.
    let mut cfg = parse(TWO_CAPTURES);
    cfg.drift = Some(beatnote_sensor::config::DriftConfig {
        phase_jitter_rad: 0.0,
        frequency_random_walk_hz2_per_s: 1e-2,
        frequency_wander_hz: 0.0,
        frequency_wander_period_s: 1.0,
    });
    let model = cfg.model_seeded(7).unwrap();
    // With the captures swapped in the file, the 100 MHz capture comes first in time and
    // records other frames: the drift process follows the schedule, not the table order.
    let mut swapped = cfg.clone();
    swapped.capture.swap(0, 1);
    let other = swapped.model_seeded(7).unwrap();
    assert_eq!(model.tables[0].target_hz(), other.tables[0].target_hz());
    assert!(model.tables[0].coeff != other.tables[0].coeff);
}

#[test]
fn malformed_sequences_are_refused() {
    let refuse = |cfg: &SensorConfig, want: &str| {
        let e = cfg.model().expect_err(want).to_string();
        assert!(e.contains(want), "want {want:?}: {e}");
    };
    let mut cfg = parse(TWO_CAPTURES);
    cfg.capture[1].frames = Some(2);
    refuse(&cfg, "sensor.capture[1].frames");
    let mut cfg = parse(TWO_CAPTURES);
    let extra = cfg.capture[1].demod[0].clone();
    cfg.capture[1].demod.push(extra);
    refuse(&cfg, "sensor.capture[1].demod: 2 demod elements for 1 emit");
    let mut cfg = parse(TWO_CAPTURES);
    cfg.capture[1].emit[0].frequency_hz = -1.0;
    refuse(&cfg, "sensor.capture[1].emit[0].frequency_hz");
    let mut cfg = parse(TWO_CAPTURES);
    cfg.unwrap = Unwrap::BeatComb;
    refuse(&cfg, "decodes the lines of one capture");
    let mut homodyne = SensorConfig::homodyne(beatnote_sensor::Waveform::Sine, 30e6);
    homodyne.capture = parse(TWO_CAPTURES).capture;
    refuse(&homodyne, "sensor.capture: only for type = \"cascade\"");
}
