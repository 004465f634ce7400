//! `beatnote render SCENE` and friends: the command line parsed, and handed to
//! [`beatnote_cli::commands`].

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use beatnote_cli::commands;
use beatnote_cli::pipeline::RenderRequest;
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "beatnote",
    version,
    about = "GPU path-traced time-of-flight renderer: scene file → depth EXR"
)]
struct Cli {
    /// Adapter to use: an index from `beatnote adapters` or part of its name (default:
    /// the best present: discrete GPU, integrated, then CPU).
    #[arg(long, global = true, env = "BEATNOTE_ADAPTER")]
    adapter: Option<String>,
    /// Graphics APIs to look for adapters on: vulkan, metal, dx12 (comma-separated) or
    /// all (default: all the platform has).
    #[arg(long, global = true, env = "BEATNOTE_BACKEND")]
    backend: Option<String>,
    /// How the tracer is shaped: cpu-adapter (packets, uniform-buffer BVH, baked
    /// enclosures, loop budgets: for lavapipe), gpu (one ray per invocation through a
    /// wide BVH in storage buffers) or auto (by the adapter's type).
    #[arg(long, global = true, env = "BEATNOTE_STRATEGY")]
    strategy: Option<String>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Write a commented starter scene (scene.toml, floor.obj, block.obj) that renders
    /// as is into DIR (default: the current directory); overwrites nothing.
    Init {
        /// Where to write it.
        #[arg(default_value = ".")]
        dir: PathBuf,
    },
    /// Render a scene file to a depth EXR and a PNG preview.
    Render {
        /// The scene file (TOML).
        scene: PathBuf,
        /// Output directory (default: the scene's [output] directory).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Samples per pixel (overrides camera.spp).
        #[arg(long)]
        spp: Option<u32>,
        /// Seed of every random stream (overrides the scene's seed).
        #[arg(long)]
        seed: Option<u64>,
        /// Pixels per tile (default: the largest that fits the memory budget).
        #[arg(long)]
        tile_pixels: Option<u32>,
        /// Also write every frame the sensor records to <name>_frames.exr.
        #[arg(long)]
        save_frames: bool,
        /// Also write the path-length histograms to <name>_transient.npy, float32
        /// (height, width, bins + 1, 2) = (Σw, Σw·(L − L_b)), and each pixel's origin
        /// (m) to <name>_transient_origin.npy (streamed: memory stays bounded).
        #[arg(long)]
        save_transient: bool,
        /// Render only shard I of N (0-based; a contiguous range of pixels) to
        /// <name>.part-I-of-N.bin in the output directory instead of the EXR and PNG;
        /// join the parts with `beatnote merge`. Batch engines give the index in the
        /// environment: --shard "$SLURM_ARRAY_TASK_ID/8" (Slurm job arrays),
        /// --shard "$JOB_COMPLETION_INDEX/8" (Kubernetes Indexed Jobs).
        #[arg(long, value_name = "I/N")]
        shard: Option<beatnote_cli::shard::Shard>,
        /// Host memory the render may use, MiB (default: what the machine has available).
        /// A render estimated to need more is refused before it starts, with the estimate
        /// and a resolution that would fit.
        #[arg(long, value_name = "MIB", env = "BEATNOTE_MAX_MEMORY_MB")]
        max_memory_mb: Option<u64>,
        /// What the tracer hands the modulation: per-pixel histograms, or each line's
        /// phasor summed at every path (no histogram); auto: the cheaper by the cost
        /// model (histograms whenever --save-transient needs them).
        #[arg(long, value_enum, default_value_t = TracerOutput::Auto)]
        tracer_output: TracerOutput,
    },
    /// Join the part files of `render --shard I/N` (all N of them) into the depth EXR
    /// and PNG preview, byte-identical to the unsharded render. Needs no GPU.
    Merge {
        /// The scene file the parts were rendered from (TOML).
        #[arg(long)]
        scene: PathBuf,
        /// The part files (<name>.part-I-of-N.bin), in any order.
        #[arg(required = true)]
        parts: Vec<PathBuf>,
        /// The EXR to write; the PNG goes next to it (default: <name>.exr in the
        /// directory of the first part, where `render --out DIR` would have written it).
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
    /// List the Vulkan adapters.
    Adapters,
    /// List every material of every mesh of a scene as it will be rendered: its name in
    /// the file, triangles, kind, albedo at the sensor's wavelength, roughness, emission,
    /// and where each value came from.
    Materials {
        /// The scene file (TOML).
        scene: PathBuf,
    },
    /// Compile ahead of time every pipeline the scenes need: renders each scene file
    /// (PATHs: files, or directories searched for *.toml) once in memory, writing
    /// nothing, so later renders start warm from the pipeline and driver caches.
    Warmup {
        #[arg(required = true, value_name = "PATH")]
        paths: Vec<PathBuf>,
    },
    /// What accuracy costs in time: sweep spp, bounces, bins, harmonics, frames,
    /// resolution and noise from a scene; CSV + Markdown with the Pareto front.
    Bench {
        scene: PathBuf,
        #[arg(long, default_value = "out/bench")]
        out: PathBuf,
        /// Fewer spp steps (for tests and slow adapters).
        #[arg(long)]
        quick: bool,
        /// Instead of the sweep: the fewest spp (1, 2, 4, …) whose depth RMSE is at
        /// most this many metres, and what that render costs in memory and as a whole
        /// `beatnote render` process (speed at equal accuracy).
        #[arg(long, value_name = "METRES")]
        target_rmse: Option<f64>,
        /// With --target-rmse: the most spp to try.
        #[arg(long, default_value_t = 4096)]
        max_spp: u32,
    },
    /// Reproduce the paper's precision experiments (Figs. 9–11) as CSV + Markdown.
    Experiments {
        /// Output directory.
        #[arg(long, default_value = "out/experiments")]
        out: PathBuf,
        /// Decoded samples per point (the paper used 200).
        #[arg(long, default_value_t = 200)]
        samples: usize,
    },
    /// Compare two EXRs (B against A): RMSE, max and p99 |B − A| over pixels valid in
    /// both, validity-mask disagreement; exits non-zero beyond the given tolerances.
    Compare(beatnote_cli::compare::CompareArgs),
    /// Print the lines of a scene's sensor that reach the detector, the target line
    /// and the phase error every other line can cause: design a cascade before rendering.
    Spectrum {
        /// The scene file (TOML).
        scene: PathBuf,
        /// Beat comb noise margins: the albedo of the stated return (a fronto-parallel
        /// Lambertian surface lit by the scene's first light).
        #[arg(long, default_value_t = 0.5)]
        albedo: f64,
        /// Beat comb noise margins: the stated return's distance from the camera, m
        /// (default: the middle of the comb's unambiguous range).
        #[arg(long, value_name = "METRES")]
        distance_m: Option<f64>,
        /// Print demod offsets that resolve the comb (its comb_lines, else every signed
        /// sum of the emit elements) at the scene's frame rate and frame count.
        #[arg(long)]
        suggest_offsets: bool,
    },
}

/// Calls the subcommand's function in [`beatnote_cli::commands`].
fn run(cli: Cli) -> Result<()> {
    let adapter = cli.adapter.as_deref();
    match cli.command {
        Command::Init { dir } => commands::init(&dir),
        Command::Adapters => commands::list_adapters(),
        Command::Materials { scene } => commands::materials(&scene),
        Command::Warmup { paths } => commands::warmup(adapter, &paths),
        Command::Compare(args) => beatnote_cli::compare::run(&args),
        Command::Merge { scene, parts, out } => commands::merge(&scene, &parts, out.as_deref()),
        Command::Bench {
            scene,
            out,
            quick,
            target_rmse: None,
            ..
        } => commands::bench_sweep(adapter, &scene, &out, quick),
        Command::Bench {
            scene,
            out,
            target_rmse: Some(target),
            max_spp,
            ..
        } => commands::bench_equal_accuracy(adapter, &scene, &out, target, max_spp),
        Command::Experiments { out, samples } => commands::experiments(&out, samples),
        Command::Spectrum {
            scene,
            albedo,
            distance_m,
            suggest_offsets,
        } => commands::spectrum(&scene, albedo, distance_m, suggest_offsets),
        Command::Render {
            scene,
            out,
            spp,
            seed,
            tile_pixels,
            save_frames,
            save_transient,
            shard,
            max_memory_mb,
            tracer_output,
        } => {
            let request = RenderRequest {
                out_dir: out,
                spp,
                seed,
                tile_pixels,
                save_frames,
                save_transient,
                shard,
                max_memory_mb,
                tracer_output: tracer_output.into(),
            };
            commands::render(adapter, &scene, &request)
        }
    }
}

/// `--tracer-output`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum TracerOutput {
    Auto,
    Histograms,
    Phasors,
}

impl From<TracerOutput> for beatnote_gpu::TransportOutput {
    fn from(t: TracerOutput) -> Self {
        match t {
            TracerOutput::Auto => Self::Auto,
            TracerOutput::Histograms => Self::Histograms,
            TracerOutput::Phasors => Self::Phasors,
        }
    }
}

fn main() -> ExitCode {
    beatnote_gpu::context::quiet_headless_vulkan();
    let cli = Cli::parse();
    if let Some(b) = &cli.backend {
        // GpuContext reads BEATNOTE_BACKEND; --backend overrides it for this process.
        // SAFETY: no other thread exists yet (the interrupt handler starts below).
        unsafe { std::env::set_var("BEATNOTE_BACKEND", b) };
    }
    if let Some(name) = &cli.strategy {
        if let Err(e) = beatnote_gpu::Strategy::parse(name) {
            eprintln!("error: --strategy / BEATNOTE_STRATEGY: {e}");
            return ExitCode::from(2);
        }
        // Strategy::Auto reads BEATNOTE_STRATEGY; --strategy overrides it.
        // SAFETY: no other thread exists yet.
        unsafe { std::env::set_var("BEATNOTE_STRATEGY", name) };
    }
    if let Err(e) = beatnote_cli::faults::install_interrupt_handler() {
        eprintln!("warning: cannot handle Ctrl-C ({e}); an interrupt ends the process at once");
    }
    // `check_interrupt` unwinds with `Interrupted` out of the render: every destructor
    // has run (temporary files are gone), nothing new was written.
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run(cli)));
    match outcome {
        Ok(Ok(())) if beatnote_cli::faults::interrupted() => {
            eprintln!("interrupted after the outputs were written");
            ExitCode::from(130)
        }
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
        Err(payload) if payload.is::<beatnote_cli::faults::Interrupted>() => {
            eprintln!("interrupted: nothing was written; the previous outputs are intact");
            ExitCode::from(130)
        }
        Err(payload) => std::panic::resume_unwind(payload),
    }
}
