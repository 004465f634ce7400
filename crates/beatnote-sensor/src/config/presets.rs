//! Ready-made sensors (`homodyne`, `mz_cascade`, `mz_sequence`) and the defaults a
//! homodyne `preset` supplies.

use super::{
    CaptureConfig, ElementConfig, ElementKind, Preset, SensorConfig, SensorKind, Waveform,
    default_amplitude_floor, default_harmonics,
};
use crate::decode::Unwrap;

impl SensorConfig {
    /// A 4-bucket homodyne camera at one frequency.
    pub fn homodyne(waveform: Waveform, frequency_hz: f64) -> Self {
        Self {
            kind: SensorKind::Homodyne,
            preset: None,
            waveform: Some(waveform),
            frequencies_hz: vec![frequency_hz],
            phase_steps_deg: vec![0.0, 90.0, 180.0, 270.0],
            emit: Vec::new(),
            demod: Vec::new(),
            capture: Vec::new(),
            frame_rate_hz: None,
            frames: None,
            start_s: 0.0,
            exposure_s: None,
            frame_period_s: None,
            detector_bandwidth_hz: None,
            range_min_m: 0.0,
            amplitude_floor: default_amplitude_floor(),
            harmonics: default_harmonics(),
            unwrap: Unwrap::CoarseToFine,
            comb_lines: None,
            photon: None,
            noise: None,
            drift: None,
            vibration: None,
        }
    }

    /// A cascade of Mach–Zehnder modulators at quadrature with η = 1: emit at
    /// `emit_hz[k]`, demod at `emit_hz[k] + offset_hz[k]`, N frames at `frame_rate_hz`.
    pub fn mz_cascade(emit_hz: &[f64], offset_hz: &[f64], frame_rate_hz: f64, frames: u32) -> Self {
        let mz = |f: f64| ElementConfig {
            kind: ElementKind::MachZehnder,
            frequency_hz: f,
            phase_deg: 0.0,
            depth: None,
            duty: None,
            rise: None,
            modulation_depth_rad: None,
            bias_rad: None,
            samples: None,
            bandwidth_hz: None,
        };
        Self {
            kind: SensorKind::Cascade,
            waveform: None,
            frequencies_hz: Vec::new(),
            phase_steps_deg: Vec::new(),
            emit: emit_hz.iter().map(|&f| mz(f)).collect(),
            demod: emit_hz
                .iter()
                .zip(offset_hz)
                .map(|(&f, &d)| mz(f + d))
                .collect(),
            frame_rate_hz: Some(frame_rate_hz),
            frames: Some(frames),
            ..Self::homodyne(Waveform::Sine, 1.0)
        }
    }

    /// Captures of single Mach–Zehnder modulators taken one after the other
    /// (`[[sensor.capture]]`), each `(emit Hz, demod offset Hz, frame rate Hz, frames)`,
    /// unwrapped coarse to fine.
    pub fn mz_sequence(captures: &[(f64, f64, f64, u32)]) -> Self {
        let (e, d, rate, n) = captures[0];
        let mut cfg = Self::mz_cascade(&[e], &[d], rate, n);
        cfg.capture = captures
            .iter()
            .map(|&(e, d, rate, n)| {
                let one = Self::mz_cascade(&[e], &[d], rate, n);
                CaptureConfig {
                    emit: one.emit,
                    demod: one.demod,
                    frame_rate_hz: Some(rate),
                    frames: Some(n),
                    exposure_s: None,
                }
            })
            .collect();
        cfg
    }

    pub(super) fn homodyne_defaults(&self) -> (Option<Waveform>, Vec<f64>, Vec<f64>) {
        let (w, f, p) = match self.preset {
            Some(Preset::Swissranger) => (
                Some(Waveform::Sine),
                vec![30e6],
                vec![0.0, 90.0, 180.0, 270.0],
            ),
            Some(Preset::KinectV2) => (
                Some(Waveform::Square),
                vec![120e6, 80e6, 16e6],
                vec![0.0, 120.0, 240.0],
            ),
            None => (None, Vec::new(), vec![0.0, 90.0, 180.0, 270.0]),
        };
        (
            self.waveform.or(w),
            if self.frequencies_hz.is_empty() {
                f
            } else {
                self.frequencies_hz.clone()
            },
            if self.phase_steps_deg.is_empty() {
                p
            } else {
                self.phase_steps_deg.clone()
            },
        )
    }
}
