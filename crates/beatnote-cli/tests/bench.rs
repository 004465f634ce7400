//! The accuracy-versus-time sweep runs end to end and marks a sensible Pareto front.

use beatnote_cli::bench::{BenchRow, mark_pareto, run};
use beatnote_cli::bench_plot;

fn row(seconds: f64, rmse_m: f64) -> BenchRow {
    BenchRow {
        setting: "x".into(),
        value: String::new(),
        seconds,
        stages: Vec::new(),
        gpu_stages: Vec::new(),
        rmse_m,
        p95_m: rmse_m,
        valid_fraction: 1.0,
        pareto: false,
        first_compile_s: 0.0,
        tracer_output: "histograms",
        model_output_s: 0.0,
    }
}

#[test]
fn pareto_front_keeps_only_undominated_runs() {
    let mut rows = vec![
        row(1.0, 3.0),
        row(2.0, 1.0),
        row(3.0, 2.0),
        row(0.5, 5.0),
        row(2.0, 1.0),
    ];
    mark_pareto(&mut rows);
    let front: Vec<bool> = rows.iter().map(|r| r.pareto).collect();
    assert_eq!(front, vec![true, true, false, true, true]);
}

/// scenes/plane/scene.toml.
fn plane_scene_path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/plane/scene.toml")
}

/// The test GPU (a missing adapter fails the test) and scenes/plane/scene.toml.
fn gpu_and_plane_scene() -> (beatnote_gpu::GpuContext, beatnote_scene::Scene) {
    let ctx = beatnote_gpu::GpuContext::new(None)
        .unwrap_or_else(|e| panic!("GPU tests need a Vulkan adapter: {e}"));
    (
        ctx,
        beatnote_scene::load_scene(&plane_scene_path()).unwrap(),
    )
}

#[test]
fn bench_sweeps_the_plane() {
    let (ctx, mut scene) = gpu_and_plane_scene();
    scene.camera.width_px = 32;
    scene.camera.height_px = 24;
    let dir = tempfile::tempdir().unwrap();
    let md = run(&ctx, &scene, dir.path(), true).unwrap();
    let csv = std::fs::read_to_string(dir.path().join("bench.csv")).unwrap();
    for setting in [
        "spp",
        "max_bounces",
        "temporal_bins",
        "bin_width_opl_m",
        "harmonics",
        "frames",
        "resolution",
        "noise",
        "tracer_output",
    ] {
        assert!(
            csv.lines().any(|l| l.starts_with(&format!("{setting},"))),
            "{setting} missing:\n{csv}"
        );
    }
    assert!(md.contains('★'), "a Pareto front is marked");
    check_plot(&dir.path().join("bench.png"));
    // Noise-free rows of the analytic plane decode within the SPEC §10.2 bound.
    let base = csv.lines().find(|l| l.starts_with("base,")).unwrap();
    let rmse: f64 = base.split(',').nth(10).unwrap().parse().unwrap();
    assert!(rmse < 2e-6, "{base}");
    // GPU seconds per stage (timestamp queries) close each row; none for the absent noise.
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let cells: Vec<&str> = base.split(',').collect();
    for name in ["trace_gpu_s", "modulate_gpu_s", "decode_gpu_s"] {
        let cell = cells[col(name)];
        if ctx.timestamps {
            assert!(cell.parse::<f64>().unwrap() > 0.0, "{name}: {base}");
        } else {
            assert!(cell.is_empty(), "{name}: {base}");
        }
    }
    assert!(cells[col("noise_gpu_s")].is_empty(), "{base}");
    // The context is new: the sweep's first render compiled its pipelines, reported apart.
    let compile: f64 = cells[col("first_compile_s")].parse().unwrap();
    assert!(compile > 0.0, "{base}");
    // Each tracer output forced once, with the model's estimate beside it: on the plane
    // (one sample of direct light, two lines, 64 bins) the phasors cost less.
    let model_s = |output: &str| {
        let row = (csv.lines())
            .find(|l| l.starts_with(&format!("tracer_output,{output},")))
            .unwrap_or_else(|| panic!("no {output} row:\n{csv}"));
        let cells: Vec<&str> = row.split(',').collect();
        assert_eq!(cells[col("tracer_output")], output, "{row}");
        cells[col("model_output_s")].parse::<f64>().unwrap()
    };
    let (h, p) = (model_s("histograms"), model_s("phasors"));
    assert!(0.0 < p && p < h, "model: histograms {h} s, phasors {p} s");
    assert_eq!(
        cells[col("tracer_output")],
        "phasors",
        "auto on the plane: {base}"
    );
    assert!(
        md.contains("Tracer output, scene as given:") && md.contains("auto chose phasors"),
        "{md}"
    );
}

/// The error-against-time plot: a PNG of the documented size with the Pareto front drawn
/// in its colour and something (markers, axes, text) besides the white page.
fn check_plot(path: &std::path::Path) {
    let img = image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8();
    assert_eq!(img.dimensions(), bench_plot::SIZE);
    let front = bench_plot::FRONT_COLOUR;
    let count = |f: &dyn Fn(&image::Rgb<u8>) -> bool| img.pixels().filter(|p| f(p)).count();
    let front_px = count(&|p| p.0 == [front.0, front.1, front.2]);
    let ink_px = count(&|p| p.0 != [255, 255, 255]);
    assert!(
        front_px > 50,
        "{front_px} pixels of the Pareto front's colour"
    );
    assert!(
        ink_px > front_px + 2000,
        "{ink_px} non-white pixels: markers, axes and text"
    );
}

#[test]
fn equal_accuracy_finds_the_fewest_spp_and_times_the_whole_process() {
    use beatnote_cli::bench::{ProcessRun, equal_accuracy};
    let (ctx, mut scene) = gpu_and_plane_scene();
    // Jittered: the error against the pixel-centre depth falls with spp.
    scene.camera.sampling = beatnote_scene::PixelSampling::Jittered;
    scene.camera.width_px = 24;
    scene.camera.height_px = 16;
    let one = equal_accuracy(&ctx, &scene, 1.0, 64, None, 1).unwrap();
    assert!(one.reached);
    assert_eq!(one.tried.len(), 1, "1 m is met at 1 spp");
    let target = one.row.rmse_m * 0.6;
    let found = equal_accuracy(&ctx, &scene, target, 64, None, 1).unwrap();
    assert!(found.reached, "{:?}", found.tried);
    let spps: Vec<u32> = found.tried.iter().map(|t| t.0).collect();
    assert_eq!(spps[..2], [1, 2], "doubling from 1");
    assert!(found.row.rmse_m <= target);
    assert!(
        found.tried[..found.tried.len() - 1]
            .iter()
            .all(|t| t.1 > target)
    );
    // Unreachable: reported as such, never as a fake success.
    let never = equal_accuracy(&ctx, &scene, 1e-12, 2, None, 1).unwrap();
    assert!(!never.reached);
    assert!(never.markdown("test").contains("Not reached by 2 spp"));
    assert!(equal_accuracy(&ctx, &scene, -1.0, 2, None, 1).is_err());

    // The whole process: `beatnote render` of the scene file at the spp found.
    let dir = tempfile::tempdir().unwrap();
    let exe = std::path::Path::new(env!("CARGO_BIN_EXE_beatnote"));
    let path = plane_scene_path();
    let plane = beatnote_scene::load_scene(&path).unwrap();
    let timed = equal_accuracy(
        &ctx,
        &plane,
        1.0,
        4,
        Some(ProcessRun {
            exe,
            scene_path: &path,
            out_dir: dir.path(),
        }),
        2,
    )
    .unwrap();
    let (fast, slow) = timed.process_seconds.expect("timed");
    assert!(fast > 0.0 && fast <= slow);
    assert!(dir.path().join("plane.exr").exists());
    assert!(
        timed
            .markdown("test")
            .contains("whole process (start to EXR")
    );
}
