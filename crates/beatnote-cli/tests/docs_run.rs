//! Docs that run: every shell block of `README.md` and `docs/**/*.md` fenced as
//! ```` ```sh runnable ```` is executed, as written, by bash with this build's `beatnote`
//! first on `PATH`. Each document gets a fresh temporary directory holding a copy of the
//! repository's `scenes/` (so `scenes/key/key_120mhz.toml` and its `../../out` resolve as
//! they do in a checkout), and its blocks run there in order, as a reader would run
//! them one after the other: a block may use the files an earlier block of the same
//! document made. A failing command fails the test with the document's `file:line`,
//! the command and its output (and the document's later blocks are not run). The
//! convention is described in `docs/architecture.md`.
//!
//! Blocks run with `set -euo pipefail`, each in its own bash (variables and `cd` do not
//! carry over; files do). Keep blocks small: they run on lavapipe in CI.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

const FENCE: &str = "```sh runnable";

#[derive(Debug)]
struct Block {
    file: String,
    /// Line (1-based) of the block's first command line.
    first_line: usize,
    lines: Vec<String>,
}

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The runnable blocks of one Markdown text. Other fenced blocks are skipped whole, so
/// a runnable fence shown inside a longer one (as in `docs/architecture.md`) is text.
fn blocks_of(file: &str, text: &str) -> Vec<Block> {
    let mut out = Vec::new();
    let mut lines = text.lines().enumerate();
    while let Some((i, line)) = lines.next() {
        let trimmed = line.trim();
        let ticks = trimmed.chars().take_while(|&c| c == '`').count();
        if ticks < 3 {
            continue;
        }
        let runnable = trimmed == FENCE;
        let mut block = Block {
            file: file.to_owned(),
            first_line: i + 2,
            lines: Vec::new(),
        };
        let mut closed = false;
        for (_, l) in lines.by_ref() {
            let t = l.trim();
            if t.len() >= ticks && t.chars().all(|c| c == '`') {
                closed = true;
                break;
            }
            block.lines.push(l.to_owned());
        }
        assert!(closed, "{file}:{}: fenced block is not closed", i + 1);
        if runnable {
            out.push(block);
        }
    }
    out
}

/// The block as a script that records, before each command, the document line it
/// starts on, and prints `docs_run failed at LINE` when it exits non-zero. Lines that
/// continue a command (after a trailing `\`) or a here-document are left alone.
fn instrumented(block: &Block) -> String {
    let mut script = String::from(
        "set -euo pipefail\n__docs_line=0\n\
         trap 'rc=$?; if [ $rc -ne 0 ]; then echo \"docs_run failed at $__docs_line (exit $rc)\" >&2; fi' EXIT\n",
    );
    let mut continued = false;
    let mut heredoc: Option<String> = None;
    for (k, line) in block.lines.iter().enumerate() {
        if let Some(end) = &heredoc {
            if line.trim() == end {
                heredoc = None;
            }
        } else if !continued && !line.trim().is_empty() && !line.trim_start().starts_with('#') {
            script.push_str(&format!("__docs_line={}\n", block.first_line + k));
        }
        if heredoc.is_none()
            && let Some((_, rest)) = line.split_once("<<")
        {
            let word = rest
                .trim_start_matches('-')
                .trim()
                .split_whitespace()
                .next()
                .unwrap_or("");
            heredoc = Some(word.trim_matches(['\'', '"']).to_owned());
        }
        continued = line.trim_end().ends_with('\\');
        script.push_str(line);
        script.push('\n');
    }
    script
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

fn markdown_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            markdown_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "md") {
            out.push(path);
        }
    }
}

/// A fresh directory holding a copy of `scenes`.
fn workdir(scenes: &Path) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    copy_dir(scenes, &dir.path().join("scenes"));
    dir
}

/// Runs `block` in `dir`; Err: what failed, where.
fn run(block: &Block, dir: &tempfile::TempDir) -> Result<f64, String> {
    let script = dir.path().join(".block.sh");
    std::fs::write(&script, instrumented(block)).unwrap();
    let bin = Path::new(env!("CARGO_BIN_EXE_beatnote"));
    let path = format!(
        "{}:{}",
        bin.parent().unwrap().display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let start = Instant::now();
    let output = Command::new("bash")
        .args(["--noprofile", "--norc"])
        .arg(&script)
        .current_dir(dir.path())
        .env("PATH", path)
        .output()
        .expect("run bash");
    let seconds = start.elapsed().as_secs_f64();
    if output.status.success() {
        return Ok(seconds);
    }
    let stderr = String::from_utf8_lossy(&output.stderr);
    let stdout = String::from_utf8_lossy(&output.stdout);
    let line = stderr
        .lines()
        .rev()
        .find_map(|l| l.strip_prefix("docs_run failed at "))
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|n| n.parse::<usize>().ok())
        .unwrap_or(block.first_line);
    let command = block
        .lines
        .get(line.saturating_sub(block.first_line))
        .map_or("", |s| s.trim());
    let tail = |s: &str| {
        let lines: Vec<&str> = s.lines().collect();
        lines[lines.len().saturating_sub(20)..].join("\n")
    };
    Err(format!(
        "{}:{line}: `{command}` failed ({}):\n--- stdout ---\n{}\n--- stderr ---\n{}",
        block.file,
        output.status,
        tail(&stdout),
        tail(&stderr)
    ))
}

#[test]
fn every_runnable_block_of_the_readme_and_docs_runs() {
    let root = repo_root();
    let mut files = vec![root.join("README.md")];
    markdown_files(&root.join("docs"), &mut files);
    let mut blocks = Vec::new();
    for path in &files {
        let name = path
            .strip_prefix(&root)
            .unwrap_or(path)
            .display()
            .to_string();
        blocks.extend(blocks_of(&name, &std::fs::read_to_string(path).unwrap()));
    }
    assert!(
        blocks.len() >= 5,
        "found only {} runnable blocks (fence: {FENCE}); is the convention intact?",
        blocks.len()
    );
    let scenes = root.join("scenes");
    let mut failures = Vec::new();
    let mut total = 0.0;
    let mut dir: Option<(String, tempfile::TempDir)> = None;
    let mut failed_file: Option<String> = None;
    for block in &blocks {
        if failed_file.as_ref() == Some(&block.file) {
            continue;
        }
        if dir.as_ref().is_none_or(|(file, _)| file != &block.file) {
            dir = Some((block.file.clone(), workdir(&scenes)));
        }
        match run(block, &dir.as_ref().unwrap().1) {
            Ok(s) => {
                total += s;
                eprintln!("{}:{}: ran in {s:.2} s", block.file, block.first_line);
            }
            Err(e) => {
                failures.push(e);
                failed_file = Some(block.file.clone());
            }
        }
    }
    eprintln!("{} runnable blocks, {total:.1} s", blocks.len());
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[test]
fn a_failing_command_is_reported_at_its_line_in_the_document() {
    let shown = "````markdown\n```sh runnable\nfalse\n```\n````\n";
    assert!(blocks_of("S.md", shown).is_empty());
    let text = "intro\n\n```sh runnable\necho ok\n# a comment\nbeatnote render \\\n  no/such/scene.toml\necho never\n```\n";
    let blocks = blocks_of("DOC.md", text);
    assert_eq!(blocks.len(), 1);
    assert_eq!(blocks[0].first_line, 4);
    let dir = workdir(&repo_root().join("scenes/plane"));
    let e = run(&blocks[0], &dir).unwrap_err();
    assert!(
        e.starts_with("DOC.md:6: `beatnote render \\` failed"),
        "{e}"
    );
    assert!(e.contains("no/such/scene.toml"), "{e}");
    // A here-document is left as written.
    let text = "```sh runnable\ncat > a.txt <<'EOF'\nx\nEOF\ngrep -q x a.txt\nfalse\n```\n";
    let e = run(&blocks_of("H.md", text)[0], &dir).unwrap_err();
    assert!(e.starts_with("H.md:6: `false` failed"), "{e}");
}
