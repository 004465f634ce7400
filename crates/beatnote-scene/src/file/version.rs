//! The version probe: `version` read leniently before the strict pass, so a future schema
//! reports "unsupported version" rather than a pile of unknown keys.

use serde::Deserialize;
use toml::Spanned;

use super::{Context, SUPPORTED_VERSIONS};
use crate::error::SceneError;

/// Only `version`, read leniently (other keys ignored) before the strict pass.
#[derive(Deserialize)]
struct VersionProbe {
    version: Option<Spanned<toml::Value>>,
}

impl Context<'_> {
    pub(super) fn check_version(&self) -> Result<(), SceneError> {
        let probe: VersionProbe = toml::from_str(self.text).map_err(|e| self.de_error(&e))?;
        let supported = SUPPORTED_VERSIONS
            .iter()
            .map(i64::to_string)
            .collect::<Vec<_>>()
            .join(", ");
        let Some(version) = probe.version else {
            return Err(self.invalid(
                0..0,
                "version",
                format!("missing; start the file with `version = 1` (supported: {supported})"),
            ));
        };
        match version.get_ref() {
            toml::Value::Integer(v) if SUPPORTED_VERSIONS.contains(v) => Ok(()),
            toml::Value::Integer(v) => Err(self.invalid(
                version.span(),
                "version",
                format!("scene file version {v} is not supported; supported versions: {supported}"),
            )),
            other => Err(self.invalid(
                version.span(),
                "version",
                format!(
                    "must be an integer (supported versions: {supported}), not a {}",
                    other.type_str()
                ),
            )),
        }
    }
}
