//! `[[sensor.emit]]` / `[[sensor.demod]]` → [`Element`]: each kind's fields checked
//! and turned into its shape.

use std::f64::consts::PI;

use super::validate::positive;
use super::{ElementConfig, ElementKind};
use crate::element::{Element, Shape};
use crate::error::{SensorConfigError, err};

impl ElementConfig {
    pub(super) fn element(&self, field: &str) -> Result<Element, SensorConfigError> {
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
        // Every optional field, in the order a misplaced one is reported; each kind
        // rejects those it does not take (a square wave rejects `rise` after checking duty).
        let takes: &[&str] = match self.kind {
            ElementKind::Sine => &["depth"],
            ElementKind::Square | ElementKind::Trapezoid => &["duty", "rise"],
            ElementKind::Triangle => &[],
            ElementKind::MachZehnder => &["modulation_depth_rad", "bias_rad"],
            ElementKind::Samples => &["samples"],
        };
        for (n, g) in [
            ("depth", self.depth.is_some()),
            ("duty", self.duty.is_some()),
            ("rise", self.rise.is_some()),
            ("samples", self.samples.is_some()),
            ("modulation_depth_rad", self.modulation_depth_rad.is_some()),
            ("bias_rad", self.bias_rad.is_some()),
        ] {
            if !takes.contains(&n) {
                unused(n, g)?;
            }
        }
        let shape = match self.kind {
            ElementKind::Sine => Shape::Sine {
                depth: fraction("depth", self.depth.unwrap_or(1.0), false)?,
            },
            ElementKind::Square | ElementKind::Trapezoid => {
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
            ElementKind::Triangle => Shape::Triangle,
            ElementKind::MachZehnder => {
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
