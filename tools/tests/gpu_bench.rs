//! tools/gpu-bench.sh runs (here on lavapipe, `--quick`): it lists the adapters and
//! prints one Markdown table naming the card, with a row per case and strategy whose
//! throughputs are positive numbers.

use std::path::Path;
use std::process::Command;

#[test]
fn the_gpu_bench_script_runs_quick_on_lavapipe_and_prints_its_table() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let bin = Path::new(env!("CARGO_BIN_EXE_beatnote-tools"));
    let out = Command::new("bash")
        .arg(repo.join("tools/gpu-bench.sh"))
        .arg("--quick")
        .env("BEATNOTE_BIN_DIR", bin.parent().unwrap())
        .output()
        .expect("bash runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "exit {:?}\n{stdout}\n{stderr}",
        out.status
    );
    assert!(stdout.contains("adapters:"), "{stdout}");
    assert!(
        stdout.contains("llvmpipe"),
        "the table names the card: {stdout}"
    );
    let rows: Vec<&str> = stdout
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| case"))
        .collect();
    // Six cases, two strategies each.
    assert_eq!(rows.len(), 12, "{stdout}");
    for strategy in ["cpu-adapter", "gpu"] {
        assert_eq!(
            rows.iter()
                .filter(|r| r.contains(&format!("| {strategy} |")))
                .count(),
            6,
            "{stdout}"
        );
    }
    let header: Vec<&str> = stdout
        .lines()
        .find(|l| l.starts_with("| case"))
        .expect("the table's header")
        .split('|')
        .map(str::trim)
        .collect();
    let compile_col = header
        .iter()
        .position(|h| *h == "compile s")
        .expect("a compile s column");
    for (i, row) in rows.iter().enumerate() {
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        for (what, cell) in [("paths/s", cells[7]), ("rays/s", cells[8])] {
            let v: f64 = cell.parse().unwrap_or_else(|_| panic!("{what} in {row}"));
            assert!(v > 0.0, "{what} in {row}");
        }
        let compile: f64 = cells[compile_col]
            .parse()
            .unwrap_or_else(|_| panic!("compile s in {row}"));
        // The process is new: its first case compiles its pipelines.
        if i == 0 {
            assert!(compile > 0.0, "compile s in {row}");
        } else {
            assert!(compile >= 0.0, "compile s in {row}");
        }
    }
    // Usage errors are errors.
    let bad = Command::new("bash")
        .arg(repo.join("tools/gpu-bench.sh"))
        .arg("--fast")
        .output()
        .expect("bash runs");
    assert_eq!(bad.status.code(), Some(2));
}
