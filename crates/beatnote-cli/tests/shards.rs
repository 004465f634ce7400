//! `render --shard I/N` + `merge`: the merged EXR and PNG are byte-identical to the
//! unsharded render, and incomplete, duplicated or mismatched parts are refused with a
//! message naming the file.

use std::path::{Path, PathBuf};

use beatnote_cli::pipeline::{RenderRequest, render_scene, validity};
use beatnote_cli::shard::{Shard, merge_parts};
use beatnote_gpu::GpuContext;

fn gpu() -> GpuContext {
    GpuContext::new(None).unwrap_or_else(|e| panic!("GPU tests need a Vulkan adapter: {e}"))
}

fn plane_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/plane")
}

/// The default plane scene, small, with jittered sampling and shot noise so that the random
/// streams (sub-pixel positions and the noise, both keyed by absolute pixel) matter,
/// and an amplitude floor that invalidates the dim corners: the mask depends on the
/// whole image's largest amplitude, which no single shard sees.
fn write_scene(dir: &Path, file: &str, albedo: f64) -> PathBuf {
    let text = std::fs::read_to_string(plane_dir().join("scene.toml"))
        .unwrap()
        .replace("\"center\"", "\"jittered\"")
        .replace("resolution = [160, 120]", "resolution = [48, 36]")
        .replace("albedo = 0.5", &format!("albedo = {albedo}"))
        .replace(
            "phase_steps_deg = [0, 90, 180, 270]",
            "phase_steps_deg = [0, 90, 180, 270]\namplitude_floor = 0.8",
        )
        .replace(
            "file = \"plane.obj\"",
            &format!("file = {:?}", plane_dir().join("plane.obj")),
        )
        .replace(
            "[output]",
            "[sensor.photon]\npixel_pitch_m = 10e-6\nf_number = 2.0\n\n\
             [sensor.noise]\nshot = true\n\n[output]",
        );
    let path = dir.join(file);
    std::fs::write(&path, text).unwrap();
    path
}

fn render(
    ctx: &GpuContext,
    scene: &Path,
    out: &Path,
    seed: u64,
    shard: Option<Shard>,
    tile_pixels: Option<u32>,
) -> beatnote_cli::pipeline::RenderReport {
    let request = RenderRequest {
        out_dir: Some(out.to_path_buf()),
        spp: Some(3),
        seed: Some(seed),
        tile_pixels,
        shard,
        ..Default::default()
    };
    render_scene(ctx, scene, &request, &mut |_| {}).unwrap()
}

fn shard(index: u32, count: u32) -> Option<Shard> {
    Some(Shard { index, count })
}

#[test]
fn merged_shards_are_byte_identical_to_the_unsharded_render() {
    let ctx = gpu();
    let dir = tempfile::tempdir().unwrap();
    let scene = write_scene(dir.path(), "plane.toml", 0.5);
    let full = render(&ctx, &scene, &dir.path().join("full"), 1, None, None);
    let exr = std::fs::read(&full.exr_path).unwrap();
    let png = std::fs::read(&full.png_path).unwrap();
    let valid = full.valid.iter().filter(|&&v| v).count();
    assert!(
        valid > 0 && valid < full.valid.len(),
        "the floor must invalidate some pixels: {valid}/{}",
        full.valid.len()
    );
    // A floor taken per shard would give another mask (so the byte comparison below
    // checks that the merge takes it over the whole image).
    let floor = full.scene.sensor.amplitude_floor;
    let per_shard: Vec<bool> = (0..7)
        .flat_map(|i| {
            let r = Shard { index: i, count: 7 }.range(48 * 36);
            validity(&full.result.pixels[r.start as usize..r.end as usize], floor)
        })
        .collect();
    assert_ne!(per_shard, full.valid);
    let other_seed = render(&ctx, &scene, &dir.path().join("seed2"), 2, None, None);
    assert_ne!(
        full.result.pixels, other_seed.result.pixels,
        "the seed must change the image (else this test proves nothing)"
    );
    for n in [1u32, 2, 3, 7] {
        let out = dir.path().join(format!("n{n}"));
        let mut parts = Vec::new();
        for i in 0..n {
            // Odd tile sizes for N = 3: tiles that start mid-row and mid-workgroup.
            let tile = (n == 3).then_some(100);
            let report = render(&ctx, &scene, &out, 1, shard(i, n), tile);
            let part = report.part_path.clone().expect("a shard writes a part");
            assert_eq!(part, out.join(format!("plane.part-{i}-of-{n}.bin")));
            let range = Shard { index: i, count: n }.range(48 * 36);
            assert_eq!(
                report.result.pixels,
                full.result.pixels[range.start as usize..range.end as usize],
                "shard {i}/{n}"
            );
            assert!(
                !out.join("plane.exr").exists(),
                "a shard must not write the EXR"
            );
            parts.push(part);
        }
        parts.reverse(); // any order
        let merged = merge_parts(&scene, &parts, None).unwrap();
        assert_eq!(merged.exr_path, out.join("plane.exr"));
        assert_eq!(merged.png_path, out.join("plane.png"));
        assert_eq!(merged.valid, full.valid, "N = {n}");
        assert!(
            std::fs::read(&merged.exr_path).unwrap() == exr,
            "N = {n}: merged EXR differs from the unsharded render"
        );
        assert!(
            std::fs::read(&merged.png_path).unwrap() == png,
            "N = {n}: merged PNG differs from the unsharded render"
        );
        assert!(merged.summary().contains(&format!("merged {n} part(s)")));
    }
    // --out FILE puts the EXR (and the PNG beside it) where asked.
    let parts: Vec<PathBuf> = (0..2)
        .map(|i| dir.path().join(format!("n2/plane.part-{i}-of-2.bin")))
        .collect();
    let target = dir.path().join("elsewhere/merged.exr");
    merge_parts(&scene, &parts, Some(&target)).unwrap();
    assert!(std::fs::read(&target).unwrap() == exr);
    assert!(std::fs::read(dir.path().join("elsewhere/merged.png")).unwrap() == png);
}

#[test]
fn merging_incomplete_duplicated_or_mismatched_parts_fails_clearly() {
    let ctx = gpu();
    let dir = tempfile::tempdir().unwrap();
    let scene = write_scene(dir.path(), "plane.toml", 0.5);
    let other_scene = write_scene(dir.path(), "plane-dark.toml", 0.25);
    let a = dir.path().join("a");
    let p: Vec<PathBuf> = (0..3)
        .map(|i| {
            render(&ctx, &scene, &a, 1, shard(i, 3), None)
                .part_path
                .unwrap()
        })
        .collect();
    let seed2 = render(&ctx, &scene, &dir.path().join("b"), 2, shard(1, 3), None)
        .part_path
        .unwrap();
    let dark = render(
        &ctx,
        &other_scene,
        &dir.path().join("c"),
        1,
        shard(1, 3),
        None,
    )
    .part_path
    .unwrap();
    let half = render(&ctx, &scene, &dir.path().join("d"), 1, shard(0, 2), None)
        .part_path
        .unwrap();
    let copy = dir.path().join("copy-of-part-1.bin");
    std::fs::copy(&p[1], &copy).unwrap();
    let junk = dir.path().join("notes.txt");
    std::fs::write(&junk, "not a part").unwrap();
    let truncated = dir.path().join("truncated.bin");
    let bytes = std::fs::read(&p[2]).unwrap();
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();

    let err = |scene: &Path, parts: &[&PathBuf]| {
        let parts: Vec<PathBuf> = parts.iter().map(|p| p.to_path_buf()).collect();
        match merge_parts(scene, &parts, None) {
            Ok(_) => panic!("merging {parts:?} must fail"),
            Err(e) => format!("{e:#}"),
        }
    };
    let has = |msg: &str, needles: &[&str]| {
        for n in needles {
            assert!(msg.contains(n), "{msg:?} should mention {n:?}");
        }
    };
    let name = |p: &Path| p.display().to_string();

    let e = err(&scene, &[&p[0], &p[2]]);
    has(
        &e,
        &[
            "missing 1 of 3 shard(s): 1",
            &name(&a.join("plane.part-1-of-3.bin")),
        ],
    );
    let e = err(&scene, &[&p[0], &p[1], &p[2], &copy]);
    has(&e, &["both shard 1/3", &name(&p[1]), &name(&copy)]);
    let e = err(&scene, &[&p[0], &seed2, &p[2]]);
    has(
        &e,
        &["seed 2", "seed 1", &name(&seed2), "different renders"],
    );
    let e = err(&scene, &[&p[0], &dark, &p[2]]);
    has(&e, &["different scenes", &name(&dark)]);
    let e = err(&other_scene, &[&p[0], &p[1], &p[2]]);
    has(&e, &["was not rendered from", &name(&other_scene)]);
    let e = err(&scene, &[&p[0], &p[1], &p[2], &half]);
    has(&e, &["shard count", &name(&half)]);
    let e = err(&scene, &[&p[0], &p[1], &junk]);
    has(&e, &["not a beatnote part file", &name(&junk)]);
    let e = err(&scene, &[&p[0], &p[1], &truncated]);
    has(&e, &["truncated", &name(&truncated)]);
    let e = err(&scene, &[]);
    has(&e, &["no part files"]);
    assert!(
        !a.join("plane.exr").exists(),
        "a failed merge must write nothing"
    );
    // And the complete set merges.
    merge_parts(&scene, &p, None).unwrap();
    assert!(a.join("plane.exr").exists());
}

#[test]
fn shard_requests_that_cannot_work_are_refused() {
    let ctx = gpu();
    let dir = tempfile::tempdir().unwrap();
    let scene = write_scene(dir.path(), "plane.toml", 0.5);
    let request = RenderRequest {
        out_dir: Some(dir.path().to_path_buf()),
        shard: shard(0, 48 * 36 + 1),
        ..Default::default()
    };
    let e = match render_scene(&ctx, &scene, &request, &mut |_| {}) {
        Ok(_) => panic!("more shards than pixels must fail"),
        Err(e) => format!("{e:#}"),
    };
    assert!(e.contains("has only 1728 pixels"), "{e}");
    let request = RenderRequest {
        out_dir: Some(dir.path().to_path_buf()),
        shard: shard(0, 2),
        save_frames: true,
        ..Default::default()
    };
    let e = match render_scene(&ctx, &scene, &request, &mut |_| {}) {
        Ok(_) => panic!("--save-frames with --shard must fail"),
        Err(e) => format!("{e:#}"),
    };
    assert!(e.contains("--save-frames"), "{e}");
}

/// The Slurm, Kubernetes and GNU parallel examples of docs/outputs.md (tools/batch/),
/// run through local loops by tools/shard-example.sh with the binary under test.
#[test]
fn readme_batch_examples_run_through_local_loops() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let out = std::process::Command::new("bash")
        .arg(root.join("tools/shard-example.sh"))
        .env("BEATNOTE", env!("CARGO_BIN_EXE_beatnote"))
        .output()
        .expect("running tools/shard-example.sh");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.status.success(),
        "tools/shard-example.sh failed:\n{text}"
    );
    for what in ["Slurm job array", "Kubernetes Indexed Job", "GNU parallel"] {
        assert!(
            text.contains(&format!("{what}: merged EXR and PNG byte-identical")),
            "{what} not checked:\n{text}"
        );
    }
}

/// `RenderOptions::pixel_range` at the library level: every per-pixel output of a range
/// is that range of the full render's, bit for bit.
#[test]
fn a_pixel_range_renders_exactly_those_pixels_of_the_full_image() {
    use beatnote_gpu::{RenderOptions, run_stages};
    let ctx = gpu();
    let dir = tempfile::tempdir().unwrap();
    let mut scene =
        beatnote_scene::load_scene(&write_scene(dir.path(), "plane.toml", 0.5)).unwrap();
    scene.camera.spp = 2;
    let bvh =
        beatnote_bvh::SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index)
            .unwrap();
    let setup = beatnote_transport::TransportSetup::new(&scene);
    let sensor = beatnote_cli::pipeline::sensor_model(&scene).unwrap();
    let run = |range: Option<std::ops::Range<u32>>, tile: Option<u32>| {
        let options = RenderOptions {
            keep_transient: true,
            keep_frames: true,
            tile_pixels: tile,
            pixel_range: range,
            ..Default::default()
        };
        run_stages(&ctx, &setup, &bvh, &sensor, &options, &mut |_| {})
    };
    let full = run(None, None).unwrap();
    let (a, b) = (37u32, 1001u32);
    let (au, bu) = (a as usize, b as usize);
    let part = run(Some(a..b), Some(300)).unwrap();
    assert_eq!((part.width, part.height), (48, 36));
    assert_eq!(part.pixels, full.pixels[au..bu]);
    assert_eq!(part.stats.paths, (b - a) as u64 * 2);
    assert_eq!(part.stats.tiles, 4);
    let fpp = part.frames_per_pixel;
    assert_eq!(
        part.frames.as_deref().unwrap(),
        &full.frames.as_deref().unwrap()[au * fpp..bu * fpp]
    );
    assert_eq!(
        part.steady.as_deref().unwrap(),
        &full.steady.as_deref().unwrap()[au..bu]
    );
    let (pt, ft) = (part.transient.unwrap(), full.transient.unwrap());
    assert_eq!(pt.first_pixel, a);
    assert_eq!(pt.headers, ft.headers[au..bu]);
    let stride = ft.bins as usize + 1;
    assert_eq!(pt.histogram, ft.histogram[au * stride..bu * stride]);
    let (nine, three) = (9, 3); // a reversed range
    for bad in [5..5, 0..48 * 36 + 1, nine..three] {
        let e = run(Some(bad.clone()), None).unwrap_err().to_string();
        assert!(e.contains("pixel range"), "{bad:?}: {e}");
    }
}
