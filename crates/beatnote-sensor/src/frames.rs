//! From a measurement (emit chain, per-frame demod chains, exposure schedule) to the
//! frame table: frame k of pixel p is I_{p,k} = Σ_j Re(C_{k,j} · H_p(ν_j)), with H_p
//! the pixel's phasor at the emitted line ν_j ≥ 0 (SPEC §5). The GPU modulation stage
//! evaluates exactly this table; so does the f64 reference.

use num_complex::Complex64;
use std::f64::consts::PI;

use crate::element::{Element, Shape, chain_lines};
use crate::phase::C_M_PER_S;
use crate::{SensorConfig, Waveform};

/// One exposure.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameSpec {
    /// The demodulation chain during this frame (homodyne: the phase-stepped reference).
    pub demod: Vec<Element>,
    pub start_s: f64,
    pub exposure_s: f64,
}

/// One measurement: a set of frames decoded together at one target line.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    pub emit: Vec<Element>,
    pub frames: Vec<FrameSpec>,
    /// Frequency (Hz) of the emitted line whose phase carries the depth (ν*/2π).
    pub target_emit_hz: f64,
    /// Lines with |ν + μ| above this average out on the detector.
    pub detector_bandwidth_hz: f64,
    /// Harmonic order H kept in every element.
    pub harmonics: u32,
    /// Start of the unambiguous path-length window, metres.
    pub window_start_m: f64,
}

/// What the modulation and decode stages evaluate for one measurement.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameTable {
    /// Distinct emitted frequencies ν_j ≥ 0 (Hz) that reach the detector.
    pub line_hz: Vec<f64>,
    /// C_{k,j}, row-major [frame][line].
    pub coeff: Vec<Complex64>,
    pub frames: usize,
    /// Decode weights w_k: Z = Σ_k w_k I_k (a matched filter of the target line).
    pub decode_weight: Vec<Complex64>,
    /// Index of the target line in `line_hz`.
    pub target: usize,
    /// Z of a unit-weight return at zero path is `response`·1 + `image`·1 (for
    /// path L: response·e^{+iφ} + image·e^{−iφ}, φ = 2π ν* L / c); arg(response)
    /// is the system phase removed by the decode, |image| the mirror leakage.
    pub response: Complex64,
    pub image: Complex64,
    pub window_start_m: f64,
}

fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-8 {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

impl Measurement {
    /// The homodyne measurements of a `[sensor]` table, one per frequency.
    pub fn homodyne(config: &SensorConfig) -> Vec<Measurement> {
        let shape = match config.waveform {
            Waveform::Sine => Shape::Sine { depth: 1.0 },
            Waveform::Square => Shape::Square { duty: 0.5 },
        };
        config
            .frequencies_hz
            .iter()
            .map(|&f| Measurement {
                emit: vec![Element {
                    shape,
                    frequency_hz: f,
                    phase_rad: 0.0,
                }],
                frames: config
                    .phase_steps_deg
                    .iter()
                    .enumerate()
                    .map(|(k, psi)| FrameSpec {
                        demod: vec![Element {
                            shape,
                            frequency_hz: f,
                            phase_rad: psi.to_radians(),
                        }],
                        start_s: k as f64 * config.exposure_s,
                        exposure_s: config.exposure_s,
                    })
                    .collect(),
                target_emit_hz: f,
                detector_bandwidth_hz: 1e3,
                harmonics: config.harmonics,
                window_start_m: 2.0 * config.range_min_m,
            })
            .collect()
    }

    /// Builds the frame table: every (emit line, demod line) pair within the detector
    /// band, integrated over each exposure (SPEC §5).
    pub fn frame_table(&self) -> FrameTable {
        let emit = chain_lines(&self.emit, self.harmonics);
        let mut line_hz: Vec<f64> = Vec::new();
        let mut per_frame: Vec<Vec<(usize, Complex64)>> = Vec::new();
        for frame in &self.frames {
            let demod = chain_lines(&frame.demod, self.harmonics);
            let mut row = Vec::new();
            for nu in &emit {
                for mu in &demod {
                    let beat_hz = nu.frequency_hz + mu.frequency_hz;
                    if beat_hz.abs() > self.detector_bandwidth_hz {
                        continue;
                    }
                    let w = 2.0 * PI * beat_hz;
                    let t = frame.exposure_s;
                    let mut c = nu.coeff
                        * mu.coeff
                        * (t * sinc(w * t / 2.0))
                        * Complex64::from_polar(1.0, w * (frame.start_s + t / 2.0));
                    // H(−ν) = conj H(ν), and Re(c·conj z) = Re(conj c · z).
                    if nu.frequency_hz < 0.0 {
                        c = c.conj();
                    }
                    let f = nu.frequency_hz.abs();
                    let j = match line_hz
                        .iter()
                        .position(|&x| (x - f).abs() <= crate::element::LINE_MERGE_HZ)
                    {
                        Some(j) => j,
                        None => {
                            line_hz.push(f);
                            line_hz.len() - 1
                        }
                    };
                    row.push((j, c));
                }
            }
            per_frame.push(row);
        }
        let frames = self.frames.len();
        let mut coeff = vec![Complex64::new(0.0, 0.0); frames * line_hz.len()];
        for (k, row) in per_frame.iter().enumerate() {
            for &(j, c) in row {
                coeff[k * line_hz.len() + j] += c;
            }
        }
        let target = line_hz
            .iter()
            .position(|&x| (x - self.target_emit_hz).abs() <= crate::element::LINE_MERGE_HZ)
            .expect("the target line reaches the detector (checked by validation)");
        let nl = line_hz.len();
        let decode_weight: Vec<Complex64> = (0..frames)
            .map(|k| {
                let c = coeff[k * nl + target];
                if c.norm() > 0.0 {
                    c / c.norm()
                } else {
                    0.0.into()
                }
            })
            .collect();
        // Z(L) for the target line alone: Σ_k w_k (c e^{−iφ} + c̄ e^{iφ})/2.
        let mut response = Complex64::new(0.0, 0.0);
        let mut image = Complex64::new(0.0, 0.0);
        for k in 0..frames {
            let c = coeff[k * nl + target];
            response += decode_weight[k] * c.conj() * 0.5;
            image += decode_weight[k] * c * 0.5;
        }
        FrameTable {
            line_hz,
            coeff,
            frames,
            decode_weight,
            target,
            response,
            image,
            window_start_m: self.window_start_m,
        }
    }
}

impl FrameTable {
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
}
