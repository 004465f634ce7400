//! `beatnote-tools gpu-bench` (run by tools/gpu-bench.sh): one Markdown table of what
//! the renderer does on the adapter at hand, each case with both trace strategies —
//! paths/s and rays/s of the trace stage, every stage's GPU seconds (timestamp queries),
//! the whole render's wall time and its device memory. Cases: scene (a) (a plane and 8
//! blocks, direct light, 2048 bins), the Cornell box at 4 bounces (8192 bins), a
//! 1M-triangle mesh under (a)'s camera, and the key, chart and bust scene files at
//! their own resolution; `quick` shrinks every case for lavapipe (and the test).

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use beatnote_bvh::SceneBvh;
use beatnote_gpu::{GpuContext, RenderOptions, Strategy};
use beatnote_scene::Scene;
use beatnote_transport::{TransportSetup, test_scenes};

/// One case of the table.
pub struct Case {
    pub name: String,
    pub scene: Scene,
}

fn with_bins(mut scene: Scene, bins: u32) -> Scene {
    scene.film.temporal_bins = bins;
    scene
}

/// The cases, full size or `quick`; scene files from `scenes` (the bust's mesh must
/// exist: [`crate::ensure`]).
pub fn cases(scenes: &Path, quick: bool) -> Result<Vec<Case>> {
    let (a_px, a_spp, b_px, b_spp, mesh_tris) = if quick {
        (64, 4, 32, 2, 20_000)
    } else {
        (1024, 256, 512, 64, 1_000_000)
    };
    let mut out = vec![
        Case {
            name: "(a) plane + blocks, direct".into(),
            scene: with_bins(test_scenes::blocks_plane(a_px, a_px, a_spp, 2), 2048),
        },
        Case {
            name: "(b) Cornell box, 4 bounces".into(),
            scene: with_bins(test_scenes::cornell_box(b_px, b_px, b_spp, 4), 8192),
        },
        Case {
            name: format!("{} mesh, direct", count(mesh_tris as f64)),
            scene: with_bins(
                test_scenes::blocks_plane(a_px, a_px, a_spp, mesh_tris),
                2048,
            ),
        },
    ];
    for (name, file) in [
        ("key, 1 GHz cascade", "key/key_1ghz.toml"),
        ("chart, 1 GHz cascade", "chart/chart_1ghz.toml"),
        ("bust, 1 GHz cascade", "bust/bust_1ghz.toml"),
    ] {
        let path = scenes.join(file);
        let mut scene = beatnote_scene::load_scene(&path)
            .with_context(|| format!("loading {}", path.display()))?;
        if quick {
            crate::render::set_resolution(&mut scene, 48, 32);
            scene.camera.spp = scene.camera.spp.min(4);
        }
        out.push(Case {
            name: name.into(),
            scene,
        });
    }
    Ok(out)
}

/// "20k-triangle", "1.0M-triangle".
fn count(x: f64) -> String {
    if x >= 1e6 {
        format!("{:.1}M-triangle", x / 1e6)
    } else {
        format!("{:.0}k-triangle", x / 1e3)
    }
}

/// Renders every case with every strategy of `strategies`; returns the Markdown report.
pub fn run(ctx: &GpuContext, cases: &[Case], strategies: &[Strategy]) -> Result<String> {
    let info = &ctx.adapter_info;
    let mut md = String::new();
    writeln!(
        md,
        "**{}** ({:?}, {:?}), driver {} {}\n",
        info.name, info.device_type, info.backend, info.driver, info.driver_info
    )?;
    writeln!(
        md,
        "| case | strategy | px | spp | bounces | triangles | trace paths/s | trace rays/s | \
         GPU s: trace / modulate / noise / decode | render s | device MiB | compile s |"
    )?;
    writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|")?;
    for case in cases {
        let scene = &case.scene;
        let bvh = SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index)
            .map_err(|e| anyhow::anyhow!("{}: {e}", case.name))?;
        let setup = TransportSetup::new(scene);
        let sensor = scene.sensor.model().map_err(|e| anyhow::anyhow!("{e}"))?;
        for &strategy in strategies {
            let options = RenderOptions {
                strategy,
                ..Default::default()
            };
            // Warm-up on a 64×64 copy: pipelines built, device set up, outside the timing.
            // (Not smaller: on lavapipe the CPU-adapter strategy's packets of 8 pixels
            // that far apart can exceed its loop budget on the large meshes.)
            let mut warm = setup.clone();
            warm.camera.width = 64;
            warm.camera.height = 64;
            warm.spp = 1;
            let warmed = beatnote_gpu::run_stages(ctx, &warm, &bvh, &sensor, &options, &mut |_| {})
                .with_context(|| format!("{} ({}): warm-up", case.name, strategy.name()))?;
            let t = Instant::now();
            let out = beatnote_gpu::run_stages(ctx, &setup, &bvh, &sensor, &options, &mut |_| {})
                .with_context(|| format!("{} ({})", case.name, strategy.name()))?;
            let seconds = t.elapsed().as_secs_f64();
            let st = &out.stats;
            let stage = |name: &str| st.stage(name);
            let trace_s = stage("trace").map_or(0.0, |s| s.gpu_seconds.unwrap_or(s.seconds));
            let gpu = ["trace", "modulate", "noise", "decode"]
                .map(|n| match stage(n).and_then(|s| s.gpu_seconds) {
                    Some(g) => format!("{g:.4}"),
                    None if stage(n).is_some() => "?".into(),
                    None => "-".into(),
                })
                .join(" / ");
            let device: u64 = st.stages.iter().map(|s| s.device_bytes).sum();
            // The cold cost, apart: what the warm-up compiled, and what the timed render
            // still did (a variant the 64×64 copy did not need), never in the stages.
            let compile_s =
                |st: &beatnote_gpu::RenderStats| st.stage("compile").map_or(0.0, |s| s.seconds);
            let compile = compile_s(&warmed.stats) + compile_s(st);
            writeln!(
                md,
                "| {} | {} | {}×{} | {} | {} | {} | {:.3e} | {:.3e} | {} | {:.3} | {:.1} | {:.3} |",
                case.name,
                st.strategy.name(),
                setup.camera.width,
                setup.camera.height,
                setup.spp,
                setup.max_bounces,
                scene.geometry.triangles.len(),
                st.paths as f64 / trace_s.max(1e-9),
                st.rays as f64 / trace_s.max(1e-9),
                gpu,
                seconds,
                device as f64 / (1u64 << 20) as f64,
                compile,
            )?;
        }
    }
    writeln!(
        md,
        "\npaths/s and rays/s are over the trace stage's GPU time (its host time where the \
         adapter has no timestamps); `?`: no timestamp queries on this adapter; `-`: the \
         stage did not run. Render s: one warm render, upload to decode (no file written). \
         Compile s: the driver compiling the case's pipelines at their first dispatch (the \
         warm-up's and any the timed render still needed), the cold cost kept out of the \
         other columns."
    )?;
    Ok(md)
}
