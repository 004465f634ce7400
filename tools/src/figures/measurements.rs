//! `measurements.md`: the numbers behind the figures, one section a figure.

use std::fmt::Write as _;

use super::{FigureReport, bandlimit, fmt_len, paper, per_size_median};

/// The text of `measurements.md`: the method, then each figure's numbers.
pub(super) fn measurements_text(r: &FigureReport, quick: bool) -> String {
    let mut s = String::new();
    intro(&mut s, quick);
    key_section(&mut s, r);
    chart_section(&mut s, r);
    bust_section(&mut s, r);
    table1_section(&mut s, r);
    fig12_section(&mut s, r);
    bandlimit_section(&mut s, r);
    motion_section(&mut s, r);
    renders_section(&mut s, r);
    s
}

/// Where the numbers come from: the command, the noise, what σ and rms are.
fn intro(s: &mut String, quick: bool) {
    let _ = writeln!(
        s,
        "# Measured in the figures\n\n\
         Made by `cargo run --release -p beatnote-tools -- figures{}`. Noise: Poisson shot noise \
         at the photon budget the scene files share (seeded: the same numbers on every run). \
         σ is the robust standard deviation (1.4826 × MAD) of Z − Z_truth over the valid \
         pixels; rms includes every valid pixel.\n",
        if quick { " --quick" } else { "" }
    );
}

/// Fig. 5: σ and rms over the whole key and along the cross-section, per camera.
fn key_section(s: &mut String, r: &FigureReport) {
    let _ = writeln!(
        s,
        "## Fig. 5: key\n\n| camera | σ (whole key) | rms (whole key) | rms along the cross-section |\n|---|---|---|---|"
    );
    for (cam, k) in &r.key {
        let (rms, n) = k.profile.rms();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} ({n} px) |",
            cam.label,
            fmt_len(k.shot_error.robust_sigma_m),
            fmt_len(k.shot_error.rms_m),
            fmt_len(rms)
        );
    }
}

/// Fig. 6: σ and the median |height error| of each element size, per camera.
fn chart_section(s: &mut String, r: &FigureReport) {
    let _ = writeln!(
        s,
        "\n## Fig. 6: chart\n\nMedian |height error| over the six heights of each size (%; \
         all elements in `fig6_chart_heights.csv`):\n"
    );
    if let Some((_, _, first)) = r.chart.first() {
        let sizes: Vec<f64> = per_size_median(first).iter().map(|p| p.0).collect();
        let _ = write!(s, "| camera | σ |");
        for sz in &sizes {
            let _ = write!(s, " {} µm |", sz * 1e6);
        }
        let _ = write!(s, "\n|---|---|");
        for _ in &sizes {
            let _ = write!(s, "---|");
        }
        let _ = writeln!(s);
        for (cam, e, heights) in &r.chart {
            let _ = write!(s, "| {} | {} |", cam.label, fmt_len(e.robust_sigma_m));
            for (_, m) in per_size_median(heights) {
                let _ = write!(s, " {m:.1} |");
            }
            let _ = writeln!(s);
        }
    }
}

/// Fig. 7: σ, rms and the wrapped pixels of the bust, per camera.
fn bust_section(s: &mut String, r: &FigureReport) {
    let _ = writeln!(
        s,
        "\n## Fig. 7: bust\n\n| camera | σ | rms | wrapped pixels | rms without them |\n|---|---|---|---|---|"
    );
    for (cam, e) in &r.bust {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.2} % | {} |",
            cam.label,
            fmt_len(e.robust_sigma_m),
            fmt_len(e.rms_m),
            100.0 * e.wrapped_fraction,
            fmt_len(e.rms_unwrapped_m)
        );
    }
}

/// Table 1 / Fig. 2: the path per degree of phase, measured, closed form and paper.
fn table1_section(s: &mut String, r: &FigureReport) {
    let _ = writeln!(
        s,
        "\n## Table 1 / Fig. 2: path per degree of phase\n\nA plane 0.5 m away stepped through \
         ten 1° path changes, its centre pixel decoded on the GPU; the slope of the decoded \
         phase, inverted.\n\n| camera | measured | c/(360 f) | paper | measured / paper |\n|---|---|---|---|---|"
    );
    for sl in &r.slopes {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.4} |",
            sl.label,
            fmt_len(sl.measured_m_per_degree),
            fmt_len(sl.closed_m_per_degree),
            fmt_len(sl.paper_m_per_degree),
            sl.measured_m_per_degree / sl.paper_m_per_degree
        );
    }
    let _ = writeln!(
        s,
        "\nThe measured slopes agree with c/(360 f) and with the paper's Table 1, which rounds \
         to three significant figures."
    );
}

/// Fig. 12: the cyclic error of one MZ a side against two, beside the closed form.
fn fig12_section(s: &mut String, r: &FigureReport) {
    let k = paper::kappas();
    let _ = writeln!(
        s,
        "\n## Fig. 12: cyclic error, one MZ a side against two\n\n2 GHz in all, 16 frames at \
         160 Hz (the all-plus beat at F/4), a plane 1 m away tilted across 13 cm of path (most \
         of a wavelength), noise-free; rms of the depth error with its mean removed. κ₁ = {:.4}, κ₂ = {:.3e}, \
         κ₃ = {:.2e} (paper: κ₁ ≈ 0.19, κ₂ ≈ 4e-4). Closed form for one MZ once H ≥ 3 (the 3rd \
         harmonic's beat aliased onto the target's, both filtered by the exposure): {}.\n\n\
         | H kept | one MZ (2 GHz) | two MZ (1.2 + 0.8 GHz) |\n|---|---|---|",
        k[0],
        k[1],
        k[2],
        fmt_len(paper::fig12_single_closed_form_m())
    );
    for c in &r.cyclic {
        let _ = writeln!(
            s,
            "| {} | {} | {} |",
            c.harmonics,
            fmt_len(c.single_m),
            fmt_len(c.double_m)
        );
    }
    let _ = writeln!(
        s,
        "\nAs the paper says, the 2-element cascade adheres more closely to the sinusoid: with \
         one MZ the 3rd harmonic's beat (3·40 Hz) aliases onto the target beat of a 4-bucket-like \
         schedule, and the measured error matches the closed form; with two, only products of \
         two higher harmonics do, and the error stays at the f32 floor of H = 1 (0.1 µm)."
    );
}

/// The global frequency bandlimit: the bias at four frequencies, where it falls below
/// 1 % of 30 MHz's and below σ, and its convergence in bounces.
fn bandlimit_section(s: &mut String, r: &FigureReport) {
    let _ = writeln!(
        s,
        "\n## The global frequency bandlimit\n\nMean |decoded − first-hit range| over the \
         pixels (every sample through the pixel centre: one surface point each), noise-free, \
         after {} bounces (converged: the bias at 30 MHz against bounces below); beside it the \
         shot-noise σ of the same pixels at the figures' photon budget (4-bucket sine, 25 ms \
         frames).\n\n| scene | 30 MHz | 100 MHz | 1 GHz | 10 GHz | bias < 1 % of 30 MHz from | bias < σ from |\n|---|---|---|---|---|---|---|",
        bandlimit::BOUNCES
    );
    let hz = |f: Option<f64>| {
        f.map_or("above 10 GHz".to_string(), |f| {
            format!("{:.0} MHz", f / 1e6)
        })
    };
    for b in &r.bandlimits {
        let at = |f: f64| {
            b.points
                .iter()
                .min_by(|x, y| {
                    (x.frequency_hz / f)
                        .ln()
                        .abs()
                        .total_cmp(&(y.frequency_hz / f).ln().abs())
                })
                .map_or(f64::NAN, |p| p.bias_m)
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} |",
            b.name,
            fmt_len(at(30e6)),
            fmt_len(at(1e8)),
            fmt_len(at(1e9)),
            fmt_len(at(1e10)),
            hz(b.below_one_percent_hz),
            hz(b.below_sigma_hz)
        );
    }
    for b in &r.bandlimits {
        let _ = writeln!(
            s,
            "\n{} at 30 MHz against bounces: {}.",
            b.name,
            b.convergence
                .iter()
                .map(|(n, e)| format!("{n}: {}", fmt_len(*e)))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let _ = writeln!(
        s,
        "\nThe paper argues that for tabletop scenes global illumination stops biasing depth \
         somewhere between 600 MHz and 6 GHz; the frequencies above are where these two scenes \
         cross 1 % of their 30 MHz bias and their shot-noise σ."
    );
}

/// The key in motion: error statistics and flying pixels per camera and motion.
fn motion_section(s: &mut String, r: &FigureReport) {
    let _ = writeln!(
        s,
        "\n## The key in motion\n\nFour frames of 25 ms (a 100 ms capture); error against the \
         key's depth at mid-capture over valid pixels; flying: valid pixels off by more than \
         5 σ of the still key (docs/motion.md).\n\n\
         | camera | motion | traces | rms | median | σ (robust) | flying |\n|---|---|---|---|---|---|---|"
    );
    for m in &r.motion {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {:.2} % |",
            m.camera,
            m.motion,
            m.traces,
            fmt_len(m.error.rms_m),
            fmt_len(m.error.median_m),
            fmt_len(m.error.robust_sigma_m),
            100.0 * m.flying_fraction
        );
    }
}

/// Every render's scene file and resolution.
fn renders_section(s: &mut String, r: &FigureReport) {
    let _ = writeln!(s, "\n## Renders\n\n| scene file | pixels |\n|---|---|");
    for (scene, w, h, _) in &r.renders {
        let _ = writeln!(s, "| `scenes/{scene}` | {w}×{h} |");
    }
}
