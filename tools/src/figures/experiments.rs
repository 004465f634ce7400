//! Figs. 9–11 of the paper as plots: the precision experiments of
//! `beatnote experiments` (one pixel through the plain-Rust modulation, noise and
//! decode), read back from their CSV files.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::plot::{self, Axes, Legend, Marker, RGBColor, Series, SeriesLabelPosition};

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

fn axes(
    title: &str,
    x_label: &str,
    y_label: &str,
    x: (f64, f64),
    y: (f64, f64),
    x_log: bool,
) -> Axes {
    Axes {
        title: title.into(),
        x_label: x_label.into(),
        y_label: y_label.into(),
        x,
        y,
        x_log,
        y_log: false,
        legend: Legend::Inside(SeriesLabelPosition::UpperLeft),
    }
}

/// Runs the experiments into `work` and draws `fig9_11_experiments.png` into `out`.
pub fn experiments_figure(out: &Path, work: &Path, samples: usize) -> Result<PathBuf> {
    beatnote_cli::experiments::run(work, samples)?;
    let blue = RGBColor(30, 90, 220);
    let orange = RGBColor(230, 120, 0);
    let um = 1e6;
    let samples9 = read_csv(&work.join("fig9_left_samples.csv"))?;
    let mean = samples9.iter().map(|r| r[1]).sum::<f64>() / samples9.len() as f64;
    let s9: Vec<(f64, f64)> = samples9
        .iter()
        .enumerate()
        .map(|(i, r)| (i as f64, (r[1] - mean) * um))
        .collect();
    let drift = read_csv(&work.join("fig9_middle_drift.csv"))?;
    let dmean = drift.iter().map(|r| r[1]).sum::<f64>() / drift.len() as f64;
    let d9: Vec<(f64, f64)> = drift
        .iter()
        .map(|r| (r[0] / 60.0, (r[1] - dmean) * um))
        .collect();
    let att: Vec<(f64, f64)> = read_csv(&work.join("fig10_left_attenuation.csv"))?
        .iter()
        .map(|r| (r[0], r[1] * um))
        .collect();
    let vib: Vec<(f64, f64)> = read_csv(&work.join("fig10_middle_vibration.csv"))?
        .iter()
        .map(|r| (r[1] * 1e3, r[2] * um))
        .collect();
    let beat: Vec<(f64, f64)> = read_csv(&work.join("fig10_right_beat.csv"))?
        .iter()
        .map(|r| (r[0], r[1] * um))
        .collect();
    let f11 = read_csv(&work.join("fig11_phase_of_delay.csv"))?;
    let span = |v: &[(f64, f64)]| {
        let m = v.iter().map(|p| p.1.abs()).fold(0.0f64, f64::max) * 1.15;
        (-m, m)
    };
    let top = |v: &[(f64, f64)]| (0.0, v.iter().map(|p| p.1).fold(0.0f64, f64::max) * 1.3);
    let panels = vec![
        (
            axes(
                "Fig. 9 left: 200 range samples at 3 GHz, 10 Hz beat",
                "sample",
                "range − mean (µm)",
                (0.0, s9.len() as f64),
                span(&s9),
                false,
            ),
            vec![series("decoded range", blue, s9.clone(), false)],
        ),
        (
            axes(
                "Fig. 9 middle: drift over 10 minutes (slow frequency wander)",
                "time (min)",
                "range − mean (µm)",
                (0.0, 10.0),
                span(&d9),
                false,
            ),
            vec![series("decoded range", blue, d9.clone(), true)],
        ),
        (
            axes(
                "Fig. 10 left: precision against attenuation",
                "attenuation (dB)",
                "range precision (µm)",
                (0.0, 50.0),
                top(&att),
                false,
            ),
            vec![series("std of samples", orange, att.clone(), true)],
        ),
        (
            axes(
                "Fig. 10 middle: precision against vibration (ISO 2372 zones A, B, C at 37 Hz)",
                "velocity rms (mm/s)",
                "range precision (µm)",
                (0.0, 5.0),
                top(&vib),
                false,
            ),
            vec![series("std of samples", orange, vib.clone(), true)],
        ),
        (
            axes(
                "Fig. 10 right: precision against beat frequency (F = 10 × beat)",
                "beat (Hz)",
                "range precision (µm)",
                (0.5, 20000.0),
                top(&beat),
                true,
            ),
            vec![series("std of samples", orange, beat.clone(), true)],
        ),
        (
            axes(
                "Fig. 11: phase of a 3.25 mm delay",
                "modulation frequency (GHz)",
                "phase (degrees)",
                (0.0, 8.0),
                (0.0, 32.0),
                false,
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
                    blue,
                    f11.iter().map(|r| (r[0] / 1e9, r[1])).collect(),
                    false,
                ),
            ],
        ),
    ];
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
