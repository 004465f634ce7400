//! Figs. 9–11 of the paper as plots: the precision experiments of
//! `beatnote experiments` (one pixel through the plain-Rust modulation, noise and
//! decode), read back from their CSV files.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::plot::{self, Axes, Legend, Marker, RGBColor, Series, SeriesLabelPosition, Ticks};

fn read_csv(path: &Path) -> Result<Vec<Vec<f64>>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    text.lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|x| {
                    x.parse::<f64>()
                        .with_context(|| format!("{}: `{x}`", path.display()))
                })
                .collect()
        })
        .collect()
}

fn series(label: &str, colour: RGBColor, points: Vec<(f64, f64)>, line: bool) -> Series {
    Series {
        label: label.into(),
        colour,
        points,
        line,
        marker: Some(Marker::Circle),
        point_labels: Vec::new(),
        faint: false,
    }
}

/// A linear plot, the legend at the upper left.
fn axes(title: &str, x_label: &str, y_label: &str, x: (f64, f64), y: (f64, f64)) -> Axes {
    Axes {
        title: title.into(),
        x_label: x_label.into(),
        y_label: y_label.into(),
        x,
        y,
        x_log: false,
        y_log: false,
        legend: Legend::Inside(SeriesLabelPosition::UpperLeft),
        x_ticks: Ticks::Plain,
        y_ticks: Ticks::Plain,
    }
}

const BLUE: RGBColor = RGBColor(30, 90, 220);
const ORANGE: RGBColor = RGBColor(230, 120, 0);
const UM: f64 = 1e6;

/// The experiments' results as the figures plot them: ranges in µm.
struct Experiments {
    /// Fig. 9 left: (sample, range − mean).
    samples: Vec<(f64, f64)>,
    /// Fig. 9 middle: (minutes, range − mean).
    drift: Vec<(f64, f64)>,
    /// Fig. 10 left: (dB, precision).
    attenuation: Vec<(f64, f64)>,
    /// Fig. 10 middle: (mm/s rms, precision).
    vibration: Vec<(f64, f64)>,
    /// Fig. 10 right: (beat Hz, precision).
    beat: Vec<(f64, f64)>,
    /// Fig. 11: the CSV's rows (frequency Hz, decoded degrees, expected degrees).
    phase_of_delay: Vec<Vec<f64>>,
}

/// Reads the CSV files `beatnote experiments` wrote into `work`.
fn read_experiments(work: &Path) -> Result<Experiments> {
    let samples9 = read_csv(&work.join("fig9_left_samples.csv"))?;
    let mean = samples9.iter().map(|r| r[1]).sum::<f64>() / samples9.len() as f64;
    let drift = read_csv(&work.join("fig9_middle_drift.csv"))?;
    let dmean = drift.iter().map(|r| r[1]).sum::<f64>() / drift.len() as f64;
    let scaled = |rows: Vec<Vec<f64>>, x: usize, x_scale: f64, y: usize| -> Vec<(f64, f64)> {
        rows.iter().map(|r| (r[x] * x_scale, r[y] * UM)).collect()
    };
    Ok(Experiments {
        samples: samples9
            .iter()
            .enumerate()
            .map(|(i, r)| (i as f64, (r[1] - mean) * UM))
            .collect(),
        drift: drift
            .iter()
            .map(|r| (r[0] / 60.0, (r[1] - dmean) * UM))
            .collect(),
        attenuation: scaled(
            read_csv(&work.join("fig10_left_attenuation.csv"))?,
            0,
            1.0,
            1,
        ),
        vibration: scaled(
            read_csv(&work.join("fig10_middle_vibration.csv"))?,
            1,
            1e3,
            2,
        ),
        beat: scaled(read_csv(&work.join("fig10_right_beat.csv"))?, 0, 1.0, 1),
        phase_of_delay: read_csv(&work.join("fig11_phase_of_delay.csv"))?,
    })
}

/// Runs the experiments into `work` and draws `fig9_11_experiments.png` into `out`.
pub fn experiments_figure(out: &Path, work: &Path, samples: usize) -> Result<PathBuf> {
    beatnote_cli::experiments::run(work, samples)?;
    let e = read_experiments(work)?;
    let mut panels = fig9_panels(&e);
    panels.extend(fig10_panels(&e));
    panels.push(fig11_panel(&e.phase_of_delay));
    let path = out.join("fig9_11_experiments.png");
    plot::plots(
        &path,
        760,
        210,
        &panels,
        &format!(
            "One pixel through the plain-Rust modulation, noise and decode (beatnote experiments, {samples} samples a point).\n\
             Noise chosen, not predicted: 3.0e11 e- per frame, 20 e- read noise, 7e-4 rad element jitter per frame."
        ),
    )?;
    Ok(path)
}

/// ± the largest |value| of `v`, padded.
fn span(v: &[(f64, f64)]) -> (f64, f64) {
    let m = v.iter().map(|p| p.1.abs()).fold(0.0f64, f64::max) * 1.15;
    (-m, m)
}

/// 0 to the largest value of `v`, padded.
fn top(v: &[(f64, f64)]) -> (f64, f64) {
    (0.0, v.iter().map(|p| p.1).fold(0.0f64, f64::max) * 1.3)
}

/// Fig. 9: the range samples and their drift.
fn fig9_panels(e: &Experiments) -> Vec<(Axes, Vec<Series>)> {
    vec![
        (
            axes(
                "Fig. 9 left: 200 range samples at 3 GHz, 10 Hz beat",
                "sample",
                "range − mean (µm)",
                (0.0, e.samples.len() as f64),
                span(&e.samples),
            ),
            vec![series("decoded range", BLUE, e.samples.clone(), false)],
        ),
        (
            Axes {
                // Under the last two minutes, where the drift climbs back above the mean.
                legend: Legend::Inside(SeriesLabelPosition::LowerRight),
                ..axes(
                    "Fig. 9 middle: drift over 10 minutes (slow frequency wander)",
                    "time (min)",
                    "range − mean (µm)",
                    (0.0, 10.0),
                    span(&e.drift),
                )
            },
            vec![series("decoded range", BLUE, e.drift.clone(), true)],
        ),
    ]
}

/// Fig. 10: the precision against attenuation, vibration and beat frequency.
fn fig10_panels(e: &Experiments) -> Vec<(Axes, Vec<Series>)> {
    // The legend at the lower right, under the lines (all above a third of the axis).
    let precision = |title: &str, x_label: &str, x: (f64, f64), v: &[(f64, f64)]| {
        let mut axes = axes(title, x_label, "range precision (µm)", x, top(v));
        axes.legend = Legend::Inside(SeriesLabelPosition::LowerRight);
        (
            axes,
            vec![series("std of samples", ORANGE, v.to_vec(), true)],
        )
    };
    let mut beat = precision(
        "Fig. 10 right: precision against beat frequency (F = 10 × beat)",
        "beat",
        (0.5, 20000.0),
        &e.beat,
    );
    beat.0.x_log = true;
    beat.0.x_ticks = Ticks::si("Hz");
    vec![
        precision(
            "Fig. 10 left: precision against attenuation",
            "attenuation (dB)",
            (0.0, 50.0),
            &e.attenuation,
        ),
        precision(
            "Fig. 10 middle: precision against vibration (ISO 2372 zones A, B, C at 37 Hz)",
            "velocity rms (mm/s)",
            (0.0, 5.0),
            &e.vibration,
        ),
        beat,
    ]
}

/// Fig. 11: the decoded phase of the delay against the expected 360 f d / c.
fn fig11_panel(f11: &[Vec<f64>]) -> (Axes, Vec<Series>) {
    (
        axes(
            "Fig. 11: phase of a 3.25 mm delay",
            "modulation frequency (GHz)",
            "phase (degrees)",
            (0.0, 8.0),
            (0.0, 32.0),
        ),
        vec![
            series(
                "expected 360 f d / c",
                RGBColor(0, 0, 0),
                f11.iter().map(|r| (r[0] / 1e9, r[2])).collect(),
                true,
            ),
            series(
                "decoded",
                BLUE,
                f11.iter().map(|r| (r[0] / 1e9, r[1])).collect(),
                false,
            ),
        ],
    )
}
