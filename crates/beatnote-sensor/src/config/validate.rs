//! Checks of `[sensor]` that no single measurement owns: the shared fields, the
//! fields each sensor type accepts, the unwrapping mode, drift and vibration.

use super::{SensorConfig, SensorKind};
use crate::decode::Unwrap;
use crate::error::{SensorConfigError, err};
use crate::frames::Measurement;

/// `v` when positive and finite, else an error naming `field`.
pub(super) fn positive(
    field: impl Into<String>,
    v: f64,
    unit: &str,
) -> Result<f64, SensorConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(err(
            field,
            format!("{v} {unit} must be positive and finite"),
        ))
    }
}

/// The first of `fields` that is given (`true`), as an error with `message`: the
/// field belongs to the other sensor type.
fn only_for(fields: &[(&str, bool)], message: &str) -> Result<(), SensorConfigError> {
    match fields.iter().find(|(_, given)| *given) {
        Some((field, _)) => Err(err(*field, message)),
        None => Ok(()),
    }
}

impl SensorConfig {
    /// Checks every field; the error names the field and what would fix it.
    pub fn validate(&self) -> Result<(), SensorConfigError> {
        let ms = self.measurements()?;
        self.comb_lines_of(&ms).map(|_| ())
    }

    /// The fields every sensor type shares: range_min_m, amplitude_floor, harmonics,
    /// start_s.
    pub(super) fn check_shared_fields(&self) -> Result<(), SensorConfigError> {
        if !(self.range_min_m.is_finite() && self.range_min_m >= 0.0) {
            return Err(err(
                "range_min_m",
                format!("{} m must be ≥ 0", self.range_min_m),
            ));
        }
        if !(self.amplitude_floor.is_finite() && (0.0..1.0).contains(&self.amplitude_floor)) {
            return Err(err(
                "amplitude_floor",
                format!("{} must be a fraction in [0, 1)", self.amplitude_floor),
            ));
        }
        if self.harmonics == 0 || self.harmonics > 63 {
            return Err(err(
                "harmonics",
                format!("{} must be in 1..=63", self.harmonics),
            ));
        }
        if !self.start_s.is_finite() {
            return Err(err("start_s", "must be finite"));
        }
        Ok(())
    }

    /// Homodyne: none of the cascade's fields are given.
    pub(super) fn reject_cascade_fields(&self) -> Result<(), SensorConfigError> {
        only_for(
            &[
                ("emit", !self.emit.is_empty()),
                ("demod", !self.demod.is_empty()),
                ("capture", !self.capture.is_empty()),
            ],
            "only for type = \"cascade\"; a homodyne camera demodulates with its own waveform (its frequencies_hz are its sequence)",
        )?;
        only_for(
            &[
                ("frame_rate_hz", self.frame_rate_hz.is_some()),
                ("frames", self.frames.is_some()),
            ],
            "only for type = \"cascade\"; homodyne frames are set by phase_steps_deg",
        )
    }

    /// Cascade: none of the homodyne camera's fields are given.
    pub(super) fn reject_homodyne_fields(&self) -> Result<(), SensorConfigError> {
        only_for(
            &[
                ("waveform", self.waveform.is_some()),
                ("preset", self.preset.is_some()),
                ("frequencies_hz", !self.frequencies_hz.is_empty()),
                ("phase_steps_deg", !self.phase_steps_deg.is_empty()),
            ],
            "only for type = \"homodyne\"; a cascade is set by [[sensor.emit]] and [[sensor.demod]]",
        )?;
        only_for(
            &[("frame_period_s", self.frame_period_s.is_some())],
            "only for type = \"homodyne\"; cascade frame k starts at start_s + k / frame_rate_hz",
        )
    }

    /// The unwrapping mode fits the measurements `out` (coarsest first).
    pub(super) fn check_unwrap(&self, out: &[Measurement]) -> Result<(), SensorConfigError> {
        if self.unwrap == Unwrap::BeatComb && !self.capture.is_empty() {
            return Err(err(
                "unwrap",
                "\"beat_comb\" decodes the lines of one capture; with [[sensor.capture]] unwrap the captures with \"coarse_to_fine\" or \"synthetic\"",
            ));
        }
        if self.unwrap == Unwrap::BeatComb
            && (self.kind != SensorKind::Cascade || out[0].emit.len() < 2)
        {
            return Err(err(
                "unwrap",
                "\"beat_comb\" decodes several lines of one cascade capture: it needs type = \"cascade\" with at least two [[sensor.emit]] and two [[sensor.demod]] elements",
            ));
        }
        if self.unwrap == Unwrap::Synthetic && out.len() != 2 {
            return Err(err(
                "unwrap",
                format!(
                    "\"synthetic\" combines exactly two frequencies, not {}",
                    out.len()
                ),
            ));
        }
        if self.unwrap == Unwrap::Synthetic
            && (out[1].target_emit_hz - out[0].target_emit_hz).abs() < 1.0
        {
            return Err(err(
                "frequencies_hz",
                "the two frequencies must differ for a synthetic wavelength",
            ));
        }
        Ok(())
    }

    /// `[sensor.drift]` and `[sensor.vibration]`, when given.
    pub(super) fn check_perturbations(&self) -> Result<(), SensorConfigError> {
        if let Some(d) = &self.drift {
            for (field, v) in [
                ("drift.phase_jitter_rad", d.phase_jitter_rad),
                (
                    "drift.frequency_random_walk_hz2_per_s",
                    d.frequency_random_walk_hz2_per_s,
                ),
                ("drift.frequency_wander_hz", d.frequency_wander_hz),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(err(field, format!("{v} must be ≥ 0")));
                }
            }
            positive(
                "drift.frequency_wander_period_s",
                d.frequency_wander_period_s,
                "s",
            )?;
        }
        if let Some(v) = &self.vibration {
            positive("vibration.frequency_hz", v.frequency_hz, "Hz")?;
            let given = [
                v.amplitude_m.is_some(),
                v.velocity_rms_m_s.is_some(),
                v.iso2372_zone.is_some(),
            ];
            if given.iter().filter(|g| **g).count() != 1 {
                return Err(err(
                    "vibration",
                    "give exactly one of amplitude_m, velocity_rms_m_s, iso2372_zone",
                ));
            }
            if let Some(z) = &v.iso2372_zone
                && crate::perturb::iso2372_velocity_rms_m_s(z).is_none()
            {
                return Err(err(
                    "vibration.iso2372_zone",
                    format!("`{z}` is not one of \"A\", \"B\", \"C\", \"D\""),
                ));
            }
            for (field, x) in [
                ("vibration.amplitude_m", v.amplitude_m),
                ("vibration.velocity_rms_m_s", v.velocity_rms_m_s),
            ] {
                if let Some(x) = x
                    && !(x.is_finite() && x >= 0.0)
                {
                    return Err(err(field, format!("{x} must be ≥ 0")));
                }
            }
        }
        Ok(())
    }
}
