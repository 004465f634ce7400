//! The paper's precision experiments run and keep their physics: Fig. 11's phases are
//! exact, shot noise takes over under strong attenuation, the precision scales with
//! the jitter floor, and drift over minutes costs precision.

use beatnote_cli::experiments::{
    dc_electrons_per_frame, decoded_series, decoded_series_every, prototype, range_precision_m, run,
};

#[test]
fn experiments_reproduce_the_trends() {
    let dir = tempfile::tempdir().unwrap();
    let summary = run(dir.path(), 40).unwrap();
    assert!(summary.contains("27.32°"), "{summary}");
    // The photon level docs/paper.md quotes (3.0e11 e⁻ per frame).
    let e = dc_electrons_per_frame(&prototype(10.0, 0.0)).unwrap();
    assert!((e / 3.0e11 - 1.0).abs() < 0.01, "{e:e} e⁻ per frame");
    for f in [
        "fig9_left_samples.csv",
        "fig9_middle_drift.csv",
        "fig10_left_attenuation.csv",
        "fig10_middle_vibration.csv",
        "fig10_right_beat.csv",
        "fig11_phase_of_delay.csv",
        "experiments.md",
    ] {
        assert!(dir.path().join(f).exists(), "{f}");
    }
    let p0 = range_precision_m(&decoded_series(&prototype(10.0, 0.0), 200, 7).unwrap());
    let p50 = range_precision_m(&decoded_series(&prototype(10.0, 50.0), 200, 7).unwrap());
    assert!(p0 > 1e-6 && p0 < 6e-6, "prototype precision {p0}");
    // 50 dB costs signal: shot noise must dominate there (≈ ×2 at these settings).
    assert!(p50 > 1.5 * p0, "{p50} vs {p0}");
    // Drift: a slow wander over 10 minutes is worse than the short-term precision.
    let mut cfg = prototype(10.0, 0.0);
    cfg.drift.as_mut().unwrap().frequency_wander_hz = 2e-5;
    let series = decoded_series_every(&cfg, 300, 8, Some(2.0)).unwrap();
    assert!(
        (series.last().unwrap().0 - 598.0).abs() < 1e-9,
        "spans 10 minutes"
    );
    let long = range_precision_m(&series);
    assert!(long > 2.0 * p0, "drift {long} vs {p0}");
}
