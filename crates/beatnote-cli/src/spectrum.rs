//! `beatnote spectrum SCENE`: what reaches the detector, before any render time is
//! spent — the target line, every (emit, demod) pair inside the detector band, and
//! the phase error each other line can cause after decoding.

use std::fmt::Write;

use beatnote_sensor::SensorConfig;
use beatnote_sensor::frames::Measurement;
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

/// The report for every measurement of `sensor`.
pub fn report(sensor: &SensorConfig) -> Result<String, beatnote_sensor::SensorConfigError> {
    let measurements = sensor.measurements()?;
    let mut out = String::new();
    for (i, m) in measurements.iter().enumerate() {
        describe(&mut out, i, measurements.len(), m);
    }
    Ok(out)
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
