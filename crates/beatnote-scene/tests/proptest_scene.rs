//! Property tests of the scene parser: random TOML-ish mutations of a valid scene never
//! panic, and either load or fail with `scene.toml:line:col: field: message` pointing
//! inside (or just past the end of) the mutated text.

mod common;

use beatnote_scene::{SceneError, parse_scene_str};
use proptest::prelude::*;

/// The valid scene every case mutates: every table, a mesh, a cascade-free sensor.
fn valid_scene() -> String {
    format!(
        "{}\n[[mesh]]\nfile = \"tri.obj\"\nalbedo = 0.5\ntranslation_m = [0, 0, -2]\n\
         scale = 1.0\n\n[output]\nname = \"out\"\n",
        common::BASE
    )
}

/// One edit of the text, at a position given as a fraction of its length.
#[derive(Debug, Clone)]
enum Edit {
    /// Delete `len` characters.
    Delete(f64, usize),
    /// Insert a TOML-ish token.
    Insert(f64, String),
    /// Replace the value after the `n`-th `=` with a token.
    ReplaceValue(usize, String),
    /// Duplicate the `n`-th line.
    DuplicateLine(usize),
    /// Swap two lines.
    SwapLines(usize, usize),
    /// Cut the text here.
    Truncate(f64),
}

/// TOML structure: brackets, quotes, separators, table headers, odd characters.
const STRUCTURE_TOKENS: &[&str] = &[
    "[",
    "]",
    "[[",
    "]]",
    "{",
    "}",
    "=",
    ",",
    ".",
    "\"",
    "'",
    "#",
    "\n",
    " ",
    "\t",
    "\"\"\"",
    "'''",
    "\\",
    "[camera]",
    "[[light]]",
    "[film]",
    "[sensor]",
    "[[mesh]]",
    "[sensor.photon]",
    "[[sensor.emit]]",
    "a.b.c = 1",
    "x = ",
    "= =",
    "\r\n",
    "é",
    "\u{0}",
    "\u{feff}",
];

/// Values: special numbers, other types, strings the schema knows.
const VALUE_TOKENS: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "+0",
    "-0",
    "0",
    "1e999",
    "-1e-999",
    "1_000",
    "0x10",
    "0o7",
    "0b1",
    "true",
    "false",
    "1979-05-27T07:32:00Z",
    "[]",
    "[1, 2]",
    "[1, 2, 3]",
    "[[1]]",
    "{}",
    "{ a = 1 }",
    "\"x\"",
    "\"\"",
    "'lit'",
    "4294967296",
    "18446744073709551616",
    "-1",
    "3.5",
    "1e300",
    "\"jittered\"",
    "\"center\"",
    "\"fixed\"",
    "\"cascade\"",
    "\"square\"",
    "\"tri.obj\"",
    "\"missing.gltf\"",
    "\"a/b\"",
    "[0, 0, 0]",
    "[nan, 0, 0]",
    "[1e308, 1e308, 1e308]",
];

/// Keys of the schema, and near misses.
const KEY_TOKENS: &[&str] = &[
    "version",
    "seed",
    "fov_deg",
    "fov_dg",
    "resolution",
    "spp",
    "sampling",
    "power_w",
    "power",
    "type",
    "bin_width_opl_m",
    "temporal_bins",
    "origin",
    "start_opl_m",
    "frequencies_hz",
    "phase_steps_deg",
    "exposure_s",
    "frame_rate_hz",
    "frames",
    "harmonics",
    "amplitude_floor",
    "file",
    "albedo",
    "scale",
    "rotation_deg",
    "name",
    "directory",
    "max_bounces",
    "emission_w_m2_sr",
];

fn token() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(STRUCTURE_TOKENS).prop_map(str::to_owned),
        prop::sample::select(VALUE_TOKENS).prop_map(str::to_owned),
        prop::sample::select(KEY_TOKENS).prop_map(str::to_owned),
        // Anything printable.
        "[ -~]{0,12}",
    ]
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (0.0f64..1.0, 1usize..20).prop_map(|(at, n)| Edit::Delete(at, n)),
        (0.0f64..1.0, token()).prop_map(|(at, t)| Edit::Insert(at, t)),
        (0usize..40, token()).prop_map(|(n, t)| Edit::ReplaceValue(n, t)),
        (0usize..40).prop_map(Edit::DuplicateLine),
        (0usize..40, 0usize..40).prop_map(|(a, b)| Edit::SwapLines(a, b)),
        (0.0f64..1.0).prop_map(Edit::Truncate),
    ]
}

/// The char boundary nearest below `fraction` of the text.
fn boundary(text: &str, fraction: f64) -> usize {
    let mut at = ((text.len() as f64) * fraction) as usize;
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    at
}

fn apply(text: &mut String, edit: &Edit) {
    match edit {
        Edit::Delete(at, n) => {
            let start = boundary(text, *at);
            let end = text[start..]
                .char_indices()
                .nth(*n)
                .map_or(text.len(), |(i, _)| start + i);
            text.replace_range(start..end, "");
        }
        Edit::Insert(at, token) => {
            let at = boundary(text, *at);
            text.insert_str(at, token);
        }
        Edit::ReplaceValue(n, token) => {
            let positions: Vec<usize> = text.match_indices('=').map(|(i, _)| i).collect();
            if let Some(&eq) = positions.get(n % positions.len().max(1)) {
                let end = text[eq..].find('\n').map_or(text.len(), |i| eq + i);
                text.replace_range(eq + 1..end, &format!(" {token}"));
            }
        }
        Edit::DuplicateLine(n) | Edit::SwapLines(n, _) => {
            let mut lines: Vec<String> = text.split('\n').map(str::to_owned).collect();
            let a = n % lines.len();
            match edit {
                Edit::SwapLines(_, b) => {
                    let b = b % lines.len();
                    lines.swap(a, b);
                }
                _ => {
                    let line = lines[a].clone();
                    lines.insert(a, line);
                }
            }
            *text = lines.join("\n");
        }
        Edit::Truncate(at) => {
            let at = boundary(text, *at);
            text.truncate(at);
        }
    }
}

/// The message of a failed parse must be located inside the text and name a field.
fn check_error(text: &str, error: &SceneError) -> Result<(), TestCaseError> {
    let location = error
        .location()
        .ok_or_else(|| TestCaseError::fail(format!("no location: {error}")))?;
    let field = error.field().unwrap_or("");
    prop_assert!(!field.is_empty(), "no field: {error}");
    let lines = text.split('\n').count();
    prop_assert!(
        location.line >= 1 && location.line <= lines,
        "line {} of {lines}: {error}",
        location.line
    );
    let line_text = text.split('\n').nth(location.line - 1).unwrap_or("");
    prop_assert!(
        location.column >= 1 && location.column <= line_text.chars().count() + 1,
        "column {} of {:?}: {error}",
        location.column,
        line_text
    );
    let prefix = format!(
        "scene.toml:{}:{}: {field}: ",
        location.line, location.column
    );
    let message = error.to_string();
    prop_assert!(message.starts_with(&prefix), "`{message}` lacks `{prefix}`");
    prop_assert!(message.len() > prefix.len(), "empty message: {message}");
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 1024,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn mutated_scenes_load_or_fail_with_a_location(edits in prop::collection::vec(edit(), 1..4)) {
        let dir = tempfile::tempdir().unwrap();
        common::write(dir.path(), "tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
        let mut text = valid_scene();
        for e in &edits {
            apply(&mut text, e);
        }
        let outcome = std::panic::catch_unwind(|| parse_scene_str(&text, dir.path(), "scene.toml"));
        match outcome {
            Err(_) => prop_assert!(false, "panicked on:\n{text}"),
            Ok(Ok(_)) => {}
            Ok(Err(e)) => check_error(&text, &e)?,
        }
    }
}

#[test]
fn the_unmutated_scene_loads() {
    let dir = tempfile::tempdir().unwrap();
    common::write(
        dir.path(),
        "tri.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    );
    let scene = parse_scene_str(&valid_scene(), dir.path(), "scene.toml").unwrap();
    assert_eq!(scene.geometry.triangles.len(), 1);
}
