//! Golden-image regression: small, noise-free renders of the paper's scene files compared
//! with the EXRs in tests/golden/ (channels Z, Z_truth and valid).
//!
//! Tolerances are relative to the scene's depth d (the golden's median Z_truth): RMSE,
//! max and p99 of |actual − golden| ≤ 1e-5·d over the pixels valid in both (2.5 µm for
//! the key at 0.25 m; a GPU and lavapipe differ by ~1e-7·d), and at most 0.5 % of the
//! pixels may differ in validity. A 1 % change of the scene's depth fails by three
//! orders of magnitude (`one_percent_deeper_fails`).
//!
//! Bless new goldens (after a change that is meant to move depths) with
//!
//! ```sh
//! BEATNOTE_BLESS=1 cargo test --test golden
//! ```
//!
//! and commit tests/golden/*.exr. On a failure the actual EXR and a difference PNG
//! (blue: actual nearer, red: farther) are written to `target/tmp/golden-failures/` and
//! the message gives their paths and `beatnote compare` reproduces the numbers.

mod common;

use std::path::{Path, PathBuf};

use beatnote_output::{ExrImage, Tolerances, compare_images, read_exr, write_diff_png, write_exr};
use beatnote_scene::Scene;
use beatnote_tools::render::{self, Rendered};

/// One golden: a scene file rendered at a small resolution, noise removed.
struct Case {
    golden: &'static str,
    scene: &'static str,
    width: u32,
    height: u32,
}

const KEY_30MHZ: Case = Case {
    golden: "key_30mhz",
    scene: "key/key_30mhz.toml",
    width: 96,
    height: 60,
};
const KEY_1GHZ: Case = Case {
    golden: "key_1ghz",
    scene: "key/key_1ghz.toml",
    width: 96,
    height: 60,
};
const CHART_120MHZ: Case = Case {
    golden: "chart_120mhz",
    scene: "chart/chart_120mhz.toml",
    width: 96,
    height: 60,
};
const CHART_10GHZ: Case = Case {
    golden: "chart_10ghz",
    scene: "chart/chart_10ghz.toml",
    width: 96,
    height: 60,
};
const BUST_120MHZ: Case = Case {
    golden: "bust_120mhz",
    scene: "bust/bust_120mhz.toml",
    width: 48,
    height: 60,
};
const BUST_500MHZ: Case = Case {
    golden: "bust_500mhz",
    scene: "bust/bust_500mhz.toml",
    width: 48,
    height: 60,
};

/// Relative tolerance on depths (times the scene's depth).
const RELATIVE: f64 = 1e-5;
/// Largest fraction of pixels whose validity may differ.
const MASK: f64 = 0.005;
/// Channels compared.
const CHANNELS: [&str; 2] = ["Z", "Z_truth"];

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn golden_path(case: &Case) -> PathBuf {
    repo()
        .join("tests")
        .join("golden")
        .join(format!("{}.exr", case.golden))
}

fn failures_dir() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("golden-failures")
}

fn blessing() -> bool {
    std::env::var_os("BEATNOTE_BLESS").is_some_and(|v| !v.is_empty() && v != "0")
}

/// The scene file at the golden's resolution, without noise (the goldens pin the
/// geometry, transport, modulation and decode; noise has its own statistical tests).
fn scene(case: &Case) -> Scene {
    let mut scene = common::scene_file(case.scene);
    render::set_resolution(&mut scene, case.width, case.height);
    scene.sensor.noise = None;
    scene.sensor.photon = None;
    scene
}

fn render(scene: &Scene) -> Rendered {
    render::render_channels(&common::gpu(), scene).unwrap_or_else(|e| panic!("{e:#}"))
}

/// What a golden holds: the compared channels, the validity mask and the attributes.
fn golden_image(r: &Rendered) -> ExrImage {
    let mut image = ExrImage::new(r.width(), r.height());
    for name in CHANNELS.iter().chain(&["valid"]) {
        image = image.with_channel(*name, r.channel(name).to_vec());
    }
    image.attributes = r.image.attributes.clone();
    image
}

/// The scene's depth: median Z_truth over the pixels that hit.
fn depth_scale(image: &ExrImage) -> f64 {
    let mut z: Vec<f64> = image
        .channel("Z_truth")
        .expect("Z_truth")
        .iter()
        .filter(|&&z| z > 0.0)
        .map(|&z| f64::from(z))
        .collect();
    assert!(!z.is_empty(), "nothing hit");
    z.sort_unstable_by(f64::total_cmp);
    z[z.len() / 2]
}

fn tolerances(depth: f64) -> Tolerances {
    Tolerances {
        max_rmse: Some(RELATIVE),
        max_abs: Some(RELATIVE),
        max_p99: Some(RELATIVE),
        max_mask_mismatch: Some(MASK),
    }
    .scaled(depth)
}

/// Every tolerance violation of `actual` against `golden`, per channel.
fn violations(
    golden: &ExrImage,
    actual: &ExrImage,
) -> Vec<(String, beatnote_output::Comparison, Vec<String>)> {
    let tol = tolerances(depth_scale(golden));
    CHANNELS
        .iter()
        .map(|ch| {
            let c = compare_images(golden, actual, ch).unwrap_or_else(|e| panic!("{e}"));
            let v = c.violations(&tol);
            (ch.to_string(), c, v)
        })
        .collect()
}

fn check(case: &Case) {
    let actual = golden_image(&render(&scene(case)));
    let path = golden_path(case);
    if blessing() {
        write_exr(&path, &actual).unwrap();
        eprintln!("blessed {}", path.display());
        return;
    }
    let golden = read_exr(&path).unwrap_or_else(|e| {
        panic!(
            "{e}\nno golden for {}: create it with `BEATNOTE_BLESS=1 cargo test --test golden`",
            case.scene
        )
    });
    let results = violations(&golden, &actual);
    if results.iter().all(|(_, _, v)| v.is_empty()) {
        return;
    }
    let dir = failures_dir();
    std::fs::create_dir_all(&dir).unwrap();
    let actual_path = dir.join(format!("{}.exr", case.golden));
    write_exr(&actual_path, &actual).unwrap();
    let mut msg = format!(
        "{} ({}x{}) differs from {}:\n",
        case.scene,
        case.width,
        case.height,
        path.display()
    );
    for (ch, c, v) in &results {
        let diff = dir.join(format!("{}_{ch}_diff.png", case.golden));
        write_diff_png(&diff, c, None).unwrap();
        msg += &format!(
            "--- channel {ch}: {}\n{}\n    difference image: {}\n",
            if v.is_empty() {
                "ok".into()
            } else {
                v.join("; ")
            },
            c.report(),
            diff.display()
        );
    }
    msg += &format!(
        "actual render: {}\nreproduce: beatnote compare {} {} --channel Z\n\
         if the change is intended: BEATNOTE_BLESS=1 cargo test --test golden",
        actual_path.display(),
        path.display(),
        actual_path.display()
    );
    panic!("{msg}");
}

#[test]
fn golden_key_30mhz_homodyne() {
    check(&KEY_30MHZ);
}

#[test]
fn golden_key_1ghz_cascade() {
    check(&KEY_1GHZ);
}

#[test]
fn golden_chart_120mhz_homodyne() {
    check(&CHART_120MHZ);
}

#[test]
fn golden_chart_10ghz_cascade() {
    check(&CHART_10GHZ);
}

#[test]
fn golden_bust_120mhz_homodyne() {
    check(&BUST_120MHZ);
}

#[test]
fn golden_bust_500mhz_cascade() {
    check(&BUST_500MHZ);
}

/// The tolerances catch a 1 % change of depth (every vertex's offset from the camera
/// scaled by 1.01: the same image, every depth 1 % larger) and pass a change of the
/// size of the last bits of the vertices (4e-7 relative, a few f32 ulps).
#[test]
fn one_percent_deeper_fails_last_bits_pass() {
    for case in [&KEY_30MHZ, &CHART_10GHZ] {
        let base = scene(case);
        let nominal = golden_image(&render(&base));
        for (factor, must_fail) in [(1.01, true), (1.0 + 4e-7, false)] {
            let mut moved = base.clone();
            render::scale_depth_about_camera(&mut moved, factor);
            let actual = golden_image(&render(&moved));
            let results = violations(&nominal, &actual);
            for (ch, c, v) in &results {
                if must_fail {
                    // Each depth statistic on its own catches it.
                    assert_eq!(
                        v.len(),
                        3,
                        "{} ×{factor}, {ch}: expected rmse, max and p99 to fail, got {v:?}\n{}",
                        case.scene,
                        c.report()
                    );
                } else {
                    assert!(
                        v.is_empty(),
                        "{} ×{factor}, {ch}: {v:?}\n{}",
                        case.scene,
                        c.report()
                    );
                }
            }
        }
    }
}
