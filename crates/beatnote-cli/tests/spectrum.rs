//! `beatnote spectrum` for a beat comb (SPEC §12): the ladder of lines with their beats,
//! wavelengths and amplitudes, the unambiguous range, each step's noise margin at a
//! stated return (warned under 5σ), and demod offsets that resolve a comb.

use beatnote_cli::spectrum::{StatedReturn, report, stated_return, suggest_offsets};
use beatnote_sensor::config::{NoiseConfig, PhotonConfig, SensorConfig, Unwrap};

fn comb(emit: &[f64], offsets: &[f64], rate: f64, frames: u32) -> SensorConfig {
    let mut cfg = SensorConfig::mz_cascade(emit, offsets, rate, frames);
    cfg.unwrap = Unwrap::BeatComb;
    cfg.photon = Some(PhotonConfig::lens(10e-6, 2.0));
    cfg.noise = Some(NoiseConfig {
        shot: true,
        ..Default::default()
    });
    cfg
}

/// A return of weight 1e-2 at `path_m`, as the report's margins take it.
fn test_return(path_m: f64) -> StatedReturn {
    StatedReturn {
        weight: 1e-2,
        path_m,
        what: "a test return".into(),
    }
}

/// Every string of `wanted` is in the report `text`.
#[track_caller]
fn assert_contains_all(text: &str, wanted: &[&str]) {
    for want in wanted {
        assert!(text.contains(want), "missing {want:?} in\n{text}");
    }
}

#[test]
fn the_report_shows_the_ladder_and_warns_of_thin_margins() {
    let cfg = comb(&[1e9, 0.9e9], &[10.0, 25.0], 280.0, 56);
    let ret = test_return(2.4);
    let text = report(&cfg, Some(&ret)).unwrap();
    assert_contains_all(
        &text,
        &[
            "beat comb: 4 lines",
            "\"+-\"",
            "100.000000 MHz",
            "2.9979 m",
            "15.0000 Hz",
            "\"++\"",
            "1.900000000 GHz",
            "unambiguous over paths [0.000 nm, 2.9979 m)",
            "noise margins for a test return",
            "\"+-\" → \"0+\"",
            "WARNING: under 5σ",
        ],
    );
    // Ten times the light: every margin clears 5σ but the step above the weak 100 MHz
    // line (4.2σ: it needs twice as much again).
    let bright = StatedReturn {
        weight: 0.1,
        ..ret.clone()
    };
    let text = report(&cfg, Some(&bright)).unwrap();
    let warned: Vec<&str> = text.lines().filter(|l| l.contains("WARNING")).collect();
    assert_eq!(warned.len(), 1, "{text}");
    assert!(warned[0].contains("\"+-\" → \"0+\""), "{text}");
    // Without a noise model the margins say what is missing.
    let mut quiet = cfg.clone();
    quiet.noise = None;
    let text = report(&quiet, Some(&ret)).unwrap();
    assert!(text.contains("has no [sensor.noise]"), "{text}");
}

#[test]
fn the_stated_return_is_the_scenes_light_on_a_lambertian_surface() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/plane/scene.toml");
    let mut scene = beatnote_scene::load_scene(std::path::Path::new(path)).unwrap();
    scene.sensor = comb(&[1.5e9, 0.4e9], &[10.0, 30.0], 560.0, 56);
    let ret = stated_return(&scene, 0.5, Some(1.3)).unwrap().unwrap();
    let intensity = match &scene.lights[0] {
        beatnote_scene::Light::Point { power_w, .. } => power_w / (4.0 * std::f64::consts::PI),
        other => panic!("{other:?}"),
    };
    let want = 0.5 / std::f64::consts::PI * intensity / (1.3 * 1.3);
    assert!(
        (ret.weight - want).abs() < 1e-6 * want,
        "{} vs {want}",
        ret.weight
    );
    assert_eq!(ret.path_m, 2.6);
    assert!(stated_return(&scene, 1.5, None).is_err());
    scene.sensor.unwrap = Unwrap::CoarseToFine;
    assert!(stated_return(&scene, 0.5, None).unwrap().is_none());
}

#[test]
fn suggested_offsets_resolve_the_comb() {
    // Every signed sum of 1 GHz and 0.9 GHz at F = 280 Hz, N = 56 (bins of 5 Hz).
    let mut cfg = comb(&[1e9, 0.9e9], &[1.0, 1.0], 280.0, 56);
    cfg.noise = None;
    cfg.photon = None;
    assert!(cfg.model().is_err(), "equal offsets collide");
    let offsets = suggest_offsets(&cfg).expect("offsets exist");
    for (d, off) in cfg.demod.iter_mut().zip(&offsets) {
        d.frequency_hz += off - 1.0;
    }
    let model = cfg.model().unwrap();
    assert_eq!(model.steps.len(), 4, "all four lines resolved");
    assert!(
        offsets.iter().all(|o| (o / 5.0).fract() == 0.0),
        "{offsets:?}"
    );
    // Four frames hold no four distinct beats below F/2.
    let mut few = comb(&[1e9, 0.9e9], &[1.0, 1.0], 280.0, 4);
    few.noise = None;
    few.photon = None;
    assert_eq!(suggest_offsets(&few), None);
}

#[test]
fn a_sequence_of_captures_shows_its_schedule_and_ladder() {
    let mut cfg = comb(&[1e9], &[10.0], 40.0, 4);
    cfg.unwrap = Unwrap::CoarseToFine;
    cfg.capture = vec![
        Default::default(),
        beatnote_sensor::config::CaptureConfig {
            emit: vec![beatnote_sensor::config::ElementConfig {
                frequency_hz: 1e8,
                ..cfg.emit[0].clone()
            }],
            demod: vec![beatnote_sensor::config::ElementConfig {
                frequency_hz: 1e8 + 5.0,
                ..cfg.demod[0].clone()
            }],
            frame_rate_hz: Some(20.0),
            frames: Some(8),
            exposure_s: None,
        },
    ];
    let ret = test_return(2.0);
    let text = report(&cfg, Some(&ret)).unwrap();
    assert_contains_all(
        &text,
        &[
            "captures, one after the other:",
            "1.000000000 GHz from 0.0000 s to 0.1000 s (4 frames)",
            "100.000000 MHz from 0.1000 s to 0.5000 s (8 frames)",
            "unwrapping ladder (2 steps, coarse to fine): unambiguous over paths [0.000 nm, 2.9979 m)",
            "100.000000 MHz → 1.000000000 GHz: half its wavelength 149.8962 mm",
        ],
    );
}
