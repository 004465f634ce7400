//! Faults during a render: an interrupted or killed `beatnote render` leaves the previous
//! outputs intact and no temporary file; a lost device ends the render with a clear
//! error, not a panic.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use beatnote_cli::pipeline::{RenderRequest, render_scene};
use beatnote_gpu::GpuContext;

fn plane_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/plane")
}

/// The plane scene with jittered sampling (so `--spp` may be raised), its mesh by
/// absolute path, written into `dir`.
fn scene_in(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(plane_dir().join("scene.toml"))
        .unwrap()
        .replace("\"center\"", "\"jittered\"")
        .replace(
            "file = \"plane.obj\"",
            &format!(
                "file = {:?}",
                plane_dir().join("plane.obj").display().to_string()
            ),
        );
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn beatnote(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_beatnote"));
    c.args(args).stdin(Stdio::null());
    c
}

/// Every file in `dir` with its bytes, sorted by name.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().into_string().unwrap(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    files.sort();
    files
}

/// Renders once (the "previous" outputs), then starts a long render of the same scene,
/// interrupts it with `signal` mid-render and checks what is left. Returns the status
/// and stderr of the interrupted run.
#[cfg(unix)]
fn interrupt_mid_render(signal: &str) -> (std::process::ExitStatus, String) {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_in(dir.path());
    let out = dir.path().join("out");
    let out_arg = out.to_str().unwrap();
    let scene_arg = scene.to_str().unwrap();
    let first = beatnote(&["render", scene_arg, "--out", out_arg])
        .output()
        .unwrap();
    assert!(first.status.success(), "{first:?}");
    let before = snapshot(&out);
    assert_eq!(
        before.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>(),
        ["plane.exr", "plane.png"]
    );

    // 300 tiles of 64 pixels × 2048 spp: tens of seconds, with a progress call (where an
    // interrupt is acted on) after every tile's dispatch.
    let mut child = beatnote(&[
        "render",
        scene_arg,
        "--out",
        out_arg,
        "--spp",
        "2048",
        "--tile-pixels",
        "64",
    ])
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the render finished before it could be interrupted"
    );
    let pid = child.id().to_string();
    let kill = Command::new("kill")
        .args([signal, pid.as_str()])
        .status()
        .unwrap();
    assert!(kill.success());
    let deadline = Instant::now() + Duration::from_secs(20);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("`beatnote render` did not stop within 20 s of {signal}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    // The previous outputs, byte for byte, and nothing else (no temporary file).
    assert!(
        snapshot(&out) == before,
        "{signal}: the output directory changed: {:?}",
        snapshot(&out).iter().map(|(n, _)| n).collect::<Vec<_>>()
    );
    (status, stderr)
}

#[cfg(unix)]
#[test]
fn ctrl_c_mid_render_stops_cleanly_and_keeps_the_previous_outputs() {
    let (status, stderr) = interrupt_mid_render("-INT");
    assert_eq!(status.code(), Some(130), "{status:?}\n{stderr}");
    assert!(
        stderr.contains("interrupted: nothing was written; the previous outputs are intact"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[cfg(unix)]
#[test]
fn sigkill_mid_render_keeps_the_previous_outputs() {
    use std::os::unix::process::ExitStatusExt;
    let (status, stderr) = interrupt_mid_render("-KILL");
    assert_eq!(status.signal(), Some(9), "{status:?}\n{stderr}");
}

/// Renders the plane on a fresh device, calling `sabotage` with the device before the
/// render or at its first progress report; the error message (a panic fails the test).
fn render_with_lost_device(before: bool) -> (String, PathBuf, tempfile::TempDir) {
    let ctx = GpuContext::new(std::env::var("BEATNOTE_ADAPTER").ok().as_deref())
        .unwrap_or_else(|e| panic!("GPU tests need a Vulkan adapter: {e}"));
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_in(dir.path());
    if before {
        ctx.device.destroy();
    }
    let out = dir.path().join("out");
    let request = RenderRequest {
        out_dir: Some(out.clone()),
        // Several tiles, so work remains after the first progress report.
        tile_pixels: Some(4096),
        ..Default::default()
    };
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        render_scene(&ctx, &scene, &request, &mut |_| ctx.device.destroy()).map(|_| ())
    }));
    let message = match outcome {
        Err(_) => panic!("rendering on a lost device panicked"),
        Ok(Ok(())) => panic!("rendering on a destroyed device succeeded"),
        Ok(Err(e)) => format!("{e:#}"),
    };
    (message, out, dir)
}

#[test]
fn a_device_lost_before_the_render_is_a_clear_error() {
    let (message, out, _dir) = render_with_lost_device(true);
    assert!(
        message.contains("the GPU device was lost before the render started"),
        "{message}"
    );
    assert!(!out.exists(), "files were written");
}

#[test]
fn a_device_lost_mid_render_is_a_clear_error_not_a_panic() {
    let (message, out, _dir) = render_with_lost_device(false);
    assert!(
        message.contains("the GPU device was lost during the render"),
        "{message}"
    );
    assert!(message.contains("nothing was written"), "{message}");
    assert!(!out.exists(), "files were written");
}
