//! What each `beatnote` subcommand does with its parsed arguments and prints: `main.rs`
//! parses the command line and calls one of these; the work is in the modules they
//! call ([`crate::pipeline`], [`crate::shard`], [`crate::bench`], [`crate::spectrum`], …).

use std::path::{Path, PathBuf};

use anyhow::Result;
use beatnote_gpu::GpuContext;
use indicatif::{ProgressBar, ProgressStyle};

use crate::pipeline::{RenderRequest, render_scene};

/// `beatnote init DIR`: writes the starter scene, names each file, says how to render it.
pub fn init(dir: &Path) -> Result<()> {
    for path in crate::init::init(dir)? {
        println!("wrote {}", path.display());
    }
    println!(
        "render it: beatnote render {}",
        dir.join("scene.toml").display()
    );
    Ok(())
}

/// `beatnote adapters`: every adapter, the default marked.
pub fn list_adapters() -> Result<()> {
    beatnote_gpu::context::backends().map_err(|e| anyhow::anyhow!(e))?;
    let adapters = beatnote_gpu::list_adapters();
    if adapters.is_empty() {
        anyhow::bail!("{}", beatnote_gpu::context::NO_ADAPTER_FIX);
    }
    let best = (adapters.iter().enumerate())
        .min_by_key(|(i, a)| (beatnote_gpu::context::best_adapter_rank(a), *i))
        .map(|(i, _)| i);
    for (i, a) in adapters.iter().enumerate() {
        println!(
            "{i}: {} ({:?}, {:?}, driver {}){}",
            a.name,
            a.backend,
            a.device_type,
            a.driver_info,
            if Some(i) == best { "  [default]" } else { "" }
        );
    }
    Ok(())
}

/// `beatnote render SCENE`: renders and writes the scene with a progress bar (Ctrl-C
/// stops it between GPU dispatches), then prints the warnings, the summary and the
/// stage table.
pub fn render(adapter: Option<&str>, scene: &Path, request: &RenderRequest) -> Result<()> {
    let ctx = GpuContext::new(adapter)?;
    let bar = ProgressBar::new(1000);
    bar.set_style(
        ProgressStyle::with_template("{spinner} rendering [{bar:40}] {percent}% eta {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let report = render_scene(&ctx, scene, request, &mut |f| {
        // Ctrl-C stops here, between GPU dispatches (faults.rs).
        crate::faults::check_interrupt();
        bar.set_position((f * 1000.0) as u64)
    })?;
    bar.finish_and_clear();
    for w in report.warnings() {
        eprintln!("warning: {w}");
    }
    println!("{}: {}", scene.display(), report.summary(&ctx.describe()));
    print!("{}", report.stage_table());
    Ok(())
}

/// `beatnote merge --scene SCENE PARTS…`: joins the parts, prints the warnings and the
/// summary.
pub fn merge(scene: &Path, parts: &[PathBuf], out: Option<&Path>) -> Result<()> {
    let report = crate::shard::merge_parts(scene, parts, out)?;
    for w in report.warnings() {
        eprintln!("warning: {w}");
    }
    println!("{}: {}", scene.display(), report.summary());
    Ok(())
}

/// `beatnote materials SCENE`: every mesh file material as it will be rendered
/// ([`materials_table`]).
pub fn materials(scene: &Path) -> Result<()> {
    let (scene, report) = beatnote_scene::load_scene_with_materials(scene)?;
    print!("{}", materials_table(&report));
    for note in &scene.load_notes {
        println!("note: {note}");
    }
    Ok(())
}

/// One line per material of each `[[mesh]]` entry's file: name, triangles, kind, albedo
/// and where it came from, roughness (GGX), emission and where the surface came from.
pub fn materials_table(report: &[beatnote_scene::MaterialReport]) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let mut entry = None;
    for r in report {
        if entry != Some(r.mesh) {
            let _ = writeln!(out, "mesh[{}] {}", r.mesh, r.file.display());
            let _ = writeln!(
                out,
                "  {:<24} {:>9}  {:<10} {:>6}  {:<40} {:>9} {:>16}  surface from",
                "material",
                "triangles",
                "kind",
                "albedo",
                "albedo from",
                "roughness",
                "emission W/m²/sr"
            );
            entry = Some(r.mesh);
        }
        if r.triangles == 0 && r.name.is_none() {
            continue;
        }
        let m = &r.material;
        let kind = match m.kind {
            beatnote_scene::MaterialKind::Lambertian => "lambertian",
            beatnote_scene::MaterialKind::Mirror => "mirror",
            beatnote_scene::MaterialKind::Ggx => "ggx",
        };
        let roughness = match m.kind {
            beatnote_scene::MaterialKind::Ggx => format!("{}", m.roughness),
            _ => "-".into(),
        };
        let name = r.name.clone().unwrap_or_else(|| "(none named)".into());
        let _ = writeln!(
            out,
            "  {:<24} {:>9}  {:<10} {:>6.3}  {:<40} {:>9} {:>16}  {}",
            name,
            r.triangles,
            kind,
            m.albedo,
            r.albedo_from,
            roughness,
            m.emission_w_m2_sr,
            r.surface_from
        );
    }
    out
}

/// `beatnote warmup PATH…`: compiles what every scene in `paths` needs
/// ([`crate::warmup`]), a line per scene, then where the compiled code is kept.
pub fn warmup(adapter: Option<&str>, paths: &[PathBuf]) -> Result<()> {
    let files = crate::warmup::scene_files(paths)?;
    let ctx = GpuContext::new(adapter)?;
    let (mut pipelines, mut compile_s) = (0, 0.0);
    for file in &files {
        let w = crate::warmup::warm(&ctx, file)?;
        println!(
            "{}: {} pipeline(s) compiled in {:.3} s (render {:.3} s)",
            w.scene.display(),
            w.pipelines,
            w.compile_s,
            w.render_s
        );
        pipelines += w.pipelines;
        compile_s += w.compile_s;
    }
    println!(
        "{} scene(s), {pipelines} pipeline(s) compiled in {compile_s:.3} s on {}",
        files.len(),
        ctx.describe()
    );
    let shown = |dir: Option<PathBuf>| dir.map_or("off".to_string(), |d| d.display().to_string());
    println!(
        "kept in: {} (beatnote's pipeline cache), {} (Mesa's shader cache, for Mesa drivers)",
        shown(ctx.pipeline_cache.as_ref().map(|s| s.path.clone())),
        shown(crate::warmup::mesa_shader_cache_dir())
    );
    Ok(())
}

/// `beatnote bench SCENE`: the sweep ([`crate::bench::run`]); prints its table.
pub fn bench_sweep(adapter: Option<&str>, scene: &Path, out: &Path, quick: bool) -> Result<()> {
    let ctx = GpuContext::new(adapter)?;
    let loaded = beatnote_scene::load_scene(scene)?;
    print!("{}", crate::bench::run(&ctx, &loaded, out, quick)?);
    Ok(())
}

/// `beatnote bench SCENE --target-rmse METRES`: the fewest spp that reach it
/// ([`crate::bench::equal_accuracy`], timing 3 whole `beatnote render` processes of
/// this executable into `out/equal_accuracy_renders`); writes and prints
/// `out/equal_accuracy.md`.
pub fn bench_equal_accuracy(
    adapter: Option<&str>,
    scene: &Path,
    out: &Path,
    target_rmse_m: f64,
    max_spp: u32,
) -> Result<()> {
    let ctx = GpuContext::new(adapter)?;
    let loaded = beatnote_scene::load_scene(scene)?;
    let exe = std::env::current_exe()?;
    let renders = out.join("equal_accuracy_renders");
    let process = crate::bench::ProcessRun {
        exe: &exe,
        scene_path: scene,
        out_dir: &renders,
    };
    let found =
        crate::bench::equal_accuracy(&ctx, &loaded, target_rmse_m, max_spp, Some(process), 3)?;
    let md = found.markdown(&ctx.describe());
    beatnote_output::write_atomic(out.join("equal_accuracy.md"), |w| {
        std::io::Write::write_all(w, md.as_bytes())
    })?;
    print!("{md}");
    Ok(())
}

/// `beatnote experiments`: runs them ([`crate::experiments::run`]), prints the summary.
pub fn experiments(out: &Path, samples: usize) -> Result<()> {
    print!("{}", crate::experiments::run(out, samples)?);
    Ok(())
}

/// `beatnote spectrum SCENE`: the sensor's report at the stated return
/// ([`crate::spectrum::report`]), or with `suggest_offsets` the demod offsets that
/// resolve its comb.
pub fn spectrum(
    scene: &Path,
    albedo: f64,
    distance_m: Option<f64>,
    suggest_offsets: bool,
) -> Result<()> {
    let loaded = beatnote_scene::load_scene(scene)?;
    if suggest_offsets {
        return print_suggested_offsets(&loaded.sensor);
    }
    let ret = crate::spectrum::stated_return(&loaded, albedo, distance_m)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    print!(
        "{}",
        crate::spectrum::report(&loaded.sensor, ret.as_ref())
            .map_err(|e| anyhow::anyhow!("{e}"))?
    );
    Ok(())
}

/// `beatnote spectrum SCENE --suggest-offsets`: one `[[sensor.demod]]` frequency per
/// emit element, or why there are none.
fn print_suggested_offsets(sensor: &beatnote_sensor::SensorConfig) -> Result<()> {
    let Some(offsets) = crate::spectrum::suggest_offsets(sensor) else {
        anyhow::bail!("{}", crate::spectrum::NO_OFFSETS_FIX);
    };
    println!(
        "demod offsets that resolve the comb at {} Hz × {} frames (whole DFT bins):",
        sensor.frame_rate_hz.unwrap_or(0.0),
        sensor.frames.unwrap_or(4)
    );
    for (k, (e, d)) in sensor.emit.iter().zip(&offsets).enumerate() {
        println!(
            "  [[sensor.demod]] {k}: frequency_hz = {} (emit {} + {d} Hz)",
            e.frequency_hz + d,
            e.frequency_hz
        );
    }
    Ok(())
}
