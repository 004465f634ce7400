//! `beatnote spectrum SCENE`: what reaches the detector, before any render time is
//! spent — the target line, every (emit, demod) pair inside the detector band, and
//! the phase error each other line can cause after decoding; for a beat comb (SPEC
//! §12) the ladder of lines, its unambiguous range and each step's noise margin at a
//! stated return; and demod offsets that resolve a comb (`--suggest-offsets`).

use std::fmt::Write;

use beatnote_sensor::SensorConfig;
use beatnote_sensor::config::Unwrap;
use beatnote_sensor::frames::Measurement;
use beatnote_sensor::model::SensorModel;
use beatnote_sensor::phase::path_per_degree_m;

fn hz(x: f64) -> String {
    let a = x.abs();
    if a >= 1e9 {
        format!("{:.9} GHz", x / 1e9)
    } else if a >= 1e6 {
        format!("{:.6} MHz", x / 1e6)
    } else if a >= 1e3 {
        format!("{:.3} kHz", x / 1e3)
    } else {
        format!("{x:.4} Hz")
    }
}

fn metres(x: f64) -> String {
    let a = x.abs();
    if a >= 1.0 {
        format!("{x:.4} m")
    } else if a >= 1e-3 {
        format!("{:.4} mm", x * 1e3)
    } else if a >= 1e-6 {
        format!("{:.4} µm", x * 1e6)
    } else {
        format!("{:.3} nm", x * 1e9)
    }
}

/// The return the noise margins of an unwrapping ladder are stated for: a pixel seeing
/// one surface.
#[derive(Debug, Clone, PartialEq)]
pub struct StatedReturn {
    /// Histogram weight of the return (radiance, W·m⁻²·sr⁻¹).
    pub weight: f64,
    /// Its optical path, metres.
    pub path_m: f64,
    /// What it is, for the report ("albedo 0.5 at 1 m, the scene's light").
    pub what: String,
}

/// The return a comb's margins are stated for: a fronto-parallel Lambertian surface of
/// `albedo` at `distance_m` (default: the middle of the comb's unambiguous range) lit by
/// the scene's first light at its on-axis intensity, seen from a co-located camera:
/// weight ρ/π · I/r², path 2r. None when the sensor decodes one step (nothing to
/// unwrap) or the scene has no light.
pub fn stated_return(
    scene: &beatnote_scene::Scene,
    albedo: f64,
    distance_m: Option<f64>,
) -> Result<Option<StatedReturn>, String> {
    if !(albedo.is_finite() && albedo > 0.0 && albedo <= 1.0) {
        return Err(format!("--albedo {albedo}: give a reflectance in (0, 1]"));
    }
    let sensor = &scene.sensor;
    let model = sensor.model().map_err(|e| e.to_string())?;
    if model.steps.len() < 2 {
        return Ok(None);
    }
    let setup = beatnote_transport::TransportSetup::new(scene);
    let Some(light) = setup.lights.first() else {
        return Ok(None);
    };
    let start = model.steps[0].table.window_start_m;
    let range = distance_m.unwrap_or((start + model.steps[0].table.wavelength_m() / 2.0) / 2.0);
    if !(range.is_finite() && range > 0.0) {
        return Err(format!("--distance-m {range}: give a positive distance"));
    }
    let intensity = light.intensity_w_sr as f64;
    Ok(Some(StatedReturn {
        weight: albedo / std::f64::consts::PI * intensity / (range * range),
        path_m: 2.0 * range,
        what: format!(
            "albedo {albedo} at {} lit by the scene's first light ({intensity:.3e} W/sr)",
            metres(range)
        ),
    }))
}

/// Why [`suggest_offsets`] found none, and what to change.
pub const NO_OFFSETS_FIX: &str = "no demod offsets on whole bins of frame_rate_hz / frames resolve \
    this comb below half the frame rate: raise frames (finer bins) or frame_rate_hz, or list fewer \
    comb_lines";

/// A margin below this many σ is warned about (SPEC §12: a 5σ step fails once in
/// 1.7 million pixels).
pub const MARGIN_WARN_SIGMA: f64 = 5.0;

/// The report for every measurement of `sensor`; with `ret` and a noise model, the
/// beat comb's noise margins for that return.
pub fn report(
    sensor: &SensorConfig,
    ret: Option<&StatedReturn>,
) -> Result<String, beatnote_sensor::SensorConfigError> {
    let measurements = sensor.measurements()?;
    let mut out = String::new();
    for (i, m) in measurements.iter().enumerate() {
        describe(&mut out, i, measurements.len(), m);
    }
    let comb = sensor.comb_lines_of(&measurements)?;
    if !comb.is_empty() {
        describe_comb(&mut out, sensor, &comb)?;
    }
    let model = sensor.model()?;
    if model.steps.len() > 1 {
        describe_ladder(&mut out, sensor, &measurements, &model, ret);
    }
    Ok(out)
}

/// The unwrapping ladder of a sensor with several steps (homodyne frequencies,
/// sequential captures, comb lines): its unambiguous range and each step's margin.
fn describe_ladder(
    out: &mut String,
    sensor: &SensorConfig,
    measurements: &[Measurement],
    model: &SensorModel,
    ret: Option<&StatedReturn>,
) {
    // What a scene in motion sees: the measurements in time order (docs/motion.md).
    if !sensor.capture.is_empty() || measurements.len() > 1 {
        describe_schedule(out, sensor, measurements);
    }
    describe_unambiguous_range(out, sensor, model);
    if let Some(ret) = ret {
        describe_margins(out, sensor, model, ret);
    }
}

/// A ladder step's name: its label, else its target frequency.
fn step_name(model: &SensorModel, i: usize) -> String {
    let step = &model.steps[i];
    if step.label.is_empty() {
        hz(step.table.target_hz())
    } else {
        format!("\"{}\"", step.label)
    }
}

/// The measurements in time order, each with when it starts and ends.
fn describe_schedule(out: &mut String, sensor: &SensorConfig, measurements: &[Measurement]) {
    let mut order: Vec<&Measurement> = measurements.iter().collect();
    order.sort_by(|a, b| a.frames[0].start_s.total_cmp(&b.frames[0].start_s));
    let what = if sensor.capture.is_empty() {
        "frequencies"
    } else {
        "captures"
    };
    let _ = writeln!(out, "{what}, one after the other:");
    for m in order {
        let last = &m.frames[m.frames.len() - 1];
        let period = match (m.frame_rate_hz, m.frames.len()) {
            (Some(r), _) => 1.0 / r,
            (None, n) if n > 1 => m.frames[1].start_s - m.frames[0].start_s,
            (None, _) => last.exposure_s,
        };
        let _ = writeln!(
            out,
            "    {:>22} from {:.4} s to {:.4} s ({} frames)",
            hz(m.target_emit_hz),
            m.frames[0].start_s,
            last.start_s + period,
            m.frames.len()
        );
    }
}

/// The ladder's steps, how it unwraps, the paths it is unambiguous over, and the
/// finest step's path per degree.
fn describe_unambiguous_range(out: &mut String, sensor: &SensorConfig, model: &SensorModel) {
    let (coarse, start) = match model.synthetic_wavelength_m() {
        Some(l) => (l, model.tables[0].window_start_m),
        None => (
            model.steps[0].table.wavelength_m(),
            model.steps[0].table.window_start_m,
        ),
    };
    let _ = writeln!(
        out,
        "unwrapping ladder ({} steps, {}): unambiguous over paths [{}, {}) (ranges {} to {}); the finest step gives {} per degree",
        model.steps.len(),
        match sensor.unwrap {
            Unwrap::CoarseToFine => "coarse to fine",
            Unwrap::Synthetic => "synthetic wavelength, then the finer",
            Unwrap::BeatComb => "beat comb",
        },
        metres(start),
        metres(start + coarse),
        metres(start / 2.0),
        metres((start + coarse) / 2.0),
        metres(path_per_degree_m(model.finest().target_hz()))
    );
}

/// Each step's σ at `ret`, and each step up the ladder's margin (half its wavelength
/// against the two steps' σ) with its chance of a wrong wrap; or why there are none.
fn describe_margins(
    out: &mut String,
    sensor: &SensorConfig,
    model: &SensorModel,
    ret: &StatedReturn,
) {
    let name = |i: usize| step_name(model, i);
    if sensor.unwrap == Unwrap::Synthetic {
        let _ = writeln!(
            out,
            "  noise margins: not computed for a synthetic wavelength (its coarse step is a phase difference)"
        );
        return;
    }
    let Some(sigmas) = model.path_sigmas_m(ret.weight, ret.path_m) else {
        let _ = writeln!(
            out,
            "  noise margins: the scene has no [sensor.noise] (and [sensor.photon]); add them to see each step's σ"
        );
        return;
    };
    let fail = model.unwrap_failure_probabilities(&sigmas);
    let _ = writeln!(
        out,
        "  noise margins for {} (path {}, weight {:.3e} W m^-2 sr^-1):",
        ret.what,
        metres(ret.path_m),
        ret.weight
    );
    let _ = writeln!(out, "    {}: σ = {}", name(0), metres(sigmas[0]));
    for i in 1..model.steps.len() {
        let half = model.steps[i].table.wavelength_m() / 2.0;
        let sigma = (sigmas[i - 1].powi(2) + sigmas[i].powi(2)).sqrt();
        let margin = half / sigma;
        let _ = writeln!(
            out,
            "    {} → {}: half its wavelength {} against σ {} of the two steps = {margin:.1}σ, wrong wrap {:.1e}{}",
            name(i - 1),
            name(i),
            metres(half),
            metres(sigma),
            fail[i],
            if margin < MARGIN_WARN_SIGMA {
                format!(
                    "   WARNING: under {MARGIN_WARN_SIGMA}σ (more light or frames, or a stronger coarse line)"
                )
            } else {
                String::new()
            }
        );
    }
    let last = sigmas.len() - 1;
    let _ = writeln!(
        out,
        "    finest {}: σ = {} of path ({} of range)",
        name(last),
        metres(sigmas[last]),
        metres(sigmas[last] / 2.0)
    );
}

fn describe_comb(
    out: &mut String,
    sensor: &SensorConfig,
    comb: &[beatnote_sensor::config::CombLine],
) -> Result<(), beatnote_sensor::SensorConfigError> {
    let m = &sensor.measurements()?[0];
    let all_plus =
        beatnote_sensor::config::comb_line(m, &m.frame_table(), &vec![1; m.emit.len()]).magnitude;
    let _ = writeln!(
        out,
        "beat comb: {} lines decoded from the one capture, longest wavelength first",
        comb.len()
    );
    let _ = writeln!(
        out,
        "    {:>6} {:>22} {:>14} {:>12} {:>14}",
        "line", "emitted", "λ (path)", "beat", "amplitude/++"
    );
    for l in comb {
        let _ = writeln!(
            out,
            "    {:>6} {:>22} {:>14} {:>12} {:>14.3}",
            format!("\"{}\"", l.label),
            hz(l.emit_hz),
            metres(l.wavelength_m()),
            hz(l.beat_hz.abs()),
            l.magnitude / all_plus
        );
    }
    Ok(())
}

/// Demod offsets that resolve every line of the comb `sensor` asks for (its
/// `comb_lines`, else every signed sum of its emit elements) at its frame rate F and
/// frame count N: offsets on whole DFT bins m_k·F/N (orthogonal beats), the smallest
/// largest bin first. None when no offsets up to F/2 do.
pub fn suggest_offsets(sensor: &SensorConfig) -> Option<Vec<f64>> {
    let k = sensor.emit.len();
    let rate = sensor.frame_rate_hz?;
    let frames = sensor.frames.unwrap_or(4);
    if k < 2 || sensor.demod.len() != k {
        return None;
    }
    let bin = rate / frames as f64;
    let bins = (frames / 2) as usize;
    let wanted = sensor.comb_lines.clone().unwrap_or_else(|| {
        let mut all = Vec::new();
        for code in 1..3usize.pow(k as u32) {
            let signs: String = (0..k)
                .map(|e| ['-', '0', '+'][(code / 3usize.pow(e as u32)) % 3])
                .collect();
            // One of each mirror pair: the first nonzero sign is '+'.
            if signs.trim_start_matches('0').starts_with('+') {
                all.push(signs);
            }
        }
        all
    });
    let mut trial = sensor.clone();
    trial.unwrap = Unwrap::BeatComb;
    trial.comb_lines = Some(wanted);
    // Bins m_k in 1..=bins, by increasing largest bin; within it, lexicographically.
    for largest in 1..=bins {
        let mut m = vec![1usize; k];
        loop {
            if m.iter().copied().max() == Some(largest) {
                for (e, d) in trial.demod.iter_mut().enumerate() {
                    d.frequency_hz = sensor.emit[e].frequency_hz + m[e] as f64 * bin;
                }
                if trial.validate().is_ok() {
                    return Some(m.iter().map(|&b| b as f64 * bin).collect());
                }
            }
            // Next m with every entry ≤ largest.
            let mut i = 0;
            while i < k && m[i] == largest {
                m[i] = 1;
                i += 1;
            }
            if i == k {
                break;
            }
            m[i] += 1;
        }
    }
    None
}

fn describe(out: &mut String, i: usize, n: usize, m: &Measurement) {
    let t = m.frame_table();
    let f = t.target_hz();
    let _ = writeln!(out, "measurement {} of {n}: {}", i + 1, m.describe());
    let _ = writeln!(
        out,
        "  target line {} (λ = {} of path, {} per degree), beat {}, {} frames{}",
        hz(f),
        metres(t.wavelength_m()),
        metres(path_per_degree_m(f)),
        hz(m.target_beat_hz.abs()),
        m.frames.len(),
        m.frame_rate_hz.map_or(String::new(), |r| format!(
            " at {} each {} s",
            hz(r),
            m.frames[0].exposure_s
        )),
    );
    let _ = writeln!(
        out,
        "  unambiguous window: paths [{}, {}); system phase {:.3}°; mirror leakage {:.2e}",
        metres(t.window_start_m),
        metres(t.window_start_m + t.wavelength_m()),
        t.response.arg().to_degrees(),
        t.image.norm() / t.response.norm()
    );
    let _ = writeln!(
        out,
        "  pairs inside the detector band (±{}):",
        hz(m.detector_bandwidth_hz)
    );
    let _ = writeln!(
        out,
        "    {:>22} {:>22} {:>14} {:>10}",
        "emit", "demod", "beat", "|G·D|"
    );
    let mut pairs = t.pairs.clone();
    pairs.retain(|p| p.emit_hz >= 0.0);
    pairs.sort_by(|a, b| b.magnitude.total_cmp(&a.magnitude));
    for p in &pairs {
        let _ = writeln!(
            out,
            "    {:>22} {:>22} {:>14} {:>10.3e}",
            hz(p.emit_hz),
            hz(p.demod_hz),
            hz(p.beat_hz),
            p.magnitude
        );
    }
    let leaks = t.leakage();
    if leaks.is_empty() {
        let _ = writeln!(out, "  no other line reaches the decode");
    } else {
        let _ = writeln!(
            out,
            "  other lines reaching the decode (for an equally strong return at each):"
        );
        for l in &leaks {
            let _ = writeln!(
                out,
                "    emit {:>22}: {:.2e} of the target → up to {:.4}° / {} of path",
                hz(l.emit_hz),
                l.relative,
                l.max_phase_error_rad.to_degrees(),
                metres(l.max_path_error_m)
            );
        }
    }
}
