//! `beatnote compare`: the report, the exit status against tolerances, the diff image.

use std::path::Path;
use std::process::{Command, Output};

use beatnote_output::{ExrImage, write_exr};

fn beatnote(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_beatnote"))
        .args(args)
        .output()
        .expect("run beatnote")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A 4×4 depth image at 2 m; `bump` is added to pixel (1, 1), pixel (3, 3) invalid
/// when `hole`.
fn write(path: &Path, bump: f32, hole: bool) {
    let mut z = vec![2.0f32; 16];
    let mut valid = vec![1.0f32; 16];
    z[5] += bump;
    if hole {
        valid[15] = 0.0;
        z[15] = 0.0;
    }
    let image = ExrImage::new(4, 4)
        .with_channel("Z", z.clone())
        .with_channel("Z_truth", vec![2.0; 16])
        .with_channel("valid", valid);
    write_exr(path, &image).unwrap();
}

#[test]
fn compare_reports_and_enforces_tolerances() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.exr");
    let b = dir.path().join("b.exr");
    write(&a, 0.0, false);
    write(&b, 0.000_976_562_5, true); // 2⁻¹⁰: exact in f32
    let (a, b) = (a.to_str().unwrap(), b.to_str().unwrap());

    // No tolerance: a report, success, and no verdict.
    let o = beatnote(&["compare", a, b]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("15 valid in both"), "{t}");
    assert!(t.contains("max abs  9.765625e-4"), "{t}");
    assert!(t.contains("at (1, 1)"), "{t}");
    assert!(t.contains("1 valid only in A"), "{t}");
    assert!(!t.contains("PASS"), "{t}");
    assert!(
        t.contains("no tolerance given, so nothing was checked"),
        "{t}"
    );

    // Within tolerances.
    let o = beatnote(&[
        "compare",
        a,
        b,
        "--max-abs",
        "2e-3",
        "--max-rmse",
        "1e-3",
        "--max-p99",
        "2e-3",
        "--max-mask-mismatch",
        "0.1",
    ]);
    assert!(o.status.success(), "{}", text(&o));

    // Beyond: non-zero exit, every violated limit named.
    let diff = dir.path().join("diff.png");
    let o = beatnote(&[
        "compare",
        a,
        b,
        "--max-abs",
        "1e-4",
        "--max-mask-mismatch",
        "0.01",
        "--diff",
        diff.to_str().unwrap(),
    ]);
    let t = text(&o);
    assert!(!o.status.success(), "{t}");
    assert!(
        t.contains("FAIL") && t.contains("max abs") && t.contains("mask mismatch"),
        "{t}"
    );
    assert!(diff.is_file(), "{t}");

    // Another channel.
    let o = beatnote(&["compare", a, b, "--channel", "Z_truth", "--max-abs", "0"]);
    assert!(o.status.success(), "{}", text(&o));

    // Errors: a missing channel, a missing file.
    let o = beatnote(&["compare", a, b, "--channel", "depth"]);
    let t = text(&o);
    assert!(
        !o.status.success() && t.contains("no channel `depth`"),
        "{t}"
    );
    let o = beatnote(&["compare", a, "/nonexistent/b.exr"]);
    assert!(!o.status.success() && text(&o).contains("/nonexistent/b.exr"));
}
