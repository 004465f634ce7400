//! `[sensor]`: checked by `beatnote-sensor`, its errors located in the scene file here.

use beatnote_sensor::SensorConfig;
use toml::Spanned;

use super::Context;
use crate::error::SceneError;

impl Context<'_> {
    /// Validates the sensor and reports at the offending key's value when it is written,
    /// else at the `[sensor]` table (a defaulted field).
    pub(super) fn sensor(&self, raw: Spanned<SensorConfig>) -> Result<SensorConfig, SceneError> {
        let span = raw.span();
        let sensor = raw.into_inner();
        if let Err(e) = sensor.validate() {
            // The field is a path below `sensor`: `frame_rate_hz`, `emit[1].duty`.
            let mut node = self.doc.get("sensor");
            for part in e.field.split('.') {
                let (key, index) = match part.split_once('[') {
                    Some((k, rest)) => (k, rest.trim_end_matches(']').parse::<usize>().ok()),
                    None => (part, None),
                };
                node = node.and_then(|n| n.get_ref().get(key));
                if let Some(i) = index {
                    node = node
                        .and_then(|n| n.get_ref().as_array())
                        .and_then(|a| a.get(i));
                }
            }
            let span = node.map_or(span, Spanned::span);
            return Err(self.invalid(span, format!("sensor.{}", e.field), e.message));
        }
        Ok(sensor)
    }
}
