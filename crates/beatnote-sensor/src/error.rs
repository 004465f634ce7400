//! The error every sensor setting reports: the field below `sensor` and what is wrong.
//! Its own module so that the modules validating settings (`config`, `frames`) share it
//! without importing each other.

/// A sensor setting that cannot be simulated, with the field that is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("sensor.{field}: {message}")]
pub struct SensorConfigError {
    /// Path below `sensor`, e.g. `frame_rate_hz` or `emit[1].frequency_hz`.
    pub field: String,
    pub message: String,
}

pub(crate) fn err(field: impl Into<String>, message: impl Into<String>) -> SensorConfigError {
    SensorConfigError {
        field: field.into(),
        message: message.into(),
    }
}
