//! The global frequency bandlimit (paper §III.2): the multipath depth bias — decoded
//! depth minus first-hit depth over pixels that each see one surface point (every
//! sample through the pixel centre) — against modulation frequency, 10 MHz to 10 GHz,
//! for a tabletop-sized concave scene (a 30 cm corner with a diffuse block in it) and
//! the Cornell box. Each scene is path traced once into path-length histograms (the
//! transient); the GPU's modulation and decode stages then read them at every
//! frequency, with a 4-bucket sine homodyne sensor (a pure tone, so that the bias is
//! the multipath's alone). The bias beside the shot-noise σ of the same pixels at the
//! figures' photon budget.

use anyhow::Result;
use beatnote_bvh::SceneBvh;
use beatnote_gpu::{GpuContext, RenderOptions, TransportOutput, modulate_and_decode, run_stages};
use beatnote_scene::{Material, PixelSampling, Scene};
use beatnote_sensor::SensorConfig;
use beatnote_sensor::config::{NoiseConfig, PhotonConfig, Waveform};
use beatnote_sensor::phase::{C_M_PER_S, cycles_f64};
use beatnote_transport::TransportSetup;
use beatnote_transport::reference::Transient;
use beatnote_transport::test_scenes;
use glam::Vec3;

use super::paper::series;
use super::plot::{self, Axes, Legend, Marker, RGBColor, Series, SeriesLabelPosition, Ticks};

/// The frequencies of the sweep: 10 MHz to 10 GHz, four a decade.
pub fn sweep_hz() -> Vec<f64> {
    (0..=12).map(|i| 1e7 * 10f64.powf(i as f64 / 4.0)).collect()
}

/// Bounces the bias is reported at (converged: see [`Bandlimit::convergence`]).
pub const BOUNCES: u32 = 16;

/// A 30 cm corner (floor and two walls) with an 8 cm diffuse block in it, seen from
/// 0.6 m, the light at the camera: a tabletop concave scene.
pub fn corner_scene(width: u32, spp: u32, bounces: u32) -> Scene {
    let mut s = test_scenes::base_scene(width, width, spp);
    s.camera.position_m = glam::DVec3::new(0.35, 0.3, 0.35);
    s.camera.look_at_m = glam::DVec3::new(0.0, 0.05, 0.0);
    s.camera.fov_deg = 40.0;
    s.lights = vec![beatnote_scene::Light::Point {
        position_m: s.camera.position_m,
        power_w: 1.0,
    }];
    let v = Vec3::new;
    let l = 0.3f32;
    let mut corner = Vec::new();
    corner.extend(test_scenes::quad(
        v(0.0, 0.0, 0.0),
        v(l, 0.0, 0.0),
        v(l, 0.0, l),
        v(0.0, 0.0, l),
    ));
    corner.extend(test_scenes::quad(
        v(0.0, 0.0, 0.0),
        v(0.0, l, 0.0),
        v(l, l, 0.0),
        v(l, 0.0, 0.0),
    ));
    corner.extend(test_scenes::quad(
        v(0.0, 0.0, 0.0),
        v(0.0, 0.0, l),
        v(0.0, l, l),
        v(0.0, l, 0.0),
    ));
    test_scenes::add_mesh(&mut s, corner, Material::lambertian(0.7));
    test_scenes::add_mesh(
        &mut s,
        test_scenes::cuboid(v(0.08, 0.0, 0.08), v(0.16, 0.08, 0.16)),
        Material::lambertian(0.7),
    );
    with_integrator(s, spp, bounces)
}

/// The Cornell box of the transport benchmark (b).
pub fn cornell_scene(width: u32, spp: u32, bounces: u32) -> Scene {
    with_integrator(
        test_scenes::cornell_box(width, width, spp, bounces),
        spp,
        bounces,
    )
}

fn with_integrator(mut s: Scene, spp: u32, bounces: u32) -> Scene {
    s.camera.sampling = PixelSampling::Center;
    s.camera.spp = spp;
    s.integrator.max_bounces = bounces;
    // Roulette late: the bias must converge, not be cut.
    s.integrator.rr_start_bounce = bounces.max(3);
    s.film.bin_width_opl_m = 1e-3;
    s.film.temporal_bins = 8192;
    s
}

/// The scene's transient (histograms of every pixel) and its setup.
pub fn transient(ctx: &GpuContext, scene: &Scene) -> Result<(TransportSetup, Transient)> {
    let bvh = SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let setup = TransportSetup::new(scene);
    let sensor = SensorConfig::homodyne(Waveform::Sine, 30e6).model()?;
    let options = RenderOptions {
        keep_transient: true,
        transport_output: TransportOutput::Histograms,
        ..Default::default()
    };
    let r = run_stages(ctx, &setup, &bvh, &sensor, &options, &mut |_| {})?;
    Ok((setup, r.transient.expect("kept")))
}

/// A 4-bucket sine homodyne camera at `frequency_hz` (with the figures' photon budget
/// when `noise`).
fn sensor(frequency_hz: f64, noise: bool) -> SensorConfig {
    let mut s = SensorConfig::homodyne(Waveform::Sine, frequency_hz);
    if noise {
        s.photon = Some(PhotonConfig::lens(10e-6, 2.0));
        s.noise = Some(NoiseConfig {
            shot: true,
            ..Default::default()
        });
        s.exposure_s = Some(0.025);
    }
    s
}

/// One frequency of the sweep.
#[derive(Debug, Clone, Copy)]
pub struct BiasPoint {
    pub frequency_hz: f64,
    /// Mean |decoded − first-hit| range over the pixels, metres (modulo the
    /// unambiguous range).
    pub bias_m: f64,
    /// The shot-noise σ of the decoded range of the same pixels (rms over them), m.
    pub sigma_m: f64,
}

/// The mean |multipath bias| of range and the shot-noise σ at `frequency_hz`.
pub fn bias_at(
    ctx: &GpuContext,
    setup: &TransportSetup,
    tr: &Transient,
    frequency_hz: f64,
) -> Result<BiasPoint> {
    let model = sensor(frequency_hz, false).model()?;
    let (pixels, _) = modulate_and_decode(ctx, setup, tr, &model)?;
    let lambda = C_M_PER_S / frequency_hz;
    let noisy = sensor(frequency_hz, true).model()?;
    let cam = &setup.camera;
    let (mut sum, mut sigma2, mut n) = (0.0, 0.0, 0usize);
    for (i, p) in pixels.iter().enumerate() {
        let h = &tr.headers[i];
        if h.truth_depth_m <= 0.0 || h.lit_samples == 0 {
            continue;
        }
        let dir = cam.ray_dir(tr.first_pixel + i as u32, [0.5, 0.5]);
        let cos = dir.dot(cam.forward) as f64;
        // First-hit path: out and back along the centre ray (the light at the camera).
        let truth = 2.0 * h.truth_depth_m as f64 / cos;
        let mut e = (p.phase_cycles as f64 - cycles_f64(frequency_hz, truth)) * lambda;
        e -= (e / lambda).round() * lambda;
        sum += (e / 2.0).abs();
        let weight: f64 = tr.pixel_bins(i).iter().map(|b| b[0] as f64).sum();
        if let Some(s) = noisy.path_sigmas_m(weight, truth) {
            sigma2 += (s[0] / 2.0).powi(2);
        }
        n += 1;
    }
    anyhow::ensure!(n > 0, "no pixel sees the scene");
    Ok(BiasPoint {
        frequency_hz,
        bias_m: sum / n as f64,
        sigma_m: (sigma2 / n as f64).sqrt(),
    })
}

/// One scene's bandlimit.
#[derive(Debug, Clone)]
pub struct Bandlimit {
    pub name: &'static str,
    pub bounces: u32,
    pub points: Vec<BiasPoint>,
    /// (bounces, bias at 30 MHz): converged when it stops changing.
    pub convergence: Vec<(u32, f64)>,
    /// The lowest swept frequency from which the bias stays below 1 % of its 30 MHz value.
    pub below_one_percent_hz: Option<f64>,
    /// The lowest swept frequency from which the bias stays below the shot-noise σ.
    pub below_sigma_hz: Option<f64>,
}

/// The sweep of one scene at `width`² pixels and `spp` (every sample through the pixel
/// centre), with the convergence in bounces at 30 MHz.
pub fn bandlimit(
    ctx: &GpuContext,
    name: &'static str,
    make: fn(u32, u32, u32) -> Scene,
    width: u32,
    spp: u32,
) -> Result<Bandlimit> {
    let mut convergence = Vec::new();
    let mut last = None;
    for b in [1, 2, 4, 8, BOUNCES] {
        let (setup, tr) = transient(ctx, &make(width, spp, b))?;
        convergence.push((b, bias_at(ctx, &setup, &tr, 30e6)?.bias_m));
        last = Some((setup, tr));
    }
    // The sweep reads the last (BOUNCES) transient; its 30 MHz bias is the last above.
    let (setup, tr) = last.expect("BOUNCES was rendered");
    let at30 = convergence[convergence.len() - 1].1;
    let points = sweep_hz()
        .into_iter()
        .map(|f| bias_at(ctx, &setup, &tr, f))
        .collect::<Result<Vec<_>>>()?;
    let from = |ok: &dyn Fn(&BiasPoint) -> bool| {
        (0..points.len())
            .find(|&i| points[i..].iter().all(ok))
            .map(|i| points[i].frequency_hz)
    };
    Ok(Bandlimit {
        name,
        bounces: BOUNCES,
        below_one_percent_hz: from(&|p| p.bias_m < 0.01 * at30),
        below_sigma_hz: from(&|p| p.bias_m < p.sigma_m),
        points,
        convergence,
    })
}

/// `fig_bandlimit.png` and `fig_bandlimit.csv` in `out`: the bias and σ against
/// frequency for each scene, and the bias at 30 MHz against bounces.
pub fn bandlimit_figure(
    out: &std::path::Path,
    scenes: &[Bandlimit],
) -> Result<Vec<std::path::PathBuf>> {
    let mut sweep = Vec::new();
    let mut bounces = Vec::new();
    for (b, &colour) in scenes.iter().zip(&COLOURS) {
        sweep.extend(sweep_series(b, colour));
        bounces.push(series(
            b.name,
            colour,
            b.convergence
                .iter()
                .map(|&(n, e)| (n as f64, e * 1e3))
                .collect(),
            true,
            Some(Marker::Circle),
        ));
    }
    let csv = bandlimit_csv(scenes);
    let csv_path = out.join("fig_bandlimit.csv");
    crate::write_atomic(&csv_path, csv.as_bytes())?;
    let top = scenes
        .iter()
        .flat_map(|b| b.convergence.iter().map(|c| c.1))
        .fold(0.0f64, f64::max)
        * 1e3
        * 1.2;
    let png = out.join("fig_bandlimit.png");
    plot::plots(
        &png,
        900,
        430,
        &[
            (
                Axes {
                    title: "The global frequency bandlimit: multipath depth bias against modulation frequency".into(),
                    x_label: "modulation frequency".into(),
                    y_label: "mean |depth bias|".into(),
                    x: (1e7, 1e10),
                    y: (1e-2, 1e3),
                    x_log: true,
                    y_log: true,
                    legend: Legend::Inside(SeriesLabelPosition::LowerLeft),
                    x_ticks: Ticks::si("Hz"),
                    y_ticks: Ticks::Si {
                        unit: "m",
                        per_value: 1e-3,
                    },
                },
                sweep,
            ),
            (
                Axes {
                    title: "convergence: bias at 30 MHz against the bounces traced".into(),
                    x_label: "max bounces".into(),
                    y_label: "mean |depth bias| (mm)".into(),
                    x: (0.5, BOUNCES as f64 + 0.5),
                    y: (0.0, top.max(1e-3)),
                    x_log: false,
                    y_log: false,
                    // Between the converged lines, clear of both.
                    legend: Legend::Inside(SeriesLabelPosition::MiddleRight),
                    x_ticks: Ticks::Plain,
                    y_ticks: Ticks::Plain,
                },
                bounces,
            ),
        ],
        "Each scene path traced once into path-length histograms (every sample through the pixel centre, so a pixel sees\n\
         one surface point), then modulated and decoded on the GPU by a 4-bucket sine camera at each frequency.\n\
         Bias: decoded minus first-hit range, modulo the unambiguous range; σ: shot noise at the figures' photon budget.",
    )?;
    Ok(vec![csv_path, png])
}

/// One colour a scene in `fig_bandlimit.png`.
const COLOURS: [RGBColor; 2] = [RGBColor(30, 90, 220), RGBColor(230, 120, 0)];

/// `fig_bandlimit.csv`: every scene's bias and σ at every frequency.
fn bandlimit_csv(scenes: &[Bandlimit]) -> String {
    let mut csv = String::from("scene,frequency_hz,bias_m,shot_sigma_m\n");
    for b in scenes {
        for p in &b.points {
            csv += &format!("{},{},{},{}\n", b.name, p.frequency_hz, p.bias_m, p.sigma_m);
        }
    }
    csv
}

/// A scene's bias (with markers) and its shot-noise σ (faint) against frequency, in mm,
/// floored at the axis's 10 µm.
fn sweep_series(b: &Bandlimit, colour: RGBColor) -> [Series; 2] {
    let mm = |f: &dyn Fn(&BiasPoint) -> f64| -> Vec<(f64, f64)> {
        b.points
            .iter()
            .map(|p| (p.frequency_hz, (f(p) * 1e3).max(1e-2)))
            .collect()
    };
    let bias = series(
        &format!("{}: multipath bias", b.name),
        colour,
        mm(&|p| p.bias_m),
        true,
        Some(Marker::Circle),
    );
    let mut sigma = series(
        &format!("{}: shot-noise σ", b.name),
        colour,
        mm(&|p| p.sigma_m),
        true,
        None,
    );
    sigma.faint = true;
    [bias, sigma]
}
