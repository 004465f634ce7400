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
    /// Not valid TOML (or not UTF-8). `field` is a best guess from the text around the
    /// error (the table and key of the line, or of the multi-line value it is inside),
    /// `(file)` when there is none.
    #[error("{location}: {field}: TOML syntax error: {message}")]
    Syntax {
        location: Location,
        field: String,
        message: String,
    },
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
            SceneError::Invalid { field, .. }
            | SceneError::Mesh { field, .. }
            | SceneError::Syntax { field, .. } => Some(field),
            SceneError::Read { .. } => None,
        }
    }
}

/// The dotted field a TOML syntax error at byte `offset` of `text` is most likely
/// about, found lexically (the text did not parse, so there is no document): the last
/// `[table]` / `[[array]]` header before it (array tables counted, `mesh[1]`), and the
/// key of the error's line or of the multi-line value (`key = [` … ) that line continues.
/// `(file)` when the error is outside every key and table.
pub(crate) fn syntax_field(text: &str, offset: usize) -> String {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let mut table = String::new();
    let mut arrays: Vec<(String, usize)> = Vec::new();
    // The key whose value is still open (more `[`/`{` than `]`/`}`), and that depth.
    let mut open: Option<(String, i64)> = None;
    let mut field = String::new();
    let mut start = 0;
    for line in text.split_inclusive('\n') {
        let end = start + line.len();
        let code = strip_comment(line).trim();
        let is_error_line = offset < end || end == text.len();
        if let Some((key, depth)) = open.take() {
            let depth = depth + bracket_balance(code);
            if is_error_line {
                field = key;
                break;
            }
            if depth > 0 {
                open = Some((key, depth));
            }
        } else if let Some(header) = code.strip_prefix('[') {
            let is_array = header.starts_with('[');
            let name = header.trim_start_matches('[');
            let name = name.split(']').next().unwrap_or("").trim();
            let name: String = name.chars().filter(|c| !matches!(c, '"' | '\'')).collect();
            table = if is_array {
                let count = match arrays.iter_mut().find(|(n, _)| *n == name) {
                    Some((_, count)) => {
                        *count += 1;
                        *count - 1
                    }
                    None => {
                        arrays.push((name.clone(), 1));
                        0
                    }
                };
                format!("{name}[{count}]")
            } else {
                name
            };
            if is_error_line {
                field = table.clone();
            }
        } else if let Some((key, value)) = code.split_once('=') {
            let key: String = key
                .trim()
                .chars()
                .filter(|c| !matches!(c, '"' | '\''))
                .collect();
            let key = if table.is_empty() {
                key
            } else if key.is_empty() {
                table.clone()
            } else {
                format!("{table}.{key}")
            };
            if is_error_line {
                field = key;
            } else {
                let depth = bracket_balance(value);
                if depth > 0 {
                    open = Some((key, depth));
                }
            }
        } else if is_error_line {
            field = table.clone();
        }
        if is_error_line {
            break;
        }
        start = end;
    }
    if field.is_empty() {
        "(file)".to_owned()
    } else {
        field
    }
}

/// `line` up to a `#` that is outside quotes.
fn strip_comment(line: &str) -> &str {
    let mut quote = None;
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '#') => return &line[..i],
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            _ => {}
        }
    }
    line
}

/// Opening minus closing brackets and braces outside quotes.
fn bracket_balance(code: &str) -> i64 {
    let mut quote = None;
    let mut depth = 0;
    for c in code.chars() {
        match (quote, c) {
            (None, '[' | '{') => depth += 1,
            (None, ']' | '}') => depth -= 1,
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            _ => {}
        }
    }
    depth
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

    #[test]
    fn syntax_field_names_the_table_key_and_open_value() {
        let text = "version = 1\n[camera]\nfov_deg = = 1\nresolution = [16,\n  12]\nspp = 1\n\
                    [[mesh]]\nfile = 'a'\n[[mesh]]\nfile = 'b' # x = [\nscale = ]\n[broken\n";
        let at = |needle: &str| syntax_field(text, text.find(needle).unwrap());
        assert_eq!(at("= = 1"), "camera.fov_deg");
        // A multi-line value: its second line belongs to the key of the first.
        assert_eq!(at("  12]"), "camera.resolution");
        assert_eq!(at("spp"), "camera.spp");
        // Inside an unclosed array that began on the line before.
        let unclosed = "[camera]\nresolution = [16, 12\nspp = 1\n";
        assert_eq!(
            syntax_field(unclosed, unclosed.find("spp").unwrap()),
            "camera.resolution"
        );
        assert_eq!(at("file = 'a'"), "mesh[0].file");
        assert_eq!(at("scale"), "mesh[1].scale");
        assert_eq!(at("[broken"), "broken");
        assert_eq!(syntax_field(text, 0), "version");
        assert_eq!(syntax_field("", 0), "(file)");
        assert_eq!(syntax_field("\n\n!", 2), "(file)");
        // Past the end and inside a multi-byte character: clamped, no panic.
        assert_eq!(syntax_field("[é]\nx", 2), "é");
        assert_eq!(syntax_field("a = 1", 99), "a");
        // An open value without a key.
        assert_eq!(syntax_field(" = [1,\n2 3", 9), "(file)");
    }
}
