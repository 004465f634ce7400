//! End to end, as a user runs it: the README's default scene file → EXR on disk.

use std::path::Path;

use beatnote_cli::pipeline::{RenderRequest, render_scene};
use beatnote_gpu::GpuContext;

fn gpu() -> GpuContext {
    GpuContext::new(None).unwrap_or_else(|e| panic!("GPU tests need a Vulkan adapter: {e}"))
}

fn scene_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/plane/scene.toml")
}

#[test]
fn default_scene_writes_a_float_depth_exr_matching_the_plane() {
    let ctx = gpu();
    let dir = tempfile::tempdir().unwrap();
    let request = RenderRequest {
        out_dir: Some(dir.path().to_path_buf()),
        ..Default::default()
    };
    let report = render_scene(&ctx, &scene_path(), &request, &mut |_| {}).unwrap();
    assert_eq!(report.exr_path, dir.path().join("plane.exr"));
    let meta = exr::meta::MetaData::read_from_file(&report.exr_path, false).unwrap();
    let z = meta.headers[0]
        .channels
        .list
        .iter()
        .find(|c| c.name.to_string() == "Z")
        .expect("Z channel");
    assert_eq!(
        z.sample_type,
        exr::meta::attribute::SampleType::F32,
        "Z must be 32-bit float"
    );
    let image = beatnote_output::read_exr(&report.exr_path).unwrap();
    assert_eq!((image.width, image.height), (160, 120));
    let z = image.channel("Z").unwrap();
    let valid = image.channel("valid").unwrap();
    let truth = image.channel("Z_truth").unwrap();
    for i in 0..z.len() {
        assert_eq!(valid[i], 1.0, "pixel {i} invalid");
        assert!((z[i] as f64 - 2.0).abs() <= 2e-6, "pixel {i}: Z = {}", z[i]);
        assert!(
            (truth[i] as f64 - 2.0).abs() <= 2e-6,
            "pixel {i}: Z_truth = {}",
            truth[i]
        );
    }
    assert!(report.png_path.exists());
    let summary = report.summary(&ctx.describe());
    for stage in ["trace", "modulate", "decode", "paths/s"] {
        assert!(summary.contains(stage), "summary lacks {stage}: {summary}");
    }
    // One line per stage that ran: name, dispatches, host s, GPU s, device MiB.
    let table = report.stage_table();
    for stage in ["trace", "modulate", "decode"] {
        let line = table
            .lines()
            .find(|l| l.split_whitespace().next() == Some(stage))
            .unwrap_or_else(|| panic!("no {stage} line:\n{table}"));
        let cells: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(cells.len(), 5, "{line}");
        assert!(cells[4].parse::<f64>().unwrap() > 0.0, "device MiB: {line}");
    }
    assert!(!table.contains("noise"), "the plane has no noise:\n{table}");
    // Its light is at the pinhole, whatever the strategy: the table says no shadow ray
    // was traced toward it.
    assert!(report.result.stats.light0_at_pinhole);
    assert!(table.contains("no shadow rays"), "{table}");
}

#[test]
fn same_scene_and_seed_give_the_same_file_whatever_the_tiling() {
    let ctx = gpu();
    let dir = tempfile::tempdir().unwrap();
    let render = |sub: &str, tile: Option<u32>, spp: u32| {
        let out = dir.path().join(sub);
        let request = RenderRequest {
            out_dir: Some(out.clone()),
            tile_pixels: tile,
            spp: Some(spp),
            ..Default::default()
        };
        // Jittered sampling so the random streams matter.
        let text = std::fs::read_to_string(scene_path())
            .unwrap()
            .replace("\"center\"", "\"jittered\"");
        let scene_file = dir.path().join(format!("{sub}.toml"));
        std::fs::write(
            &scene_file,
            text.replace(
                "file = \"plane.obj\"",
                &format!(
                    "file = {:?}",
                    scene_path().parent().unwrap().join("plane.obj")
                ),
            ),
        )
        .unwrap();
        render_scene(&ctx, &scene_file, &request, &mut |_| {}).unwrap();
        std::fs::read(out.join("plane.exr")).unwrap()
    };
    let a = render("a", None, 3);
    let b = render("b", Some(640), 3);
    assert_eq!(a.len(), b.len());
    if a != b {
        let (ia, ib) = (
            beatnote_output::read_exr(dir.path().join("a/plane.exr")).unwrap(),
            beatnote_output::read_exr(dir.path().join("b/plane.exr")).unwrap(),
        );
        for (name, va) in &ia.channels {
            let vb = ib.channel(name).unwrap();
            let diff = va
                .iter()
                .zip(vb)
                .filter(|(x, y)| x.to_bits() != y.to_bits())
                .count();
            eprintln!("channel {name}: {diff} pixels differ");
        }
        eprintln!("attrs {:?} vs {:?}", ia.attributes, ib.attributes);
        panic!("tiling changed the EXR bytes");
    }
    let c = render("c", None, 4);
    assert!(
        a != c,
        "a different spp must change the image (the test can fail)"
    );
}

/// `beatnote warmup`: a scene's first render on a device compiles its pipelines (the
/// plane: trace, modulate, decode), the same scene again compiles none; directories are
/// searched for scene files at any depth, in sorted order; a path that is neither names
/// itself.
#[test]
fn warmup_compiles_each_scene_once_and_finds_scene_files() {
    use beatnote_cli::warmup::{scene_files, warm};
    let ctx = gpu();
    let first = warm(&ctx, &scene_path()).unwrap();
    assert_eq!(first.pipelines, 3, "{first:?}");
    assert!(
        first.compile_s > 0.0 && first.compile_s <= first.render_s,
        "{first:?}"
    );
    let again = warm(&ctx, &scene_path()).unwrap();
    assert_eq!(again.pipelines, 0, "{again:?}");

    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("b/deeper")).unwrap();
    for f in ["b/deeper/z.toml", "a.toml", "b/notes.md"] {
        std::fs::write(dir.path().join(f), "").unwrap();
    }
    let found = scene_files(&[dir.path().to_path_buf()]).unwrap();
    assert_eq!(
        found,
        [
            dir.path().join("a.toml"),
            dir.path().join("b/deeper/z.toml")
        ]
    );
    let missing = dir.path().join("nope");
    let err = scene_files(&[missing.clone()]).unwrap_err().to_string();
    assert!(err.contains(&missing.display().to_string()), "{err}");
    let empty = dir.path().join("b/deeper/empty");
    std::fs::create_dir(&empty).unwrap();
    let err = scene_files(&[empty.clone()]).unwrap_err().to_string();
    assert!(err.contains("no scene files"), "{err}");
}
