//! `[sensor]` → [`Measurement`]s: the homodyne taps and cascade captures with their
//! frame schedules, nominal or as recorded with drift and vibration.

use super::validate::positive;
use super::{CaptureConfig, SensorConfig, SensorKind, Waveform};
use crate::element::{Element, Shape};
use crate::error::{SensorConfigError, err};
use crate::frames::{FrameSpec, Measurement};

impl SensorConfig {
    /// The measurements this sensor takes, in unwrapping order (coarsest first).
    pub fn measurements(&self) -> Result<Vec<Measurement>, SensorConfigError> {
        self.check_shared_fields()?;
        let bandwidth = match self.detector_bandwidth_hz {
            Some(b) => positive("detector_bandwidth_hz", b, "Hz")?,
            None => 1e3,
        };
        let window_start_m = 2.0 * self.range_min_m;
        let mut out = match self.kind {
            SensorKind::Homodyne => self.homodyne_measurements(bandwidth, window_start_m)?,
            SensorKind::Cascade => self.cascade_measurements(bandwidth, window_start_m)?,
        };
        // Coarsest (lowest target frequency) first: it fixes the unambiguous window.
        out.sort_by(|a, b| a.target_emit_hz.total_cmp(&b.target_emit_hz));
        self.check_unwrap(&out)?;
        for m in &out {
            m.check()?;
        }
        self.check_perturbations()?;
        Ok(out)
    }

    fn homodyne_measurements(
        &self,
        bandwidth: f64,
        window_start_m: f64,
    ) -> Result<Vec<Measurement>, SensorConfigError> {
        self.reject_cascade_fields()?;
        let (waveform, freqs, steps) = self.homodyne_defaults();
        let waveform = waveform.ok_or_else(|| {
            err("waveform", "required for type = \"homodyne\" (\"sine\", \"square\" or \"triangle\"), or give a preset")
        })?;
        if freqs.is_empty() {
            return Err(err(
                "frequencies_hz",
                "needs at least one frequency, e.g. [30e6]",
            ));
        }
        for (i, &f) in freqs.iter().enumerate() {
            positive(format!("frequencies_hz[{i}]"), f, "Hz")?;
            if freqs[..i].iter().any(|&g| (g - f).abs() < 1.0) {
                return Err(err(
                    format!("frequencies_hz[{i}]"),
                    format!("{f} Hz is given twice"),
                ));
            }
        }
        if steps.len() < 3 {
            return Err(err(
                "phase_steps_deg",
                format!(
                    "{} phase steps cannot determine offset, amplitude and phase; give at least 3",
                    steps.len()
                ),
            ));
        }
        if steps.iter().any(|p| !p.is_finite()) {
            return Err(err("phase_steps_deg", "phase steps must be finite degrees"));
        }
        let exposure_s = match self.exposure_s {
            Some(t) => positive("exposure_s", t, "s")?,
            None => 1e-3,
        };
        let period_s = match self.frame_period_s {
            Some(p) => {
                let p = positive("frame_period_s", p, "s")?;
                if p < exposure_s * (1.0 - 1e-12) {
                    return Err(err(
                        "frame_period_s",
                        format!(
                            "{p} s is shorter than the exposure {exposure_s} s: a frame cannot start before the one before it ends; raise frame_period_s or lower exposure_s"
                        ),
                    ));
                }
                p
            }
            None => exposure_s,
        };
        let shape = match waveform {
            Waveform::Sine => Shape::Sine { depth: 1.0 },
            Waveform::Square => Shape::Square { duty: 0.5 },
            Waveform::Triangle => Shape::Triangle,
        };
        Ok(freqs
            .iter()
            .enumerate()
            .map(|(i, &f)| Measurement {
                emit: vec![Element {
                    shape: shape.clone(),
                    frequency_hz: f,
                    phase_rad: 0.0,
                }],
                frames: steps
                    .iter()
                    .enumerate()
                    .map(|(k, psi)| FrameSpec {
                        demod: vec![Element {
                            shape: shape.clone(),
                            frequency_hz: f,
                            phase_rad: psi.to_radians(),
                        }],
                        // In order: every tap of frequency i − 1, then those of i.
                        start_s: self.start_s + (i * steps.len() + k) as f64 * period_s,
                        exposure_s,
                        emit_phase_rad: Vec::new(),
                        vibration: None,
                    })
                    .collect(),
                target_emit_hz: f,
                target_beat_hz: 0.0,
                detector_bandwidth_hz: bandwidth,
                harmonics: self.harmonics,
                window_start_m,
                frame_rate_hz: None,
            })
            .collect())
    }

    /// The cascade's captures in time order: the `[sensor]` chains as one capture, or
    /// every `[[sensor.capture]]`, each starting when the one before it ends.
    fn cascade_measurements(
        &self,
        bandwidth: f64,
        window_start_m: f64,
    ) -> Result<Vec<Measurement>, SensorConfigError> {
        self.reject_homodyne_fields()?;
        if self.capture.is_empty() {
            return Ok(vec![self.cascade_capture(
                "",
                &CaptureConfig::default(),
                self.start_s,
                bandwidth,
                window_start_m,
            )?]);
        }
        let mut start = self.start_s;
        let mut out = Vec::new();
        for (i, c) in self.capture.iter().enumerate() {
            let m = self.cascade_capture(
                &format!("capture[{i}]."),
                c,
                start,
                bandwidth,
                window_start_m,
            )?;
            // The next capture starts when this one's last frame period ends.
            start += m.frames.len() as f64 / m.frame_rate_hz.unwrap_or(1.0);
            out.push(m);
        }
        Ok(out)
    }

    /// One cascade capture from `c`, every field it omits taken from `[sensor]`; fields
    /// in errors are prefixed with `prefix` (`capture[1].`).
    fn cascade_capture(
        &self,
        prefix: &str,
        c: &CaptureConfig,
        start_s: f64,
        bandwidth: f64,
        window_start_m: f64,
    ) -> Result<Measurement, SensorConfigError> {
        let field = |name: &str| {
            // A field the capture does not give is [sensor]'s own.
            format!("{prefix}{name}")
        };
        let (emit_cfg, emit_field) = if c.emit.is_empty() {
            (&self.emit, "emit".to_string())
        } else {
            (&c.emit, field("emit"))
        };
        let (demod_cfg, demod_field) = if c.demod.is_empty() {
            (&self.demod, "demod".to_string())
        } else {
            (&c.demod, field("demod"))
        };
        if emit_cfg.is_empty() || demod_cfg.is_empty() {
            let what = if prefix.is_empty() {
                "a cascade needs at least one [[sensor.emit]] and one [[sensor.demod]] element"
            } else {
                "a capture needs emit and demod elements: its own [[sensor.capture.emit]] / [[sensor.capture.demod]], or [sensor]'s"
            };
            return Err(err(
                if emit_cfg.is_empty() {
                    &emit_field
                } else {
                    &demod_field
                },
                what,
            ));
        }
        if emit_cfg.len() != demod_cfg.len() {
            return Err(err(
                &demod_field,
                format!(
                    "{} demod elements for {} emit elements: each emit modulator k beats against demod k",
                    demod_cfg.len(),
                    emit_cfg.len()
                ),
            ));
        }
        let emit = emit_cfg
            .iter()
            .enumerate()
            .map(|(i, e)| e.element(&format!("{emit_field}[{i}]")))
            .collect::<Result<Vec<_>, _>>()?;
        let demod = demod_cfg
            .iter()
            .enumerate()
            .map(|(i, e)| e.element(&format!("{demod_field}[{i}]")))
            .collect::<Result<Vec<_>, _>>()?;
        let (rate_field, rate) = match c.frame_rate_hz {
            Some(r) => (field("frame_rate_hz"), Some(r)),
            None => ("frame_rate_hz".to_string(), self.frame_rate_hz),
        };
        let frame_rate = positive(
            &rate_field,
            rate.ok_or_else(|| err(&rate_field, "required for a cascade, e.g. 40"))?,
            "Hz",
        )?;
        let (frames_field, frames) = match c.frames {
            Some(n) => (field("frames"), n),
            None => ("frames".to_string(), self.frames.unwrap_or(4)),
        };
        if frames < 3 {
            return Err(err(
                &frames_field,
                format!("{frames} frames cannot determine offset, amplitude and phase; give ≥ 3"),
            ));
        }
        let period = 1.0 / frame_rate;
        let (exposure_field, exposure) = match c.exposure_s {
            Some(t) => (field("exposure_s"), Some(t)),
            None => ("exposure_s".to_string(), self.exposure_s),
        };
        let exposure_s = match exposure {
            Some(t) => positive(&exposure_field, t, "s")?,
            None => period,
        };
        if exposure_s > period * (1.0 + 1e-12) {
            return Err(err(
                &exposure_field,
                format!(
                    "{exposure_s} s is longer than the frame period 1/frame_rate_hz = {period} s"
                ),
            ));
        }
        // The all-plus line: Σ Ω₁^(k) emitted, beating at Σ (Ω₁^(k) − Ω₂^(k)).
        let target_emit_hz: f64 = emit.iter().map(|e| e.frequency_hz).sum();
        let target_beat_hz: f64 = emit
            .iter()
            .zip(&demod)
            .map(|(e, d)| e.frequency_hz - d.frequency_hz)
            .sum();
        Ok(Measurement {
            emit,
            frames: (0..frames)
                .map(|k| FrameSpec {
                    demod: demod.clone(),
                    start_s: start_s + k as f64 * period,
                    exposure_s,
                    emit_phase_rad: Vec::new(),
                    vibration: None,
                })
                .collect(),
            target_emit_hz,
            target_beat_hz,
            detector_bandwidth_hz: bandwidth,
            harmonics: self.harmonics,
            window_start_m,
            frame_rate_hz: Some(frame_rate),
        })
    }

    /// The measurements as the camera records them: with drift and vibration realised
    /// from `seed` (as [`model_seeded`](Self::model_seeded) does), else the nominal
    /// ones. A scene in motion integrates its frames from these.
    pub fn recorded_measurements(&self, seed: u64) -> Result<Vec<Measurement>, SensorConfigError> {
        let measurements = self.measurements()?;
        Ok(self
            .perturbed_measurements(&measurements, seed)
            .unwrap_or(measurements))
    }

    /// Drift and vibration realised in time order (sequential captures: capture i after
    /// capture i − 1), whatever the unwrapping order; None when neither is asked for.
    pub(super) fn perturbed_measurements(
        &self,
        measurements: &[Measurement],
        seed: u64,
    ) -> Option<Vec<Measurement>> {
        if self.drift.is_none() && self.vibration.is_none() {
            return None;
        }
        let elements: usize = measurements
            .iter()
            .map(|m| m.emit.len() + m.frames[0].demod.len())
            .max()
            .unwrap_or(0);
        let mut drift = self
            .drift
            .as_ref()
            .map(|d| crate::perturb::DriftProcess::new(d, elements, seed));
        let mut by_time: Vec<usize> = (0..measurements.len()).collect();
        by_time.sort_by(|&a, &b| {
            measurements[a].frames[0]
                .start_s
                .total_cmp(&measurements[b].frames[0].start_s)
        });
        let mut out: Vec<Option<Measurement>> = vec![None; measurements.len()];
        for &i in &by_time {
            out[i] = Some(crate::perturb::perturbed(
                &measurements[i],
                drift.as_mut(),
                self.vibration.as_ref(),
                0.0,
                0.0,
            ));
        }
        Some(
            out.into_iter()
                .map(|m| m.expect("every measurement realised"))
                .collect(),
        )
    }

    /// Short description for file metadata and summaries.
    pub fn describe(&self) -> String {
        match self.measurements() {
            Ok(ms) => ms
                .iter()
                .map(Measurement::describe)
                .collect::<Vec<_>>()
                .join("; "),
            Err(e) => e.to_string(),
        }
    }
}
