//! `beatnote render SCENE` and friends.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use beatnote_cli::pipeline::{RenderRequest, render_scene};
use beatnote_gpu::GpuContext;
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

#[derive(Parser)]
#[command(
    name = "beatnote",
    version,
    about = "GPU path-traced time-of-flight renderer: scene file → depth EXR"
)]
struct Cli {
    /// Vulkan adapter to use: an index from `beatnote adapters` or part of its name.
    #[arg(long, global = true, env = "BEATNOTE_ADAPTER")]
    adapter: Option<String>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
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
    },
    /// List the Vulkan adapters.
    Adapters,
    /// Print the lines of a scene's sensor that reach the detector, the target line
    /// and the phase error every other line can cause: design a cascade before rendering.
    Spectrum {
        /// The scene file (TOML).
        scene: PathBuf,
    },
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Adapters => {
            let adapters = beatnote_gpu::list_adapters();
            if adapters.is_empty() {
                anyhow::bail!("{}", beatnote_gpu::context::NO_ADAPTER_FIX);
            }
            for (i, a) in adapters.iter().enumerate() {
                println!(
                    "{i}: {} ({:?}, {:?}, driver {})",
                    a.name, a.backend, a.device_type, a.driver_info
                );
            }
            Ok(())
        }
        Command::Spectrum { scene } => {
            let loaded = beatnote_scene::load_scene(&scene)?;
            print!(
                "{}",
                beatnote_cli::spectrum::report(&loaded.sensor)
                    .map_err(|e| anyhow::anyhow!("{e}"))?
            );
            Ok(())
        }
        Command::Render {
            scene,
            out,
            spp,
            seed,
            tile_pixels,
            save_frames,
        } => {
            let ctx = GpuContext::new(cli.adapter.as_deref())?;
            let bar = ProgressBar::new(1000);
            bar.set_style(
                ProgressStyle::with_template("{spinner} rendering [{bar:40}] {percent}% eta {eta}")
                    .expect("valid template")
                    .progress_chars("=> "),
            );
            let request = RenderRequest {
                out_dir: out,
                spp,
                seed,
                tile_pixels,
                save_frames,
            };
            let report = render_scene(&ctx, &scene, &request, &mut |f| {
                bar.set_position((f * 1000.0) as u64)
            })?;
            bar.finish_and_clear();
            for w in report.warnings() {
                eprintln!("warning: {w}");
            }
            println!("{}: {}", scene.display(), report.summary(&ctx.describe()));
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
