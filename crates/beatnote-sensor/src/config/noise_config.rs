//! `[sensor.noise]`: which noise effects are on, and their per-measurement models.

use serde::Deserialize;

use super::SensorConfig;
use super::validate::positive;
use crate::error::{SensorConfigError, err};
use crate::frames::Measurement;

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

impl SensorConfig {
    pub(super) fn noise_models(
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
}
