//! Scene file → GPU render → decoded image → files.
//!
//! # Which function to call
//!
//! - [`render_scene`]: what `beatnote render SCENE` does, file to files: loads the scene,
//!   applies the request's `--spp`, `--seed` and `--out`, then [`render_loaded`] and
//!   [`write_report`] (and finishes the transient's files). The CLI and the end-to-end
//!   tests call it.
//! - [`render_loaded`]: the same render of a scene already loaded (and possibly
//!   edited), in memory, with the options a [`RenderRequest`] holds: the memory budget
//!   check, the shard and transient checks, then the BVH and GPU render under the fault
//!   watch. [`write_report`] writes its files when asked. The Python module's
//!   `beatnote.render` is this pair.
//! - [`render_in_memory`]: a scene and [`RenderOptions`] as given (any traversal, output
//!   or transient setting), no budget check and no fault watch: the bench, the figures
//!   and the tests that set GPU options the command line does not. It is not a use of
//!   [`render_loaded`], whose budget check would refuse renders these callers make, whose
//!   fault watch would take over the caller's device's error handlers, and whose request
//!   holds fewer options.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result};
use beatnote_bvh::SceneBvh;
use beatnote_gpu::{GpuContext, RenderOptions, RenderResult};
use beatnote_output::write_exr;
use beatnote_scene::Scene;
use beatnote_sensor::model::SensorModel;
use beatnote_transport::TransportSetup;

pub use crate::images::{
    count_valid, depth_image, depth_image_of, frame_plane, frames_exr_path, frames_image, validity,
    write_depth_outputs,
};
use crate::shard::{Part, Shard, scene_fingerprint};
use crate::transient::{TransientFiles, TransientOut};

/// Overrides from the command line.
#[derive(Debug, Clone, Default)]
pub struct RenderRequest {
    pub out_dir: Option<PathBuf>,
    pub spp: Option<u32>,
    pub seed: Option<u64>,
    pub tile_pixels: Option<u32>,
    /// Also write every frame to `<name>_frames.exr`.
    pub save_frames: bool,
    /// Also take the path-length histograms and their origins ([`crate::transient`]):
    /// [`render_scene`] writes them to `<name>_transient.npy` and
    /// `<name>_transient_origin.npy`; [`render_loaded`] hands them to its caller's
    /// [`TransientOut`].
    pub save_transient: bool,
    /// Render only this shard's pixels to `<name>.part-I-of-N.bin` (merged by
    /// [`crate::shard::merge_parts`]) instead of the EXR and PNG.
    pub shard: Option<Shard>,
    /// Host memory the render may use, MiB (default: `MemAvailable`); see [`crate::budget`].
    pub max_memory_mb: Option<u64>,
    /// What the tracer hands the modulation (default: the cost model's choice).
    pub tracer_output: beatnote_gpu::TransportOutput,
}

/// What a render produced, for the summary line and for tests.
pub struct RenderReport {
    pub scene: Arc<Scene>,
    /// The scene's sensor as frame tables (the frames EXR is laid out by them).
    pub sensor: SensorModel,
    pub result: RenderResult,
    /// [`RenderRequest::shard`]: `result.pixels` holds only the shard's pixels, and
    /// [`write_report`] writes its part file instead of the EXR and PNG.
    pub shard: Option<Shard>,
    /// Pixels that pass every validity test (return seen, amplitude above the floor);
    /// empty for a shard, whose validity is decided at the merge, against the whole image.
    pub valid: Vec<bool>,
    /// The depth EXR and PNG preview of the scene's `[output]`, set by [`write_report`]
    /// (empty before; a shard writes [`Self::part_path`] instead).
    pub exr_path: PathBuf,
    pub png_path: PathBuf,
    /// With [`Self::shard`]: the part file written.
    pub part_path: Option<PathBuf>,
    pub bvh_seconds: f64,
    /// Exact duplicate triangles the BVH build dropped.
    pub duplicates_removed: usize,
    pub write_seconds: f64,
    pub seconds: f64,
}

/// A render of an already loaded (and possibly edited) scene, kept in memory.
pub struct InMemoryRender {
    pub result: RenderResult,
    pub valid: Vec<bool>,
    pub bvh_seconds: f64,
}

/// BVH → transport setup → sensor model → GPU render → validity, without files: the
/// bench and the figure tool render edited scenes through this one sequence.
pub fn render_in_memory(
    ctx: &GpuContext,
    scene: &Scene,
    options: &RenderOptions,
) -> Result<InMemoryRender> {
    let sensor = sensor_model(scene)?;
    if scene.motion.is_some() {
        let m = crate::motion::render_in_motion(ctx, scene, &sensor, options, &mut |_| {})?;
        let valid = validity(&m.result.pixels, scene.sensor.amplitude_floor);
        return Ok(InMemoryRender {
            result: m.result,
            valid,
            bvh_seconds: m.bvh_seconds,
        });
    }
    let t = Instant::now();
    let bvh = build_bvh(scene, &scene.output.name)?;
    let bvh_seconds = t.elapsed().as_secs_f64();
    let result = beatnote_gpu::run_stages(
        ctx,
        &TransportSetup::new(scene),
        &bvh,
        &sensor,
        options,
        &mut |_| {},
    )
    .with_context(|| format!("rendering {}", scene.output.name))?;
    let valid = validity(&result.pixels, scene.sensor.amplitude_floor);
    Ok(InMemoryRender {
        result,
        valid,
        bvh_seconds,
    })
}

/// The BVH of a static scene; errors start with `label`.
fn build_bvh(scene: &Scene, label: &str) -> Result<SceneBvh> {
    SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index)
        .map_err(|e| anyhow::anyhow!("{label}: {e}"))
}

/// The scene's sensor as frame tables (validated when the scene was loaded).
pub fn sensor_model(scene: &Scene) -> Result<SensorModel> {
    scene.sensor.model().map_err(|e| anyhow::anyhow!("{e}"))
}

/// Loads, renders and writes one scene.
pub fn render_scene(
    ctx: &GpuContext,
    scene_path: &Path,
    request: &RenderRequest,
    progress: &mut dyn FnMut(f64),
) -> Result<RenderReport> {
    let start = Instant::now();
    let mut scene = beatnote_scene::load_scene(scene_path)?;
    if let Some(spp) = request.spp {
        anyhow::ensure!(spp >= 1, "--spp must be at least 1");
        anyhow::ensure!(
            spp == 1 || scene.camera.sampling != beatnote_scene::PixelSampling::Center,
            "--spp {spp} with camera.sampling = \"center\" repeats one ray; set sampling = \"jittered\""
        );
        scene.camera.spp = spp;
    }
    if let Some(seed) = request.seed {
        scene.seed = seed;
    }
    if let Some(dir) = &request.out_dir {
        scene.output.directory = dir.clone();
    }
    let (mut report, transient) =
        render_loaded::<TransientFiles>(ctx, Arc::new(scene), request, progress)?;
    if let Some(files) = transient {
        files.finish()?;
    }
    write_report(&mut report, &ctx.describe())?;
    report.seconds = start.elapsed().as_secs_f64();
    Ok(report)
}

/// Renders a loaded scene (its overrides applied) as `render` does, in memory: the
/// budget check, BVH, transport setup, sensor model and GPU render under the fault watch.
/// With `request.save_transient`, the histograms go to a `T` (files or memory), opened
/// once the render is accepted and returned unfinished: the caller finishes it. Nothing
/// else is written: [`write_report`] writes the rest. `request.spp`, `seed` and
/// `out_dir` are not read here (apply them to `scene` first).
pub fn render_loaded<T: TransientOut>(
    ctx: &GpuContext,
    scene: Arc<Scene>,
    request: &RenderRequest,
    progress: &mut dyn FnMut(f64),
) -> Result<(RenderReport, Option<T>)> {
    let start = Instant::now();
    let label = scene
        .source
        .as_ref()
        .map_or_else(|| scene.output.name.clone(), |p| p.display().to_string());
    let total = scene.camera.width_px.saturating_mul(scene.camera.height_px);
    check_shard(request, total, &label)?;
    // Refuse what cannot fit before anything large is allocated (see budget.rs).
    check_budget(ctx, &scene, request)?;
    // A scene in motion builds a BVH per instant it is traced at (motion.rs).
    let t = Instant::now();
    let bvh = match scene.motion {
        None => Some(build_bvh(&scene, &label)?),
        Some(_) => None,
    };
    let mut bvh_seconds = t.elapsed().as_secs_f64();
    let duplicates_removed = bvh.as_ref().map_or(0, |b| b.duplicates_removed);
    let setup = TransportSetup::new(&scene);
    let sensor = sensor_model(&scene)?;
    let transient = (request.save_transient)
        .then(|| T::open(&scene))
        .transpose()?;
    let options = RenderOptions {
        tile_pixels: request.tile_pixels,
        keep_frames: request.save_frames,
        pixel_range: request.shard.map(|s| s.range(total)),
        transient_sink: transient.as_ref().map(T::sink),
        transport_output: request.tracer_output,
        ..Default::default()
    };
    // Device loss and uncaptured device errors become this render's error (faults.rs).
    let faults = crate::faults::FaultWatch::install(ctx);
    faults.preflight(ctx)?;
    let result = match &bvh {
        Some(bvh) => faults
            .run(|| beatnote_gpu::run_stages(ctx, &setup, bvh, &sensor, &options, progress))
            .with_context(|| format!("rendering {label}"))?,
        None => {
            let m = faults
                .run(|| crate::motion::render_in_motion(ctx, &scene, &sensor, &options, progress))
                .with_context(|| format!("rendering {label}"))?;
            bvh_seconds += m.bvh_seconds;
            m.result
        }
    };
    let valid = match request.shard {
        Some(_) => Vec::new(),
        None => validity(&result.pixels, scene.sensor.amplitude_floor),
    };
    let report = RenderReport {
        scene,
        sensor,
        result,
        shard: request.shard,
        valid,
        exr_path: PathBuf::new(),
        png_path: PathBuf::new(),
        part_path: None,
        bvh_seconds,
        duplicates_removed,
        write_seconds: 0.0,
        seconds: start.elapsed().as_secs_f64(),
    };
    Ok((report, transient))
}

/// The memory budget check of [`crate::budget`] for this request (its tile size, the
/// shard's pixels, the frames kept, the memory cap).
fn check_budget(ctx: &GpuContext, scene: &Scene, request: &RenderRequest) -> Result<()> {
    let pixels = scene.camera.width_px as u64 * scene.camera.height_px as u64;
    let options = RenderOptions {
        tile_pixels: request.tile_pixels,
        keep_frames: request.save_frames,
        keep_transient: request.save_transient,
        pixel_range: (request.shard)
            .filter(|_| pixels <= u32::MAX as u64)
            .map(|s| s.range(pixels as u32)),
        transport_output: request.tracer_output,
        ..Default::default()
    };
    crate::budget::check_render(ctx, scene, &options, request.max_memory_mb)?;
    Ok(())
}

/// A shard request fits the image (`total` pixels) and keeps neither frames nor transient.
fn check_shard(request: &RenderRequest, total: u32, label: &str) -> Result<()> {
    if let Some(shard) = request.shard {
        anyhow::ensure!(
            shard.count <= total,
            "--shard {shard}: {label} has only {total} pixels; use at most {total} shards"
        );
        anyhow::ensure!(
            !request.save_frames,
            "--save-frames is not supported with --shard (render the frames unsharded)"
        );
        anyhow::ensure!(
            !request.save_transient,
            "--save-transient is not supported with --shard (render the transient unsharded)"
        );
    }
    Ok(())
}

/// Writes a finished render's files into its scene's output directory: for a shard, the
/// part file (`adapter` is recorded in it); else the depth EXR, the PNG preview and,
/// when kept, the frames EXR. Sets the report's paths and write time. The transient is
/// not written here ([`crate::transient`]).
pub fn write_report(report: &mut RenderReport, adapter: &str) -> Result<()> {
    // A second Ctrl-C waits for the files to be written whole (faults.rs).
    let _writing = crate::faults::writing();
    let t = Instant::now();
    let scene = &report.scene;
    let result = &report.result;
    report.exr_path = scene.output.depth_exr();
    report.png_path = scene.output.preview_png();
    if let Some(shard) = report.shard {
        let total = scene.camera.width_px * scene.camera.height_px;
        let part_path = scene
            .output
            .directory
            .join(shard.file_name(&scene.output.name));
        Part {
            fingerprint: scene_fingerprint(scene),
            seed: scene.seed,
            spp: scene.camera.spp,
            width: result.width,
            height: result.height,
            shard,
            range: shard.range(total),
            beatnote_version: env!("CARGO_PKG_VERSION").to_string(),
            adapter: adapter.to_owned(),
            pixels: result.pixels.clone(),
        }
        .write(&part_path)?;
        report.part_path = Some(part_path);
    } else {
        write_depth_outputs(
            scene,
            result.width,
            result.height,
            &result.pixels,
            &report.valid,
            &report.exr_path,
            &report.png_path,
        )?;
        if let Some(frames) = &result.frames {
            write_exr(
                frames_exr_path(scene),
                &frames_image(&report.sensor, result, frames),
            )?;
        }
    }
    report.write_seconds = t.elapsed().as_secs_f64();
    Ok(())
}

/// A row of the stage table: a stage that ran and what it cost.
#[derive(Debug, Clone)]
pub struct StageRow<'a> {
    pub name: &'a str,
    /// Compute passes dispatched; None for the host's stages (`bvh`, `write`).
    pub dispatches: Option<u32>,
    pub host_seconds: f64,
    /// From timestamp queries; None where the adapter has none or the stage runs on
    /// the host.
    pub gpu_seconds: Option<f64>,
    /// Device memory the stage allocated; None for the host's stages.
    pub device_mib: Option<f64>,
}

impl RenderReport {
    /// How many pixels pass every validity test (0 for a shard: see [`Self::valid`]).
    pub fn valid_pixels(&self) -> usize {
        count_valid(&self.valid)
    }

    /// The stages that ran, in order: `bvh`, the GPU's, `write`.
    pub fn stage_rows(&self) -> Vec<StageRow<'_>> {
        let host = |name, host_seconds| StageRow {
            name,
            dispatches: None,
            host_seconds,
            gpu_seconds: None,
            device_mib: None,
        };
        let gpu = self.result.stats.stages.iter().map(|s| StageRow {
            name: s.name,
            dispatches: Some(s.dispatches),
            host_seconds: s.seconds,
            gpu_seconds: s.gpu_seconds,
            device_mib: Some(s.device_bytes as f64 / (1u64 << 20) as f64),
        });
        std::iter::once(host("bvh", self.bvh_seconds))
            .chain(gpu)
            .chain(std::iter::once(host("write", self.write_seconds)))
            .collect()
    }

    /// One line: what was rendered, how fast, which stages ran and what each cost.
    pub fn summary(&self, adapter: &str) -> String {
        let s = &self.result.stats;
        let cam = &self.scene.camera;
        let stages: Vec<String> = (self.stage_rows().iter())
            .map(|r| format!("{} {:.3}s", r.name, r.host_seconds))
            .collect();
        let valid = self.valid_pixels();
        let (shard, wrote) = match (&self.part_path, self.result.pixels.len()) {
            (Some(part), n) => (
                format!(" (this shard: {n} px)"),
                format!(
                    "validity at merge; wrote {} (merge the parts with `beatnote merge`)",
                    part.display()
                ),
            ),
            (None, _) => (
                String::new(),
                format!(
                    "{valid}/{} px valid; wrote {} and {}",
                    self.valid.len(),
                    self.exr_path.display(),
                    self.png_path.display()
                ),
            ),
        };
        format!(
            "{}x{} px{shard} × {} spp in {:.2}s ({:.3e} paths/s, {:.3e} rays/s) on {adapter}; {} tile(s) of {} px; \
             stages: {}; {wrote}",
            cam.width_px,
            cam.height_px,
            cam.spp,
            self.seconds,
            s.paths as f64 / s.seconds,
            s.rays as f64 / s.seconds,
            s.tiles,
            s.tile_pixels,
            stages.join(", "),
        )
    }

    /// One line per stage that ran: compute passes dispatched, host seconds, GPU
    /// seconds (timestamp queries; "-" where the adapter has none or the stage runs on
    /// the host) and the device memory it allocated.
    pub fn stage_table(&self) -> String {
        let dash = || "-".to_string();
        let mut t = format!(
            "  {:<10} {:>10} {:>9} {:>9} {:>11}\n",
            "stage", "dispatches", "host s", "GPU s", "device MiB"
        );
        for r in self.stage_rows() {
            t += &format!(
                "  {:<10} {:>10} {:>9.4} {:>9} {:>11}\n",
                r.name,
                r.dispatches.map_or_else(dash, |d| d.to_string()),
                r.host_seconds,
                r.gpu_seconds.map_or_else(dash, |g| format!("{g:.4}")),
                r.device_mib.map_or_else(dash, |m| format!("{m:.3}")),
            );
        }
        t += &match (
            self.result.stats.strategy,
            self.result.stats.baked_triangles,
            self.result.stats.camera_lists,
        ) {
            (beatnote_gpu::Strategy::Gpu, ..) => {
                "  strategy gpu: one ray per invocation through the wide BVH (storage buffers)\n"
                    .to_string()
            }
            (_, 0, Some(mean)) => format!(
                "  strategy cpu-adapter: camera rays test their packet's candidate list ({mean:.1} triangles on average), shadow rays traverse the BVH\n"
            ),
            (_, 0, None) => {
                "  strategy cpu-adapter: packets of rays traverse the BVH\n".to_string()
            }
            (_, n, _) => format!(
                "  strategy cpu-adapter: rays test all {n} triangles, baked into the trace shader (a small scene: cheaper than the BVH); shadow rays skip {} that cannot block them\n",
                self.result.stats.shadow_free_triangles
            ),
        };
        if self.result.stats.light0_at_pinhole {
            t += "  the first light sits at the pinhole: no shadow rays toward it from the camera rays' hits (they see it by construction)\n";
        }
        t += &match self.result.stats.phasor_lines {
            0 => format!(
                "  the tracer wrote histograms of {} bins; the modulation read the bins each pixel used\n",
                self.scene.film.temporal_bins
            ),
            n => format!(
                "  the tracer summed the phasors of {n} lines at every path (no histogram, no bin-by-bin modulation)\n"
            ),
        };
        let s = &self.result.stats;
        if s.motion_traces > 0 {
            t += &format!(
                "  the scene moves: {} traces, each of the scene at its own instant ({} piece(s) of every exposure, one more at the middle of the capture for the truth); their frames summed, then decoded once\n",
                s.motion_traces, s.motion_pieces
            );
        }
        t
    }

    /// Things the user should know about (never silently dropped).
    pub fn warnings(&self) -> Vec<String> {
        let mut w = self.scene.load_notes.clone();
        let g = &self.scene.geometry;
        if g.skipped_degenerate + g.skipped_non_finite > 0 {
            w.push(format!(
                "skipped {} degenerate and {} non-finite triangles while loading",
                g.skipped_degenerate, g.skipped_non_finite
            ));
        }
        if self.duplicates_removed > 0 {
            w.push(format!(
                "dropped {} exact duplicate triangles before building the BVH",
                self.duplicates_removed
            ));
        }
        if g.triangles.is_empty() {
            w.push(
                "the scene has no triangles: every pixel is \"no return\" (valid = 0); add a \
                 [[mesh]] (or check that its file has faces)"
                    .to_owned(),
            );
        } else {
            // A [[mesh]] entry whose file gave nothing (empty, or all dropped); in a scene
            // built in code, each material is a mesh.
            let mut per_material = vec![0usize; self.scene.materials.len()];
            for &m in &g.material_index {
                if let Some(n) = per_material.get_mut(m as usize) {
                    *n += 1;
                }
            }
            let per_entry: Vec<usize> = match self.scene.mesh_materials.is_empty() {
                true => per_material,
                false => (self.scene.mesh_materials.iter())
                    .map(|ms| ms.iter().map(|&m| per_material[m as usize]).sum())
                    .collect(),
            };
            for (i, _) in per_entry.iter().enumerate().filter(|(_, n)| **n == 0) {
                w.push(format!(
                    "mesh[{i}] has no triangles (its file is empty, or every triangle was \
                     degenerate or non-finite)"
                ));
            }
            if self.shard.is_none() && !self.valid.iter().any(|&v| v) {
                w.push(
                    "no pixel has a valid return: the geometry is outside the view, unlit, or \
                     below sensor.amplitude_floor"
                        .to_owned(),
                );
            }
        }
        if self.result.stats.overflow_samples > 0 {
            w.push(format!(
                "{} sample paths fell past the last histogram bin (kept in the overflow bin at their mean path); \
                 raise film.temporal_bins or film.bin_width_opl_m to resolve them",
                self.result.stats.overflow_samples
            ));
        }
        w
    }
}
