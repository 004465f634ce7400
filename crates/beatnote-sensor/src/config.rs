//! The `[sensor]` table of a scene file, as the user writes it, and its translation
//! into [`Measurement`](crate::frames::Measurement)s.
//!
//! Deserialised by the scene crate (which owns file/line/column reporting) and checked
//! here; every error names its field (`emit[1].frequency_hz`) and the fix.
//!
//! This file holds the plain data types; what `SensorConfig` does with them is split
//! by responsibility into the submodules: `presets`, `measurements`, `model`,
//! `validate`, `element_config`, `comb`, `photon` and `noise_config`.

use serde::Deserialize;

mod comb;
mod element_config;
mod measurements;
mod model;
mod noise_config;
mod photon;
mod presets;
mod validate;

pub use comb::{COMB_AMPLITUDE_FLOOR, CombLine, comb_line};
pub use noise_config::NoiseConfig;
pub use photon::PhotonConfig;

pub use crate::decode::Unwrap;
pub use crate::error::SensorConfigError;
pub use crate::perturb::{DriftConfig, VibrationConfig};

/// Kind of ToF sensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorKind {
    /// Kinect-like: the pixel demodulates with the emitter's own waveform, stepped in phase.
    Homodyne,
    /// Kadambi & Raskar: Mach–Zehnder chains before and after the scene, heterodyned to a
    /// Hz-level beat note sampled by a slow camera (paper §IV–V).
    Cascade,
}

/// Waveform of a homodyne camera's emitter and reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Waveform {
    /// A pure tone: no cyclic error.
    Sine,
    /// 50 % duty square wave (Kinect-style): odd harmonics alias into the decode.
    Square,
    Triangle,
}

/// Homodyne presets; explicit fields override them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// SwissRanger-like: 30 MHz, sine, 4 taps (0/90/180/270°).
    Swissranger,
    /// Kinect-v2-like: square waves at 120, 80 and 16 MHz, three phase steps each
    /// (0/120/240°), unwrapped coarse-to-fine from 16 MHz (unambiguous to 9.37 m).
    KinectV2,
}

/// Kind of a modulating element of a cascade.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ElementKind {
    Sine,
    Square,
    Triangle,
    Trapezoid,
    MachZehnder,
    Samples,
}

/// One `[[sensor.emit]]` / `[[sensor.demod]]` element.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElementConfig {
    pub kind: ElementKind,
    pub frequency_hz: f64,
    /// θ of the element, degrees.
    #[serde(default)]
    pub phase_deg: f64,
    /// Sine: modulation depth m in [0, 1] (default 1).
    pub depth: Option<f64>,
    /// Square / trapezoid: fraction of the period that is on (default 0.5).
    pub duty: Option<f64>,
    /// Trapezoid: fraction of the period each edge takes (default 0.1).
    pub rise: Option<f64>,
    /// Mach–Zehnder: modulation depth η = πV₀/V_π in radians (default 1, as in the paper).
    pub modulation_depth_rad: Option<f64>,
    /// Mach–Zehnder: bias phase φ_b = πV_b/V_π in radians (default π/2, quadrature).
    pub bias_rad: Option<f64>,
    /// Samples: one period of the transmission, equally spaced from phase 0.
    pub samples: Option<Vec<f64>>,
    /// Highest frequency the element can be driven at, Hz (checked when given).
    pub bandwidth_hz: Option<f64>,
}

/// One `[[sensor.capture]]` of a cascade taking several captures in sequence; what it
/// omits is `[sensor]`'s.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaptureConfig {
    /// `[[sensor.capture.emit]]`: this capture's modulators before the scene.
    #[serde(default)]
    pub emit: Vec<ElementConfig>,
    /// `[[sensor.capture.demod]]`: this capture's modulators after it.
    #[serde(default)]
    pub demod: Vec<ElementConfig>,
    pub frame_rate_hz: Option<f64>,
    pub frames: Option<u32>,
    pub exposure_s: Option<f64>,
}

/// `[sensor]` in a scene file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    #[serde(rename = "type")]
    pub kind: SensorKind,
    /// Homodyne: preset defaults for waveform, frequencies and phase steps.
    pub preset: Option<Preset>,
    /// Homodyne: waveform of both the emitter and the pixel's reference.
    pub waveform: Option<Waveform>,
    /// Homodyne: modulation frequencies, one measurement each, unwrapped together.
    #[serde(default)]
    pub frequencies_hz: Vec<f64>,
    /// Homodyne: demodulation phase steps ψ_k in degrees, one frame each.
    #[serde(default)]
    pub phase_steps_deg: Vec<f64>,
    /// Cascade: the modulators before the scene, in series.
    #[serde(default)]
    pub emit: Vec<ElementConfig>,
    /// Cascade: the modulators after the scene (the receive side), in series.
    #[serde(default)]
    pub demod: Vec<ElementConfig>,
    /// Cascade: captures taken one after the other, each with its own chains, frame
    /// rate and frame count (defaults: the fields above), unwrapped together as homodyne
    /// frequencies are. Capture i starts when capture i − 1's last frame period ends.
    #[serde(default)]
    pub capture: Vec<CaptureConfig>,
    /// Cascade: camera frame rate F, Hz; frame k starts at start_s + k/F.
    pub frame_rate_hz: Option<f64>,
    /// Cascade: number of frames N (default 4).
    pub frames: Option<u32>,
    /// Time of the first frame, seconds (default 0).
    #[serde(default)]
    pub start_s: f64,
    /// Exposure of one frame, seconds (cascade default 1/F, homodyne default 1e-3).
    pub exposure_s: Option<f64>,
    /// Homodyne: time from one frame's start to the next, seconds (default: the
    /// exposure). Taps are taken in order, frequency after frequency: frame k of
    /// frequency i starts at start_s + (i·taps + k)·frame_period_s. Only a scene in
    /// motion sees the difference.
    pub frame_period_s: Option<f64>,
    /// Lines whose beat |ν + μ| exceeds this average out on the detector (default 1 kHz).
    pub detector_bandwidth_hz: Option<f64>,
    /// Start of the unambiguous window as a radial distance in metres: the coarsest
    /// measurement decodes to paths in [2·range_min_m, 2·range_min_m + λ).
    #[serde(default)]
    pub range_min_m: f64,
    /// Pixels whose amplitude is below this fraction of the image's largest are invalid.
    #[serde(default = "default_amplitude_floor")]
    pub amplitude_floor: f64,
    /// Highest harmonic order H kept in each element's Fourier series (default 1).
    #[serde(default = "default_harmonics")]
    pub harmonics: u32,
    #[serde(default)]
    pub unwrap: Unwrap,
    /// `unwrap = "beat_comb"`: the lines to decode, one sign character per emit element
    /// in order (`+`, `-`, `0`), e.g. `["+-", "++"]` for Ω₁ − Ω₂ then Ω₁ + Ω₂. Default:
    /// every line whose beat is resolved and whose amplitude is at least
    /// [`COMB_AMPLITUDE_FLOOR`] of the all-plus line's.
    pub comb_lines: Option<Vec<String>>,
    /// Photon budget: turns frames into electrons (needed by every noise effect).
    pub photon: Option<PhotonConfig>,
    /// Noise effects, each off unless given.
    pub noise: Option<NoiseConfig>,
    /// Frequency drift and phase jitter of every modulating element.
    pub drift: Option<DriftConfig>,
    /// Vibration of the target along the line of sight.
    pub vibration: Option<VibrationConfig>,
}

fn default_amplitude_floor() -> f64 {
    1e-6
}
fn default_harmonics() -> u32 {
    1
}
