//! The paper's Table 1 / Fig. 2 and Fig. 12 (Appendix C) through the real pipeline:
//! rendered planes decoded on the GPU, the closed form beside each measurement.
//!
//! * Table 1 / Fig. 2 — a fronto-parallel plane stepped through small path changes, seen
//!   by homodyne cameras at 30 and 120 MHz and single Mach–Zehnder cascades at 1 and
//!   10 GHz: the decoded phase against the path change, its slope, and the path change
//!   that moves the phase by one degree, z₁° = c / (360 f).
//! * Fig. 12 — the cyclic (higher-order) depth error of a single MZ cascade against a
//!   2-element cascade at the same total frequency (2 GHz) and frame schedule (16 frames
//!   at 160 Hz, the all-plus beat at F/4 as in a 4-bucket decode), on a tilted plane, as
//!   a function of the harmonic order H kept, beside κₙ = J_{2n−1}(1)².

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use beatnote_cli::pipeline::render_in_memory;
use beatnote_gpu::{GpuContext, RenderOptions};
use beatnote_scene::{Material, PixelSampling, Scene};
use beatnote_sensor::SensorConfig;
use beatnote_sensor::config::Waveform;
use beatnote_sensor::phase::C_M_PER_S;
use beatnote_transport::test_scenes;
use glam::Vec3;

use super::plot::{self, Axes, Legend, Marker, RGBColor, Series, SeriesLabelPosition, Ticks};

/// One camera of Table 1: the decoded phase at each path change, and the slope.
#[derive(Debug, Clone)]
pub struct PhaseSlope {
    pub label: &'static str,
    pub frequency_hz: f64,
    /// (path change m, decoded phase change degrees), the first at 0.
    pub points: Vec<(f64, f64)>,
    /// Least-squares slope of phase against path, inverted: metres of path per degree.
    pub measured_m_per_degree: f64,
    /// c / (360 f).
    pub closed_m_per_degree: f64,
    /// The paper's Table 1.
    pub paper_m_per_degree: f64,
}

/// The cameras of Table 1, each with the paper's z₁°.
fn table1_cameras() -> Vec<(&'static str, f64, SensorConfig, f64)> {
    let homodyne = |f| SensorConfig::homodyne(Waveform::Sine, f);
    let cascade = |f| SensorConfig::mz_cascade(&[f], &[10.0], 40.0, 4);
    vec![
        ("30 MHz homodyne", 30e6, homodyne(30e6), 27.8e-3),
        ("120 MHz homodyne", 120e6, homodyne(120e6), 6.94e-3),
        ("1 GHz cascade", 1e9, cascade(1e9), 833e-6),
        ("10 GHz cascade", 10e9, cascade(10e9), 83.3e-6),
    ]
}

/// A fronto-parallel Lambertian plane `depth_m` in front of a 9×9-pixel pinhole camera
/// (pixel-centre rays, one sample, the light at the camera), seen by `sensor`.
fn plane_at(depth_m: f64, sensor: &SensorConfig) -> Scene {
    let mut s = test_scenes::base_scene(9, 9, 1);
    s.camera.sampling = PixelSampling::Center;
    s.camera.fov_deg = 10.0;
    let z = -depth_m as f32;
    test_scenes::add_mesh(
        &mut s,
        test_scenes::quad(
            Vec3::new(-1.0, -1.0, z),
            Vec3::new(1.0, -1.0, z),
            Vec3::new(1.0, 1.0, z),
            Vec3::new(-1.0, 1.0, z),
        ),
        Material::lambertian(0.5),
    );
    s.sensor = sensor.clone();
    s
}

/// Table 1 / Fig. 2: each camera decodes the centre pixel of the plane stepped in 10
/// path changes over 10° of its phase; the slope of the unwrapped phase changes.
pub fn phase_slopes(ctx: &GpuContext) -> Result<Vec<PhaseSlope>> {
    let mut out = Vec::new();
    for (label, f, sensor, paper) in table1_cameras() {
        let closed = C_M_PER_S / (360.0 * f);
        let base_m = 0.5;
        let mut points = Vec::new();
        let mut previous: Option<f64> = None;
        let mut unwrapped = 0.0;
        for i in 0..=10 {
            // Path changes of 1° each (10° in all), from a plane 0.5 m away.
            let path_change = i as f64 * closed;
            let scene = plane_at(base_m + path_change / 2.0, &sensor);
            let r = render_in_memory(ctx, &scene, &RenderOptions::default())
                .with_context(|| format!("{label}: plane {i}"))?;
            let centre = &r.result.pixels[4 * 9 + 4];
            let cycles = centre.phase_cycles as f64;
            if let Some(p) = previous {
                let d = cycles - p;
                unwrapped += d - d.round();
            }
            previous = Some(cycles);
            points.push((path_change, unwrapped * 360.0));
        }
        let n = points.len() as f64;
        let (mx, my) = (
            points.iter().map(|p| p.0).sum::<f64>() / n,
            points.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
        let degrees_per_m = sxy / sxx;
        out.push(PhaseSlope {
            label,
            frequency_hz: f,
            points,
            // The decoded phase falls as the path grows (e^{−iφ}): the magnitude.
            measured_m_per_degree: 1.0 / degrees_per_m.abs(),
            closed_m_per_degree: closed,
            paper_m_per_degree: paper,
        });
    }
    Ok(out)
}

/// One point of Fig. 12: the cyclic depth error of each cascade at harmonic order H.
#[derive(Debug, Clone, Copy)]
pub struct CyclicError {
    pub harmonics: u32,
    /// RMS of the depth error over the tilted plane, its mean removed, metres.
    pub single_m: f64,
    pub double_m: f64,
}

/// The two cascades of Fig. 12: 2 GHz from one MZ a side (beat 40 Hz), or from 1.2 and
/// 0.8 GHz (beats 10 and 30 Hz: the all-plus line at 40 Hz), 16 frames at 160 Hz.
pub fn fig12_cascades(harmonics: u32) -> (SensorConfig, SensorConfig) {
    let mut single = SensorConfig::mz_cascade(&[2e9], &[40.0], 160.0, 16);
    let mut double = SensorConfig::mz_cascade(&[1.2e9, 0.8e9], &[10.0, 30.0], 160.0, 16);
    for s in [&mut single, &mut double] {
        s.harmonics = harmonics;
        // The window [1.93, 2.08) m of path holds the whole tilted plane.
        s.range_min_m = 0.965;
    }
    (single, double)
}

/// A plane about 1 m away tilted across a 64×8 image with a 10° field of view: paths
/// over 13 cm, most of the 15 cm wavelength at 2 GHz, so every phase of the cyclic error
/// shows.
fn tilted_plane(sensor: &SensorConfig) -> Scene {
    let mut s = test_scenes::base_scene(64, 8, 1);
    s.camera.sampling = PixelSampling::Center;
    s.camera.fov_deg = 10.0;
    let z = |x: f32| -1.0 - 0.35 * x;
    test_scenes::add_mesh(
        &mut s,
        test_scenes::quad(
            Vec3::new(-2.0, -2.0, z(-2.0)),
            Vec3::new(2.0, -2.0, z(2.0)),
            Vec3::new(2.0, 2.0, z(2.0)),
            Vec3::new(-2.0, 2.0, z(-2.0)),
        ),
        Material::lambertian(0.5),
    );
    s.sensor = sensor.clone();
    s
}

/// RMS of the depth error of every valid pixel, its mean removed.
fn cyclic_rms(ctx: &GpuContext, scene: &Scene) -> Result<f64> {
    let r = render_in_memory(ctx, scene, &RenderOptions::default())?;
    let e: Vec<f64> = r
        .result
        .pixels
        .iter()
        .zip(&r.valid)
        .filter(|(p, v)| **v && p.truth_depth_m > 0.0)
        .map(|(p, _)| p.depth_m as f64 - p.truth_depth_m as f64)
        .collect();
    anyhow::ensure!(
        e.len() > 100,
        "{}: {} valid pixels",
        scene.output.name,
        e.len()
    );
    let mean = e.iter().sum::<f64>() / e.len() as f64;
    Ok((e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / e.len() as f64).sqrt())
}

/// The harmonic orders Fig. 12 shows.
pub const FIG12_ORDERS: [u32; 4] = [1, 3, 5, 7];

/// The closed form of one MZ's cyclic error once H ≥ 3: the 3rd harmonic's beat (120 Hz)
/// aliases onto the target's (−40 Hz ≡ 120 Hz at 160 Hz), a phase error of amplitude
/// ε = (κ₂/κ₁)·|sinc(3βT/2) / sinc(βT/2)| (the exposure T = 1/F filters both beats),
/// ε λ/2π of path, half that of depth, rms 1/√2 of the amplitude over whole cycles.
pub fn fig12_single_closed_form_m() -> f64 {
    let k = kappas();
    let (beat, exposure) = (2.0 * std::f64::consts::PI * 40.0, 1.0 / 160.0);
    let sinc = |x: f64| x.sin() / x;
    let eps = k[1] / k[0] * (sinc(3.0 * beat * exposure / 2.0) / sinc(beat * exposure / 2.0)).abs();
    eps / (2.0 * std::f64::consts::PI) * (C_M_PER_S / 2e9) / 2.0 / 2f64.sqrt()
}

/// Fig. 12 at each harmonic order in `orders`.
pub fn cyclic_errors(ctx: &GpuContext, orders: &[u32]) -> Result<Vec<CyclicError>> {
    orders
        .iter()
        .map(|&h| {
            let (single, double) = fig12_cascades(h);
            Ok(CyclicError {
                harmonics: h,
                single_m: cyclic_rms(ctx, &tilted_plane(&single))?,
                double_m: cyclic_rms(ctx, &tilted_plane(&double))?,
            })
        })
        .collect()
}

/// κₙ = J_{2n−1}(1)², n = 1, 2, 3 (the paper's Appendix C).
pub fn kappas() -> [f64; 3] {
    [1, 2, 3].map(|n| beatnote_sensor::bessel::bessel_j(2 * n - 1, 1.0).powi(2))
}

pub(super) fn series(
    label: &str,
    colour: RGBColor,
    points: Vec<(f64, f64)>,
    line: bool,
    marker: Option<Marker>,
) -> Series {
    Series {
        label: label.into(),
        colour,
        points,
        line,
        marker,
        point_labels: Vec::new(),
        faint: false,
    }
}

const COLOURS: [RGBColor; 4] = [
    RGBColor(30, 90, 220),
    RGBColor(230, 120, 0),
    RGBColor(20, 150, 60),
    RGBColor(200, 30, 60),
];

/// `fig2_phase_vs_path.png`, `fig12_cyclic_error.png` and their CSVs in `out`.
pub fn paper_figures(
    out: &Path,
    slopes: &[PhaseSlope],
    cyclic: &[CyclicError],
) -> Result<Vec<PathBuf>> {
    let mut files = fig2_phase_vs_path(out, slopes)?;
    files.extend(fig12_cyclic_error(out, cyclic)?);
    Ok(files)
}

/// Fig. 2: phase change against path change, log–log: one line of slope 1 a frequency
/// (the closed form) through each camera's measured points. The CSV, then the PNG.
fn fig2_phase_vs_path(out: &Path, slopes: &[PhaseSlope]) -> Result<Vec<PathBuf>> {
    let csv_path = out.join("fig2_phase_vs_path.csv");
    crate::write_atomic(&csv_path, fig2_csv(slopes).as_bytes())?;
    let png = out.join("fig2_phase_vs_path.png");
    plot::plots(
        &png,
        900,
        520,
        &[(
            Axes {
                title: "Fig. 2 / Table 1: decoded phase change against path change (lines: 360° f ΔL / c)".into(),
                x_label: "path change ΔL".into(),
                y_label: "phase change (degrees)".into(),
                x: (1e-3, 1e3),
                y: (1e-2, 20.0),
                x_log: true,
                y_log: true,
                legend: Legend::Inside(SeriesLabelPosition::UpperLeft),
                x_ticks: Ticks::Si {
                    unit: "m",
                    per_value: 1e-3,
                },
                y_ticks: Ticks::Plain,
            },
            fig2_series(slopes),
        )],
        &format!(
            "A plane 0.5 m away stepped by 1° of each camera's phase, its centre pixel decoded on the GPU.\n\
             Path per degree z₁° measured (paper): {}",
            slopes
                .iter()
                .map(|s| format!("{} {} ({})", s.label, super::fmt_len(s.measured_m_per_degree), super::fmt_len(s.paper_m_per_degree)))
                .collect::<Vec<_>>()
                .chunks(2)
                .map(|c| c.join(", "))
                .collect::<Vec<_>>()
                .join(",\n")
        ),
    )?;
    Ok(vec![csv_path, png])
}

/// Every camera's decoded phase at every path change, beside the closed form.
fn fig2_csv(slopes: &[PhaseSlope]) -> String {
    let mut csv =
        String::from("label,frequency_hz,path_change_m,phase_change_deg,closed_form_deg\n");
    for s in slopes {
        for &(l, p) in &s.points {
            csv += &format!(
                "{},{},{l},{},{}\n",
                s.label,
                s.frequency_hz,
                p.abs(),
                l / s.closed_m_per_degree
            );
        }
    }
    csv
}

/// Each camera's measured points (path in mm, the first at 0 left out) and its closed
/// form as an unlabelled line in the same colour.
fn fig2_series(slopes: &[PhaseSlope]) -> Vec<Series> {
    let mut panel = Vec::new();
    for (s, &colour) in slopes.iter().zip(&COLOURS) {
        let measured: Vec<(f64, f64)> = s
            .points
            .iter()
            .skip(1)
            .map(|&(l, p)| (l * 1e3, p.abs()))
            .collect();
        // The closed form across the visible degrees (plotters does not clip lines to
        // log axes): ΔL = z₁° · degrees, in mm.
        let closed: Vec<(f64, f64)> = [1e-2, 20.0]
            .iter()
            .map(|&deg| ((deg * s.closed_m_per_degree * 1e3).clamp(1e-3, 1e3), deg))
            .collect();
        panel.push(series(
            s.label,
            colour,
            measured,
            false,
            Some(Marker::Circle),
        ));
        panel.push(series("", colour, closed, true, None));
    }
    panel
}

/// Fig. 12: the cyclic error of each cascade against H, log y (µm, floored at 1 nm).
/// The CSV, then the PNG.
fn fig12_cyclic_error(out: &Path, cyclic: &[CyclicError]) -> Result<Vec<PathBuf>> {
    let floor = 1e-9;
    let pts = |f: &dyn Fn(&CyclicError) -> f64| -> Vec<(f64, f64)> {
        cyclic
            .iter()
            .map(|c| (c.harmonics as f64, (f(c) * 1e6).max(floor * 1e6)))
            .collect()
    };
    let mut csv = String::from("harmonics,single_mz_rms_m,two_element_rms_m\n");
    for c in cyclic {
        csv += &format!("{},{},{}\n", c.harmonics, c.single_m, c.double_m);
    }
    let csv_path = out.join("fig12_cyclic_error.csv");
    crate::write_atomic(&csv_path, csv.as_bytes())?;
    let k = kappas();
    let png = out.join("fig12_cyclic_error.png");
    plot::plots(
        &png,
        900,
        480,
        &[(
            Axes {
                title: "Fig. 12: cyclic depth error against the harmonic order kept, 2 GHz in all"
                    .into(),
                x_label: "harmonic order H kept in every element".into(),
                y_label: "cyclic depth error, rms".into(),
                x: (0.5, 7.5),
                y: (1e-4, 1e3),
                x_log: false,
                y_log: true,
                legend: Legend::Inside(SeriesLabelPosition::UpperLeft),
                x_ticks: Ticks::Plain,
                y_ticks: Ticks::Si {
                    unit: "m",
                    per_value: 1e-6,
                },
            },
            vec![
                series(
                    "one MZ a side (2 GHz, beat 40 Hz)",
                    COLOURS[0],
                    pts(&|c| c.single_m),
                    true,
                    Some(Marker::Circle),
                ),
                series(
                    "two MZ a side (1.2 + 0.8 GHz, beats 10 + 30 Hz)",
                    COLOURS[1],
                    pts(&|c| c.double_m),
                    true,
                    Some(Marker::Circle),
                ),
            ],
        )],
        &format!(
            "A plane 1 m away tilted across 13 cm of path (most of a wavelength), 16 frames at 160 Hz (the all-plus beat at F/4), noise-free.\n\
             κ₁ = {:.4}, κ₂ = {:.2e}, κ₃ = {:.1e} (J_{{2n−1}}(1)²): the 3rd harmonic's beat aliases onto the target for one MZ;\n\
             for two, only products of two higher harmonics do.",
            k[0], k[1], k[2]
        ),
    )?;
    Ok(vec![csv_path, png])
}
