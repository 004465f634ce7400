//! The `[sensor]` table of a scene file, as the user writes it.
//!
//! Deserialised by the scene crate (which owns file/line/column reporting) and checked
//! here by [`SensorConfig::validate`], which names the offending field.

use serde::Deserialize;

/// Kind of ToF sensor. Only homodyne (Kinect-like) cameras exist so far; the GHz cascade
/// grows from the same line-spectrum model (see `model.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorKind {
    Homodyne,
}

/// Waveform of the light modulation and of the demodulation reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Waveform {
    /// g = ½(1 + cos(ωt + θ)): a pure tone, no cyclic error.
    Sine,
    /// 50 % duty square wave (Kinect-style): odd harmonics alias into the decode.
    Square,
}

fn default_phase_steps_deg() -> Vec<f64> {
    vec![0.0, 90.0, 180.0, 270.0]
}
fn default_exposure_s() -> f64 {
    1e-3
}
fn default_amplitude_floor() -> f64 {
    1e-6
}
fn default_harmonics() -> u32 {
    1
}

/// `[sensor]` in a scene file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    #[serde(rename = "type")]
    pub kind: SensorKind,
    /// Waveform of both the emitter and the pixel's demodulation reference.
    pub waveform: Waveform,
    /// Modulation frequencies in Hz; the first one gives the reported depth, several
    /// are unwrapped coarse-to-fine (issue: cascade/unwrapping).
    pub frequencies_hz: Vec<f64>,
    /// Demodulation phase steps ψ_k in degrees, one frame each (4-bucket by default).
    #[serde(default = "default_phase_steps_deg")]
    pub phase_steps_deg: Vec<f64>,
    /// Exposure of one frame in seconds (scales the frames, not the decoded phase).
    #[serde(default = "default_exposure_s")]
    pub exposure_s: f64,
    /// Start of the unambiguous window as a radial distance in metres: a single
    /// frequency decodes to path lengths in [2·range_min_m, 2·range_min_m + c/f).
    #[serde(default)]
    pub range_min_m: f64,
    /// Pixels whose demodulated amplitude is below this fraction of the image's
    /// largest amplitude are flagged invalid.
    #[serde(default = "default_amplitude_floor")]
    pub amplitude_floor: f64,
    /// Highest harmonic order H kept in each element's Fourier series.
    #[serde(default = "default_harmonics")]
    pub harmonics: u32,
}

/// A sensor setting that cannot be simulated, with the field that is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("sensor.{field}: {message}")]
pub struct SensorConfigError {
    pub field: &'static str,
    pub message: String,
}

fn err(field: &'static str, message: impl Into<String>) -> SensorConfigError {
    SensorConfigError {
        field,
        message: message.into(),
    }
}

impl SensorConfig {
    /// A 4-bucket homodyne camera at one frequency: the slice's default sensor.
    pub fn homodyne(waveform: Waveform, frequency_hz: f64) -> Self {
        Self {
            kind: SensorKind::Homodyne,
            waveform,
            frequencies_hz: vec![frequency_hz],
            phase_steps_deg: default_phase_steps_deg(),
            exposure_s: default_exposure_s(),
            range_min_m: 0.0,
            amplitude_floor: default_amplitude_floor(),
            harmonics: default_harmonics(),
        }
    }

    /// Checks every field; the error names the field and what would fix it.
    pub fn validate(&self) -> Result<(), SensorConfigError> {
        if self.frequencies_hz.is_empty() {
            return Err(err(
                "frequencies_hz",
                "needs at least one frequency, e.g. [30e6]",
            ));
        }
        for &f in &self.frequencies_hz {
            if !(f.is_finite() && f > 0.0) {
                return Err(err(
                    "frequencies_hz",
                    format!("{f} Hz is not a positive finite frequency"),
                ));
            }
        }
        if self.frequencies_hz.len() > 1 {
            return Err(err(
                "frequencies_hz",
                "multi-frequency unwrapping is not implemented yet; give one frequency",
            ));
        }
        if self.phase_steps_deg.len() < 3 {
            return Err(err(
                "phase_steps_deg",
                format!(
                    "{} phase steps cannot determine offset, amplitude and phase; give at least 3 (e.g. [0, 90, 180, 270])",
                    self.phase_steps_deg.len()
                ),
            ));
        }
        if self.phase_steps_deg.iter().any(|p| !p.is_finite()) {
            return Err(err("phase_steps_deg", "phase steps must be finite degrees"));
        }
        if !(self.exposure_s.is_finite() && self.exposure_s > 0.0) {
            return Err(err(
                "exposure_s",
                format!("{} s must be positive", self.exposure_s),
            ));
        }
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
        Ok(())
    }
}
