//! The paper's figures from the scene files under `scenes/` (`beatnote-tools figures`):
//!
//! * Fig. 5 — the key at 30 MHz and 120 MHz (homodyne), 1 GHz and 10 GHz (cascade), and
//!   a cross-section across the blade (decoded against true surface height);
//! * Fig. 6 — the resolution chart at 1 GHz and 10 GHz, and every element's height
//!   error against its size at 500 MHz, 1 GHz and 10 GHz;
//! * Fig. 7 — the bust at 120 MHz (Kinect-like), 500 MHz and 1 GHz (cascade) and seen
//!   by a K = 2 cascade decoded as a beat comb (SPEC §12), with maps of the depth error.
//!
//! Every camera renders its scene file as `beatnote render` does (same stages, same
//! EXR), at the file's resolution or half of it (`quick`). The scene files share one
//! photon budget with shot noise, so the cameras compare at equal light.

pub mod bandlimit;
pub mod experiments;
pub mod measure;
mod measurements;
pub mod motion;
pub mod paper;
/// The drawing helpers, shared with `beatnote bench` (its error-against-time plot).
pub use beatnote_cli::plot;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use beatnote_gpu::GpuContext;
use beatnote_output::{PreviewOptions, write_depth_preview_png, write_exr};
use beatnote_scene::Scene;
use beatnote_sensor::phase::C_M_PER_S;

use crate::chart::ChartSidecar;
use crate::key::KeySidecar;
use crate::render::{self, Rendered};
use measure::{DepthError, ElementHeight, KeyProfile, depth_error};
use plot::{
    Axes, ColourBar, ColourMap, Legend, Marker, RGBColor, Raster, Row, Series, SeriesLabelPosition,
    Ticks, Tile,
};

/// What to make and where.
#[derive(Debug, Clone)]
pub struct FigureOptions {
    /// The scene files' directory (`scenes/`).
    pub scenes: PathBuf,
    /// Where the figures (PNG), the chart's CSV and `measurements.md` go.
    pub out: PathBuf,
    /// Where every render's EXR and single-panel preview go.
    pub work: PathBuf,
    /// Half the scene files' resolution in each direction (tests).
    pub quick: bool,
}

impl FigureOptions {
    /// `docs/figures` and `target/figures` of this repository.
    pub fn default_for_repo() -> Self {
        let scenes = crate::default_scenes_dir();
        let root = scenes.parent().map(Path::to_path_buf).unwrap_or_default();
        Self {
            out: root.join("docs").join("figures"),
            work: root.join("target").join("figures"),
            scenes,
            quick: false,
        }
    }
}

/// One camera of a figure.
#[derive(Debug, Clone, Copy)]
pub struct Camera {
    /// Scene file, relative to the scenes directory.
    pub scene: &'static str,
    pub label: &'static str,
    /// Frequency of the decoded line (for the record; the scene file is what counts).
    pub frequency_hz: f64,
}

pub const FIG5: [Camera; 4] = [
    Camera {
        scene: "key/key_30mhz.toml",
        label: "30 MHz homodyne (SwissRanger-like)",
        frequency_hz: 30e6,
    },
    Camera {
        scene: "key/key_120mhz.toml",
        label: "120 MHz homodyne (Kinect-like)",
        frequency_hz: 120e6,
    },
    Camera {
        scene: "key/key_1ghz.toml",
        label: "1 GHz cascade",
        frequency_hz: 1e9,
    },
    Camera {
        scene: "key/key_10ghz.toml",
        label: "10 GHz cascade",
        frequency_hz: 10e9,
    },
];

pub const FIG6: [Camera; 3] = [
    Camera {
        scene: "chart/chart_500mhz.toml",
        label: "500 MHz cascade",
        frequency_hz: 500e6,
    },
    Camera {
        scene: "chart/chart_1ghz.toml",
        label: "1 GHz cascade",
        frequency_hz: 1e9,
    },
    Camera {
        scene: "chart/chart_10ghz.toml",
        label: "10 GHz cascade",
        frequency_hz: 10e9,
    },
];

pub const FIG7: [Camera; 4] = [
    Camera {
        scene: "bust/bust_120mhz.toml",
        label: "120 MHz homodyne (Kinect-like)",
        frequency_hz: 120e6,
    },
    Camera {
        scene: "bust/bust_500mhz.toml",
        label: "500 MHz cascade",
        frequency_hz: 500e6,
    },
    Camera {
        scene: "bust/bust_1ghz.toml",
        label: "1 GHz cascade",
        frequency_hz: 1e9,
    },
    Camera {
        scene: "bust/bust_comb.toml",
        label: "beat comb 0.4 + 1.5 GHz (one capture)",
        frequency_hz: 1.5e9,
    },
];

/// Distance of the key's cross-section from its shoulder: between the third and the
/// fourth bitting cut, where the blade has its full width and all three grooves.
pub const KEY_SECTION_X_M: f64 = 0.01375;

/// One render of a figure and its error statistics.
pub struct Shot {
    pub camera: Camera,
    pub scene: Scene,
    pub render: Rendered,
    pub error: DepthError,
}

/// The key's numbers (Fig. 5).
pub struct KeyResult {
    pub shot_error: DepthError,
    pub profile: KeyProfile,
}

/// Everything the figures measured.
#[derive(Default)]
pub struct FigureReport {
    pub files: Vec<PathBuf>,
    pub key: Vec<(Camera, KeyResult)>,
    pub chart: Vec<(Camera, DepthError, Vec<ElementHeight>)>,
    pub bust: Vec<(Camera, DepthError)>,
    /// Table 1 / Fig. 2: every camera's phase against path.
    pub slopes: Vec<paper::PhaseSlope>,
    /// Fig. 12: the cyclic error of one and two MZs a side against H.
    pub cyclic: Vec<paper::CyclicError>,
    /// The global frequency bandlimit of the corner and the Cornell box.
    pub bandlimits: Vec<bandlimit::Bandlimit>,
    /// The key in motion, every camera × motion.
    pub motion: Vec<motion::MotionShot>,
    /// (scene, width, height, seconds) per render.
    pub renders: Vec<(String, u32, u32, f64)>,
    /// The text of `measurements.md`.
    pub measurements: String,
    pub seconds: f64,
}

/// Makes every figure; `log` gets one line per step.
pub fn make_figures(
    ctx: &GpuContext,
    opts: &FigureOptions,
    log: &mut dyn FnMut(&str),
) -> Result<FigureReport> {
    let start = Instant::now();
    plot::ensure_font()?;
    crate::ensure(&opts.scenes)?;
    for dir in [&opts.out, &opts.work] {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let mut report = FigureReport::default();
    let key_shots = shoot_all(ctx, opts, &FIG5, &mut report, log)?;
    fig5(opts, &key_shots, &mut report)?;
    let chart_shots = shoot_all(ctx, opts, &FIG6, &mut report, log)?;
    fig6(opts, &chart_shots, &mut report)?;
    let bust_shots = shoot_all(ctx, opts, &FIG7, &mut report, log)?;
    fig7(opts, &bust_shots, &mut report)?;
    paper_step(ctx, opts, &mut report, log)?;
    let (width, spp) = if opts.quick { (16, 64) } else { (32, 256) };
    report.bandlimits = vec![
        bandlimit::bandlimit(ctx, "30 cm corner", bandlimit::corner_scene, width, spp)?,
        bandlimit::bandlimit(ctx, "Cornell box", bandlimit::cornell_scene, width, spp)?,
    ];
    report
        .files
        .extend(bandlimit::bandlimit_figure(&opts.out, &report.bandlimits)?);
    motion_step(ctx, opts, &mut report, log)?;

    report.measurements = measurements::measurements_text(&report, opts.quick);
    let md = opts.out.join("measurements.md");
    crate::write_atomic(&md, report.measurements.as_bytes())?;
    report.files.push(md);
    let samples = if opts.quick { 40 } else { 200 };
    report.files.push(experiments::experiments_figure(
        &opts.out, &opts.work, samples,
    )?);
    report.seconds = start.elapsed().as_secs_f64();
    Ok(report)
}

/// [`shoot`]s every camera, logging and recording each render.
fn shoot_all(
    ctx: &GpuContext,
    opts: &FigureOptions,
    cams: &[Camera],
    report: &mut FigureReport,
    log: &mut dyn FnMut(&str),
) -> Result<Vec<Shot>> {
    cams.iter()
        .map(|&camera| {
            let shot = shoot(ctx, opts, camera)?;
            let c = &shot.scene.camera;
            log(&format!(
                "{}: {}x{} in {:.2} s, depth error σ {:.4} mm (rms {:.4} mm)",
                camera.scene,
                c.width_px,
                c.height_px,
                shot.render.seconds,
                shot.error.robust_sigma_m * 1e3,
                shot.error.rms_m * 1e3
            ));
            report.renders.push((
                camera.scene.to_string(),
                c.width_px,
                c.height_px,
                shot.render.seconds,
            ));
            Ok(shot)
        })
        .collect()
}

/// Table 1 / Fig. 2 and Fig. 12: measures the phase slopes and the cyclic errors and
/// plots them.
fn paper_step(
    ctx: &GpuContext,
    opts: &FigureOptions,
    report: &mut FigureReport,
    log: &mut dyn FnMut(&str),
) -> Result<()> {
    report.slopes = paper::phase_slopes(ctx)?;
    report.cyclic = paper::cyclic_errors(ctx, &paper::FIG12_ORDERS)?;
    for s in &report.slopes {
        log(&format!(
            "Table 1, {}: {} of path per degree (closed form {}, paper {})",
            s.label,
            fmt_len(s.measured_m_per_degree),
            fmt_len(s.closed_m_per_degree),
            fmt_len(s.paper_m_per_degree)
        ));
    }
    report.files.extend(paper::paper_figures(
        &opts.out,
        &report.slopes,
        &report.cyclic,
    )?);
    Ok(())
}

/// The key in motion: renders and plots it, logging each camera × motion.
fn motion_step(
    ctx: &GpuContext,
    opts: &FigureOptions,
    report: &mut FigureReport,
    log: &mut dyn FnMut(&str),
) -> Result<()> {
    let (moving, path) = motion::motion_figure(ctx, opts)?;
    for m in &moving {
        log(&format!(
            "key {} {}: {} traces in {:.2} s, rms {} , {:.2} % flying",
            m.camera,
            m.motion,
            m.traces,
            m.seconds,
            fmt_len(m.error.rms_m),
            100.0 * m.flying_fraction
        ));
    }
    report.motion = moving;
    report.files.push(path);
    Ok(())
}

/// Renders one camera's scene file, writes its EXR and preview into the work directory.
fn shoot(ctx: &GpuContext, opts: &FigureOptions, camera: Camera) -> Result<Shot> {
    let mut scene = render::load(&opts.scenes.join(camera.scene))?;
    if opts.quick {
        let (w, h) = (scene.camera.width_px, scene.camera.height_px);
        render::set_resolution(&mut scene, w.div_ceil(2), h.div_ceil(2));
    }
    let r = render::render_channels(ctx, &scene)?;
    let stem = Path::new(camera.scene)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("render");
    write_exr(opts.work.join(format!("{stem}.exr")), &r.image)?;
    let window = 0.5 * C_M_PER_S / camera.frequency_hz;
    Ok(Shot {
        camera,
        error: depth_error(&r, window),
        scene,
        render: r,
    })
}

/// Percentile `p` (0..=100, nearest rank) of `v`; NaN when empty.
fn percentile(v: &[f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_unstable_by(f64::total_cmp);
    s[((p / 100.0) * (s.len() - 1) as f64).round() as usize]
}

/// A colour range for depth maps of `shots`: the ground truth's 1–99 % range, padded.
fn truth_range(shot: &Shot, min_span: f64) -> (f64, f64) {
    let t: Vec<f64> = shot
        .render
        .channel("Z_truth")
        .iter()
        .filter(|&&z| z > 0.0)
        .map(|&z| f64::from(z))
        .collect();
    let (lo, hi) = (percentile(&t, 1.0), percentile(&t, 99.0));
    let pad = ((hi - lo) * 0.1).max((min_span - (hi - lo)) / 2.0).max(0.0);
    (lo - pad, hi + pad)
}

/// Enlargement so that a panel is at least `min_w` pixels wide.
fn display_scale(width: usize, min_w: usize) -> usize {
    min_w.div_ceil(width).max(1)
}

/// The render's valid depths on the turbo map over `range` (metres).
fn depth_raster(r: &Rendered, range: (f64, f64)) -> Raster {
    Raster::map(
        r.width(),
        r.height(),
        &depth_values(r),
        range.0,
        range.1,
        ColourMap::Turbo,
    )
}

/// Z − Z_true over the valid pixels, on the diverging map over ±`e_range` metres.
fn error_raster(r: &Rendered, e_range: f64) -> Raster {
    Raster::map(
        r.width(),
        r.height(),
        &error_values(r),
        -e_range,
        e_range,
        ColourMap::Diverging,
    )
}

fn depth_values(r: &Rendered) -> Vec<Option<f64>> {
    let (z, v) = (r.channel("Z"), r.channel("valid"));
    z.iter()
        .zip(v)
        .map(|(&z, &v)| (v > 0.5).then_some(f64::from(z)))
        .collect()
}

fn error_values(r: &Rendered) -> Vec<Option<f64>> {
    let (z, t, v) = (r.channel("Z"), r.channel("Z_truth"), r.channel("valid"));
    (0..z.len())
        .map(|i| (v[i] > 0.5 && t[i] > 0.0).then(|| f64::from(z[i]) - f64::from(t[i])))
        .collect()
}

/// Single-panel preview with the existing writer (Turbo, labelled scale bar).
fn preview(opts: &FigureOptions, shot: &Shot, range: (f64, f64)) -> Result<()> {
    let stem = Path::new(shot.camera.scene)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("render");
    let r = &shot.render;
    write_depth_preview_png(
        opts.work.join(format!("{stem}.png")),
        r.width(),
        r.height(),
        r.channel("Z"),
        r.channel("valid"),
        &PreviewOptions {
            range_m: Some((range.0 as f32, range.1 as f32)),
            ..PreviewOptions::default()
        },
    )?;
    Ok(())
}

fn fmt_len(m: f64) -> String {
    let a = m.abs();
    if !a.is_finite() {
        "n/a".into()
    } else if a >= 1e-3 {
        format!("{:.2} mm", m * 1e3)
    } else {
        format!("{:.1} µm", m * 1e6)
    }
}

const SERIES_COLOURS: [RGBColor; 4] = [
    RGBColor(230, 120, 0),
    RGBColor(0, 150, 60),
    RGBColor(30, 90, 220),
    RGBColor(170, 0, 170),
];

/// Fig. 5: the key's depth maps and its cross-section.
fn fig5(opts: &FigureOptions, shots: &[Shot], report: &mut FigureReport) -> Result<()> {
    let key: KeySidecar = read_json(&opts.scenes.join("key").join("key.json"))?;
    let truth = &shots[shots.len() - 1];
    let range = truth_range(truth, 0.6e-3);
    let mut tiles = Vec::new();
    for shot in shots {
        preview(opts, shot, range)?;
        let profile = measure::key_profile(&shot.scene, &key, &shot.render, KEY_SECTION_X_M);
        tiles.push(key_tile(shot, &profile, range));
        report.key.push((
            shot.camera,
            KeyResult {
                shot_error: shot.error,
                profile,
            },
        ));
    }
    report.files.push(fig5_depth(opts, shots, tiles, range)?);
    report.files.push(fig5_cross_section(opts, &report.key)?);
    Ok(())
}

/// One camera's depth map of the key, the section's column marked white where it runs
/// over the background.
fn key_tile(shot: &Shot, profile: &KeyProfile, range: (f64, f64)) -> Tile {
    let r = &shot.render;
    let mut raster = depth_raster(r, range);
    let v = r.channel("valid");
    for y in 0..r.height() {
        let i = y * r.width() + profile.column;
        if v[i] <= 0.5 {
            raster.rgb[i * 3..i * 3 + 3].copy_from_slice(&[255, 255, 255]);
        }
    }
    Tile {
        image: raster.scaled(display_scale(r.width(), 256)),
        title: format!(
            "{}\nσ(Z − Z_true) = {}",
            shot.camera.label,
            fmt_len(shot.error.robust_sigma_m)
        ),
    }
}

/// `fig5_key_depth.png`: the four depth maps in two rows over one colour bar.
fn fig5_depth(
    opts: &FigureOptions,
    shots: &[Shot],
    mut tiles: Vec<Tile>,
    range: (f64, f64),
) -> Result<PathBuf> {
    let (w, h) = (shots[0].render.width(), shots[0].render.height());
    let second = tiles.split_off(2);
    let rows = vec![
        Row { tiles, bar: None },
        Row {
            tiles: second,
            bar: Some(ColourBar {
                lo: range.0,
                hi: range.1,
                map: ColourMap::Turbo,
                scale: 1e3,
                decimals: 2,
                label: "decoded planar depth Z (mm); grey: invalid".into(),
            }),
        },
    ];
    let path = opts.out.join("fig5_key_depth.png");
    plot::composite(
        &path,
        "Fig. 5: key, 0.25 m from the camera, at equal light (shot noise)",
        &rows,
        &format!(
            "{w}x{h} px, 1 spp; white line: the cross-section, {:.2} mm from the shoulder",
            KEY_SECTION_X_M * 1e3
        ),
    )?;
    Ok(path)
}

/// The surface heights of Fig. 5's cross-section.
const SECTION_HEIGHTS_MM: (f64, f64) = (-1.2, 1.0);

/// `fig5_key_cross_section.png`: one panel per camera.
fn fig5_cross_section(opts: &FigureOptions, key: &[(Camera, KeyResult)]) -> Result<PathBuf> {
    let panels: Vec<_> = key
        .iter()
        .enumerate()
        .map(|(i, (cam, k))| {
            cross_section_panel(cam, &k.profile, SERIES_COLOURS[i % SERIES_COLOURS.len()])
        })
        .collect();
    let path = opts.out.join("fig5_key_cross_section.png");
    let x_mm = key.first().map_or(0.0, |(_, k)| k.profile.x_key_m * 1e3);
    plot::plots(
        &path,
        760,
        230,
        &panels,
        &format!(
            "Fig. 5, cross-section: image column {} ({x_mm:.2} mm from the shoulder) across the blade and its\n\
             grooves 0.50, 0.35 and 0.25 mm deep; height relative to the front face, 0.24 mm per pixel.\n\
             Decoded values beyond the axis are drawn at its edge.",
            key.first().map_or(0, |(_, k)| k.profile.column)
        ),
    )?;
    Ok(path)
}

/// One camera's cross-section: the true and the decoded surface height across the
/// blade, in mm, decoded values clamped to the axis.
fn cross_section_panel(cam: &Camera, p: &KeyProfile, colour: RGBColor) -> (Axes, Vec<Series>) {
    let (y0, y1) = SECTION_HEIGHTS_MM;
    let pts = |vals: &[f64]| -> Vec<(f64, f64)> {
        p.y_key_m
            .iter()
            .zip(vals)
            .map(|(&y, &v)| {
                (
                    y * 1e3,
                    if v.is_finite() {
                        (v * 1e3).clamp(y0, y1)
                    } else {
                        f64::NAN
                    },
                )
            })
            .collect()
    };
    let (rms, n) = p.rms();
    (
        Axes {
            title: format!("{}: rms error {} over {n} px", cam.label, fmt_len(rms)),
            x_label: "across the blade, from its bottom edge (mm)".into(),
            y_label: "surface height (mm)".into(),
            x: (-0.5, 9.5),
            y: (y0, y1),
            x_log: false,
            y_log: false,
            legend: Legend::Inside(SeriesLabelPosition::UpperRight),
            x_ticks: Ticks::Plain,
            y_ticks: Ticks::Plain,
        },
        vec![
            Series {
                label: "ground truth".into(),
                colour: RGBColor(0, 0, 0),
                points: pts(&p.truth_m),
                line: true,
                marker: None,
                point_labels: Vec::new(),
                faint: false,
            },
            Series {
                label: "decoded".into(),
                colour,
                points: pts(&p.decoded_m),
                line: true,
                marker: Some(Marker::Circle),
                point_labels: Vec::new(),
                faint: false,
            },
        ],
    )
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
}

/// Fig. 6: the chart's depth maps and every element's height error.
fn fig6(opts: &FigureOptions, shots: &[Shot], report: &mut FigureReport) -> Result<()> {
    let chart: ChartSidecar = read_json(&opts.scenes.join("chart").join("chart.json"))?;
    let range = truth_range(&shots[shots.len() - 1], 1e-3);
    let mut tiles = Vec::new();
    for shot in shots {
        preview(opts, shot, range)?;
        let heights = measure::chart_heights(&shot.scene, &chart, &shot.render);
        if shot.camera.frequency_hz >= 1e9 {
            let r = &shot.render;
            tiles.push(Tile {
                image: depth_raster(r, range).scaled(display_scale(r.width(), 256)),
                title: format!(
                    "{}\nσ(Z − Z_true) = {}",
                    shot.camera.label,
                    fmt_len(shot.error.robust_sigma_m)
                ),
            });
        }
        report.chart.push((shot.camera, shot.error, heights));
    }
    report.files.push(fig6_depth(opts, shots, tiles, range)?);
    let pixel = {
        let cam = measure::Pinhole::new(&shots[0].scene);
        cam.pixel_size_at(cam.planar_depth(glam::DVec3::new(0.0, 0.0, chart.plate_front_z_m)))
    };
    report
        .files
        .push(fig6_height_error(opts, &report.chart, pixel)?);
    let path = opts.out.join("fig6_chart_heights.csv");
    crate::write_atomic(&path, chart_csv(&report.chart).as_bytes())?;
    report.files.push(path);
    Ok(())
}

/// `fig6_chart_depth.png`: the depth maps at 1 GHz and above over one colour bar.
fn fig6_depth(
    opts: &FigureOptions,
    shots: &[Shot],
    tiles: Vec<Tile>,
    range: (f64, f64),
) -> Result<PathBuf> {
    let (w, h) = (shots[0].render.width(), shots[0].render.height());
    let path = opts.out.join("fig6_chart_depth.png");
    plot::composite(
        &path,
        "Fig. 6: resolution chart, 0.3 m from the camera",
        &[Row {
            tiles,
            bar: Some(ColourBar {
                lo: range.0,
                hi: range.1,
                map: ColourMap::Turbo,
                scale: 1e3,
                decimals: 2,
                label: "decoded planar depth Z (mm)".into(),
            }),
        }],
        &format!(
            "{w}x{h} px, 1 spp. Rows: element sizes 50 µm – 10 mm (bottom to top);\n\
             columns: heights 50 µm – 2 mm (left to right)."
        ),
    )?;
    Ok(path)
}

/// `fig6_chart_heights.csv`: every element's measurement, every camera.
fn chart_csv(chart: &[(Camera, DepthError, Vec<ElementHeight>)]) -> String {
    let mut csv = String::from(
        "frequency_hz,element,size_um,height_um,top_pixels,ring_pixels,measured_um,error_percent\n",
    );
    for (cam, _, heights) in chart {
        for e in heights {
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{},{:.3},{:.3}",
                cam.frequency_hz,
                e.id,
                e.size_m * 1e6,
                e.height_m * 1e6,
                e.top_pixels,
                e.ring_pixels,
                e.measured_m * 1e6,
                e.error_percent
            );
        }
    }
    csv
}

/// The |height error| (%) axis of Fig. 6: errors beyond it are drawn at its edges.
const HEIGHT_ERRORS_PERCENT: (f64, f64) = (0.01, 1000.0);

/// `fig6_chart_height_error.png`: |height error| against element size (µm), a faint
/// dot per element and a line through the median per size for each camera, and the
/// pixel footprint (`pixel_m`) as a vertical line.
fn fig6_height_error(
    opts: &FigureOptions,
    chart: &[(Camera, DepthError, Vec<ElementHeight>)],
    pixel_m: f64,
) -> Result<PathBuf> {
    let (ylo, yhi) = HEIGHT_ERRORS_PERCENT;
    let mut series = Vec::new();
    for (i, (cam, _, heights)) in chart.iter().enumerate() {
        let colour = SERIES_COLOURS[i % SERIES_COLOURS.len()];
        series.push(Series {
            label: String::new(),
            colour,
            points: heights
                .iter()
                .map(|e| (e.size_m * 1e6, e.error_percent.abs().clamp(ylo, yhi)))
                .collect(),
            line: false,
            marker: Some(Marker::Circle),
            point_labels: Vec::new(),
            faint: true,
        });
        series.push(Series {
            label: format!("{} (median over heights)", cam.label),
            colour,
            points: per_size_median(heights)
                .into_iter()
                .map(|(s, e)| (s * 1e6, e.clamp(ylo, yhi)))
                .collect(),
            line: true,
            marker: Some(Marker::Circle),
            point_labels: Vec::new(),
            faint: false,
        });
    }
    series.push(Series {
        label: format!("pixel footprint ({:.0} µm)", pixel_m * 1e6),
        colour: RGBColor(120, 120, 120),
        points: vec![(pixel_m * 1e6, ylo), (pixel_m * 1e6, yhi)],
        line: true,
        marker: None,
        point_labels: Vec::new(),
        faint: false,
    });
    let path = opts.out.join("fig6_chart_height_error.png");
    plot::plots(
        &path,
        760,
        470,
        &[(
            Axes {
                title: "Fig. 6: height error of each chart element".into(),
                x_label: "element size".into(),
                y_label: "|height error| (%)".into(),
                x: (30.0, 20000.0),
                y: (ylo, yhi),
                x_log: true,
                y_log: true,
                legend: Legend::Inside(SeriesLabelPosition::LowerLeft),
                x_ticks: Ticks::Si {
                    unit: "m",
                    per_value: 1e-6,
                },
                y_ticks: Ticks::Plain,
            },
            series,
        )],
        "Height = median decoded depth of the plate around the element − median over the element's pixels.\n\
         Dots: each of the 6 heights (50 µm – 2 mm) of a size. An element no pixel centre lands on is read at\n\
         the pixel nearest its centre, which shows the plate: about 100 % (plus noise).",
    )?;
    Ok(path)
}

/// Median |error %| over the elements of each size, sizes ascending.
pub fn per_size_median(heights: &[ElementHeight]) -> Vec<(f64, f64)> {
    let mut sizes: Vec<f64> = heights.iter().map(|e| e.size_m).collect();
    sizes.sort_unstable_by(f64::total_cmp);
    sizes.dedup();
    sizes
        .into_iter()
        .map(|s| {
            let mut v: Vec<f64> = heights
                .iter()
                .filter(|e| e.size_m == s)
                .map(|e| e.error_percent.abs())
                .collect();
            (s, measure::median(&mut v))
        })
        .collect()
}

fn fig7(opts: &FigureOptions, shots: &[Shot], report: &mut FigureReport) -> Result<()> {
    let range = truth_range(&shots[0], 1e-3);
    // Error maps: ± 2.5 σ of the noisiest camera, to a round number of millimetres.
    let sigma = shots
        .iter()
        .map(|s| s.error.robust_sigma_m)
        .fold(0.0, f64::max);
    let e_range = ((2.5 * sigma * 1e3).ceil().max(1.0)) * 1e-3;
    let mut depth_tiles = Vec::new();
    let mut error_tiles = Vec::new();
    for shot in shots {
        preview(opts, shot, range)?;
        let r = &shot.render;
        let k = display_scale(r.width(), 192);
        depth_tiles.push(Tile {
            image: depth_raster(r, range).scaled(k),
            title: shot.camera.label.replacen(" (", "\n(", 1),
        });
        let wrapped = if shot.error.wrapped_fraction > 0.0 {
            format!(", {:.2} % wrapped", 100.0 * shot.error.wrapped_fraction)
        } else {
            String::new()
        };
        error_tiles.push(Tile {
            image: error_raster(r, e_range).scaled(k),
            title: format!(
                "σ(Z − Z_true) = {}\n{}",
                fmt_len(shot.error.robust_sigma_m),
                wrapped.trim_start_matches(", ")
            ),
        });
        report.bust.push((shot.camera, shot.error));
    }
    let (w, h) = (shots[0].render.width(), shots[0].render.height());
    let path = opts.out.join("fig7_bust_depth.png");
    plot::composite(
        &path,
        "Fig. 7: bust, 1.3 m from the camera",
        &[
            Row {
                tiles: depth_tiles,
                bar: Some(ColourBar {
                    lo: range.0,
                    hi: range.1,
                    map: ColourMap::Turbo,
                    scale: 1e3,
                    decimals: 0,
                    label: "decoded planar depth Z (mm)".into(),
                }),
            },
            Row {
                tiles: error_tiles,
                bar: Some(ColourBar {
                    lo: -e_range,
                    hi: e_range,
                    map: ColourMap::Diverging,
                    scale: 1e3,
                    decimals: 1,
                    label: "depth error Z − Z_true (mm)".into(),
                }),
            },
        ],
        &format!(
            "{w}x{h} px, 1 spp, equal light (shot noise). At 1 GHz the unambiguous range (15 cm)\n\
             is less than the bust's depth (16.6 cm): the far edges of the shoulders wrap to the\n\
             near end (dark blue above, saturated blue below). The beat comb decodes two lines of\n\
             one K = 2 capture and unwraps them coarse to fine (37 cm of range)."
        ),
    )?;
    report.files.push(path);
    Ok(())
}
