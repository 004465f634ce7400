//! Environment effects that act on every pixel alike (SPEC §7): frequency drift and
//! phase jitter of each modulating element, and vibration of the path. They change
//! the frames the camera records, never the decoder, which only knows the nominal
//! configuration (`FrameTable::with_actual_frames`).

use std::f64::consts::{PI, TAU};

use serde::Deserialize;

use crate::frames::{Measurement, Vibration};
use crate::noise::gaussian;
use crate::random::{pcg4d, to_unit};

/// `[sensor.drift]`: applied independently to every element (emit and demod).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriftConfig {
    /// White phase jitter, rad rms per frame.
    #[serde(default)]
    pub phase_jitter_rad: f64,
    /// Frequency random walk: the frequency's variance grows by this much per second, Hz²/s.
    #[serde(default)]
    pub frequency_random_walk_hz2_per_s: f64,
    /// Slow sinusoidal frequency wander: amplitude, Hz ...
    #[serde(default)]
    pub frequency_wander_hz: f64,
    /// ... and its period, s (default 600).
    #[serde(default = "default_wander_period")]
    pub frequency_wander_period_s: f64,
}

fn default_wander_period() -> f64 {
    600.0
}

impl Default for DriftConfig {
    fn default() -> Self {
        Self {
            phase_jitter_rad: 0.0,
            frequency_random_walk_hz2_per_s: 0.0,
            frequency_wander_hz: 0.0,
            frequency_wander_period_s: default_wander_period(),
        }
    }
}

/// `[sensor.vibration]`: sinusoidal displacement of the target along the view, given
/// as an amplitude, an rms velocity, or an ISO 2372 zone ("A" … "D", machine class I).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VibrationConfig {
    pub frequency_hz: f64,
    pub amplitude_m: Option<f64>,
    pub velocity_rms_m_s: Option<f64>,
    pub iso2372_zone: Option<String>,
}

/// ISO 2372 zone boundaries (machine class I): velocity rms, m/s. A zone stands for
/// its upper bound; D (beyond "maximum tolerable") for twice C's.
pub fn iso2372_velocity_rms_m_s(zone: &str) -> Option<f64> {
    match zone {
        "A" => Some(0.71e-3),
        "B" => Some(1.8e-3),
        "C" => Some(4.5e-3),
        "D" => Some(9.0e-3),
        _ => None,
    }
}

/// The state of every element's drift, advanced through time.
#[derive(Debug, Clone)]
pub struct DriftProcess {
    config: DriftConfig,
    seed: [u32; 2],
    /// Per element (emit elements first, then demod): frequency offset (Hz) and
    /// accumulated phase (rad).
    state: Vec<(f64, f64)>,
    time_s: f64,
    step: u32,
}

impl DriftProcess {
    pub fn new(config: &DriftConfig, elements: usize, seed: u64) -> Self {
        Self {
            config: config.clone(),
            seed: crate::random::seed_words(seed),
            state: vec![(0.0, 0.0); elements],
            time_s: 0.0,
            step: 0,
        }
    }

    fn normal(&self, element: usize, dim: u32) -> f64 {
        let h = pcg4d([
            element as u32,
            self.step,
            dim ^ 0x6472_6966 ^ self.seed[1],
            self.seed[0],
        ]);
        gaussian(to_unit(h[0]), to_unit(h[1])) as f64
    }

    /// Moves to time `t` (≥ now) and returns every element's phase error there.
    pub fn phases_at(&mut self, t: f64) -> Vec<f64> {
        let dt = (t - self.time_s).max(0.0);
        let c = &self.config;
        for e in 0..self.state.len() {
            let walk = (c.frequency_random_walk_hz2_per_s * dt).sqrt() * self.normal(e, 0);
            let (f, phase) = self.state[e];
            let f_next = f + walk;
            // Trapezoidal phase of the walk plus the exact integral of the wander.
            let wander = |t: f64| {
                if c.frequency_wander_hz == 0.0 {
                    0.0
                } else {
                    -c.frequency_wander_hz * c.frequency_wander_period_s / TAU
                        * (TAU * t / c.frequency_wander_period_s + e as f64).cos()
                }
            };
            let phase_next =
                phase + TAU * (0.5 * (f + f_next) * dt + wander(t) - wander(self.time_s));
            self.state[e] = (f_next, phase_next);
        }
        self.time_s = t;
        self.step += 1;
        (0..self.state.len())
            .map(|e| self.state[e].1 + c.phase_jitter_rad * self.normal(e, 1))
            .collect()
    }
}

impl VibrationConfig {
    /// Path amplitude (m): twice the target's displacement amplitude along the view.
    pub fn path_amplitude_m(&self) -> f64 {
        let displacement = match (
            self.amplitude_m,
            self.velocity_rms_m_s,
            self.iso2372_zone.as_deref(),
        ) {
            (Some(a), _, _) => a,
            (None, Some(v), _) => v * 2f64.sqrt() / (TAU * self.frequency_hz),
            (None, None, Some(z)) => {
                iso2372_velocity_rms_m_s(z).unwrap_or(0.0) * 2f64.sqrt() / (TAU * self.frequency_hz)
            }
            _ => 0.0,
        };
        2.0 * displacement
    }
}

/// The measurement as actually recorded starting at `t0`: drifted element phases and
/// a vibrating path. `drift` advances with every call, so successive calls give a
/// time series.
pub fn perturbed(
    m: &Measurement,
    drift: Option<&mut DriftProcess>,
    vibration: Option<&VibrationConfig>,
    t0: f64,
    vib_phase_rad: f64,
) -> Measurement {
    let mut out = m.clone();
    let n_emit = m.emit.len();
    let mut drift = drift;
    for frame in &mut out.frames {
        frame.start_s += t0;
        if let Some(d) = drift.as_deref_mut() {
            let phases = d.phases_at(frame.start_s + frame.exposure_s / 2.0);
            frame.emit_phase_rad = phases[..n_emit].to_vec();
            for (e, p) in frame.demod.iter_mut().zip(&phases[n_emit..]) {
                e.phase_rad += p;
            }
        }
        if let Some(v) = vibration {
            frame.vibration = Some(Vibration {
                path_amplitude_m: v.path_amplitude_m(),
                frequency_hz: v.frequency_hz,
                phase_rad: vib_phase_rad,
            });
        }
    }
    let _ = PI;
    out
}
