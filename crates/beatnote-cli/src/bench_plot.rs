//! The error-against-time plot of `beatnote bench` (`bench.png`, next to `bench.csv` and
//! `bench.md`): cost in seconds ([`BenchRow::cost_seconds`]: GPU seconds of the stages
//! where the adapter times them, else wall time; log) against depth RMSE (log, upper panel) and p95 error (log,
//! lower panel), one colour and marker shape per swept setting, the Pareto front of
//! [`mark_pareto`](crate::bench_row::mark_pareto) drawn as a line through its runs in time
//! order, each of them ringed and named.

use std::path::Path;

use anyhow::Result;
use beatnote_scene::Scene;

use crate::bench_row::BenchRow;
use crate::plot::{self, Axes, Legend, Marker, RGBColor, Series};

/// Width of the PNG in pixels.
pub const WIDTH: u32 = 1000;
/// Width of the legend column right of each panel.
const LEGEND_WIDTH: u32 = 160;
/// Height of each of the two panels in pixels.
pub const PANEL_HEIGHT: u32 = 440;
/// Lines of text under the panels (always this many, so the size is fixed).
const FOOTER_LINES: usize = 2;
/// Size of the PNG in pixels: two panels and the footer (16 px a line + 10, as
/// [`plot::plots`] lays it out).
pub const SIZE: (u32, u32) = (WIDTH, 2 * PANEL_HEIGHT + FOOTER_LINES as u32 * 16 + 10);

/// Colour of the Pareto front (line and rings); no setting is drawn in it.
pub const FRONT_COLOUR: RGBColor = RGBColor(214, 39, 40);

/// Colours of the settings, in the order they first appear in the sweep.
const PALETTE: [RGBColor; 9] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Each setting's colour and marker shape, in the order the settings first appear.
/// Nine colours and five shapes: the first 45 settings all look different.
fn setting_styles(rows: &[BenchRow]) -> Vec<(&str, RGBColor, Marker)> {
    let mut styles: Vec<(&str, RGBColor, Marker)> = Vec::new();
    for r in rows {
        if !styles.iter().any(|(s, _, _)| *s == r.setting) {
            let i = styles.len();
            styles.push((
                &r.setting,
                PALETTE[i % PALETTE.len()],
                Marker::SHAPES[i % Marker::SHAPES.len()],
            ));
        }
    }
    styles
}

/// The runs on the Pareto front (those [`mark_pareto`](crate::bench_row::mark_pareto)
/// marked), fastest first (ties: the more accurate first).
pub fn pareto_front(rows: &[BenchRow]) -> Vec<&BenchRow> {
    let mut front: Vec<&BenchRow> = rows.iter().filter(|r| r.pareto).collect();
    front.sort_by(|a, b| {
        a.cost_seconds()
            .total_cmp(&b.cost_seconds())
            .then(a.rmse_m.total_cmp(&b.rmse_m))
    });
    front
}

/// A log axis spanning the positive finite `values`, padded.
fn log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if hi == 0.0 {
        return (1e-9, 1.0);
    }
    let (lo, hi) = if hi / lo < 2.0 {
        (lo / 1.5, hi * 1.5)
    } else {
        (lo, hi)
    };
    let pad = 10f64.powf(0.06 * (hi / lo).log10());
    (lo / pad, hi * pad)
}

/// How a run is named next to its point: the setting and its value.
fn run_label(r: &BenchRow) -> String {
    if r.setting == "base" {
        "base".into()
    } else {
        format!("{} {}", r.setting, r.value)
    }
}

/// The two panels handed to [`plot::plots`]: RMSE and p95 against time.
pub(crate) fn panels(rows: &[BenchRow], title: &str) -> Vec<(Axes, Vec<Series>)> {
    let styles = setting_styles(rows);
    let front = pareto_front(rows);
    let x = log_range(rows.iter().map(|r| r.cost_seconds()));
    let x_label = if rows.iter().all(|r| !r.gpu_stages.is_empty()) {
        "GPU time of the stages (s)".to_string()
    } else {
        "wall time (s)".to_string()
    };
    let panel = |error: fn(&BenchRow) -> f64, title: String, y_label: &str, front_label: &str| {
        let y = log_range(rows.iter().map(error));
        // A run with no error (0) is drawn on the bottom edge rather than left out.
        let at = |r: &BenchRow| (r.cost_seconds(), error(r).max(y.0));
        let mut series: Vec<Series> = styles
            .iter()
            .map(|&(setting, colour, marker)| Series {
                label: setting.to_string(),
                colour,
                points: rows
                    .iter()
                    .filter(|r| r.setting == setting)
                    .map(at)
                    .collect(),
                line: false,
                marker: Some(marker),
                point_labels: Vec::new(),
                faint: false,
            })
            .collect();
        series.push(Series {
            label: front_label.into(),
            colour: FRONT_COLOUR,
            points: front.iter().map(|r| at(r)).collect(),
            line: true,
            marker: Some(Marker::Ring),
            point_labels: front.iter().map(|r| run_label(r)).collect(),
            faint: false,
        });
        (
            Axes {
                title,
                x_label: x_label.clone(),
                y_label: y_label.into(),
                x,
                y,
                x_log: true,
                y_log: true,
                legend: Legend::Right(LEGEND_WIDTH),
                x_ticks: plot::Ticks::Plain,
                y_ticks: plot::Ticks::Plain,
            },
            series,
        )
    };
    vec![
        panel(
            |r| r.rmse_m,
            title.to_string(),
            "depth RMSE (m)",
            "Pareto front",
        ),
        panel(
            |r| r.p95_m,
            "95th percentile of |depth error|, same runs".into(),
            "depth p95 error (m)",
            "RMSE's Pareto front",
        ),
    ]
}

/// Draws the sweep `rows` (Pareto front already marked) of `scene` on `adapter` into
/// the PNG `path` ([`SIZE`] pixels).
pub fn write(path: &Path, rows: &[BenchRow], scene: &Scene, adapter: &str) -> Result<()> {
    let name = scene
        .source
        .as_deref()
        .and_then(Path::file_name)
        .map_or_else(|| "scene".to_string(), |n| n.to_string_lossy().into_owned());
    let timed = rows.iter().all(|r| !r.gpu_stages.is_empty());
    let what = if timed { "GPU time" } else { "wall time" };
    let title = format!("{name}: depth RMSE against {what}, {adapter}");
    let footer = format!(
        "{name} as given: {}×{} px, {} spp. One marker per render, one setting changed from the scene's; \
         {what}: {how}.\n\
         Pareto front (red line, rings): no other run is both faster and more accurate (RMSE). An error of 0 is drawn on the bottom edge.",
        scene.camera.width_px,
        scene.camera.height_px,
        scene.camera.spp,
        how = if timed {
            "compute passes only (timestamps)"
        } else {
            "whole render, no compilation"
        }
    );
    debug_assert_eq!(footer.lines().count(), FOOTER_LINES);
    plot::plots(path, WIDTH, PANEL_HEIGHT, &panels(rows, &title), &footer)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench_row::mark_pareto;

    fn rows(n: usize, seed: u64) -> Vec<BenchRow> {
        // A small LCG: times and errors spread over decades, times rounded to 10 ms so that
        // some tie.
        let mut state = seed;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) as f64 / (1u64 << 31) as f64
        };
        let settings = ["spp", "frames", "resolution", "noise"];
        (0..n)
            .map(|i| {
                let seconds = 10f64.powf(-1.0 + 2.0 * next());
                let rmse_m = 10f64.powf(-5.0 + 3.0 * next());
                // Odd seeds: timed on the device, GPU seconds unrelated to wall seconds
                // (the front must follow the GPU cost then).
                let gpu = 10f64.powf(-2.0 + 2.0 * next());
                BenchRow {
                    setting: settings[i % settings.len()].into(),
                    value: i.to_string(),
                    seconds: (seconds * 100.0).round() / 100.0,
                    stages: Vec::new(),
                    gpu_stages: if seed % 2 == 1 {
                        vec![("trace".into(), gpu), ("decode".into(), 0.001)]
                    } else {
                        Vec::new()
                    },
                    rmse_m,
                    p95_m: 2.0 * rmse_m,
                    valid_fraction: 1.0,
                    pareto: false,
                    first_compile_s: 0.0,
                    tracer_output: "histograms",
                    model_output_s: 0.0,
                }
            })
            .collect()
    }

    #[test]
    fn the_front_line_is_the_marked_runs_in_time_order() {
        for seed in 1..20 {
            let mut rows = rows(30, seed);
            mark_pareto(&mut rows);
            let mut expected: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.pareto)
                .map(|r| (r.cost_seconds(), r.rmse_m))
                .collect();
            expected.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
            assert!(!expected.is_empty());
            let panels = panels(&rows, "t");
            let line: Vec<&Series> = panels[0].1.iter().filter(|s| s.line).collect();
            assert_eq!(line.len(), 1, "one line: the front");
            assert_eq!(line[0].label, "Pareto front");
            assert_eq!(line[0].colour, FRONT_COLOUR);
            assert_eq!(line[0].points, expected, "seed {seed}");
            // Along a front, more time buys strictly less error.
            for w in line[0].points.windows(2) {
                assert!(w[0].0 <= w[1].0 && w[0].1 > w[1].1, "{w:?}");
            }
            // The p95 panel rings the same runs, in the same order.
            let p95: Vec<&Series> = panels[1].1.iter().filter(|s| s.line).collect();
            assert_eq!(
                p95[0].points,
                expected
                    .iter()
                    .map(|&(t, e)| (t, 2.0 * e))
                    .collect::<Vec<_>>()
            );
        }
    }

    #[test]
    fn every_run_is_drawn_once_per_panel_in_its_settings_style() {
        let mut rows = rows(23, 7);
        mark_pareto(&mut rows);
        for (_, series) in panels(&rows, "t") {
            let markers: Vec<&Series> = series.iter().filter(|s| !s.line).collect();
            assert_eq!(markers.iter().map(|s| s.points.len()).sum::<usize>(), 23);
            for (i, a) in markers.iter().enumerate() {
                assert_ne!(a.colour, FRONT_COLOUR);
                for b in &markers[i + 1..] {
                    assert!((a.colour, a.marker) != (b.colour, b.marker));
                }
            }
        }
    }

    #[test]
    fn log_ranges_cover_the_data() {
        let (lo, hi) = log_range([0.2, 3.0, f64::NAN, 0.0, 40.0].into_iter());
        assert!(lo < 0.2 && lo > 0.1 && hi > 40.0 && hi < 80.0, "{lo} {hi}");
        let (lo, hi) = log_range([1e-3].into_iter());
        assert!(lo < 1e-3 && hi > 1e-3);
        assert_eq!(log_range([0.0, f64::NAN].into_iter()), (1e-9, 1.0));
    }
}
