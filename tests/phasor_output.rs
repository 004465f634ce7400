//! The tracer's phasor output (`TransportOutput::Phasors`: no histogram, every line's
//! phasor summed at each contribution's exact path) decodes the same depth as the
//! histogram path within f32 rounding, on every sensor kind (homodyne sine and square,
//! two frequencies, a Mach–Zehnder cascade with harmonics to the third), noise on and
//! off, direct and path-traced; and the auto choice follows the cost model.

mod common;

use beatnote_gpu::layout::{DecodedPixel, FLAG_RETURN};
use beatnote_gpu::{RenderOptions, TransportOutput};
use beatnote_scene::{PixelSampling, Scene};
use beatnote_sensor::config::{NoiseConfig, SensorConfig, Waveform};
use beatnote_transport::TransportSetup;

fn render_with(scene: &Scene, output: TransportOutput) -> (Vec<DecodedPixel>, u32, u64) {
    let options = RenderOptions {
        transport_output: output,
        // Several tiles and passes: the phasors carry over between dispatches.
        tile_pixels: Some(97),
        samples_per_pass: Some(3),
        ..Default::default()
    };
    let out = common::render_with(scene, &options).unwrap();
    (
        out.pixels,
        out.stats.phasor_lines,
        out.stats.overflow_samples,
    )
}

/// Worst |Δdepth| / depth between the two outputs; flags must agree. The histogram
/// must be exact for that to hold: no overflow, and no two samples of a pixel in one
/// bin at very different paths (pixel-centre sampling keeps every path at or beyond the
/// origin).
fn compare(name: &str, scene: &Scene) -> f64 {
    let (hist, none, overflow) = render_with(scene, TransportOutput::Histograms);
    let (ph, lines, _) = render_with(scene, TransportOutput::Phasors);
    assert_eq!(none, 0);
    assert_eq!(overflow, 0, "{name}: the histogram must hold every path");
    assert!(lines >= 1, "{name}: phasors must have been summed");
    let mut worst = 0.0f64;
    let mut returns = 0;
    for (i, (a, b)) in hist.iter().zip(&ph).enumerate() {
        assert_eq!(a.flags, b.flags, "{name}: pixel {i} flags");
        assert_eq!(a.truth_depth_m, b.truth_depth_m, "{name}: pixel {i} truth");
        if a.flags & FLAG_RETURN != 0 {
            returns += 1;
            worst = worst.max(((a.depth_m - b.depth_m) as f64 / a.depth_m as f64).abs());
        }
    }
    assert!(returns * 2 > hist.len(), "{name}: returns {returns}");
    eprintln!("{name}: {lines} lines, worst relative depth difference {worst:e}");
    worst
}

fn sensors() -> Vec<(&'static str, SensorConfig)> {
    let mut square = SensorConfig::homodyne(Waveform::Square, 30e6);
    square.range_min_m = 0.5;
    let mut two = SensorConfig::homodyne(Waveform::Sine, 30e6);
    two.frequencies_hz = vec![30e6, 120e6];
    let mut mz = SensorConfig::mz_cascade(&[1e9], &[1.0], 4.0, 4);
    mz.harmonics = 3;
    mz.range_min_m = 1.9;
    vec![
        ("30 MHz sine", SensorConfig::homodyne(Waveform::Sine, 30e6)),
        ("30 MHz square", square),
        ("30 + 120 MHz", two),
        ("1 GHz MZ cascade, harmonics to 3", mz),
    ]
}

/// Bound: 2⁻²⁰ of the depth (8–16 f32 ulps): the histogram places a bin's samples at
/// their mean path, the phasors each at its own, and both sum in f32.
const BOUND_REL: f64 = 1.0 / (1u64 << 20) as f64;

/// The f64 reference of a jittered plane pixel: the phasor of every line summed over
/// the very sub-pixel samples the renderer drew (CPU twin of its sampler), each at its
/// exact path, then the plain-Rust frames, decode and unwrapping. Returns the path.
fn reference_path(scene: &Scene, setup: &TransportSetup, d: f64, pixel: u32) -> f64 {
    use beatnote_sensor::Complex64;
    use beatnote_sensor::decode::{decode, frames_from_phasors, unwrap};
    let model = scene.sensor.model().unwrap();
    let decoded: Vec<_> = (model.tables.iter())
        .map(|t| {
            let phasors: Vec<Complex64> = (t.line_hz.iter())
                .map(|&f| common::plane_pixel_phasor(setup, pixel, d, f, 0.0))
                .collect();
            decode(t, &frames_from_phasors(t, &phasors))
        })
        .collect();
    unwrap(&model.tables, &decoded, model.unwrap).path_m
}

#[test]
fn jittered_plane_on_every_sensor_kind_against_the_f64_reference() {
    // Every sample of a pixel at its own exact path: the phasors decode within f32
    // rounding of the f64 mean phasor. So does the histogram, whose first-hit origin
    // lies below the centre's and the four corners' paths: with the centre's alone the
    // samples before it shared bin 0 at their mean path (off-axis a pixel's paths
    // spread by cm), 7.2e-4 off at 1 GHz.
    let d = 2.0;
    let mut scene = common::plane_scene(d, 24, 16, 4, PixelSampling::Jittered);
    scene.film.temporal_bins = 256;
    for (name, sensor) in sensors() {
        scene.sensor = sensor;
        let setup = TransportSetup::new(&scene);
        let (ph, lines, _) = render_with(&scene, TransportOutput::Phasors);
        let (hist, _, _) = render_with(&scene, TransportOutput::Histograms);
        assert!(lines >= 2, "{name}: {lines} lines");
        let (mut worst_ph, mut worst_hist) = (0.0f64, 0.0f64);
        for (i, (p, h)) in ph.iter().zip(&hist).enumerate() {
            assert_eq!(p.flags & FLAG_RETURN, FLAG_RETURN, "{name}: pixel {i}");
            let want = reference_path(&scene, &setup, d, i as u32);
            worst_ph = worst_ph.max((p.path_m as f64 - want).abs() / want);
            worst_hist = worst_hist.max((h.path_m as f64 - want).abs() / want);
        }
        eprintln!(
            "{name}: {lines} lines, worst relative path error: phasors {worst_ph:.2e}, \
             histograms {worst_hist:.2e}"
        );
        assert!(worst_ph <= BOUND_REL, "{name}: phasors {worst_ph:e}");
        assert!(worst_hist <= BOUND_REL, "{name}: histograms {worst_hist:e}");
    }
}

#[test]
fn noise_on_and_path_tracing() {
    let mut scene = beatnote_transport::test_scenes::cornell_box(16, 12, 6, 3);
    scene.camera.sampling = PixelSampling::Center;
    scene.film.temporal_bins = 16384;
    let worst = compare("Cornell box, 3 bounces", &scene);
    assert!(worst <= BOUND_REL, "{worst:e}");
    scene.sensor.photon = Some(common::photon(1e4));
    scene.sensor.noise = Some(NoiseConfig {
        shot: true,
        read_noise_e: 2.0,
        ..Default::default()
    });
    // The noise draws from the frames' values: with frames equal to rounding, the
    // same draws shift them alike.
    let worst = compare("Cornell box, shot + read noise", &scene);
    assert!(worst <= BOUND_REL, "{worst:e}");
}

#[test]
fn the_auto_choice_follows_the_cost_model_and_forcing_the_impossible_is_an_error() {
    use beatnote_gpu::render::phasors_pay;
    let mut scene = common::plane_scene(2.0, 8, 8, 4, PixelSampling::Jittered);
    let model = |s: &Scene| s.sensor.model().unwrap();
    // Two lines, few samples: the phasors pay.
    assert!(phasors_pay(&TransportSetup::new(&scene), &model(&scene)));
    let (_, lines, _) = render_with(&scene, TransportOutput::Auto);
    assert_eq!(lines, 2);
    // More lines at many samples over few bins: the histogram.
    let (_, mz) = sensors().pop().unwrap();
    scene.sensor = mz;
    assert!(model(&scene).lines() > 2);
    scene.camera.spp = 4096;
    scene.film.temporal_bins = 64;
    assert!(!phasors_pay(&TransportSetup::new(&scene), &model(&scene)));
    // Few samples over many bins: the phasors (the histograms' clear costs more).
    scene.camera.spp = 4;
    scene.film.temporal_bins = 4096;
    assert!(phasors_pay(&TransportSetup::new(&scene), &model(&scene)));
    // Light that bounces scatters its binning over the histogram: at 8 lines, 256 spp
    // over 4096 bins, the phasors (measured on the box: 4.32 s against 4.95 s), over 256
    // bins the histograms (3.17 s against 5.56 s; tools/profile/cost_model.py).
    scene.integrator.max_bounces = 4;
    scene.camera.spp = 256;
    scene.sensor = SensorConfig::homodyne(Waveform::Sine, 30e6);
    scene.sensor.frequencies_hz = vec![30e6, 60e6, 90e6, 120e6];
    assert_eq!(model(&scene).lines(), 8);
    assert!(phasors_pay(&TransportSetup::new(&scene), &model(&scene)));
    scene.film.temporal_bins = 256;
    assert!(!phasors_pay(&TransportSetup::new(&scene), &model(&scene)));

    // A transient needs the histograms: Auto keeps them, Phasors refuses.
    let go = |output| {
        let options = RenderOptions {
            keep_transient: true,
            transport_output: output,
            ..Default::default()
        };
        common::render_with(&scene, &options)
    };
    assert_eq!(go(TransportOutput::Auto).unwrap().stats.phasor_lines, 0);
    let err = go(TransportOutput::Phasors).unwrap_err().to_string();
    assert!(err.contains("--save-transient"), "{err}");
}

#[test]
fn many_lines_over_many_samples_lose_no_contribution() {
    // Guards the phasor loop against lavapipe's loop limit (65535 iterations per batch
    // and dispatch): it counts toward the tracer's iteration budget, so a dispatch of
    // many samples × lines is split, not cut short. Pixel-centre rays: every sample
    // has the same path, so the histogram is exact and the amplitudes must agree.
    let mut scene = common::plane_scene(2.0, 4, 2, 1 << 14, PixelSampling::Center);
    let mut cfg = SensorConfig::mz_cascade(&[1.0e9, 1.5e9], &[1.0, 2.0], 16.0, 16);
    cfg.harmonics = 2;
    cfg.range_min_m = 1.9;
    scene.sensor = cfg;
    let lines = scene.sensor.model().unwrap().lines();
    assert!((5..=8).contains(&lines), "{lines} lines");
    let go = |output| {
        let options = RenderOptions {
            transport_output: output,
            ..Default::default()
        };
        common::render_with(&scene, &options).unwrap()
    };
    let (ph, hist) = (
        go(TransportOutput::Phasors),
        go(TransportOutput::Histograms),
    );
    assert_eq!(ph.stats.phasor_lines as usize, lines);
    for (i, (p, h)) in ph.pixels.iter().zip(&hist.pixels).enumerate() {
        let rel = ((p.amplitude - h.amplitude) / h.amplitude).abs();
        assert!(
            rel < 1e-5,
            "pixel {i}: amplitude {} vs {}",
            p.amplitude,
            h.amplitude
        );
        assert!(
            ((p.path_m - h.path_m) / h.path_m).abs() < 1e-6,
            "pixel {i}: path"
        );
    }
}
