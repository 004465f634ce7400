//! `[output]`: where results are written, resolved into [`OutputPaths`].

use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use super::Context;
use crate::error::SceneError;
use crate::types::OutputPaths;

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawOutput {
    directory: Option<Spanned<String>>,
    name: Option<Spanned<String>>,
}

impl Context<'_> {
    pub(super) fn output(
        &self,
        raw: &RawOutput,
        scene_dir: &Path,
    ) -> Result<OutputPaths, SceneError> {
        let directory = raw
            .directory
            .as_ref()
            .map_or_else(|| PathBuf::from("out"), |d| PathBuf::from(d.get_ref()));
        let name = match &raw.name {
            Some(name) => {
                let n = name.get_ref();
                if n.is_empty() || n.contains(['/', '\\']) || n == "." || n == ".." {
                    return Err(self.invalid(
                        name.span(),
                        "output.name",
                        format!("{n:?} must be a plain file stem (no directory separators)"),
                    ));
                }
                n.clone()
            }
            None => Path::new(self.file)
                .file_stem()
                .and_then(|s| s.to_str())
                .filter(|s| !s.is_empty())
                .unwrap_or("scene")
                .to_owned(),
        };
        Ok(OutputPaths {
            directory: scene_dir.join(directory),
            name,
        })
    }
}
