//! A serde error made a [`SceneError`]: located, its field named from the spanned document,
//! and the hints of `hints.rs` added.

use std::ops::Range;

use toml::Spanned;
use toml::de::{DeTable, DeValue};

use super::Context;
use super::hints::{suggestion, type_hint, unit_of};
use crate::error::SceneError;

impl Context<'_> {
    /// A serde error: locate it, name the field from the spanned document, add a
    /// "did you mean" for unknown keys and variants.
    pub(super) fn de_error(&self, error: &toml::de::Error) -> SceneError {
        let span = error.span().unwrap_or(0..0);
        let mut field = field_at(&self.doc, &span);
        let mut message = error.message().to_owned();
        // Missing-field errors point at the table; name the field that is missing.
        if let Some(missing) = message
            .strip_prefix("missing field `")
            .and_then(|rest| rest.split('`').next())
        {
            field = join(&field, missing);
        }
        if let Some(suggestion) = suggestion(&message) {
            message.push_str(&format!("; did you mean `{suggestion}`?"));
            // `fov_rad` for `fov_deg`: the value needs converting, not just the key.
            let unknown = message.split('`').nth(1).unwrap_or("").to_owned();
            // Only a misplaced underscore (`velocity_ms`): the same unit, spelt otherwise.
            let respelt = unknown.replace('_', "") == suggestion.replace('_', "");
            if let (Some(want), Some(given)) = (unit_of(&suggestion), unit_of(&unknown))
                && want != given
                && !respelt
            {
                message.push_str(&format!(
                    " (units are part of the key: `{suggestion}` is in {want}, not {given}; \
                     convert the value)"
                ));
            }
        }
        if let Some(hint) = type_hint(&field, &message) {
            message.push_str(&hint);
        }
        if field.is_empty() {
            field.push_str("(file)");
        }
        self.invalid(span, field, message)
    }
}

// ---------------------------------------------------------------------------------------
// Naming the field at an error's position.

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_owned()
    } else {
        format!("{prefix}.{key}")
    }
}

fn contains(outer: &Range<usize>, inner: &Range<usize>) -> bool {
    outer.start <= inner.start && inner.end <= outer.end
}

/// The dotted path of the deepest key or value whose span contains `span` (`""` for the
/// document itself). The whole tree is searched: a `[table]`'s span covers only its header.
fn field_at(doc: &DeTable, span: &Range<usize>) -> String {
    fn walk(
        value: &DeValue,
        path: &str,
        depth: usize,
        span: &Range<usize>,
        best: &mut (usize, String),
    ) {
        let mut visit = |child: &Spanned<DeValue>, key_span: Option<Range<usize>>, path: String| {
            let hit = contains(&child.span(), span) || key_span.is_some_and(|k| contains(&k, span));
            if hit && depth + 1 > best.0 {
                *best = (depth + 1, path.clone());
            }
            walk(child.get_ref(), &path, depth + 1, span, best);
        };
        match value {
            DeValue::Table(table) => {
                for (key, child) in table.iter() {
                    visit(child, Some(key.span()), join(path, key.get_ref()));
                }
            }
            DeValue::Array(array) => {
                for (i, child) in array.iter().enumerate() {
                    visit(child, None, format!("{path}[{i}]"));
                }
            }
            _ => {}
        }
    }
    if span.is_empty() {
        return String::new();
    }
    let mut best = (0, String::new());
    for (key, child) in doc.iter() {
        let path = key.get_ref().to_string();
        let hit = contains(&child.span(), span) || contains(&key.span(), span);
        if hit && best.0 < 1 {
            best = (1, path.clone());
        }
        walk(child.get_ref(), &path, 1, span, &mut best);
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_at_names_nested_keys_and_array_elements() {
        let text =
            "version = 1\n[camera]\nfov_deg = 'x'\n[[mesh]]\nfile = 'a'\n[[mesh]]\nfile = 1\n";
        let doc = DeTable::parse(text).unwrap().into_inner();
        let at = |needle: &str| {
            let start = text.rfind(needle).unwrap();
            field_at(&doc, &(start..start + needle.len()))
        };
        assert_eq!(at("'x'"), "camera.fov_deg");
        assert_eq!(at("[camera]"), "camera");
        assert_eq!(at("1"), "mesh[1].file");
        assert_eq!(at("'a'"), "mesh[0].file");
        assert_eq!(field_at(&doc, &(0..0)), "");
    }
}
