//! SPEC §12 beat-comb decode, f64 reference: the comb lines of a K = 2 cascade, their
//! amplitudes against the product of the elements' coefficients, unwrapping from one
//! capture across the whole coarse window, and the schedules that must be refused.

use beatnote_sensor::SensorConfigError;
use beatnote_sensor::bessel::bessel_j;
use beatnote_sensor::config::{SensorConfig, Unwrap};
use beatnote_sensor::element::Element;
use beatnote_sensor::phase::C_M_PER_S;

/// SPEC §12's example: Ω = 1 GHz and 0.9 GHz, δ = 10 and 25 Hz, F = 280 Hz, N = 56.
fn spec_example() -> SensorConfig {
    let mut cfg = SensorConfig::mz_cascade(&[1e9, 0.9e9], &[10.0, 25.0], 280.0, 56);
    cfg.unwrap = Unwrap::BeatComb;
    cfg
}

fn error_of(cfg: &SensorConfig) -> SensorConfigError {
    cfg.model().expect_err("the schedule must be refused")
}

#[test]
fn the_spec_example_has_four_lines_ordered_by_wavelength() {
    let cfg = spec_example();
    let lines = cfg.comb_lines_of(&cfg.measurements().unwrap()).unwrap();
    let got: Vec<(&str, f64, f64)> = lines
        .iter()
        .map(|l| (l.label.as_str(), l.emit_hz, l.beat_hz.abs()))
        .collect();
    assert_eq!(
        got,
        [
            ("+-", 0.1e9, 15.0),
            ("0+", 0.9e9, 25.0),
            ("+0", 1.0e9, 10.0),
            ("++", 1.9e9, 35.0)
        ]
    );
    let model = cfg.model().unwrap();
    assert_eq!(model.tables.len(), 1, "one capture");
    assert_eq!(model.steps.len(), 4);
    assert!(model.steps.iter().all(|s| s.capture == 0));
    // The ladder: 3 m of unambiguous path down to 15.8 cm.
    assert!((model.steps[0].table.wavelength_m() - C_M_PER_S / 0.1e9).abs() < 1e-9);
    assert!((model.finest().wavelength_m() - C_M_PER_S / 1.9e9).abs() < 1e-12);
}

#[test]
fn each_line_has_the_product_of_its_elements_coefficients() {
    // SPEC §12: |Π_k G^(k)_{s_k} D^(k)_{s_k}|; at quadrature with η = 1, |G_±1| = J₁(1)/2
    // and G₀ = 1/2 (the paper's κ₁ = J₁(1)² generalised to K elements).
    let cfg = spec_example();
    let ms = cfg.measurements().unwrap();
    let lines = cfg.comb_lines_of(&ms).unwrap();
    let m = &ms[0];
    let coefficient = |e: &Element, s: i8| e.shape.coefficient(s as i32).norm();
    for line in &lines {
        let want: f64 = line
            .signs
            .iter()
            .enumerate()
            .map(|(k, &s)| coefficient(&m.emit[k], s) * coefficient(&m.frames[0].demod[k], s))
            .product();
        assert!(
            (line.magnitude - want).abs() < 1e-12 * want,
            "{}: {} vs {want}",
            line.label,
            line.magnitude
        );
        let g1 = bessel_j(1, 1.0) / 2.0;
        let closed = line
            .signs
            .iter()
            .map(|&s| if s == 0 { 0.25 } else { g1 * g1 })
            .product::<f64>();
        assert!(
            (line.magnitude - closed).abs() < 1e-12 * closed,
            "{}",
            line.label
        );
    }
    // And every decoded line reads the return's weight back.
    let model = cfg.model().unwrap();
    let frames = model.single_return_frames(0.6, 1.234).concat();
    let (decoded, _) = model.decode_pixel(&frames);
    for (d, s) in decoded.iter().zip(&model.steps) {
        assert!(
            (d.amplitude - 0.6).abs() < 1e-9,
            "{}: {}",
            s.label,
            d.amplitude
        );
    }
}

#[test]
fn one_capture_unwraps_across_the_whole_coarse_window() {
    let mut cfg = spec_example();
    cfg.range_min_m = 0.25;
    let model = cfg.model().unwrap();
    let coarse = model.steps[0].table.wavelength_m();
    let fine = model.finest().wavelength_m();
    assert!(coarse / fine > 10.0);
    // Beats on DFT bins of the N frames: the lines do not leak into each other, so the
    // comb decodes to rounding (f64).
    let n = 997;
    for i in 0..n {
        let path = 0.5 + coarse * (i as f64 + 0.5) / n as f64;
        let (decoded, u) = model.decode_pixel(&model.single_return_frames(1.0, path).concat());
        assert!(u.consistent, "path {path}: steps disagree");
        assert!((u.path_m - path).abs() < 1e-9, "path {path}: {}", u.path_m);
        // Every step alone is right modulo its own wavelength.
        for (d, s) in decoded.iter().zip(&model.steps) {
            let lambda = s.table.wavelength_m();
            let r = (d.path_m - path) / lambda;
            assert!((r - r.round()).abs() < 1e-9, "{}: {r}", s.label);
        }
    }
    // The single all-plus line alone wraps every 15.8 cm.
    let mut single = spec_example();
    single.unwrap = Unwrap::CoarseToFine;
    let alone = single.model().unwrap();
    let (_, u) = alone.decode_pixel(&alone.single_return_frames(1.0, 2.0).concat());
    assert!(
        (u.path_m - 2.0).abs() > 0.1,
        "one line cannot reach 2 m: {}",
        u.path_m
    );
}

#[test]
fn a_chosen_subset_decodes_in_wavelength_order() {
    let mut cfg = spec_example();
    cfg.comb_lines = Some(vec!["++".into(), "-+".into()]);
    let model = cfg.model().unwrap();
    let labels: Vec<&str> = model.steps.iter().map(|s| s.label.as_str()).collect();
    // "-+" is the line "+-" (its mirror), and it is the coarser.
    assert_eq!(labels, ["+-", "++"]);
    let (_, u) = model.decode_pixel(&model.single_return_frames(1.0, 2.345).concat());
    assert!((u.path_m - 2.345).abs() < 1e-9);
}

#[test]
fn colliding_and_malformed_combs_are_refused() {
    // δ = 10 and 12 Hz at F/N = 5 Hz: "+0" and "0+" beat 2 Hz apart.
    let mut clash = SensorConfig::mz_cascade(&[1e9, 0.9e9], &[10.0, 12.0], 280.0, 56);
    clash.unwrap = Unwrap::BeatComb;
    clash.comb_lines = Some(vec!["+0".into(), "0+".into(), "++".into()]);
    let e = error_of(&clash).to_string();
    assert!(e.contains("comb_lines[0]") && e.contains("collides"), "{e}");
    assert!(
        e.contains("900000000 Hz") && e.contains("12 Hz"),
        "names the other line: {e}"
    );
    // A beat at or above Nyquist.
    let mut fast = spec_example();
    fast.frame_rate_hz = Some(60.0);
    fast.frames = Some(12);
    fast.comb_lines = Some(vec!["+-".into(), "++".into()]);
    let e = error_of(&fast).to_string();
    assert!(
        e.contains("half the frame rate") && e.contains("35 Hz"),
        "{e}"
    );
    for (lines, want) in [
        (vec!["+-", "+"], "2 emit elements"),
        (vec!["+-", "+x"], "`x`"),
        (vec!["00", "++"], "selects no element"),
        (vec!["+-", "-+"], "again"),
        (vec!["++"], "at least two lines"),
    ] {
        let mut cfg = spec_example();
        cfg.comb_lines = Some(lines.iter().map(|s| s.to_string()).collect());
        let e = error_of(&cfg).to_string();
        assert!(e.contains(want), "{lines:?}: {e}");
    }
    // No comb of one element, of a homodyne camera, or comb_lines without a comb.
    let mut one = SensorConfig::mz_cascade(&[1e9], &[10.0], 280.0, 56);
    one.unwrap = Unwrap::BeatComb;
    assert!(
        error_of(&one)
            .to_string()
            .contains("at least two [[sensor.emit]]")
    );
    let mut stray = spec_example();
    stray.unwrap = Unwrap::CoarseToFine;
    stray.comb_lines = Some(vec!["+-".into(), "++".into()]);
    assert!(
        error_of(&stray)
            .to_string()
            .contains("only with unwrap = \"beat_comb\"")
    );
    // Equal offsets: every line but the DC beats at a multiple of one δ, "+-" at 0 Hz.
    let mut equal = SensorConfig::mz_cascade(&[1e9, 0.9e9], &[10.0, 10.0], 280.0, 56);
    equal.unwrap = Unwrap::BeatComb;
    equal.comb_lines = Some(vec!["+-".into(), "++".into()]);
    assert!(error_of(&equal).to_string().contains("beats at 0 Hz"));
}

#[test]
fn erfc_matches_tabulated_values() {
    use beatnote_sensor::model::erfc;
    for (x, want) in [
        (0.0, 1.0),
        (0.5, 0.479_500_122_186_953_5),
        (1.0, 0.157_299_207_050_285_1),
        (2.0, 4.677_734_981_047_266e-3),
        (3.0, 2.209_049_699_858_544e-5),
        (-1.0, 1.842_700_792_949_715),
    ] {
        assert!(
            (erfc(x) - want).abs() < 1.2e-7 * want,
            "erfc({x}) = {}",
            erfc(x)
        );
    }
}
