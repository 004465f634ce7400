//! Errors of scene loading. Every message is complete on its own (`file:line:col:
//! field: what is wrong and how to fix it`), so callers print `Display` and nothing else:
//! the underlying errors are part of the text, not exposed as `source()`, so that
//! chain-printing reporters (anyhow's `{:#}`) do not repeat them.

use std::fmt;
use std::path::PathBuf;

use crate::mesh::MeshError;

/// A position in a scene file, 1-based, columns counted in characters.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The scene file as the user named it (what messages show).
    pub file: String,
    pub line: usize,
    pub column: usize,
}

impl Location {
    /// The location of byte `offset` of `text`.
    pub fn at(file: &str, text: &str, offset: usize) -> Self {
        let mut offset = offset.min(text.len());
        while !text.is_char_boundary(offset) {
            offset -= 1;
        }
        let before = &text[..offset];
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        Location {
            file: file.to_owned(),
            line: before.matches('\n').count() + 1,
            column: before[line_start..].chars().count() + 1,
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file, self.line, self.column)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The scene file itself could not be read.
    #[error("{}: cannot read scene file: {error}", path.display())]
    Read {
        path: PathBuf,
        error: std::io::Error,
    },
    /// Not valid TOML.
    #[error("{location}: TOML syntax error: {message}")]
    Syntax { location: Location, message: String },
    /// Valid TOML, but not a valid scene: wrong key, type or value. `field` is the
    /// dotted path (`camera.fov_deg`, `mesh[1].albedo`, `sensor.frequencies_hz`).
    #[error("{location}: {field}: {message}")]
    Invalid {
        location: Location,
        field: String,
        message: String,
    },
    /// A `[[mesh]]` file could not be loaded; `location` is that entry's `file` value.
    #[error("{location}: {field}: cannot load mesh `{}`: {error}", path.display())]
    Mesh {
        location: Location,
        field: String,
        path: PathBuf,
        /// Boxed: it is large, and errors travel by value through every `?`.
        error: Box<MeshError>,
    },
}

impl SceneError {
    /// Where in the scene file the problem is (`None` when the file could not be read).
    pub fn location(&self) -> Option<&Location> {
        match self {
            SceneError::Read { .. } => None,
            SceneError::Syntax { location, .. }
            | SceneError::Invalid { location, .. }
            | SceneError::Mesh { location, .. } => Some(location),
        }
    }

    /// The dotted field path the problem is about, if any.
    pub fn field(&self) -> Option<&str> {
        match self {
            SceneError::Invalid { field, .. } | SceneError::Mesh { field, .. } => Some(field),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn location_is_one_based_in_characters() {
        let text = "a = 1\nbé = 2\n";
        assert_eq!(Location::at("f", text, 0).to_string(), "f:1:1");
        assert_eq!(Location::at("f", text, 4).to_string(), "f:1:5");
        assert_eq!(Location::at("f", text, 6).to_string(), "f:2:1");
        // After the two-byte `é`: third character of line 2.
        assert_eq!(Location::at("f", text, 9).to_string(), "f:2:3");
        // Past the end and inside a multi-byte character are clamped, not panics.
        assert_eq!(Location::at("f", text, 99).line, 3);
        assert_eq!(Location::at("f", text, 8).to_string(), "f:2:2");
    }
}
