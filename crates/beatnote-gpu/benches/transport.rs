//! Transport benchmark (a bench binary, not a timed test): paths/s, rays/s, peak memory
//! and the adapter for the two reference scenes of issue 3, and the scaling of time with
//! triangles, pixels, samples and bins.
//!
//! ```sh
//! cargo bench -p beatnote-gpu --bench transport              # full (1024 spp)
//! cargo bench -p beatnote-gpu --bench transport -- --quick   # 64 spp, sweeps at 16 spp
//! cargo bench -p beatnote-gpu --bench transport -- --only a  # one case: a, b, tris, px, spp, bins
//! cargo bench -p beatnote-gpu --bench transport -- --quick --only tris,px,spp,bins --repeat 3
//! cargo bench -p beatnote-gpu --bench transport -- --quick --only wide   # the kept wide BVH
//! ```
//!
//! `--every-bin` modulates every histogram bin instead of the range the tracer wrote;
//! `--phasors` / `--histograms` force the tracer's output (default: the cost model).
//! `--only` takes a comma-separated list; `--repeat N` times each case N times and keeps
//! the fastest (the others' load on a shared machine only ever slows a run down);
//! `--bvh` traces every case through the BVH (`Traversal::Bvh`) instead of letting small
//! path-traced scenes bake their triangles into the shader and direct-light scenes test
//! camera rays against candidate lists. Each line says which ran ("bvh", "baked" or
//! "lists").
//!
//! `--only wide` measures what the GPU strategy's kept wide BVH saves: two meshes of the
//! same size rendered alternately (A, B, A, B: every render builds and uploads its wide
//! BVH, the device keeps one) against one rendered again and again (A, A, A: the kept
//! one is reused), three rounds each, fastest and range of the upload stage and of the
//! whole render.
//!
//! After each scaling sweep (triangles 1k → 1M, pixels, spp, bins) the exponent k of the
//! least-squares power law `time ∝ x^k` ([`beatnote_gpu::scaling::PowerLaw`]) is printed
//! with its R², for the trace stage and end to end, as a Markdown row; the whole table
//! is printed again at the end, ready to paste into docs/performance.md.
//!
//! Peak memory is the process's peak resident set (VmHWM, reset before each case via
//! /proc/self/clear_refs): with lavapipe the "device" buffers live in host memory, so it
//! covers them; the device bytes the tracer allocated are printed too. "trace" paths/s is
//! the trace stage alone (what a transient renderer such as mitransient does); "total"
//! adds modulation and decode. On a shared machine, CPU seconds (all of lavapipe's
//! threads run in this process) and the 1-minute load are printed too: paths per CPU-s ×
//! the core count is what an idle machine reaches.

use std::time::Instant;

use beatnote_bvh::SceneBvh;
use beatnote_gpu::scaling::PowerLaw;
use beatnote_gpu::{GpuContext, RenderOptions, Strategy, TransportOutput, Traversal, run_stages};
use beatnote_scene::Scene;
use beatnote_transport::{TransportSetup, test_scenes};

struct Case {
    name: String,
    scene: Scene,
}

fn vm_hwm_bytes() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        .map_or(0, |kb| kb * 1024)
}

/// CPU seconds of this process (all threads: lavapipe's workers run in it), which is
/// steadier than wall time on a shared machine.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the command name: utime is the 14th, stime the 15th (clock ticks).
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<&str> = rest.split_whitespace().collect();
    let field = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    (field(11) + field(12)) / 100.0
}

fn reset_peak() {
    // "5" resets the peak RSS (Linux ≥ 4.0); harmless where unsupported.
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// What a scaling sweep needs of one case.
struct Measured {
    triangles: usize,
    width: u32,
    height: u32,
    spp: u32,
    bins: u32,
    trace_s: f64,
    total_s: f64,
    /// CPU seconds of the whole render: steadier than wall time on a shared machine.
    cpu_s: f64,
}

/// How a case renders: the traversal, and whether to modulate every bin (`--every-bin`)
/// instead of the range the tracer wrote (to measure what the range saves).
#[derive(Clone, Copy)]
struct Mode {
    traversal: Traversal,
    modulate_every_bin: bool,
    transport_output: TransportOutput,
}

fn run(ctx: &GpuContext, case: &Case, repeat: usize, mode: Mode) -> Measured {
    let scene = &case.scene;
    reset_peak();
    let t = Instant::now();
    let bvh =
        SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index).expect("bvh");
    let bvh_s = t.elapsed().as_secs_f64();
    let setup = TransportSetup::new(scene);
    let sensor = scene.sensor.model().expect("sensor");
    let go = |setup: &TransportSetup, what: &str| {
        run_stages(
            ctx,
            setup,
            &bvh,
            &sensor,
            &RenderOptions {
                traversal: mode.traversal,
                modulate_every_bin: mode.modulate_every_bin,
                transport_output: mode.transport_output,
                ..Default::default()
            },
            &mut |_| {},
        )
        .expect(what)
    };
    // Warm-up at 1 spp: the process's first render pays one-time device and driver
    // setup outside the timing, and builds the pipeline variants the case uses (the
    // device keeps them: GpuContext's memo), as mitransient's warm-up JITs its kernels:
    // `total` is a warm render. (The same image: whether camera lists pay depends on
    // what each packet of pixels sees.) A variant the warm-up did not build (the cost
    // model may choose another tracer output at other spp) is built inside `total`.
    {
        let mut warm = setup.clone();
        warm.spp = 1;
        go(&warm, "warm-up");
    }
    // The fastest of `repeat` renders: on a shared machine the others' load only ever
    // slows a run down.
    let (out, total_s, cpu_s) = (0..repeat.max(1))
        .map(|_| {
            let t = Instant::now();
            let cpu0 = cpu_seconds();
            let out = go(&setup, "render");
            (out, t.elapsed().as_secs_f64(), cpu_seconds() - cpu0)
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("at least one render");
    let st = &out.stats;
    let trace_s: f64 = st
        .stages
        .iter()
        .filter(|s| s.name == "trace")
        .map(|s| s.seconds)
        .sum();
    let stages: Vec<String> = st
        .stages
        .iter()
        .map(|s| match s.gpu_seconds {
            // Host seconds, and the GPU seconds of its passes (timestamp queries).
            Some(g) => format!("{} {:.3}s (GPU {:.3}s)", s.name, s.seconds, g),
            None => format!("{} {:.3}s", s.name, s.seconds),
        })
        .collect();
    println!(
        "{:<28} {:>4}x{:<4} {:>5} spp {:>2} bnc {:>5} bins {:>8} tris {:>5} | trace {:>7.3}s {:>9.3e} paths/s {:>9.3e} rays/s | \
         total {:>7.3}s {:>9.3e} paths/s, {:.2} CPU-s = {:.3e} paths per CPU-s | load {} | peak RSS {:>7.1} MiB, trace buffers {:>7.1} MiB, {} tile(s) of {} px | bvh {:.3}s, {}",
        case.name,
        setup.camera.width,
        setup.camera.height,
        setup.spp,
        setup.max_bounces,
        setup.bins,
        scene.geometry.triangles.len(),
        format!(
            "{}{}",
            match (st.baked_triangles > 0, st.camera_lists.is_some()) {
                (true, _) => "baked",
                (false, true) => "lists",
                (false, false) => "bvh",
            },
            if st.phasor_lines > 0 { "+ph" } else { "" }
        ),
        trace_s,
        st.paths as f64 / trace_s,
        st.rays as f64 / trace_s,
        total_s,
        st.paths as f64 / total_s,
        cpu_s,
        st.paths as f64 / cpu_s.max(1e-9),
        std::fs::read_to_string("/proc/loadavg")
            .ok()
            .and_then(|l| l.split_whitespace().next().map(str::to_owned))
            .unwrap_or_default(),
        vm_hwm_bytes() as f64 / (1 << 20) as f64,
        st.trace_device_bytes as f64 / (1 << 20) as f64,
        st.tiles,
        st.tile_pixels,
        bvh_s,
        stages.join(", "),
    );
    Measured {
        triangles: scene.geometry.triangles.len(),
        width: setup.camera.width,
        height: setup.camera.height,
        spp: setup.spp,
        bins: setup.bins,
        trace_s,
        total_s,
        cpu_s,
    }
}

/// A scaling sweep: the group's name in `--only`, what it varies, that quantity (the
/// fit's x) and how the table writes it.
struct Sweep {
    group: &'static str,
    varied: &'static str,
    x: fn(&Measured) -> f64,
    label: fn(&Measured) -> String,
}

const SWEEPS: [Sweep; 4] = [
    Sweep {
        group: "tris",
        varied: "triangles",
        x: |m| m.triangles as f64,
        label: |m| count(m.triangles as f64),
    },
    Sweep {
        group: "px",
        varied: "pixels",
        x: |m| f64::from(m.width) * f64::from(m.height),
        label: |m| format!("{}×{}", m.width, m.height),
    },
    Sweep {
        group: "spp",
        varied: "spp",
        x: |m| f64::from(m.spp),
        label: |m| m.spp.to_string(),
    },
    Sweep {
        group: "bins",
        varied: "bins",
        x: |m| f64::from(m.bins),
        label: |m| m.bins.to_string(),
    },
];

/// A count as docs/performance.md writes it: 1.2k, 10k, 1.0M, 256.
fn count(x: f64) -> String {
    let (v, unit) = if x >= 1e6 {
        (x / 1e6, "M")
    } else if x >= 1e3 {
        (x / 1e3, "k")
    } else {
        (x, "")
    };
    match (unit, v < 10.0) {
        ("", _) => format!("{v:.0}"),
        (_, true) => format!("{v:.1}{unit}"),
        (_, false) => format!("{v:.0}{unit}"),
    }
}

fn exponent(fit: Option<PowerLaw>) -> String {
    fit.map_or_else(
        || "–".into(),
        |f| format!("{:.2} (R² {:.2})", f.exponent, f.r_squared),
    )
}

/// The columns of [`scaling_row`].
const SCALING_COLUMNS: [&str; 8] = [
    "varied",
    "values",
    "trace s",
    "k (trace)",
    "total s",
    "k (total)",
    "CPU s",
    "k (CPU)",
];

/// The Markdown header of the Scaling table.
fn scaling_header() -> String {
    format!(
        "| {} |\n|{}",
        SCALING_COLUMNS.join(" | "),
        "---|".repeat(SCALING_COLUMNS.len())
    )
}

/// The fitted exponents of one sweep as a row of the Scaling table in docs/performance.md.
fn scaling_row(sweep: &Sweep, runs: &[Measured]) -> String {
    let x: Vec<f64> = runs.iter().map(sweep.x).collect();
    let join = |v: &mut dyn Iterator<Item = String>| v.collect::<Vec<_>>().join(" / ");
    let fit = |t: fn(&Measured) -> f64| {
        PowerLaw::fit(
            &x.iter()
                .zip(runs)
                .map(|(&x, m)| (x, t(m)))
                .collect::<Vec<_>>(),
        )
    };
    let column = |t: fn(&Measured) -> f64| {
        format!(
            "{} | {}",
            join(&mut runs.iter().map(|m| format!("{:.3}", t(m)))),
            exponent(fit(t))
        )
    };
    format!(
        "| {} | {} | {} | {} | {} |",
        sweep.varied,
        join(&mut runs.iter().map(sweep.label)),
        column(|m| m.trace_s),
        column(|m| m.total_s),
        column(|m| m.cpu_s),
    )
}

fn with(mut scene: Scene, bins: u32) -> Scene {
    scene.film.temporal_bins = bins;
    scene
}

/// `--only wide`: the GPU strategy's wide BVH built at every render (two meshes
/// alternating: the device keeps one) against kept across renders of one mesh.
fn wide_memo(ctx: &GpuContext, quick: bool) {
    let triangles = if quick { 20_000 } else { 1_000_000 };
    // B is A moved 1 mm away from the camera: the same size and cost, other triangles.
    let meshes = [0.0f32, -1e-3].map(|shift_z_m| {
        let mut scene = test_scenes::blocks_plane(64, 64, 4, triangles);
        for v in scene.geometry.triangles.iter_mut().flatten() {
            v.z += shift_z_m;
        }
        let bvh = SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index)
            .expect("bvh");
        let setup = TransportSetup::new(&scene);
        let sensor = scene.sensor.model().expect("sensor");
        (setup, bvh, sensor)
    });
    let options = RenderOptions {
        strategy: Strategy::Gpu,
        ..Default::default()
    };
    // (upload s, whole render s, reused) of one render of mesh `i`.
    let render = |i: usize| {
        let (setup, bvh, sensor) = &meshes[i];
        let t = Instant::now();
        let out = run_stages(ctx, setup, bvh, sensor, &options, &mut |_| {}).expect("render");
        let upload_s: f64 = out
            .stats
            .stages
            .iter()
            .filter(|s| s.name == "upload")
            .map(|s| s.seconds)
            .sum();
        (
            upload_s,
            t.elapsed().as_secs_f64(),
            out.stats.wide_bvh_reused,
        )
    };
    // Warm-up: both meshes' pipelines, outside the timing; the device keeps A's.
    render(1);
    render(0);
    let (mut rebuilt, mut kept) = (Vec::new(), Vec::new());
    for _ in 0..3 {
        // Starts with B: the device holds A's wide BVH here.
        for i in [1, 0, 1, 0] {
            let r = render(i);
            assert!(!r.2, "alternating meshes must rebuild the wide BVH");
            rebuilt.push(r);
        }
        for _ in 0..4 {
            let r = render(0);
            assert!(r.2, "the same mesh again must reuse the kept wide BVH");
            kept.push(r);
        }
    }
    let span = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(0.0, f64::max);
        (lo, hi)
    };
    for (what, runs) in [
        ("built every render", &rebuilt),
        ("kept across renders", &kept),
    ] {
        let (u, w) = (
            span(&runs.iter().map(|r| r.0).collect::<Vec<_>>()),
            span(&runs.iter().map(|r| r.1).collect::<Vec<_>>()),
        );
        println!(
            "wide BVH {what:<20} {triangles} tris, 64x64, 4 spp, gpu strategy | upload {:.4}s ({:.4}–{:.4}) | render {:.4}s ({:.4}–{:.4}) | {} renders",
            u.0,
            u.0,
            u.1,
            w.0,
            w.0,
            w.1,
            runs.len()
        );
    }
}

/// The command line: see the module documentation.
struct Args {
    quick: bool,
    mode: Mode,
    /// The `--only` groups, comma-separated.
    only: Option<String>,
    spp: u32,
    repeat: usize,
    /// `--bins`: every case's temporal bins.
    bins_override: Option<u32>,
}

/// The value after `flag` in `args`, parsed.
fn value_after<T: std::str::FromStr>(args: &[String], flag: &str) -> Option<T> {
    args.iter()
        .position(|a| a == flag)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
}

fn parse_args() -> Args {
    let args: Vec<String> = std::env::args().collect();
    let has = |flag: &str| args.iter().any(|a| a == flag);
    let quick = has("--quick");
    let traversal = if has("--bvh") {
        Traversal::Bvh
    } else {
        Traversal::Auto
    };
    let mode = Mode {
        traversal,
        modulate_every_bin: has("--every-bin"),
        transport_output: if has("--phasors") {
            TransportOutput::Phasors
        } else if has("--histograms") {
            TransportOutput::Histograms
        } else {
            TransportOutput::Auto
        },
    };
    Args {
        quick,
        mode,
        only: value_after(&args, "--only"),
        spp: value_after(&args, "--spp").unwrap_or(if quick { 64 } else { 1024 }),
        repeat: value_after(&args, "--repeat").unwrap_or(1),
        bins_override: value_after(&args, "--bins"),
    }
}

/// The sweeps' spp.
fn sweep_spp(args: &Args) -> u32 {
    if args.quick { 16 } else { 64 }
}

/// Every case with its `--only` group, in the order they run: the reference scenes (a)
/// and (b), then the sweeps.
fn cases(args: &Args) -> Vec<(&'static str, Case)> {
    let with = |scene: Scene, bins: u32| with(scene, args.bins_override.unwrap_or(bins));
    let (spp, sweep_spp) = (args.spp, sweep_spp(args));
    let mut cases: Vec<(&str, Case)> = Vec::new();
    let mut push =
        |group: &'static str, name: String, scene: Scene| cases.push((group, Case { name, scene }));
    push(
        "a",
        "(a) blocks plane, direct".into(),
        with(test_scenes::blocks_plane(128, 128, spp, 2), 2048),
    );
    push(
        "b",
        "(b) cornell box, 4 bounces".into(),
        with(test_scenes::cornell_box(128, 128, spp, 4), 8192),
    );
    for &n in &[1_000usize, 10_000, 100_000, 1_000_000] {
        push(
            "tris",
            format!("triangles {n}"),
            with(test_scenes::blocks_plane(128, 128, sweep_spp, n), 2048),
        );
    }
    for &w in &[64u32, 128, 256] {
        push(
            "px",
            format!("pixels {w}x{w}"),
            with(test_scenes::blocks_plane(w, w, sweep_spp, 2), 2048),
        );
    }
    for &s in &[16u32, 64, 256] {
        push(
            "spp",
            format!("spp {s}"),
            with(test_scenes::blocks_plane(128, 128, s, 2), 2048),
        );
    }
    for &b in &[256u32, 2048, 8192] {
        push(
            "bins",
            format!("bins {b}"),
            with(test_scenes::blocks_plane(128, 128, sweep_spp, 2), b),
        );
    }
    cases
}

fn main() {
    // Before any thread: no XDG_RUNTIME_DIR complaints on headless machines.
    beatnote_gpu::context::quiet_headless_vulkan();
    let args = parse_args();
    let ctx = GpuContext::new(std::env::var("BEATNOTE_ADAPTER").ok().as_deref()).expect("GPU");
    println!(
        "adapter: {} | driver: {} | host: {} CPUs, {}",
        ctx.describe(),
        ctx.adapter_info.driver_info,
        std::thread::available_parallelism().map_or(0, |n| n.get()),
        std::env::consts::ARCH
    );
    let only = |group: &str| {
        args.only
            .as_deref()
            .is_none_or(|o| o.split(',').any(|o| o == group))
    };
    let cases = cases(&args);
    let mut groups: Vec<&str> = cases.iter().map(|(g, _)| *g).collect();
    groups.dedup();
    let mut rows = Vec::new();
    for group in groups {
        if !only(group) {
            continue;
        }
        let runs: Vec<Measured> = cases
            .iter()
            .filter(|(g, _)| *g == group)
            .map(|(_, case)| run(&ctx, case, args.repeat, args.mode))
            .collect();
        if let Some(sweep) = SWEEPS.iter().find(|s| s.group == group) {
            let row = scaling_row(sweep, &runs);
            println!("scaling, time ∝ {}^k:\n{row}", sweep.varied);
            rows.push(row);
        }
    }
    if only("wide") {
        wide_memo(&ctx, args.quick);
    }
    if !rows.is_empty() {
        println!(
            "\nScaling (blocks plane, 128×128, {} spp, {} bins unless varied; k: least-squares exponent of time ∝ x^k, R² of the log–log fit; trace and total: wall s, CPU: CPU s of the whole render):\n\n{}\n{}",
            sweep_spp(&args),
            args.bins_override.unwrap_or(2048),
            scaling_header(),
            rows.join("\n")
        );
    }
}
