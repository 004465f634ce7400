//! `beatnote init`: the starter scene renders as is (the block shows above the floor),
//! and a second init into the same directory overwrites nothing.

use beatnote_cli::init::init;
use beatnote_cli::pipeline::{RenderRequest, render_scene};
use beatnote_gpu::GpuContext;

#[test]
fn the_starter_scene_renders_as_is_and_is_never_overwritten() {
    let dir = tempfile::tempdir().unwrap();
    let at = dir.path().join("starter");
    let files = init(&at).unwrap();
    assert_eq!(files.len(), 3);
    let scene = at.join("scene.toml");
    beatnote_scene::load_scene(&scene).unwrap_or_else(|e| panic!("{e}"));
    let ctx =
        GpuContext::new(None).unwrap_or_else(|e| panic!("GPU tests need a Vulkan adapter: {e}"));
    let report = render_scene(&ctx, &scene, &RenderRequest::default(), &mut |_| {}).unwrap();
    assert_eq!(report.exr_path, at.join("out/starter.exr"));
    let image = beatnote_output::read_exr(&report.exr_path).unwrap();
    let (z, valid, truth) = (
        image.channel("Z").unwrap(),
        image.channel("valid").unwrap(),
        image.channel("Z_truth").unwrap(),
    );
    let seen: Vec<usize> = (0..z.len()).filter(|&i| valid[i] == 1.0).collect();
    assert!(
        seen.len() > z.len() * 9 / 10,
        "{} of {} valid",
        seen.len(),
        z.len()
    );
    // The block's top is 20 cm nearer than the floor around it; depths decode to within
    // a few mm, but for the mixed pixels along the block's edges (flying pixels).
    let (lo, hi) = seen.iter().fold((f32::MAX, 0.0f32), |(lo, hi), &i| {
        (lo.min(truth[i]), hi.max(truth[i]))
    });
    assert!(hi - lo > 0.2, "depths {lo}..{hi}");
    let close = seen
        .iter()
        .filter(|&&i| (z[i] - truth[i]).abs() < 5e-3)
        .count();
    assert!(
        close > seen.len() * 95 / 100,
        "{close} of {} within 5 mm",
        seen.len()
    );
    // Again: refused, naming the file; the scene is untouched.
    std::fs::write(&scene, "edited").unwrap();
    let e = init(&at).unwrap_err().to_string();
    assert!(
        e.contains("scene.toml exists") && e.contains("overwrites nothing"),
        "{e}"
    );
    assert_eq!(std::fs::read_to_string(&scene).unwrap(), "edited");
}
