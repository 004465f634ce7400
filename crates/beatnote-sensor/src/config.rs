//! The `[sensor]` table of a scene file, as the user writes it, and its translation
//! into [`Measurement`]s.
//!
//! Deserialised by the scene crate (which owns file/line/column reporting) and checked
//! here; every error names its field (`emit[1].frequency_hz`) and the fix.

use std::f64::consts::PI;

use serde::Deserialize;

pub use crate::decode::Unwrap;
use crate::element::{Element, LINE_MERGE_HZ, Shape};
pub use crate::error::SensorConfigError;
use crate::error::err;
use crate::frames::{FrameSpec, Measurement};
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

/// The default comb keeps lines with at least this fraction of the all-plus line's
/// amplitude |Π G D| (weaker lines are noisy coarse steps: SPEC §12).
pub const COMB_AMPLITUDE_FLOOR: f64 = 0.01;

/// One line of a beat comb: signs s_k per element, the emitted frequency Σ s_k f_k
/// (positive: a line and its mirror are one line), its beat Σ s_k (f_emit − f_demod)
/// and its pair's magnitude Π |G_{s_k} D_{s_k}|.
#[derive(Debug, Clone, PartialEq)]
pub struct CombLine {
    pub signs: Vec<i8>,
    pub label: String,
    pub emit_hz: f64,
    pub beat_hz: f64,
    pub magnitude: f64,
}

impl CombLine {
    /// Path wavelength c / f, metres.
    pub fn wavelength_m(&self) -> f64 {
        crate::phase::C_M_PER_S / self.emit_hz
    }

    /// The beat is resolved: |β| in (0, F/2), at least F/N from every other pair
    /// reaching the detector (all harmonics, combos and signs) whose magnitude is above
    /// 1e-3 of this line's (SPEC §12).
    pub fn check(&self, m: &Measurement, table: &crate::frames::FrameTable) -> Result<(), String> {
        let beat = self.beat_hz.abs();
        let rate = m.frame_rate_hz.unwrap_or(0.0);
        if beat == 0.0 {
            return Err(format!(
                "line \"{}\" beats at 0 Hz: offset its demod elements so that their signed sum is not 0",
                self.label
            ));
        }
        if beat >= rate / 2.0 {
            return Err(format!(
                "line \"{}\" beats at {beat} Hz, at or above half the frame rate ({} Hz): raise frame_rate_hz above {} Hz or lower the demod offsets",
                self.label,
                rate / 2.0,
                2.0 * beat
            ));
        }
        if beat > m.detector_bandwidth_hz {
            return Err(format!(
                "line \"{}\" beats at {beat} Hz, outside the detector band of {} Hz",
                self.label, m.detector_bandwidth_hz
            ));
        }
        let resolution = rate / m.frames.len() as f64;
        for p in &table.pairs {
            let same_line = (p.emit_hz.abs() - self.emit_hz).abs() <= LINE_MERGE_HZ;
            if !same_line
                && (p.beat_hz.abs() - beat).abs() < resolution * (1.0 - 1e-9)
                && p.magnitude > 1e-3 * self.magnitude
            {
                return Err(format!(
                    "line \"{}\" ({} Hz, beat {beat} Hz) collides with the line emitted at {} Hz beating at {} Hz: their beats are closer than the frame resolution frame_rate_hz / frames = {resolution} Hz; choose other demod offsets or more frames (beatnote spectrum shows the comb)",
                    self.label,
                    self.emit_hz,
                    p.emit_hz.abs(),
                    p.beat_hz.abs()
                ));
            }
        }
        Ok(())
    }
}

/// "+-" → [1, −1] for `k` elements.
fn parse_signs(text: &str, k: usize) -> Result<Vec<i8>, String> {
    let signs: Vec<i8> = text
        .chars()
        .map(|c| match c {
            '+' => Ok(1),
            '-' | '−' => Ok(-1),
            '0' => Ok(0),
            other => Err(format!(
                "`{other}` in \"{text}\": use one of +, -, 0 per emit element"
            )),
        })
        .collect::<Result<_, _>>()?;
    if signs.len() != k {
        return Err(format!(
            "\"{text}\" has {} sign(s); this cascade has {k} emit elements, one sign each (e.g. \"{}\")",
            signs.len(),
            "+".repeat(k)
        ));
    }
    if signs.iter().all(|&s| s == 0) {
        return Err(format!("\"{text}\" selects no element"));
    }
    Ok(signs)
}

/// The comb line of `signs` on measurement `m` (canonical: positive emitted
/// frequency), with its pair's magnitude in `table` (`m.frame_table()`).
pub fn comb_line(m: &Measurement, table: &crate::frames::FrameTable, signs: &[i8]) -> CombLine {
    let demod = &m.frames[0].demod;
    let sum = |f: &dyn Fn(usize) -> f64| -> f64 {
        signs
            .iter()
            .enumerate()
            .map(|(k, &s)| s as f64 * f(k))
            .sum()
    };
    let mut emit_hz = sum(&|k| m.emit[k].frequency_hz);
    let mut beat_hz = sum(&|k| m.emit[k].frequency_hz - demod[k].frequency_hz);
    let mut signs = signs.to_vec();
    if emit_hz < 0.0 {
        emit_hz = -emit_hz;
        beat_hz = -beat_hz;
        signs.iter_mut().for_each(|s| *s = -*s);
    }
    let label: String = signs
        .iter()
        .map(|&s| match s {
            1 => '+',
            -1 => '-',
            _ => '0',
        })
        .collect();
    let magnitude = table
        .pairs_of(emit_hz, beat_hz)
        .fold(0.0f64, |x, p| x.max(p.magnitude));
    CombLine {
        signs,
        label,
        emit_hz,
        beat_hz,
        magnitude,
    }
}

/// `[sensor.photon]`: how much of the pixel's radiance becomes electrons.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhotonConfig {
    /// Laser wavelength, metres (photons per joule = λ / hc). Default 850 nm.
    #[serde(default = "default_wavelength")]
    pub wavelength_m: f64,
    /// Electrons per photon (default 0.5).
    #[serde(default = "default_qe")]
    pub quantum_efficiency: f64,
    /// Pixel pitch (square pixel), metres; with `f_number` gives the étendue
    /// pitch² · π / (4 N²).
    pub pixel_pitch_m: Option<f64>,
    pub f_number: Option<f64>,
    /// Or the étendue directly, m²·sr.
    pub collection_factor_m2_sr: Option<f64>,
    /// Extra attenuation of the laser's path, dB (paper Fig. 10 left).
    #[serde(default)]
    pub attenuation_db: f64,
}

impl PhotonConfig {
    /// Square pixels of `pixel_pitch_m` behind a lens of `f_number`, 850 nm, quantum
    /// efficiency 0.5, no attenuation (the budget of the paper's figures: 10 µm at f/2).
    pub fn lens(pixel_pitch_m: f64, f_number: f64) -> Self {
        Self {
            wavelength_m: default_wavelength(),
            quantum_efficiency: default_qe(),
            pixel_pitch_m: Some(pixel_pitch_m),
            f_number: Some(f_number),
            collection_factor_m2_sr: None,
            attenuation_db: 0.0,
        }
    }
}

fn default_wavelength() -> f64 {
    850e-9
}
fn default_qe() -> f64 {
    0.5
}

/// `[sensor.noise]`: every effect is off unless given.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseConfig {
    /// Poisson shot noise on each frame's electrons.
    #[serde(default)]
    pub shot: bool,
    /// Gaussian read noise, electrons rms per frame.
    #[serde(default)]
    pub read_noise_e: f64,
    /// Dark current, electrons per second.
    #[serde(default)]
    pub dark_current_e_per_s: f64,
    /// Ambient radiance at the laser wavelength (after the pixel's filter), W·m⁻²·sr⁻¹:
    /// adds a DC level (and its shot noise) through the demod chain's DC transmission.
    #[serde(default)]
    pub ambient_radiance_w_m2_sr: f64,
    /// ADC resolution; with `gain_e_per_dn`, frames are quantised to whole DN.
    pub adc_bits: Option<u32>,
    /// Conversion gain, electrons per DN (default 1).
    pub gain_e_per_dn: Option<f64>,
    /// Full-well capacity, electrons: a frame at or above it saturates the pixel.
    pub full_well_e: Option<f64>,
}

fn default_amplitude_floor() -> f64 {
    1e-6
}
fn default_harmonics() -> u32 {
    1
}

fn positive(field: impl Into<String>, v: f64, unit: &str) -> Result<f64, SensorConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(err(
            field,
            format!("{v} {unit} must be positive and finite"),
        ))
    }
}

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

    fn homodyne_defaults(&self) -> (Option<Waveform>, Vec<f64>, Vec<f64>) {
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

    /// The measurements this sensor takes, in unwrapping order (coarsest first).
    pub fn measurements(&self) -> Result<Vec<Measurement>, SensorConfigError> {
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
        for m in &out {
            m.check()?;
        }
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
        Ok(out)
    }

    fn homodyne_measurements(
        &self,
        bandwidth: f64,
        window_start_m: f64,
    ) -> Result<Vec<Measurement>, SensorConfigError> {
        for (field, given) in [
            ("emit", !self.emit.is_empty()),
            ("demod", !self.demod.is_empty()),
            ("capture", !self.capture.is_empty()),
        ] {
            if given {
                return Err(err(
                    field,
                    "only for type = \"cascade\"; a homodyne camera demodulates with its own waveform (its frequencies_hz are its sequence)",
                ));
            }
        }
        for (field, given) in [
            ("frame_rate_hz", self.frame_rate_hz.is_some()),
            ("frames", self.frames.is_some()),
        ] {
            if given {
                return Err(err(
                    field,
                    "only for type = \"cascade\"; homodyne frames are set by phase_steps_deg",
                ));
            }
        }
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
        for (field, given) in [
            ("waveform", self.waveform.is_some()),
            ("preset", self.preset.is_some()),
            ("frequencies_hz", !self.frequencies_hz.is_empty()),
            ("phase_steps_deg", !self.phase_steps_deg.is_empty()),
        ] {
            if given {
                return Err(err(
                    field,
                    "only for type = \"homodyne\"; a cascade is set by [[sensor.emit]] and [[sensor.demod]]",
                ));
            }
        }
        if self.frame_period_s.is_some() {
            return Err(err(
                "frame_period_s",
                "only for type = \"homodyne\"; cascade frame k starts at start_s + k / frame_rate_hz",
            ));
        }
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
    fn perturbed_measurements(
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

    /// The frame tables of every measurement, the unwrapping mode and the noise.
    pub fn model(&self) -> Result<crate::frames::SensorModel, SensorConfigError> {
        self.model_seeded(0)
    }

    /// As [`model`](Self::model), with drift and vibration realised from `seed`: the
    /// tables' frame coefficients are those actually recorded, their decode weights
    /// the nominal ones.
    pub fn model_seeded(&self, seed: u64) -> Result<crate::frames::SensorModel, SensorConfigError> {
        let measurements = self.measurements()?;
        let noise = self.noise_models(&measurements)?;
        let comb = self.comb_lines_of(&measurements)?;
        let actual_tables: Vec<Option<crate::frames::FrameTable>> =
            match self.perturbed_measurements(&measurements, seed) {
                Some(recorded) => recorded.iter().map(|m| Some(m.frame_table())).collect(),
                None => vec![None; measurements.len()],
            };
        let tables = measurements
            .iter()
            .zip(&actual_tables)
            .map(|(m, actual)| {
                let nominal = m.frame_table();
                match actual {
                    Some(actual) => nominal.with_actual_frames(actual),
                    None => nominal,
                }
            })
            .collect();
        let mut model = crate::frames::SensorModel::from_tables(tables, self.unwrap, noise);
        if !comb.is_empty() {
            // One capture; each line decodes its (actual) frames with its nominal filter.
            model.steps = comb
                .iter()
                .map(|line| {
                    let nominal = measurements[0].frame_table_for(line.emit_hz, line.beat_hz);
                    crate::frames::DecodeStep {
                        capture: 0,
                        table: match &actual_tables[0] {
                            Some(actual) => nominal.with_actual_frames(actual),
                            None => nominal,
                        },
                        label: line.label.clone(),
                    }
                })
                .collect();
        }
        Ok(model)
    }

    /// `unwrap = "beat_comb"`: the comb lines decoded from the one capture, longest
    /// wavelength first (SPEC §12); empty for every other unwrapping mode.
    pub fn comb_lines_of(&self, ms: &[Measurement]) -> Result<Vec<CombLine>, SensorConfigError> {
        if self.unwrap != Unwrap::BeatComb {
            if self.comb_lines.is_some() {
                return Err(err("comb_lines", "only with unwrap = \"beat_comb\""));
            }
            return Ok(Vec::new());
        }
        let m = &ms[0];
        let k = m.emit.len();
        let table = m.frame_table();
        let all_plus = comb_line(m, &table, &vec![1; k]);
        let mut lines = match &self.comb_lines {
            Some(given) => {
                if given.len() < 2 {
                    return Err(err(
                        "comb_lines",
                        "a beat comb decodes at least two lines, e.g. [\"+-\", \"++\"]",
                    ));
                }
                let mut out: Vec<CombLine> = Vec::new();
                for (i, text) in given.iter().enumerate() {
                    let field = format!("comb_lines[{i}]");
                    let signs = parse_signs(text, k).map_err(|e| err(&field, e))?;
                    let line = comb_line(m, &table, &signs);
                    if line.emit_hz == 0.0 {
                        return Err(err(
                            &field,
                            format!("\"{text}\" emits at 0 Hz: it carries no phase"),
                        ));
                    }
                    if let Some(other) = out
                        .iter()
                        .find(|o| (o.emit_hz - line.emit_hz).abs() <= LINE_MERGE_HZ)
                    {
                        return Err(err(
                            &field,
                            format!(
                                "\"{text}\" is the line \"{}\" again ({} Hz)",
                                other.label, line.emit_hz
                            ),
                        ));
                    }
                    line.check(m, &table).map_err(|e| err(&field, e))?;
                    if line.magnitude == 0.0 {
                        return Err(err(&field, format!("\"{text}\" has no power")));
                    }
                    out.push(line);
                }
                out
            }
            None => {
                let mut out: Vec<CombLine> = Vec::new();
                for code in 1..3usize.pow(k as u32) {
                    let signs: Vec<i8> = (0..k)
                        .map(|e| ((code / 3usize.pow(e as u32)) % 3) as i8 - 1)
                        .collect();
                    let line = comb_line(m, &table, &signs);
                    // Each line once (s and −s are one line), none at 0 Hz.
                    if line.emit_hz <= 0.0
                        || out
                            .iter()
                            .any(|o| (o.emit_hz - line.emit_hz).abs() <= LINE_MERGE_HZ)
                        || line.magnitude < COMB_AMPLITUDE_FLOOR * all_plus.magnitude
                        || line.check(m, &table).is_err()
                    {
                        continue;
                    }
                    out.push(line);
                }
                if out.len() < 2 {
                    return Err(err(
                        "comb_lines",
                        format!(
                            "only {} line(s) of this cascade have a resolved beat and at least {} of the all-plus line's amplitude: choose demod offsets whose signed sums differ by at least frame_rate_hz / frames, or list comb_lines",
                            out.len(),
                            COMB_AMPLITUDE_FLOOR
                        ),
                    ));
                }
                out
            }
        };
        lines.sort_by(|a, b| a.emit_hz.total_cmp(&b.emit_hz));
        Ok(lines)
    }

    /// Electrons per frame unit of laser light: étendue · QE · λ/hc · 10^(−dB/10).
    pub fn electrons_per_unit(&self) -> Result<Option<f64>, SensorConfigError> {
        Ok(self
            .photon_budget()?
            .map(|(per_unit, attenuation)| per_unit * attenuation))
    }

    /// (electrons per frame unit without attenuation, the attenuation factor).
    fn photon_budget(&self) -> Result<Option<(f64, f64)>, SensorConfigError> {
        let Some(p) = &self.photon else {
            return Ok(None);
        };
        positive("photon.wavelength_m", p.wavelength_m, "m")?;
        if !(p.quantum_efficiency > 0.0 && p.quantum_efficiency <= 1.0) {
            return Err(err(
                "photon.quantum_efficiency",
                format!("{} must be in (0, 1]", p.quantum_efficiency),
            ));
        }
        if !(p.attenuation_db.is_finite() && p.attenuation_db >= 0.0) {
            return Err(err(
                "photon.attenuation_db",
                format!("{} dB must be ≥ 0", p.attenuation_db),
            ));
        }
        let etendue = match (p.collection_factor_m2_sr, p.pixel_pitch_m, p.f_number) {
            (Some(g), None, None) => positive("photon.collection_factor_m2_sr", g, "m²·sr")?,
            (None, Some(pitch), Some(n)) => {
                let pitch = positive("photon.pixel_pitch_m", pitch, "m")?;
                let n = positive("photon.f_number", n, "")?;
                pitch * pitch * PI / (4.0 * n * n)
            }
            _ => {
                return Err(err(
                    "photon",
                    "give either collection_factor_m2_sr, or both pixel_pitch_m and f_number",
                ));
            }
        };
        let per_unit = etendue * p.quantum_efficiency * p.wavelength_m / crate::noise::HC_J_M;
        Ok(Some((per_unit, 10f64.powf(-p.attenuation_db / 10.0))))
    }

    fn noise_models(
        &self,
        ms: &[Measurement],
    ) -> Result<Option<Vec<crate::noise::NoiseModel>>, SensorConfigError> {
        let budget = self.photon_budget()?;
        let Some(n) = &self.noise else {
            return Ok(None);
        };
        let (per_unit, attenuation) = budget.ok_or_else(|| {
            err(
                "noise",
                "needs [sensor.photon] to turn frames into electrons",
            )
        })?;
        for (field, v) in [
            ("noise.read_noise_e", n.read_noise_e),
            ("noise.dark_current_e_per_s", n.dark_current_e_per_s),
            ("noise.ambient_radiance_w_m2_sr", n.ambient_radiance_w_m2_sr),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(err(field, format!("{v} must be ≥ 0")));
            }
        }
        let adc = match (n.adc_bits, n.gain_e_per_dn) {
            (Some(bits), gain) => {
                if !(1..=32).contains(&bits) {
                    return Err(err("noise.adc_bits", format!("{bits} must be in 1..=32")));
                }
                Some((
                    bits,
                    positive("noise.gain_e_per_dn", gain.unwrap_or(1.0), "e⁻/DN")?,
                ))
            }
            (None, Some(_)) => return Err(err("noise.gain_e_per_dn", "only with adc_bits")),
            (None, None) => None,
        };
        let full_well_e = n
            .full_well_e
            .map(|w| positive("noise.full_well_e", w, "e⁻"))
            .transpose()?;
        Ok(Some(
            ms.iter()
                .map(|m| crate::noise::NoiseModel {
                    // The attenuator sits in the laser's path; ambient light bypasses it.
                    electrons_per_unit: per_unit * attenuation,
                    offset_e: m
                        .frames
                        .iter()
                        .map(|f| {
                            n.ambient_radiance_w_m2_sr * per_unit * m.demod_dc_transmission(f)
                                + n.dark_current_e_per_s * f.exposure_s
                        })
                        .collect(),
                    shot: n.shot,
                    read_noise_e: n.read_noise_e,
                    adc,
                    full_well_e,
                })
                .collect(),
        ))
    }

    /// Checks every field; the error names the field and what would fix it.
    pub fn validate(&self) -> Result<(), SensorConfigError> {
        let ms = self.measurements()?;
        self.comb_lines_of(&ms).map(|_| ())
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

impl ElementConfig {
    fn element(&self, field: &str) -> Result<Element, SensorConfigError> {
        let f = |name: &str| format!("{field}.{name}");
        let frequency_hz = positive(f("frequency_hz"), self.frequency_hz, "Hz")?;
        if let Some(b) = self.bandwidth_hz {
            positive(f("bandwidth_hz"), b, "Hz")?;
            if frequency_hz > b {
                return Err(err(
                    f("frequency_hz"),
                    format!("{frequency_hz} Hz is above this element's bandwidth_hz = {b} Hz"),
                ));
            }
        }
        if !self.phase_deg.is_finite() {
            return Err(err(f("phase_deg"), "must be finite"));
        }
        let unused = |name: &str, given: bool| -> Result<(), SensorConfigError> {
            if given {
                Err(err(
                    f(name),
                    format!("does not apply to kind {:?}", self.kind),
                ))
            } else {
                Ok(())
            }
        };
        let fraction = |name: &str, v: f64, lo_open: bool| -> Result<f64, SensorConfigError> {
            let ok = v.is_finite() && v <= 1.0 && if lo_open { v > 0.0 } else { v >= 0.0 };
            if ok {
                Ok(v)
            } else {
                Err(err(f(name), format!("{v} must be a fraction in (0, 1]")))
            }
        };
        let shape = match self.kind {
            ElementKind::Sine => {
                for (n, g) in [
                    ("duty", self.duty.is_some()),
                    ("rise", self.rise.is_some()),
                    ("samples", self.samples.is_some()),
                    ("modulation_depth_rad", self.modulation_depth_rad.is_some()),
                    ("bias_rad", self.bias_rad.is_some()),
                ] {
                    unused(n, g)?;
                }
                Shape::Sine {
                    depth: fraction("depth", self.depth.unwrap_or(1.0), false)?,
                }
            }
            ElementKind::Square | ElementKind::Trapezoid => {
                for (n, g) in [
                    ("depth", self.depth.is_some()),
                    ("samples", self.samples.is_some()),
                    ("modulation_depth_rad", self.modulation_depth_rad.is_some()),
                    ("bias_rad", self.bias_rad.is_some()),
                ] {
                    unused(n, g)?;
                }
                let duty = fraction("duty", self.duty.unwrap_or(0.5), true)?;
                if self.kind == ElementKind::Square {
                    unused("rise", self.rise.is_some())?;
                    Shape::Square { duty }
                } else {
                    let rise = fraction("rise", self.rise.unwrap_or(0.1), true)?;
                    if duty + rise > 1.0 || rise > duty {
                        return Err(err(
                            f("rise"),
                            format!("rise {rise} must be ≤ duty {duty} and duty + rise ≤ 1"),
                        ));
                    }
                    Shape::Trapezoid { duty, rise }
                }
            }
            ElementKind::Triangle => {
                for (n, g) in [
                    ("depth", self.depth.is_some()),
                    ("duty", self.duty.is_some()),
                    ("rise", self.rise.is_some()),
                    ("samples", self.samples.is_some()),
                    ("modulation_depth_rad", self.modulation_depth_rad.is_some()),
                    ("bias_rad", self.bias_rad.is_some()),
                ] {
                    unused(n, g)?;
                }
                Shape::Triangle
            }
            ElementKind::MachZehnder => {
                for (n, g) in [
                    ("depth", self.depth.is_some()),
                    ("duty", self.duty.is_some()),
                    ("rise", self.rise.is_some()),
                    ("samples", self.samples.is_some()),
                ] {
                    unused(n, g)?;
                }
                let depth_rad = self.modulation_depth_rad.unwrap_or(1.0);
                if !(depth_rad.is_finite() && (0.0..=50.0).contains(&depth_rad)) {
                    return Err(err(
                        f("modulation_depth_rad"),
                        format!("{depth_rad} rad must be in [0, 50]"),
                    ));
                }
                let bias_rad = self.bias_rad.unwrap_or(PI / 2.0);
                if !bias_rad.is_finite() {
                    return Err(err(f("bias_rad"), "must be finite"));
                }
                Shape::MachZehnder {
                    depth_rad,
                    bias_rad,
                }
            }
            ElementKind::Samples => {
                for (n, g) in [
                    ("depth", self.depth.is_some()),
                    ("duty", self.duty.is_some()),
                    ("rise", self.rise.is_some()),
                    ("modulation_depth_rad", self.modulation_depth_rad.is_some()),
                    ("bias_rad", self.bias_rad.is_some()),
                ] {
                    unused(n, g)?;
                }
                let s = self
                    .samples
                    .as_ref()
                    .ok_or_else(|| err(f("samples"), "required for kind = \"samples\""))?;
                if s.len() < 2
                    || s.iter()
                        .any(|v| !(v.is_finite() && (0.0..=1.0).contains(v)))
                {
                    return Err(err(f("samples"), "needs ≥ 2 transmissions, each in [0, 1]"));
                }
                Shape::Samples(s.clone().into())
            }
        };
        Ok(Element {
            shape,
            frequency_hz,
            phase_rad: self.phase_deg.to_radians(),
        })
    }
}
