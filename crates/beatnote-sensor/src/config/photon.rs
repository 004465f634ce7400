//! `[sensor.photon]`: the photon budget that turns frame units into electrons.

use std::f64::consts::PI;

use serde::Deserialize;

use super::SensorConfig;
use super::validate::positive;
use crate::error::{SensorConfigError, err};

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

impl SensorConfig {
    /// Electrons per frame unit of laser light: étendue · QE · λ/hc · 10^(−dB/10).
    pub fn electrons_per_unit(&self) -> Result<Option<f64>, SensorConfigError> {
        Ok(self
            .photon_budget()?
            .map(|(per_unit, attenuation)| per_unit * attenuation))
    }

    /// (electrons per frame unit without attenuation, the attenuation factor).
    pub(super) fn photon_budget(&self) -> Result<Option<(f64, f64)>, SensorConfigError> {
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
}
