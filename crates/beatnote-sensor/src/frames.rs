//! From a measurement (emit chain, per-frame demod chains, exposure schedule) to the
//! frame table: frame k of pixel p is I_{p,k} = Σ_j Re(C_{k,j} · H_p(ν_j)), with H_p
//! the pixel's phasor at the emitted line ν_j ≥ 0 (SPEC §5). The GPU modulation stage
//! evaluates exactly this table; so does the f64 reference.

use num_complex::Complex64;
use std::f64::consts::PI;

use crate::element::{Element, LINE_MERGE_HZ, Line, chain_lines};
use crate::error::{SensorConfigError, err};
use crate::phase::C_M_PER_S;

/// One exposure.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameSpec {
    /// The demodulation chain during this frame (homodyne: the phase-stepped reference).
    pub demod: Vec<Element>,
    pub start_s: f64,
    pub exposure_s: f64,
    /// Extra phase of each emit element during this frame (drift, jitter); empty = 0.
    pub emit_phase_rad: Vec<f64>,
    /// Path change during this frame (vibration), if any.
    pub vibration: Option<Vibration>,
}

/// Sinusoidal change of every optical path, Δp(t) = amplitude·sin(2π f t + phase).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vibration {
    pub path_amplitude_m: f64,
    pub frequency_hz: f64,
    pub phase_rad: f64,
}

/// One measurement: a set of frames decoded together at one target line.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    pub emit: Vec<Element>,
    pub frames: Vec<FrameSpec>,
    /// Frequency (Hz) of the emitted line whose phase carries the depth (ν*/2π).
    pub target_emit_hz: f64,
    /// Beat (Hz) at which that line reaches the detector (0 for homodyne).
    pub target_beat_hz: f64,
    /// Lines with |ν + μ| above this average out on the detector.
    pub detector_bandwidth_hz: f64,
    /// Harmonic order H kept in every element.
    pub harmonics: u32,
    /// Start of the unambiguous path-length window, metres.
    pub window_start_m: f64,
    /// Camera frame rate (cascades), for the Nyquist and collision checks.
    pub frame_rate_hz: Option<f64>,
}

/// One (emit line, demod line) pair that reaches the detector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectedPair {
    pub emit_hz: f64,
    pub demod_hz: f64,
    pub beat_hz: f64,
    /// |G_ν D_μ| (per unit exposure time).
    pub magnitude: f64,
}

/// What the modulation and decode stages evaluate for one measurement.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameTable {
    /// Distinct emitted frequencies ν_j ≥ 0 (Hz) that reach the detector.
    pub line_hz: Vec<f64>,
    /// C_{k,j}, row-major [frame][line].
    pub coeff: Vec<Complex64>,
    pub frames: usize,
    /// Decode weights w_k: Z = Σ_k w_k I_k, a matched filter of the target pair.
    pub decode_weight: Vec<Complex64>,
    /// Index of the target line in `line_hz`.
    pub target: usize,
    /// For a unit return at path L, the target line alone gives
    /// Z = response·e^{+iφ} + image·e^{−iφ}, φ = 2π ν* L / c. arg(response) is the
    /// system phase the decode removes, |image/response| the mirror leakage.
    pub response: Complex64,
    pub image: Complex64,
    pub window_start_m: f64,
    /// Every pair that reaches the detector (diagnostics: `beatnote spectrum`).
    pub pairs: Vec<DetectedPair>,
}

/// A line other than the target that reaches the decode, and what it can cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leak {
    pub emit_hz: f64,
    /// Its lock-in contribution relative to the target's (for equal return strength).
    pub relative: f64,
    /// Largest phase error it can cause, radians (asin of `relative`).
    pub max_phase_error_rad: f64,
    /// The same as a path error, metres.
    pub max_path_error_m: f64,
}

fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-8 {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

/// ∫ over [start, start + T] of e^{i2π beat t} dt, in closed form.
pub fn exposure_integral(beat_hz: f64, start_s: f64, exposure_s: f64) -> Complex64 {
    let w = 2.0 * PI * beat_hz;
    exposure_s
        * sinc(w * exposure_s / 2.0)
        * Complex64::from_polar(1.0, w * (start_s + exposure_s / 2.0))
}

/// ∫ e^{i2π beat t} · e^{−i2π ν Δp(t)/c} dt over the exposure: a vibrating path shifts
/// the phase of line ν during the exposure (Gauss–Legendre is overkill; 256 midpoints
/// resolve vibrations up to ~50 periods per exposure).
pub fn vibrating_exposure_integral(
    beat_hz: f64,
    line_hz: f64,
    start_s: f64,
    exposure_s: f64,
    v: &Vibration,
) -> Complex64 {
    let n = 256;
    let dt = exposure_s / n as f64;
    (0..n)
        .map(|i| {
            let t = start_s + (i as f64 + 0.5) * dt;
            let shift = v.path_amplitude_m * (2.0 * PI * v.frequency_hz * t + v.phase_rad).sin();
            Complex64::from_polar(dt, 2.0 * PI * (beat_hz * t - line_hz * shift / C_M_PER_S))
        })
        .sum()
}

impl Measurement {
    /// Validation that needs the line spectra: the target must reach the detector,
    /// sit below Nyquist and not collide with another line's beat.
    pub fn check(&self) -> Result<(), SensorConfigError> {
        let beat = self.target_beat_hz.abs();
        if beat > self.detector_bandwidth_hz {
            return Err(err(
                "detector_bandwidth_hz",
                format!(
                    "the target beat {beat} Hz is outside the detector band of {} Hz",
                    self.detector_bandwidth_hz
                ),
            ));
        }
        if let Some(rate) = self.frame_rate_hz {
            if beat >= rate / 2.0 {
                return Err(err(
                    "frame_rate_hz",
                    format!(
                        "the target beat {beat} Hz is at or above half the frame rate ({} Hz): raise frame_rate_hz above {} Hz or lower the demod offsets",
                        rate / 2.0,
                        2.0 * beat
                    ),
                ));
            }
            if beat == 0.0 {
                return Err(err(
                    "demod",
                    "the demod frequencies equal the emit ones: no beat to sample; offset them by a few Hz",
                ));
            }
            let resolution = rate / self.frames.len() as f64;
            let table = self.frame_table();
            let target_mag = table
                .pairs_of(self.target_emit_hz, self.target_beat_hz)
                .fold(0.0f64, |m, p| m.max(p.magnitude));
            if target_mag == 0.0 {
                return Err(err(
                    "emit",
                    "the target line (every emit modulator's fundamental) has no power",
                ));
            }
            for p in &table.pairs {
                let same_line = (p.emit_hz.abs() - self.target_emit_hz).abs() <= LINE_MERGE_HZ;
                let collides = (p.beat_hz.abs() - beat).abs() < resolution / 2.0;
                if !same_line && collides && p.magnitude > 1e-3 * target_mag {
                    return Err(err(
                        "demod",
                        format!(
                            "the line emitted at {} Hz beats at {} Hz, within the frame resolution ({resolution} Hz) of the target beat {beat} Hz: choose demod offsets whose signed sums differ",
                            p.emit_hz.abs(),
                            p.beat_hz.abs()
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// "homodyne 30 MHz ×4" or "cascade 1 GHz → beat 1 Hz ×4".
    pub fn describe(&self) -> String {
        let f = |x: f64| {
            if x >= 1e9 {
                format!("{} GHz", x / 1e9)
            } else if x >= 1e6 {
                format!("{} MHz", x / 1e6)
            } else {
                format!("{x} Hz")
            }
        };
        if self.target_beat_hz == 0.0 {
            format!("homodyne {} x{}", f(self.target_emit_hz), self.frames.len())
        } else {
            format!(
                "cascade {} beat {} Hz x{}",
                f(self.target_emit_hz),
                self.target_beat_hz.abs(),
                self.frames.len()
            )
        }
    }

    /// ∫ g_demod(t) dt over the exposure, keeping the lines inside the detector band:
    /// how much of a constant (ambient) radiance a frame integrates, in seconds.
    pub fn demod_dc_transmission(&self, frame: &FrameSpec) -> f64 {
        chain_lines(&frame.demod, self.harmonics)
            .iter()
            .filter(|mu| mu.frequency_hz.abs() <= self.detector_bandwidth_hz)
            .map(|mu| {
                (mu.coeff * exposure_integral(mu.frequency_hz, frame.start_s, frame.exposure_s)).re
            })
            .sum()
    }

    fn detected(&self, emit: &[Line], frame: &FrameSpec) -> Vec<(Line, Line)> {
        let demod = chain_lines(&frame.demod, self.harmonics);
        let mut out = Vec::new();
        for nu in emit {
            for mu in &demod {
                if (nu.frequency_hz + mu.frequency_hz).abs() <= self.detector_bandwidth_hz {
                    out.push((*nu, *mu));
                }
            }
        }
        out
    }

    /// Builds the frame table: every (emit line, demod line) pair within the detector
    /// band, integrated over each exposure (SPEC §5), decoded at the measurement's
    /// target.
    pub fn frame_table(&self) -> FrameTable {
        self.frame_table_for(self.target_emit_hz, self.target_beat_hz)
    }

    /// The same frames, decoded at the line emitted at `target_emit_hz` that beats at
    /// `target_beat_hz` (a beat-comb line, SPEC §12): its own matched filter and
    /// response.
    pub fn frame_table_for(&self, target_emit_hz: f64, target_beat_hz: f64) -> FrameTable {
        self.table(target_emit_hz, target_beat_hz, 0.0)
    }

    /// The frames of a return whose path changes at the constant rate `path_rate_m_s`
    /// (its phasor taken at t = 0): each line's exposure integral ∫ e^{iΔt} e^{−iνL̇t/c} dt
    /// is a sinc about the Doppler-shifted beat Δ − νL̇/c, in closed form (SPEC §13).
    /// The f64 reference a scene in motion is tested against.
    pub fn frame_table_with_path_rate(&self, path_rate_m_s: f64) -> FrameTable {
        self.table(self.target_emit_hz, self.target_beat_hz, path_rate_m_s)
    }

    /// This measurement with only frame `frame` exposed, over [`start_s`, `start_s` +
    /// `exposure_s`] (every other frame's exposure is 0, so its row of the table is 0):
    /// a scene in motion integrates each exposure piece by piece, the scene placed
    /// where it is during each piece.
    pub fn exposed_window(&self, frame: usize, start_s: f64, exposure_s: f64) -> Measurement {
        let mut out = self.clone();
        for (k, f) in out.frames.iter_mut().enumerate() {
            if k == frame {
                f.start_s = start_s;
                f.exposure_s = exposure_s;
            } else {
                f.exposure_s = 0.0;
            }
        }
        out
    }

    fn table(&self, target_emit_hz: f64, target_beat_hz: f64, path_rate_m_s: f64) -> FrameTable {
        let nominal_emit = chain_lines(&self.emit, self.harmonics);
        let mut line_hz: Vec<f64> = Vec::new();
        let mut rows: Vec<Vec<(usize, Complex64)>> = Vec::new();
        let mut target_pair = Vec::new();
        let mut pairs: Vec<DetectedPair> = Vec::new();
        for frame in &self.frames {
            let mut row = Vec::new();
            let mut target_c = Complex64::new(0.0, 0.0);
            let perturbed_emit;
            let emit = if frame.emit_phase_rad.is_empty() {
                &nominal_emit
            } else {
                let mut chain = self.emit.clone();
                for (e, d) in chain.iter_mut().zip(&frame.emit_phase_rad) {
                    e.phase_rad += d;
                }
                perturbed_emit = chain_lines(&chain, self.harmonics);
                &perturbed_emit
            };
            for (nu, mu) in self.detected(emit, frame) {
                let beat_hz = nu.frequency_hz + mu.frequency_hz;
                // The beat as the detector sees it: shifted where the path moves.
                let seen_hz = if path_rate_m_s == 0.0 {
                    beat_hz
                } else {
                    beat_hz - nu.frequency_hz * path_rate_m_s / C_M_PER_S
                };
                let integral = match frame.vibration {
                    None => exposure_integral(seen_hz, frame.start_s, frame.exposure_s),
                    Some(v) => vibrating_exposure_integral(
                        beat_hz,
                        nu.frequency_hz,
                        frame.start_s,
                        frame.exposure_s,
                        &v,
                    ),
                };
                let mut c = nu.coeff * mu.coeff * integral;
                if (nu.frequency_hz - target_emit_hz).abs() <= LINE_MERGE_HZ
                    && (beat_hz - target_beat_hz).abs() <= LINE_MERGE_HZ
                {
                    target_c += c;
                }
                if !pairs.iter().any(|p| {
                    (p.emit_hz - nu.frequency_hz).abs() <= LINE_MERGE_HZ
                        && (p.demod_hz - mu.frequency_hz).abs() <= LINE_MERGE_HZ
                }) {
                    pairs.push(DetectedPair {
                        emit_hz: nu.frequency_hz,
                        demod_hz: mu.frequency_hz,
                        beat_hz,
                        magnitude: (nu.coeff * mu.coeff).norm(),
                    });
                }
                // H(−ν) = conj H(ν), and Re(c·conj z) = Re(conj c · z).
                if nu.frequency_hz < 0.0 {
                    c = c.conj();
                }
                let f = nu.frequency_hz.abs();
                let j = match line_hz.iter().position(|&x| (x - f).abs() <= LINE_MERGE_HZ) {
                    Some(j) => j,
                    None => {
                        line_hz.push(f);
                        line_hz.len() - 1
                    }
                };
                row.push((j, c));
            }
            rows.push(row);
            target_pair.push(target_c);
        }
        let frames = self.frames.len();
        let nl = line_hz.len();
        let mut coeff = vec![Complex64::new(0.0, 0.0); frames * nl];
        for (k, row) in rows.iter().enumerate() {
            for &(j, c) in row {
                coeff[k * nl + j] += c;
            }
        }
        let target = line_hz
            .iter()
            .position(|&x| (x - target_emit_hz.abs()).abs() <= LINE_MERGE_HZ)
            .unwrap_or(0);
        // Matched filter of the target pair alone, so other pairs on the same line do
        // not bend the weights.
        let decode_weight: Vec<Complex64> = target_pair
            .iter()
            .map(|c| {
                if c.norm() > 0.0 {
                    c / c.norm()
                } else {
                    0.0.into()
                }
            })
            .collect();
        let mut table = FrameTable {
            line_hz,
            coeff,
            frames,
            decode_weight,
            target,
            response: 0.0.into(),
            image: 0.0.into(),
            window_start_m: self.window_start_m,
            pairs,
        };
        (table.image, table.response) = table.lock_in(target);
        table
    }
}

impl FrameTable {
    /// The frames of `actual` (the same measurement with drift, jitter or vibration)
    /// decoded as the sensor would: with this nominal table's weights and response —
    /// a real camera does not know its drift.
    pub fn with_actual_frames(&self, actual: &FrameTable) -> FrameTable {
        let mut out = self.clone();
        out.line_hz = actual.line_hz.clone();
        out.coeff = actual.coeff.clone();
        out.target = actual.target;
        out
    }

    /// The same table recording frame `k` alone (one frame, its row of coefficients).
    pub fn only_frame(&self, k: usize) -> FrameTable {
        let lines = self.lines();
        let mut out = self.clone();
        out.coeff = self.coeff[k * lines..(k + 1) * lines].to_vec();
        out.frames = 1;
        out
    }

    pub fn lines(&self) -> usize {
        self.line_hz.len()
    }
    pub fn coeff(&self, frame: usize, line: usize) -> Complex64 {
        self.coeff[frame * self.line_hz.len() + line]
    }
    /// Unambiguous path range of the target line, metres.
    pub fn wavelength_m(&self) -> f64 {
        C_M_PER_S / self.line_hz[self.target]
    }
    pub fn target_hz(&self) -> f64 {
        self.line_hz[self.target]
    }

    /// (P, Q) with Z = P·H(ν_j) + Q·conj H(ν_j) for line j's share of the lock-in.
    pub fn lock_in(&self, j: usize) -> (Complex64, Complex64) {
        let mut p = Complex64::new(0.0, 0.0);
        let mut q = Complex64::new(0.0, 0.0);
        for k in 0..self.frames {
            let c = self.coeff(k, j);
            p += self.decode_weight[k] * c * 0.5;
            q += self.decode_weight[k] * c.conj() * 0.5;
        }
        (p, q)
    }

    pub fn pairs_of(&self, emit_hz: f64, beat_hz: f64) -> impl Iterator<Item = &DetectedPair> {
        self.pairs.iter().filter(move |p| {
            (p.emit_hz - emit_hz).abs() <= LINE_MERGE_HZ
                && (p.beat_hz - beat_hz).abs() <= LINE_MERGE_HZ
        })
    }

    /// Every other line that reaches the decode, strongest first, plus the target's own
    /// mirror term (emit_hz = target, relative = |image/response|).
    pub fn leakage(&self) -> Vec<Leak> {
        let r = self.response.norm();
        let lambda = self.wavelength_m();
        let mut out: Vec<Leak> = (0..self.lines())
            .filter_map(|j| {
                let (p, q) = self.lock_in(j);
                let rel = if j == self.target {
                    p.norm() / r
                } else {
                    (p.norm() + q.norm()) / r
                };
                (rel > 1e-15).then(|| {
                    let e = rel.min(1.0).asin();
                    Leak {
                        emit_hz: self.line_hz[j],
                        relative: rel,
                        max_phase_error_rad: e,
                        max_path_error_m: e / (2.0 * PI) * lambda,
                    }
                })
            })
            .collect();
        out.sort_by(|a, b| b.relative.total_cmp(&a.relative));
        out
    }
}
