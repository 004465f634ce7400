//! `beatnote-tools`: generators of the key, resolution-chart and bust meshes (glTF
//! binary) used by the scene files under `scenes/`. Same flags, same bytes.

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;
use std::time::Instant;

use anyhow::Result;
use clap::{Args, Parser, Subcommand};

use beatnote_tools::bust::BustParams;
use beatnote_tools::chart::ChartParams;
#[cfg(feature = "figures")]
use beatnote_tools::figures::{FigureOptions, make_figures};
use beatnote_tools::key::{Groove, KeyParams};
use beatnote_tools::{EnsureAction, Generated, default_scenes_dir};

#[derive(Parser)]
#[command(
    name = "beatnote-tools",
    version,
    about = "Deterministic scene-mesh generators (glTF binary)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Pin-tumbler key: writes OUT (.glb) and OUT with .json (cut and groove geometry).
    Key(KeyArgs),
    /// Resolution chart: writes OUT (.glb) and OUT with .json (every element's centre,
    /// size and height).
    Chart(ChartArgs),
    /// Human bust: writes OUT (.glb).
    Bust(BustArgs),
    /// Generates the default meshes that are missing or stale (made by other parameters
    /// or generator version) under the scenes directory; fast when all are current.
    Ensure {
        /// Scenes directory [default: the repository's scenes/]
        #[arg(long)]
        scenes: Option<PathBuf>,
    },
    #[cfg(feature = "figures")]
    /// Renders the paper's figures (Fig. 5 key, Fig. 6 chart, Fig. 7 bust) from the scene
    /// files and writes them as PNGs, with the chart's CSV and measurements.md.
    Figures {
        /// Where the figures go [default: the repository's docs/figures]
        #[arg(long)]
        out: Option<PathBuf>,
        /// Where every render's EXR and single-panel preview go [default: target/figures]
        #[arg(long)]
        work: Option<PathBuf>,
        /// Half resolution in each direction (about 4× faster; for tests)
        #[arg(long)]
        quick: bool,
        /// Vulkan adapter: an index from `beatnote adapters` or part of its name
        #[arg(long, env = "BEATNOTE_ADAPTER")]
        adapter: Option<String>,
    },
    #[cfg(feature = "figures")]
    /// Benchmarks the adapter (tools/gpu-bench.sh runs this): the adapters present, then
    /// one Markdown table of scene (a) direct at 1024² and 256 spp, the Cornell box at 4
    /// bounces, a 1M-triangle mesh and the key, chart and bust, each with both trace
    /// strategies: paths/s, rays/s, per-stage GPU seconds, device memory.
    GpuBench {
        /// Small sizes (lavapipe, tests): every case shrunk to seconds.
        #[arg(long)]
        quick: bool,
        /// Scenes directory (the bust's mesh is generated there when missing)
        /// [default: the repository's scenes/]
        #[arg(long)]
        scenes: Option<PathBuf>,
        /// Only this strategy (cpu-adapter or gpu) [default: both]
        #[arg(long)]
        strategy: Option<String>,
        /// Vulkan adapter: an index from `beatnote adapters` or part of its name
        #[arg(long, env = "BEATNOTE_ADAPTER")]
        adapter: Option<String>,
    },
    /// Regenerates every default mesh (and sidecar) under the scenes directory.
    All {
        /// Scenes directory [default: the repository's scenes/]
        #[arg(long)]
        scenes: Option<PathBuf>,
    },
}

/// `Y:WIDTH:DEPTH` in millimetres.
#[derive(Clone, Copy)]
struct GrooveArg(Groove);

impl FromStr for GrooveArg {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let v: Vec<f64> = s
            .split(':')
            .map(|t| t.trim().parse::<f64>().map_err(|e| format!("`{t}`: {e}")))
            .collect::<Result<_, _>>()?;
        match v[..] {
            [y_mm, width_mm, depth_mm] => Ok(GrooveArg(Groove {
                y_mm,
                width_mm,
                depth_mm,
            })),
            _ => Err(format!("expected Y:WIDTH:DEPTH (mm), got `{s}`")),
        }
    }
}

impl fmt::Display for GrooveArg {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "{}:{}:{}", self.0.y_mm, self.0.width_mm, self.0.depth_mm)
    }
}

fn default_grooves() -> Vec<GrooveArg> {
    KeyParams::default()
        .grooves
        .into_iter()
        .map(GrooveArg)
        .collect()
}

#[derive(Args)]
struct KeyArgs {
    /// Output .glb [default: scenes/key/key.glb]
    #[arg(long)]
    out: Option<PathBuf>,
    #[arg(long, default_value_t = KeyParams::default().blade_length_mm)]
    blade_length_mm: f64,
    #[arg(long, default_value_t = KeyParams::default().blade_width_mm)]
    blade_width_mm: f64,
    #[arg(long, default_value_t = KeyParams::default().thickness_mm)]
    thickness_mm: f64,
    /// Bitting cut depths, shoulder to tip (0 = no cut)
    #[arg(long, value_delimiter = ',', default_values_t = KeyParams::default().cut_depths_mm)]
    cuts_mm: Vec<f64>,
    /// Distance of the first cut's centre from the shoulder
    #[arg(long, default_value_t = KeyParams::default().first_cut_mm)]
    first_cut_mm: f64,
    #[arg(long, default_value_t = KeyParams::default().cut_pitch_mm)]
    cut_pitch_mm: f64,
    /// Included angle of the V cuts
    #[arg(long, default_value_t = KeyParams::default().cut_angle_deg)]
    cut_angle_deg: f64,
    /// Width of each cut's flat bottom
    #[arg(long, default_value_t = KeyParams::default().cut_flat_mm)]
    cut_flat_mm: f64,
    /// Warding grooves in the front face as Y:WIDTH:DEPTH (mm), comma-separated
    #[arg(long, value_delimiter = ',', default_values_t = default_grooves())]
    grooves: Vec<GrooveArg>,
    #[arg(long, default_value_t = KeyParams::default().groove_start_mm)]
    groove_start_mm: f64,
    #[arg(long, default_value_t = KeyParams::default().groove_end_mm)]
    groove_end_mm: f64,
    #[arg(long, default_value_t = KeyParams::default().bow_radius_mm)]
    bow_radius_mm: f64,
    #[arg(long, default_value_t = KeyParams::default().hole_radius_mm)]
    hole_radius_mm: f64,
}

#[derive(Args)]
struct ChartArgs {
    /// Output .glb [default: scenes/chart/chart.glb]
    #[arg(long)]
    out: Option<PathBuf>,
    /// Element sizes (square side), one row each, bottom to top
    #[arg(long, value_delimiter = ',', default_values_t = ChartParams::default().sizes_um)]
    sizes_um: Vec<f64>,
    /// Element heights above the plate, one column each, left to right
    #[arg(long, value_delimiter = ',', default_values_t = ChartParams::default().heights_um)]
    heights_um: Vec<f64>,
    /// Clear space between elements
    #[arg(long, default_value_t = ChartParams::default().gap_mm)]
    gap_mm: f64,
    #[arg(long, default_value_t = ChartParams::default().margin_mm)]
    margin_mm: f64,
    #[arg(long, default_value_t = ChartParams::default().plate_thickness_mm)]
    plate_thickness_mm: f64,
}

#[derive(Args)]
struct BustArgs {
    /// Output .glb [default: scenes/bust/bust.glb]
    #[arg(long)]
    out: Option<PathBuf>,
    /// Grid spacing around the head and neck (sets the triangle count: ~1/cell²)
    #[arg(long, default_value_t = BustParams::default().fine_cell_mm)]
    fine_cell_mm: f64,
    /// Grid spacing over the torso and the back
    #[arg(long, default_value_t = BustParams::default().coarse_cell_mm)]
    coarse_cell_mm: f64,
    /// Seed of the hair and clothing noise
    #[arg(long, default_value_t = BustParams::default().seed)]
    seed: u64,
    #[arg(long, default_value_t = BustParams::default().hair_strands)]
    hair_strands: u32,
    #[arg(long, default_value_t = BustParams::default().hair_depth_mm)]
    hair_depth_mm: f64,
    #[arg(long, default_value_t = BustParams::default().wrinkle_depth_mm)]
    wrinkle_depth_mm: f64,
    /// Peak-to-trough depth of the clothing folds
    #[arg(long, default_value_t = BustParams::default().fold_depth_mm)]
    fold_depth_mm: f64,
}

fn report(path: &std::path::Path, g: &Generated, started: Instant) {
    println!(
        "{}: {} triangles, {} vertices, {} bytes{} ({:.2} s)",
        path.display(),
        g.triangles,
        g.vertices,
        g.glb.len(),
        if g.sidecar.is_some() {
            " (+ .json sidecar)"
        } else {
            ""
        },
        started.elapsed().as_secs_f64()
    );
}

fn main() -> Result<()> {
    #[cfg(feature = "figures")]
    beatnote_gpu::context::quiet_headless_vulkan();
    let cli = Cli::parse();
    let started = Instant::now();
    let scenes = default_scenes_dir();
    match cli.command {
        Command::Key(a) => {
            let out = a
                .out
                .clone()
                .unwrap_or_else(|| scenes.join(beatnote_tools::KEY_GLB));
            write_and_report(&out, &beatnote_tools::key_files(&a.params())?, started)?;
        }
        Command::Chart(a) => {
            let out = a
                .out
                .clone()
                .unwrap_or_else(|| scenes.join(beatnote_tools::CHART_GLB));
            write_and_report(&out, &beatnote_tools::chart_files(&a.params())?, started)?;
        }
        Command::Bust(a) => {
            let out = a
                .out
                .clone()
                .unwrap_or_else(|| scenes.join(beatnote_tools::BUST_GLB));
            write_and_report(&out, &beatnote_tools::bust_files(&a.params())?, started)?;
        }
        Command::Ensure { scenes: dir } => {
            for (path, action) in beatnote_tools::ensure(&dir.unwrap_or(scenes))? {
                let what = match action {
                    EnsureAction::UpToDate => "up to date",
                    EnsureAction::Generated => "generated",
                };
                println!("{}: {what}", path.display());
            }
        }
        #[cfg(feature = "figures")]
        Command::Figures {
            out,
            work,
            quick,
            adapter,
        } => figures(out, work, quick, adapter.as_deref())?,
        #[cfg(feature = "figures")]
        Command::GpuBench {
            quick,
            scenes: dir,
            strategy,
            adapter,
        } => gpu_bench(
            &dir.unwrap_or(scenes),
            quick,
            strategy.as_deref(),
            adapter.as_deref(),
        )?,
        Command::All { scenes: dir } => {
            for (path, g) in beatnote_tools::regenerate_all(&dir.unwrap_or(scenes))? {
                report(&path, &g, started);
            }
        }
    }
    Ok(())
}

/// Writes a generated mesh (and its sidecar) to `out` and says so.
fn write_and_report(out: &std::path::Path, g: &Generated, started: Instant) -> Result<()> {
    beatnote_tools::write_generated(out, g)?;
    report(out, g, started);
    Ok(())
}

impl KeyArgs {
    fn params(&self) -> KeyParams {
        KeyParams {
            blade_length_mm: self.blade_length_mm,
            blade_width_mm: self.blade_width_mm,
            thickness_mm: self.thickness_mm,
            cut_depths_mm: self.cuts_mm.clone(),
            first_cut_mm: self.first_cut_mm,
            cut_pitch_mm: self.cut_pitch_mm,
            cut_angle_deg: self.cut_angle_deg,
            cut_flat_mm: self.cut_flat_mm,
            grooves: self.grooves.iter().map(|g| g.0).collect(),
            groove_start_mm: self.groove_start_mm,
            groove_end_mm: self.groove_end_mm,
            bow_radius_mm: self.bow_radius_mm,
            hole_radius_mm: self.hole_radius_mm,
            ..KeyParams::default()
        }
    }
}

impl ChartArgs {
    fn params(&self) -> ChartParams {
        ChartParams {
            sizes_um: self.sizes_um.clone(),
            heights_um: self.heights_um.clone(),
            gap_mm: self.gap_mm,
            margin_mm: self.margin_mm,
            plate_thickness_mm: self.plate_thickness_mm,
        }
    }
}

impl BustArgs {
    fn params(&self) -> BustParams {
        BustParams {
            fine_cell_mm: self.fine_cell_mm,
            coarse_cell_mm: self.coarse_cell_mm,
            seed: self.seed,
            hair_strands: self.hair_strands,
            hair_depth_mm: self.hair_depth_mm,
            wrinkle_depth_mm: self.wrinkle_depth_mm,
            fold_depth_mm: self.fold_depth_mm,
        }
    }
}

/// `figures`: renders the paper's figures on the adapter and lists what it wrote.
#[cfg(feature = "figures")]
fn figures(
    out: Option<PathBuf>,
    work: Option<PathBuf>,
    quick: bool,
    adapter: Option<&str>,
) -> Result<()> {
    let defaults = FigureOptions::default_for_repo();
    let opts = FigureOptions {
        out: out.unwrap_or(defaults.out),
        work: work.unwrap_or(defaults.work),
        quick,
        scenes: defaults.scenes,
    };
    let ctx = beatnote_gpu::GpuContext::new(adapter)?;
    println!("rendering on {}", ctx.describe());
    let report = make_figures(&ctx, &opts, &mut |line| println!("{line}"))?;
    for f in &report.files {
        println!("wrote {}", f.display());
    }
    println!(
        "{} renders ({:.1} s of rendering), {:.1} s in all; EXRs and single previews in {}",
        report.renders.len(),
        report.renders.iter().map(|r| r.3).sum::<f64>(),
        report.seconds,
        opts.work.display()
    );
    Ok(())
}

/// `gpu-bench`: the adapters present, then the benchmark table for `strategy` (both
/// when `None`) on the chosen adapter.
#[cfg(feature = "figures")]
fn gpu_bench(
    dir: &std::path::Path,
    quick: bool,
    strategy: Option<&str>,
    adapter: Option<&str>,
) -> Result<()> {
    beatnote_tools::ensure(dir)?;
    let strategies = match strategy {
        None => vec![
            beatnote_gpu::Strategy::CpuAdapter,
            beatnote_gpu::Strategy::Gpu,
        ],
        Some(s) => vec![beatnote_gpu::Strategy::parse(s).map_err(anyhow::Error::msg)?],
    };
    println!("adapters:");
    for (i, a) in beatnote_gpu::list_adapters().iter().enumerate() {
        println!(
            "  {i}: {} ({:?}, {:?}), driver {} {}",
            a.name, a.device_type, a.backend, a.driver, a.driver_info
        );
    }
    let ctx = beatnote_gpu::GpuContext::new(adapter)?;
    println!("benchmarking on {}\n", ctx.describe());
    let cases = beatnote_tools::gpu_bench::cases(dir, quick)?;
    print!(
        "{}",
        beatnote_tools::gpu_bench::run(&ctx, &cases, &strategies)?
    );
    Ok(())
}
