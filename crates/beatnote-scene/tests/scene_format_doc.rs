//! `docs/scene-format.md` against the parser, so the reference cannot drift.
//!
//! The document marks each key table with `<!-- scene-keys: [camera] -->` (or
//! `[[light]]`, several tables sharing one list, `top` for the file's top level) and the
//! complete example scenes with `<!-- scene-base: NAME -->` before a `toml` block. This
//! test, with no knowledge of the schema of its own:
//!
//! - parses every example scene;
//! - for every documented table, inserts an unknown key into it and reads the keys the
//!   parser accepts from its "unknown field `…`, expected one of `a`, `b`, …" message, and
//!   fails on a key accepted but not documented, or documented but not accepted (a
//!   sub-table counts as a key of its parent: `[sensor.photon]` documents `photon`);
//! - for every documented key, sets it to the table's example value (with the
//!   `key = value`s the example cell names after "with") and requires one of the example
//!   scenes to parse with it;
//! - for every key whose range lists only quoted strings (`"sine"`, `"square"`), inserts an
//!   unknown string and compares the parser's variants with the documented ones.
//!
//! A key added to `file.rs` or `file/` or the sensor config without its row here fails the first
//! check; a row whose example is of the wrong type or out of range fails the second.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use beatnote_scene::parse_scene_str;

const DOC: &str = "docs/scene-format.md";
const PROBE_KEY: &str = "zz_undocumented_probe";
const PROBE_VARIANT: &str = "zz_probe_variant";

/// A table of the scene file: `camera` (`[camera]`), `light` (`[[light]]`), or the top
/// level (empty path).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
struct Table {
    path: String,
    array: bool,
}

impl Table {
    fn header(&self) -> String {
        if self.array {
            format!("[[{}]]", self.path)
        } else {
            format!("[{}]", self.path)
        }
    }

    fn name(&self) -> String {
        if self.path.is_empty() {
            "the top level".to_owned()
        } else {
            self.header()
        }
    }

    /// The parent table's path and this table's key in it.
    fn parent_and_key(&self) -> Option<(&str, &str)> {
        if self.path.is_empty() {
            return None;
        }
        Some(self.path.rsplit_once('.').unwrap_or(("", &self.path)))
    }
}

#[derive(Debug)]
struct Row {
    line: usize,
    key: String,
    /// The example value, as TOML.
    example: String,
    /// Other `key = value` lines of the same table the example needs.
    with: Vec<String>,
    /// The quoted strings of the range column, when it lists nothing else.
    variants: Option<BTreeSet<String>>,
}

#[derive(Debug)]
struct Section {
    line: usize,
    tables: Vec<Table>,
    rows: Vec<Row>,
}

struct Doc {
    sections: Vec<Section>,
    /// (name, line of the block's first line, text).
    bases: Vec<(String, usize, String)>,
}

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The text inside each pair of backticks.
fn code_spans(cell: &str) -> Vec<String> {
    cell.split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_owned)
        .collect()
}

/// The cells of a Markdown table row (`\|` is a pipe inside a cell).
fn cells(line: &str) -> Vec<String> {
    let inner = line.trim().trim_start_matches('|').trim_end_matches('|');
    let mut out = vec![String::new()];
    let mut chars = inner.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' if chars.peek() == Some(&'|') => {
                out.last_mut().unwrap().push(chars.next().unwrap())
            }
            '|' => out.push(String::new()),
            c => out.last_mut().unwrap().push(c),
        }
    }
    out.iter().map(|c| c.trim().to_owned()).collect()
}

/// The tables a `<!-- scene-keys: … -->` marker on line `line` names.
fn marker_tables(spec: &str, line: usize) -> Vec<Table> {
    spec.split_whitespace()
        .map(|t| {
            if t == "top" {
                Table {
                    path: String::new(),
                    array: false,
                }
            } else if let Some(p) = t.strip_prefix("[[").and_then(|t| t.strip_suffix("]]")) {
                Table {
                    path: p.to_owned(),
                    array: true,
                }
            } else if let Some(p) = t.strip_prefix('[').and_then(|t| t.strip_suffix(']')) {
                Table {
                    path: p.to_owned(),
                    array: false,
                }
            } else {
                panic!("{DOC}:{line}: `{t}` is not `top`, `[table]` or `[[table]]`")
            }
        })
        .collect()
}

/// One row of a key table (`line` is its 1-based line): its key, example and variants.
fn key_row(row: &str, line: usize, key_col: usize, example_col: usize, range_col: usize) -> Row {
    let c = cells(row);
    let cell = |col: usize| {
        c.get(col)
            .unwrap_or_else(|| panic!("{DOC}:{line}: row has too few columns"))
    };
    let key = code_spans(cell(key_col));
    assert!(
        key.len() == 1,
        "{DOC}:{line}: the key cell must be one `key`"
    );
    let example = code_spans(cell(example_col));
    assert!(
        !example.is_empty(),
        "{DOC}:{line}: the example cell needs a `value` (then `key = value`s it needs)"
    );
    let range = code_spans(cell(range_col));
    let variants = (!range.is_empty()
        && range
            .iter()
            .all(|r| r.len() >= 2 && r.starts_with('"') && r.ends_with('"')))
    .then(|| {
        range
            .iter()
            .map(|r| r.trim_matches('"').to_owned())
            .collect()
    });
    Row {
        line,
        key: key[0].clone(),
        example: example[0].clone(),
        with: example[1..].to_vec(),
        variants,
    }
}

/// The rows of the first Markdown key table at or after `lines[*i]` (header, separator,
/// rows); `*i` is left on the line after it. `marker` is the marker's line, for messages.
fn key_table(lines: &[&str], i: &mut usize, marker: usize) -> Vec<Row> {
    while *i < lines.len() && !lines[*i].trim_start().starts_with('|') {
        *i += 1;
    }
    assert!(
        *i < lines.len(),
        "{DOC}:{marker}: no key table after the marker"
    );
    let header: Vec<String> = cells(lines[*i]).iter().map(|c| c.to_lowercase()).collect();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("{DOC}:{}: the key table has no `{name}` column", *i + 1))
    };
    let (key_col, example_col, range_col) = (column("key"), column("example"), column("range"));
    *i += 2;
    let mut rows = Vec::new();
    while *i < lines.len() && lines[*i].trim_start().starts_with('|') {
        rows.push(key_row(lines[*i], *i + 1, key_col, example_col, range_col));
        *i += 1;
    }
    rows
}

/// The line of the first line and the text of the ```toml block at or after `lines[*i]`;
/// `*i` is left on its closing fence. `marker` is the marker's line, for messages.
fn toml_block(lines: &[&str], i: &mut usize, marker: usize) -> (usize, String) {
    while *i < lines.len() && !lines[*i].trim_start().starts_with("```") {
        *i += 1;
    }
    assert!(
        *i < lines.len() && lines[*i].trim() == "```toml",
        "{DOC}:{marker}: a scene-base marker must precede a ```toml block"
    );
    let first = *i + 2;
    let mut body = String::new();
    *i += 1;
    while *i < lines.len() && lines[*i].trim_end() != "```" {
        body.push_str(lines[*i]);
        body.push('\n');
        *i += 1;
    }
    (first, body)
}

fn parse_doc(text: &str) -> Doc {
    let lines: Vec<&str> = text.lines().collect();
    let mut sections = Vec::new();
    let mut bases = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i].trim();
        if let Some(spec) = line
            .strip_prefix("<!-- scene-keys:")
            .and_then(|s| s.strip_suffix("-->"))
        {
            let marker = i + 1;
            let tables = marker_tables(spec, marker);
            i += 1;
            let rows = key_table(&lines, &mut i, marker);
            sections.push(Section {
                line: marker,
                tables,
                rows,
            });
            continue;
        }
        if let Some(name) = line
            .strip_prefix("<!-- scene-base:")
            .and_then(|s| s.strip_suffix("-->"))
        {
            let marker = i + 1;
            i += 1;
            let (first, body) = toml_block(&lines, &mut i, marker);
            bases.push((name.trim().to_owned(), first, body));
        }
        i += 1;
    }
    Doc { sections, bases }
}

fn is_header(line: &str) -> bool {
    line.trim_start().starts_with('[')
}

/// The key a `key = value` line assigns, if it is one.
fn assigned_key(line: &str) -> Option<&str> {
    let t = line.trim();
    if t.starts_with('#') || is_header(t) {
        return None;
    }
    t.split_once('=').map(|(k, _)| k.trim())
}

/// `base` with `assignments` in `table`'s first occurrence (replacing the same keys
/// there), the table appended when the base lacks it.
fn with_keys(base: &str, table: &Table, assignments: &[String]) -> String {
    let lines: Vec<&str> = base.lines().collect();
    let start = if table.path.is_empty() {
        Some(0)
    } else {
        let header = table.header();
        lines
            .iter()
            .position(|l| l.split('#').next().unwrap().trim() == header)
            .map(|i| i + 1)
    };
    let set: Vec<&str> = assignments.iter().filter_map(|a| assigned_key(a)).collect();
    let Some(start) = start else {
        let mut out = base.to_owned();
        out.push_str(&format!("\n{}\n", table.header()));
        for a in assignments {
            out.push_str(a);
            out.push('\n');
        }
        return out;
    };
    let end = (start..lines.len())
        .find(|&i| is_header(lines[i]))
        .unwrap_or(lines.len());
    let mut out = String::new();
    for (i, line) in lines.iter().enumerate() {
        if i == start {
            for a in assignments {
                out.push_str(a);
                out.push('\n');
            }
        }
        if (start..end).contains(&i) && assigned_key(line).is_some_and(|k| set.contains(&k)) {
            continue;
        }
        out.push_str(line);
        out.push('\n');
    }
    if start == lines.len() {
        for a in assignments {
            out.push_str(a);
            out.push('\n');
        }
    }
    out
}

/// The backquoted names after `marker` in an error message, up to the next `;`.
fn names_after(message: &str, marker: &str) -> Option<BTreeSet<String>> {
    let rest = &message[message.find(marker)? + marker.len()..];
    let rest = rest.split(';').next().unwrap_or("");
    Some(code_spans(rest).into_iter().collect())
}

struct Checker {
    dir: tempfile::TempDir,
    bases: Vec<(String, usize, String)>,
}

impl Checker {
    fn parse(&self, text: &str) -> Result<(), String> {
        parse_scene_str(text, self.dir.path(), "scene.toml")
            .map(|_| ())
            .map_err(|e| e.to_string())
    }

    /// Every example scene, those that have `table` first (the others get it appended).
    fn bases_for(&self, table: &Table) -> Vec<&(String, usize, String)> {
        let header = table.header();
        let has = |text: &str| {
            table.path.is_empty()
                || text
                    .lines()
                    .any(|l| l.split('#').next().unwrap().trim() == header)
        };
        let (mut with, without): (Vec<_>, Vec<_>) =
            self.bases.iter().partition(|(_, _, text)| has(text));
        with.extend(without);
        with
    }

    /// The keys the parser accepts in `table`.
    fn accepted_keys(&self, table: &Table) -> Result<BTreeSet<String>, String> {
        let mut errors = Vec::new();
        for (name, _, base) in self.bases_for(table) {
            let text = with_keys(base, table, &[format!("{PROBE_KEY} = 0")]);
            match self.parse(&text) {
                Ok(()) => errors.push(format!("{name}: an unknown key parsed")),
                Err(e) => {
                    let marker = format!("unknown field `{PROBE_KEY}`");
                    if e.contains(&marker) {
                        return Ok(names_after(&e, &marker).unwrap_or_default());
                    }
                    errors.push(format!("{name}: {e}"));
                }
            }
        }
        Err(errors.join("\n  "))
    }
}

/// A directory holding every mesh file `text` names (`file = "…"`, no `/`): one triangle
/// each, of the material `white` (`[[mesh.materials]]` examples name it), so the example
/// scenes load.
fn mesh_files_named_in(text: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("doc.mtl"), "newmtl white\nKd 0.7 0.7 0.7\n").unwrap();
    for piece in text.split("file = \"").skip(1) {
        let name = piece.split('"').next().unwrap();
        if !name.is_empty() && !name.contains('/') {
            std::fs::write(
                dir.path().join(name),
                "mtllib doc.mtl\nusemtl white\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
            )
            .unwrap();
        }
    }
    dir
}

/// The line of the first section documenting `table`, 1 when there is none.
fn section_line(sections: &[Section], table: &Table) -> usize {
    sections
        .iter()
        .find(|s| s.tables.contains(table))
        .map_or(1, |s| s.line)
}

/// The documented keys of `table` (its rows, and its documented sub-tables among
/// `tables`), each with the line that documents it.
fn documented_keys(
    sections: &[Section],
    tables: &BTreeSet<Table>,
    table: &Table,
) -> BTreeMap<String, usize> {
    let mut line_of = BTreeMap::new();
    for s in sections.iter().filter(|s| s.tables.contains(table)) {
        for r in &s.rows {
            line_of.insert(r.key.clone(), r.line);
        }
    }
    for child in tables {
        if let Some((parent, key)) = child.parent_and_key()
            && parent == table.path
        {
            line_of.insert(key.to_owned(), section_line(sections, child));
        }
    }
    line_of
}

/// For every documented table: the keys the parser accepts but the document lacks, and
/// the keys the document has but the parser does not accept.
fn key_mismatches(checker: &Checker, sections: &[Section]) -> Vec<String> {
    let mut failures = Vec::new();
    let mut tables: BTreeSet<Table> = BTreeSet::new();
    tables.insert(Table {
        path: String::new(),
        array: false,
    });
    for s in sections {
        tables.extend(s.tables.iter().cloned());
    }
    for table in &tables {
        let line_of = documented_keys(sections, &tables, table);
        let documented: BTreeSet<String> = line_of.keys().cloned().collect();
        let section_line = section_line(sections, table);
        let accepted = match checker.accepted_keys(table) {
            Ok(keys) => keys,
            Err(e) => {
                failures.push(format!(
                    "{DOC}:{section_line}: cannot read the keys {} accepts (no example scene \
                     reports an unknown key there):\n  {e}",
                    table.name()
                ));
                continue;
            }
        };
        for key in accepted.difference(&documented) {
            failures.push(format!(
                "{DOC}:{section_line}: {} accepts `{key}`, which is not documented: add its row \
                 (key, example, unit, default, range, meaning)",
                table.name()
            ));
        }
        for key in documented.difference(&accepted) {
            failures.push(format!(
                "{DOC}:{}: {} documents `{key}`, which the parser does not accept (it accepts {})",
                line_of[key],
                table.name(),
                accepted
                    .iter()
                    .map(|k| format!("`{k}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
    }
    failures
}

/// `None` when the row's example parses (or there is nowhere to try it) in one of the example scenes, in one of the
/// tables its section covers (they share one struct: an emit element's example may suit
/// only the emit side's partner); otherwise the failure.
fn example_failure(checker: &Checker, s: &Section, r: &Row) -> Option<String> {
    let mut assignments = r.with.clone();
    assignments.push(format!("{} = {}", r.key, r.example));
    let mut errors = Vec::new();
    for table in &s.tables {
        for (name, _, base) in checker.bases_for(table) {
            match checker.parse(&with_keys(base, table, &assignments)) {
                Ok(()) => return None,
                Err(e) => errors.push(format!("{} in `{name}`: {e}", table.name())),
            }
        }
    }
    (!errors.is_empty()).then(|| {
        format!(
            "{DOC}:{}: the example `{}` does not parse in any example scene (name what \
             it needs after \"with\" in the example cell):\n  {}",
            r.line,
            assignments.join("; "),
            errors.join("\n  ")
        )
    })
}

/// For a row whose range lists only quoted strings: each table of its section whose
/// parser variants differ from the documented ones.
fn variant_failures(checker: &Checker, s: &Section, r: &Row) -> Vec<String> {
    let Some(documented) = &r.variants else {
        return Vec::new();
    };
    let mut failures = Vec::new();
    for table in &s.tables {
        let mut probe = r.with.clone();
        probe.push(format!("{} = \"{PROBE_VARIANT}\"", r.key));
        let marker = format!("unknown variant `{PROBE_VARIANT}`");
        let parser = checker
            .bases_for(table)
            .into_iter()
            .find_map(|(_, _, base)| {
                let e = checker.parse(&with_keys(base, table, &probe)).err()?;
                names_after(&e, &marker)
            });
        // A string the parser checks itself (not an enum) has no variant list.
        if let Some(parser) = parser
            && &parser != documented
        {
            failures.push(format!(
                "{DOC}:{}: `{}` of {} documents the values {:?}; the parser takes {:?}",
                r.line,
                r.key,
                table.name(),
                documented,
                parser
            ));
        }
    }
    failures
}

#[test]
fn the_scene_format_reference_matches_the_parser() {
    let root = repo_root();
    let text = std::fs::read_to_string(root.join(DOC)).unwrap();
    let doc = parse_doc(&text);
    assert!(
        doc.sections.len() >= 10 && !doc.bases.is_empty(),
        "{DOC}: found {} key tables and {} example scenes; is the marker syntax intact?",
        doc.sections.len(),
        doc.bases.len()
    );
    let checker = Checker {
        dir: mesh_files_named_in(&text),
        bases: doc.bases,
    };
    let mut failures = Vec::new();

    for (name, line, base) in &checker.bases {
        if let Err(e) = checker.parse(base) {
            failures.push(format!(
                "{DOC}:{line}: example scene `{name}` does not parse: {e}"
            ));
        }
    }
    failures.extend(key_mismatches(&checker, &doc.sections));
    // Every row's example parses; enum variants match in each table.
    for s in &doc.sections {
        for r in &s.rows {
            failures.extend(example_failure(&checker, s, r));
            failures.extend(variant_failures(&checker, s, r));
        }
    }

    assert!(
        failures.is_empty(),
        "{} mismatch(es) between {DOC} and the parser:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn inserting_keys_replaces_the_tables_own_and_appends_missing_tables() {
    let base =
        "version = 1\nseed = 3\n[camera]\nfov_deg = 60 # x\nspp = 1\n[[light]]\ntype = \"point\"\n";
    let camera = Table {
        path: "camera".into(),
        array: false,
    };
    let out = with_keys(base, &camera, &["fov_deg = 30".into()]);
    assert_eq!(
        out,
        "version = 1\nseed = 3\n[camera]\nfov_deg = 30\nspp = 1\n[[light]]\ntype = \"point\"\n"
    );
    let top = Table {
        path: String::new(),
        array: false,
    };
    assert!(
        with_keys(base, &top, &["seed = 9".into()]).starts_with("seed = 9\nversion = 1\n[camera]")
    );
    let photon = Table {
        path: "sensor.photon".into(),
        array: false,
    };
    assert!(
        with_keys(base, &photon, &["f_number = 2".into()])
            .ends_with("\n[sensor.photon]\nf_number = 2\n")
    );
    assert_eq!(cells("| `k` | `1` | c/\\|f\\| |"), ["`k`", "`1`", "c/|f|"]);
    assert_eq!(
        names_after(
            "x: unknown field `q`, expected one of `a`, `b_m`; did you mean `b`?",
            "unknown field `q`"
        )
        .unwrap(),
        BTreeSet::from(["a".to_owned(), "b_m".to_owned()])
    );
}
