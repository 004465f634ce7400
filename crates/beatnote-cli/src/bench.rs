//! `beatnote bench SCENE`: what accuracy costs in time. Sweeps one setting at a time
//! from the scene's own values (spp, bounces, bins, bin width, harmonics, frames,
//! resolution, noise; for a scene in motion, pieces per exposure and the scene held
//! still), renders in memory, and measures the time of every stage and the
//! depth error against the noise-free first-hit depth. Writes CSV and a Markdown table
//! with the Pareto front (no other run is both faster and more accurate) marked, and a
//! plot of error against time ([`crate::bench_plot`]).

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use beatnote_gpu::render::TransportOutput;
use beatnote_gpu::{GpuContext, RenderOptions};
use beatnote_scene::{PixelSampling, Scene};
use beatnote_sensor::SensorKind;
use beatnote_sensor::config::{NoiseConfig, PhotonConfig};

pub use crate::bench_row::{BenchRow, mark_pareto};
use crate::pipeline::{InMemoryRender, render_in_memory};

fn measure(
    ctx: &GpuContext,
    scene: &Scene,
    setting: &str,
    value: String,
    options: &RenderOptions,
) -> Result<BenchRow> {
    let start = Instant::now();
    let InMemoryRender {
        result: out,
        valid,
        bvh_seconds: bvh_s,
    } = render_in_memory(ctx, scene, options)?;
    let mut errors: Vec<f64> = Vec::new();
    let mut hits = 0usize;
    for (p, v) in out.pixels.iter().zip(&valid) {
        if p.truth_depth_m > 0.0 {
            hits += 1;
            if *v {
                errors.push((p.depth_m as f64 - p.truth_depth_m as f64).abs());
            }
        }
    }
    errors.sort_by(f64::total_cmp);
    let rmse = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len().max(1) as f64).sqrt();
    let p95 = errors
        .get(((errors.len() as f64 * 0.95) as usize).min(errors.len().saturating_sub(1)))
        .copied()
        .unwrap_or(f64::NAN);
    let mut stages = vec![("bvh".to_string(), bvh_s)];
    stages.extend(
        out.stats
            .stages
            .iter()
            .map(|s| (s.name.to_string(), s.seconds)),
    );
    let gpu_stages = out
        .stats
        .stages
        .iter()
        .filter_map(|s| Some((s.name.to_string(), s.gpu_seconds?)))
        .collect();
    let phasors = out.stats.phasor_lines > 0;
    let costs = (out.stats.output_costs)
        .ok_or_else(|| anyhow::anyhow!("the render reported no cost-model estimate"))?;
    Ok(BenchRow {
        setting: setting.into(),
        value,
        seconds: start.elapsed().as_secs_f64(),
        stages,
        gpu_stages,
        rmse_m: rmse,
        p95_m: p95,
        valid_fraction: errors.len() as f64 / hits.max(1) as f64,
        pareto: false,
        first_compile_s: 0.0,
        tracer_output: TransportOutput::of_lines(out.stats.phasor_lines).name(),
        model_output_s: if phasors {
            costs.phasors_s
        } else {
            costs.histograms_s
        },
    })
}

/// `measure` twice, billed the faster run by [`BenchRow::cost_seconds`]: the first render
/// of a pipeline variant (bounces, noise, ...) pays its shader compilation, reported
/// apart as the row's `first_compile_s` (the cold cost).
fn measure_warm(
    ctx: &GpuContext,
    scene: &Scene,
    setting: &str,
    value: String,
    options: &RenderOptions,
) -> Result<BenchRow> {
    let first = measure(ctx, scene, setting, value.clone(), options)?;
    let again = measure(ctx, scene, setting, value, options)?;
    let first_compile_s = first.stage_seconds("compile");
    let mut row = if again.cost_seconds() < first.cost_seconds() {
        again
    } else {
        first
    };
    row.first_compile_s = first_compile_s;
    Ok(row)
}

/// The sweep's variants of `base`: (setting, value label, scene).
fn variants(base: &Scene, quick: bool) -> Vec<(&'static str, String, Scene)> {
    let mut v = Vec::new();
    v.push(("base", "scene as given".to_string(), base.clone()));
    let spps: &[u32] = if quick { &[1, 4] } else { &[1, 4, 16, 64] };
    for &spp in spps {
        let mut s = base.clone();
        s.camera.spp = spp;
        s.camera.sampling = if spp == 1 {
            PixelSampling::Center
        } else {
            PixelSampling::Jittered
        };
        v.push(("spp", spp.to_string(), s));
    }
    for b in [1u32, 2, 4] {
        let mut s = base.clone();
        s.integrator.max_bounces = b;
        v.push(("max_bounces", b.to_string(), s));
    }
    for bins in [16u32, 64, 256, 1024] {
        let mut s = base.clone();
        s.film.temporal_bins = bins;
        v.push(("temporal_bins", bins.to_string(), s));
    }
    for w in [1e-4, 1e-3, 1e-2] {
        let mut s = base.clone();
        s.film.bin_width_opl_m = w;
        v.push(("bin_width_opl_m", format!("{w:e}"), s));
    }
    for h in [1u32, 3, 7] {
        let mut s = base.clone();
        s.sensor.harmonics = h;
        v.push(("harmonics", h.to_string(), s));
    }
    for n in [3usize, 4, 8] {
        let mut s = base.clone();
        match s.sensor.kind {
            SensorKind::Homodyne => {
                s.sensor.phase_steps_deg = (0..n).map(|k| 360.0 * k as f64 / n as f64).collect()
            }
            SensorKind::Cascade => {
                let rate = s.sensor.frame_rate_hz.unwrap_or(40.0);
                s.sensor.frames = Some(n as u32);
                // Keep the beat below Nyquist: frames sample at least one beat period.
                s.sensor.frame_rate_hz = Some(rate);
            }
        }
        if s.sensor.validate().is_ok() {
            v.push(("frames", n.to_string(), s));
        }
    }
    for scale in [0.5f64, 1.0, 2.0] {
        let mut s = base.clone();
        s.camera.width_px = ((s.camera.width_px as f64 * scale) as u32).max(1);
        s.camera.height_px = ((s.camera.height_px as f64 * scale) as u32).max(1);
        v.push((
            "resolution",
            format!("{}x{}", s.camera.width_px, s.camera.height_px),
            s,
        ));
    }
    let mut s = base.clone();
    s.sensor.photon = Some(PhotonConfig {
        wavelength_m: 850e-9,
        quantum_efficiency: 0.5,
        pixel_pitch_m: Some(10e-6),
        f_number: Some(1.4),
        collection_factor_m2_sr: None,
        attenuation_db: 0.0,
    });
    s.sensor.noise = Some(NoiseConfig {
        shot: true,
        read_noise_e: 3.0,
        ..Default::default()
    });
    v.push(("noise", "shot + 3 e⁻ read".to_string(), s));
    // A scene in motion: what the motion costs (the scene held still at t = 0), and what
    // more pieces per exposure buy (motion.rs).
    if let Some(motion) = &base.motion {
        let mut s = base.clone();
        s.motion = None;
        v.push(("motion", "held still at t = 0".to_string(), s));
        for n in [1u32, 2, 4, 8] {
            let mut s = base.clone();
            s.motion = Some(beatnote_scene::Motion {
                substeps: Some(n),
                ..motion.clone()
            });
            v.push(("motion_substeps", n.to_string(), s));
        }
    }
    v.retain(|(_, _, s)| s.sensor.validate().is_ok());
    v
}

/// Runs the sweep, writes `bench.csv`, `bench.md` and `bench.png` into `dir`, returns
/// the table.
pub fn run(ctx: &GpuContext, scene: &Scene, dir: &Path, quick: bool) -> Result<String> {
    let mut rows = Vec::new();
    for (setting, value, s) in variants(scene, quick) {
        rows.push(measure_warm(
            ctx,
            &s,
            setting,
            value,
            &RenderOptions::default(),
        )?);
    }
    // The scene as given with each tracer output forced: the cost model's estimate
    // beside what each measures.
    let mut outputs = vec![TransportOutput::Histograms];
    if scene.sensor.model()?.lines() <= beatnote_gpu::trace::MAX_PHASOR_LINES {
        outputs.push(TransportOutput::Phasors);
    }
    for output in outputs {
        let options = RenderOptions {
            transport_output: output,
            ..Default::default()
        };
        rows.push(measure_warm(
            ctx,
            scene,
            "tracer_output",
            output.name().into(),
            &options,
        )?);
    }
    mark_pareto(&mut rows);
    let stage_names = [
        "bvh", "upload", "trace", "modulate", "noise", "decode", "readback",
    ];
    // GPU seconds last, so the earlier columns keep their places; empty where untimed.
    let gpu_names = ["trace", "modulate", "noise", "decode"];
    let mut csv = format!(
        "setting,value,total_s,{},rmse_m,p95_m,valid_fraction,pareto,{},first_compile_s,tracer_output,model_output_s\n",
        stage_names.map(|n| format!("{n}_s")).join(","),
        gpu_names.map(|n| format!("{n}_gpu_s")).join(",")
    );
    let mut md = format!(
        "Machine: {}; scene {}x{} px, {} spp. *Tracer output*: what the tracer handed the \
         modulation, and the seconds the cost model of `--tracer-output auto` estimates it \
         adds (beyond the tracing both outputs share).\n\n| setting | value | total s | trace s | modulate+noise+decode s | trace GPU s | modulate+noise+decode GPU s | RMSE | p95 | valid | Pareto | first run: compile s | tracer output (model s) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        ctx.describe(),
        scene.camera.width_px,
        scene.camera.height_px,
        scene.camera.spp
    );
    for r in &rows {
        let stage = |n: &str| r.stage_seconds(n);
        let gpu = |names: &[&str]| r.gpu_seconds(names);
        let cell =
            |t: Option<f64>, digits: usize| t.map_or(String::new(), |t| format!("{t:.digits$}"));
        let _ = writeln!(
            csv,
            "{},{},{:.6},{},{:.6e},{:.6e},{:.4},{},{},{:.6},{},{:.6e}",
            r.setting,
            r.value,
            r.seconds,
            stage_names.map(|n| format!("{:.6}", stage(n))).join(","),
            r.rmse_m,
            r.p95_m,
            r.valid_fraction,
            r.pareto,
            gpu_names.map(|n| cell(gpu(&[n]), 6)).join(","),
            r.first_compile_s,
            r.tracer_output,
            r.model_output_s
        );
        let _ = writeln!(
            md,
            "| {} | {} | {:.3} | {:.3} | {:.3} | {} | {} | {:.2e} m | {:.2e} m | {:.1} % | {} | {:.3} | {} ({:.2e}) |",
            r.setting,
            r.value,
            r.seconds,
            stage("trace"),
            stage("modulate") + stage("noise") + stage("decode"),
            cell(gpu(&["trace"]), 3),
            cell(gpu(&["modulate", "noise", "decode"]), 3),
            r.rmse_m,
            r.p95_m,
            100.0 * r.valid_fraction,
            if r.pareto { "★" } else { "" },
            r.first_compile_s,
            r.tracer_output,
            r.model_output_s
        );
    }
    md.push_str(&output_paragraph(&rows));
    beatnote_output::write_atomic(dir.join("bench.csv"), |w| {
        std::io::Write::write_all(w, csv.as_bytes())
    })?;
    beatnote_output::write_atomic(dir.join("bench.md"), |w| {
        std::io::Write::write_all(w, md.as_bytes())
    })?;
    crate::bench_plot::write(&dir.join("bench.png"), &rows, scene, &ctx.describe())?;
    Ok(md)
}

/// The `tracer_output` rows side by side: measured trace + modulate against the model's
/// estimates, and whether auto (the base row) chose the faster.
fn output_paragraph(rows: &[BenchRow]) -> String {
    let forced = |name: &str| {
        rows.iter()
            .find(|r| r.setting == "tracer_output" && r.value == name)
    };
    let part = |r: &BenchRow| {
        (r.gpu_seconds(&["trace", "modulate"]))
            .unwrap_or_else(|| r.stage_seconds("trace") + r.stage_seconds("modulate"))
    };
    let (Some(h), Some(p), Some(base)) = (
        forced("histograms"),
        forced("phasors"),
        rows.iter().find(|r| r.setting == "base"),
    ) else {
        return String::new();
    };
    let faster = if part(p) <= part(h) {
        "phasors"
    } else {
        "histograms"
    };
    format!(
        "\nTracer output, scene as given: trace + modulate {:.3} s with histograms, {:.3} s \
         with phasors (measured: {faster} faster by {:.1} %); the model estimates histograms \
         add {:.2e} s, phasors {:.2e} s; auto chose {}.\n",
        part(h),
        part(p),
        100.0 * (part(h) - part(p)).abs() / part(h).min(part(p)).max(1e-12),
        h.model_output_s,
        p.model_output_s,
        base.tracer_output
    )
}

/// What reaching a depth accuracy costs: [`equal_accuracy`]'s answer.
#[derive(Debug, Clone)]
pub struct EqualAccuracy {
    pub target_rmse_m: f64,
    /// Every spp tried, in order, with its RMSE (the last reached the target, unless
    /// `reached` is false).
    pub tried: Vec<(u32, f64)>,
    pub reached: bool,
    /// The render at the last spp tried (in memory, the faster of two).
    pub row: BenchRow,
    /// Whole process, start to EXR (`beatnote render --spp N`, warm caches): fastest
    /// of the runs and the slowest.
    pub process_seconds: Option<(f64, f64)>,
}

/// A whole `beatnote render` process to time: the executable, the scene file, and
/// where its outputs go.
#[derive(Debug, Clone, Copy)]
pub struct ProcessRun<'a> {
    pub exe: &'a Path,
    pub scene_path: &'a Path,
    pub out_dir: &'a Path,
}

/// The fewest samples per pixel (1, 2, 4, … up to `max_spp`, the scene's sampling
/// otherwise unchanged) whose depth RMSE against the noise-free first-hit depth is at
/// most `target_rmse_m`, with what that render costs: in memory (every stage) and, when
/// `process` is given, as a whole `beatnote render` process (start to EXR, `runs`
/// times). RMSE is measured as the sweep measures it ([`measure`]).
pub fn equal_accuracy(
    ctx: &GpuContext,
    scene: &Scene,
    target_rmse_m: f64,
    max_spp: u32,
    process: Option<ProcessRun<'_>>,
    runs: usize,
) -> Result<EqualAccuracy> {
    anyhow::ensure!(
        target_rmse_m > 0.0 && target_rmse_m.is_finite(),
        "--target-rmse must be a positive length in metres (got {target_rmse_m})"
    );
    let mut tried = Vec::new();
    let mut spp = 1u32;
    let (row, reached) = loop {
        let mut s = scene.clone();
        s.camera.spp = spp;
        let row = measure_warm(ctx, &s, "spp", spp.to_string(), &RenderOptions::default())?;
        tried.push((spp, row.rmse_m));
        if row.rmse_m <= target_rmse_m {
            break (row, true);
        }
        if spp >= max_spp {
            break (row, false);
        }
        spp = (spp * 2).min(max_spp);
    };
    let process_seconds = match process {
        Some(run) if reached => {
            let mut times = Vec::new();
            for _ in 0..runs.max(1) {
                let t = Instant::now();
                let status = std::process::Command::new(run.exe)
                    .arg("render")
                    .arg(run.scene_path)
                    .args(["--spp", &spp.to_string(), "--out"])
                    .arg(run.out_dir)
                    .stdout(std::process::Stdio::null())
                    .stderr(std::process::Stdio::null())
                    .status()?;
                anyhow::ensure!(status.success(), "`beatnote render` failed ({status})");
                times.push(t.elapsed().as_secs_f64());
            }
            let fastest = times.iter().copied().fold(f64::INFINITY, f64::min);
            let slowest = times.iter().copied().fold(0.0, f64::max);
            Some((fastest, slowest))
        }
        _ => None,
    };
    Ok(EqualAccuracy {
        target_rmse_m,
        tried,
        reached,
        row,
        process_seconds,
    })
}

impl EqualAccuracy {
    /// A Markdown paragraph for `machine`.
    pub fn markdown(&self, machine: &str) -> String {
        let stage = |n: &str| self.row.stage_seconds(n);
        let tried = (self.tried.iter())
            .map(|(spp, e)| format!("{spp} spp: {e:.3e} m"))
            .collect::<Vec<_>>()
            .join(", ");
        let spp = self.tried.last().map_or(0, |t| t.0);
        let mut md = format!(
            "Machine: {machine}. Target depth RMSE {:.3e} m (against the noise-free first-hit depth).\n\nTried: {tried}.\n\n",
            self.target_rmse_m
        );
        if self.reached {
            let _ = write!(
                md,
                "Reached at **{spp} spp** (RMSE {:.3e} m): render in memory {:.3} s (trace {:.3} s, \
                 modulate+noise+decode {:.3} s)",
                self.row.rmse_m,
                self.row.seconds,
                stage("trace"),
                stage("modulate") + stage("noise") + stage("decode")
            );
            match self.process_seconds {
                Some((fast, slow)) => {
                    let _ = writeln!(
                        md,
                        "; whole process (start to EXR, warm caches) {fast:.3} s (slowest {slow:.3} s)."
                    );
                }
                None => md.push_str(".\n"),
            }
        } else {
            let _ = writeln!(
                md,
                "Not reached by {spp} spp (RMSE {:.3e} m): more samples do not lower it here \
                 (a sampling floor such as the box filter's mean-phasor shift, or noise that \
                 spp does not average), or raise --max-spp.",
                self.row.rmse_m
            );
        }
        md
    }
}
