//! Memory budget of a render, checked before anything large is allocated: the pixel
//! count, the storage-binding limits of the device, and an estimate of device and host
//! memory against what the machine has (`MemAvailable` in `/proc/meminfo`) or
//! `--max-memory-mb`. A render that cannot fit is refused with the estimate and the
//! setting that would make it fit, instead of failing (or being OOM-killed) hours later.
//!
//! What is and is not tiled (see `beatnote_gpu::run_stages`): the histograms, trace states
//! and frames live per tile (`choose_tile_pixels` keeps a tile under ~96 MiB and one
//! storage binding); the decoded image is one device buffer over the whole image (up to
//! the shard's last pixel), so the image size is bounded by one storage binding. On the
//! host the whole image (decoded pixels, EXR channels, PNG) is held at once.
//!
//! wgpu cannot tell how much memory a discrete GPU has, so device memory is checked
//! against the per-buffer and per-binding limits only; on a CPU adapter (lavapipe) device
//! memory *is* host memory and counts against the host budget.

use std::fmt;

use anyhow::Result;
use beatnote_gpu::GpuContext;
use beatnote_gpu::layout::DecodedPixel;
use beatnote_gpu::trace::TRACE_BYTES_PER_PIXEL;
use beatnote_scene::Scene;

/// Pixels per tile the GPU stage requires at least (one workgroup).
const MIN_TILE_PIXELS: u64 = 64;
/// Bytes of one decoded pixel (device buffer and host copy).
const DECODED_BYTES: u64 = std::mem::size_of::<DecodedPixel>() as u64;
/// Host bytes per output pixel besides the decoded pixels: EXR channels (6 × f32) and
/// the encoder's compressed copy, validity masks, depth for the preview, PNG RGB and its
/// encoder. Measured allocations, rounded up.
const OUTPUT_BYTES_PER_PIXEL: u64 = 2 * 6 * 4 + 1 + 4 + 4 + 2 * 3;
/// Host bytes per triangle while the BVH is built (obvhs: bounds, Morton codes, nodes).
const BVH_BUILD_BYTES_PER_TRIANGLE: u64 = 256;
/// Device bytes per triangle: BVH2 nodes (≈ 2 × 32 B) and the triangle (3 × vec4).
const BVH_DEVICE_BYTES_PER_TRIANGLE: u64 = 2 * 32 + 48;

/// What the device allows, from its limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DeviceLimits {
    /// Largest storage buffer binding, bytes.
    pub max_binding_bytes: u64,
    /// Device memory is host memory (a CPU adapter such as lavapipe).
    pub unified_memory: bool,
}

impl DeviceLimits {
    pub fn of(ctx: &GpuContext) -> Self {
        Self {
            max_binding_bytes: ctx.max_binding_bytes(),
            unified_memory: ctx.adapter_info.device_type == wgpu::DeviceType::Cpu,
        }
    }
}

/// The render's shape, as far as memory is concerned.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub width: u32,
    pub height: u32,
    pub bins: u32,
    pub bin_width_m: f64,
    pub frames_per_pixel: u64,
    pub triangles: u64,
    /// Pixels per tile, as the render will use them.
    pub tile_pixels: u32,
    /// The phasor lines the tracer sums (0: it writes histograms of `bins` + 1 bins).
    pub phasor_lines: u32,
    /// Pixels whose results the host keeps (the shard's, else the whole image).
    pub output_pixels: u64,
    /// Pixels the decoded device buffer covers (up to the shard's last pixel).
    pub decoded_pixels: u64,
    /// An EXR and PNG are written (not a shard's part file).
    pub writes_image: bool,
    pub save_frames: bool,
}

impl Plan {
    /// Device bytes per pixel of the tracer's output: its phasors, or its histogram.
    pub fn output_bytes_per_pixel(&self) -> u64 {
        beatnote_gpu::render::tracer_output_bytes(self.bins, self.phasor_lines)
    }

    fn output_name(&self) -> &'static str {
        beatnote_gpu::TransportOutput::of_lines(self.phasor_lines).name()
    }
}

/// Memory a render will use, by part.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    pub device: Vec<(&'static str, u64)>,
    pub host: Vec<(&'static str, u64)>,
}

impl Estimate {
    pub fn device_bytes(&self) -> u64 {
        self.device.iter().map(|(_, b)| b).sum()
    }
    pub fn host_bytes(&self) -> u64 {
        self.host.iter().map(|(_, b)| b).sum()
    }
}

impl fmt::Display for Estimate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let parts = |parts: &[(&str, u64)]| {
            parts
                .iter()
                .filter(|(_, b)| *b > 0)
                .map(|(name, b)| format!("{name} {}", Bytes(*b)))
                .collect::<Vec<_>>()
                .join(", ")
        };
        write!(
            f,
            "device ≈ {} ({}); host ≈ {} ({})",
            Bytes(self.device_bytes()),
            parts(&self.device),
            Bytes(self.host_bytes()),
            parts(&self.host)
        )
    }
}

/// Bytes in binary units: `512 B`, `3.2 MiB`, `1.5 TiB`.
#[derive(Debug, Clone, Copy)]
pub struct Bytes(pub u64);

impl fmt::Display for Bytes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        const UNITS: [&str; 6] = ["B", "KiB", "MiB", "GiB", "TiB", "PiB"];
        let mut v = self.0 as f64;
        let mut unit = 0;
        while v >= 1024.0 && unit + 1 < UNITS.len() {
            v /= 1024.0;
            unit += 1;
        }
        if unit == 0 {
            write!(f, "{} B", self.0)
        } else {
            write!(f, "{v:.1} {}", UNITS[unit])
        }
    }
}

/// Width × height with the aspect of `width`:`height` and at most `pixels` pixels.
fn fitting_resolution(width: u32, height: u32, pixels: u64) -> (u64, u64) {
    let scale = (pixels as f64 / (width as f64 * height as f64))
        .sqrt()
        .min(1.0);
    let w = ((width as f64 * scale).floor() as u64).max(1);
    let h = ((height as f64 * scale).floor() as u64).max(1);
    (w, h)
}

/// Hard limits that do not depend on the machine's memory: the pixel count must be
/// addressable (u32), a minimal tile's histograms and the decoded image must each fit
/// one storage binding. Checked before a tile size is chosen.
pub fn check_limits(plan: &Plan, limits: &DeviceLimits) -> Result<(), String> {
    let pixels = plan.width as u64 * plan.height as u64;
    if pixels > u32::MAX as u64 {
        let (w, h) = fitting_resolution(plan.width, plan.height, u32::MAX as u64);
        return Err(format!(
            "camera.resolution [{}, {}] is {pixels} pixels; at most {} fit one render \
             (e.g. [{w}, {h}]): reduce camera.resolution",
            plan.width,
            plan.height,
            u32::MAX
        ));
    }
    let hist_per_pixel = (plan.bins as u64 + 1) * 8;
    // Whichever output the tracer writes: the film's histogram must be one a render with
    // `--save-transient` (or `--tracer-output histograms`) can hold.
    if MIN_TILE_PIXELS * hist_per_pixel > limits.max_binding_bytes {
        let max_bins = (limits.max_binding_bytes / (MIN_TILE_PIXELS * 8)).saturating_sub(1);
        return Err(format!(
            "film.temporal_bins = {}: one pixel's histogram is {}, and a tile of \
             {MIN_TILE_PIXELS} pixels must fit one storage binding ({} on this adapter): use \
             at most {max_bins} bins (and a wider film.bin_width_opl_m to cover the same \
             {} m of path)",
            plan.bins,
            Bytes(hist_per_pixel),
            Bytes(limits.max_binding_bytes),
            // Six significant digits: 100000 m, not 100000.00000000001 m.
            format!("{:.5e}", plan.bins as f64 * plan.bin_width_m)
                .parse::<f64>()
                .unwrap_or(0.0)
        ));
    }
    let output_per_pixel = plan.output_bytes_per_pixel();
    let tile_output = plan.tile_pixels as u64 * output_per_pixel;
    if tile_output > limits.max_binding_bytes {
        let max_tile = limits.max_binding_bytes / output_per_pixel;
        return Err(format!(
            "--tile-pixels {}: the tile's {} are {}, more than one storage binding \
             ({}): use --tile-pixels {max_tile} or less (or leave it out to choose \
             automatically)",
            plan.tile_pixels,
            plan.output_name(),
            Bytes(tile_output),
            Bytes(limits.max_binding_bytes)
        ));
    }
    let decoded = plan.decoded_pixels * DECODED_BYTES;
    if decoded > limits.max_binding_bytes {
        let max_pixels = limits.max_binding_bytes / DECODED_BYTES;
        let (w, h) = fitting_resolution(plan.width, plan.height, max_pixels);
        return Err(format!(
            "camera.resolution [{}, {}]: the decoded image is one device buffer of {} \
             ({DECODED_BYTES} B per pixel), more than one storage binding ({} on this \
             adapter): at most {max_pixels} pixels fit (e.g. [{w}, {h}]): reduce \
             camera.resolution",
            plan.width,
            plan.height,
            Bytes(decoded),
            Bytes(limits.max_binding_bytes)
        ));
    }
    Ok(())
}

/// Device and host memory of a render, by part (see the module notes for what is tiled).
pub fn estimate(plan: &Plan) -> Estimate {
    let tile = plan.tile_pixels as u64;
    let output = tile * plan.output_bytes_per_pixel();
    let frames_tile = tile * plan.frames_per_pixel.max(1) * 4;
    let decoded = plan.decoded_pixels * DECODED_BYTES;
    let device = vec![
        (plan.output_name(), output),
        ("trace state", tile * TRACE_BYTES_PER_PIXEL),
        ("frames", frames_tile),
        ("decoded image", decoded),
        // The readback copy of the decoded image (host-visible staging memory).
        ("readback", decoded),
        ("scene", plan.triangles * BVH_DEVICE_BYTES_PER_TRIANGLE),
    ];
    let frames_host = if plan.save_frames {
        // The frames, their EXR channels and the encoder's copy.
        3 * plan.output_pixels * plan.frames_per_pixel * 4
    } else {
        0
    };
    let host = vec![
        // The mapped readback copied into a Vec, then kept in the result.
        ("decoded pixels", 2 * plan.output_pixels * DECODED_BYTES),
        (
            "EXR and PNG",
            if plan.writes_image {
                plan.output_pixels * OUTPUT_BYTES_PER_PIXEL
            } else {
                0
            },
        ),
        ("frames", frames_host),
        ("BVH build", plan.triangles * BVH_BUILD_BYTES_PER_TRIANGLE),
    ];
    Estimate { device, host }
}

/// Where the host memory limit comes from, for messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LimitSource {
    /// `--max-memory-mb`.
    Flag,
    /// `MemAvailable` in `/proc/meminfo`.
    Available,
}

/// Checks the estimate against `limit` bytes of host memory (device memory counts too on
/// a unified-memory adapter); the error has the estimate and what to change.
pub fn check_memory(
    plan: &Plan,
    limits: &DeviceLimits,
    estimate: &Estimate,
    limit: u64,
    source: LimitSource,
) -> Result<(), String> {
    let need = estimate.host_bytes()
        + if limits.unified_memory {
            estimate.device_bytes()
        } else {
            0
        };
    if need <= limit {
        return Ok(());
    }
    // The per-tile device buffers stay the same size as the image shrinks, unless the
    // tile is the whole image; everything else scales with the pixel count.
    let tile_parts: u64 = if limits.unified_memory && (plan.tile_pixels as u64) < plan.output_pixels
    {
        estimate
            .device
            .iter()
            .filter(|(name, _)| {
                matches!(*name, "histograms" | "phasors" | "trace state" | "frames")
            })
            .map(|(_, b)| b)
            .sum()
    } else {
        0
    };
    let per_pixel = (need - tile_parts) as f64 / plan.output_pixels.max(1) as f64;
    let max_pixels = (limit.saturating_sub(tile_parts) as f64 / per_pixel) as u64;
    let (w, h) = fitting_resolution(plan.width, plan.height, max_pixels);
    let tile_hint = if tile_parts > limit / 2 {
        let tile = (plan.tile_pixels as u64 * (limit / 4) / tile_parts.max(1)).max(64) / 64 * 64;
        format!(
            ", pass --tile-pixels {tile} (the tiles' buffers alone are {})",
            Bytes(tile_parts)
        )
    } else {
        String::new()
    };
    let what = if limits.unified_memory {
        "memory (host and device: on a CPU adapter device memory is host memory)"
    } else {
        "host memory"
    };
    let limit_text = match source {
        LimitSource::Flag => format!("the --max-memory-mb limit of {}", Bytes(limit)),
        LimitSource::Available => format!(
            "the {} available (MemAvailable in /proc/meminfo)",
            Bytes(limit)
        ),
    };
    let frames_hint = if plan.save_frames {
        ", drop --save-frames"
    } else {
        ""
    };
    Err(format!(
        "a {}×{} render needs ≈ {} of {what}, more than {limit_text}: {estimate}. \
         Reduce camera.resolution (≈ [{w}, {h}] would fit){tile_hint}{frames_hint}, or render in \
         parts with --shard I/N",
        plan.width,
        plan.height,
        Bytes(need)
    ))
}

/// `MemAvailable` from `/proc/meminfo`, bytes (None where there is no such file).
pub fn available_memory_bytes() -> Option<u64> {
    parse_meminfo(&std::fs::read_to_string("/proc/meminfo").ok()?)
}

fn parse_meminfo(text: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Everything above for one render: refuses (with the estimate and the fix) what cannot
/// fit, else returns the estimate. `tile_pixels`, `output_range` and `max_memory_mb` are
/// the render's (the request's overrides applied).
pub fn check_render(
    ctx: &GpuContext,
    scene: &Scene,
    options: &beatnote_gpu::RenderOptions,
    max_memory_mb: Option<u64>,
) -> Result<Estimate> {
    let tile_pixels = options.tile_pixels;
    let output_range = options.pixel_range.clone();
    let save_frames = options.keep_frames;
    let limits = DeviceLimits::of(ctx);
    let name = scene
        .source
        .as_ref()
        .map_or_else(|| "scene".to_owned(), |p| p.display().to_string());
    let cam = &scene.camera;
    let pixels = cam.width_px as u64 * cam.height_px as u64;
    let sensor = (scene.sensor.model()).map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
    let frames_per_pixel = sensor.frames_per_pixel() as u64;
    let setup = beatnote_transport::TransportSetup::new(scene);
    // The render's own choice of output and tile (a scene in motion renders pieces of the
    // same shape), once the image is small enough to address.
    let planned = (pixels <= u32::MAX as u64)
        .then(|| beatnote_gpu::render::plan_tiles(ctx, options, &setup, &sensor));
    let (output_pixels, decoded_pixels) = match &output_range {
        Some(r) => ((r.end - r.start) as u64, r.end as u64),
        None => (pixels, pixels),
    };
    let mut plan = Plan {
        width: cam.width_px,
        height: cam.height_px,
        bins: scene.film.temporal_bins,
        bin_width_m: scene.film.bin_width_opl_m,
        frames_per_pixel,
        triangles: scene.geometry.triangles.len() as u64,
        tile_pixels: tile_pixels.unwrap_or(MIN_TILE_PIXELS as u32).max(1),
        phasor_lines: match &planned {
            Some(Ok(p)) => p.phasor_lines,
            _ => 0,
        },
        output_pixels,
        decoded_pixels,
        writes_image: output_range.is_none(),
        save_frames,
    };
    check_limits(&plan, &limits).map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
    if tile_pixels.is_none() {
        // check_limits refused an image too large to plan.
        let planned = planned.expect("at most u32::MAX pixels");
        plan.tile_pixels = planned
            .map_err(|e| anyhow::anyhow!("{name}: {e}"))?
            .tile_pixels;
    }
    let estimate = estimate(&plan);
    let (limit, source) = match max_memory_mb {
        Some(mb) => (mb.saturating_mul(1 << 20), LimitSource::Flag),
        None => match available_memory_bytes() {
            Some(bytes) => (bytes, LimitSource::Available),
            None => return Ok(estimate),
        },
    };
    check_memory(&plan, &limits, &estimate, limit, source)
        .map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
    Ok(estimate)
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAVAPIPE: DeviceLimits = DeviceLimits {
        max_binding_bytes: 128 << 20,
        unified_memory: true,
    };

    fn plan(width: u32, height: u32, bins: u32) -> Plan {
        let pixels = width as u64 * height as u64;
        Plan {
            width,
            height,
            bins,
            bin_width_m: 1e-3,
            frames_per_pixel: 4,
            triangles: 2,
            tile_pixels: 4096,
            phasor_lines: 0,
            output_pixels: pixels,
            decoded_pixels: pixels,
            writes_image: true,
            save_frames: false,
        }
    }

    #[test]
    fn bytes_print_in_binary_units() {
        assert_eq!(Bytes(512).to_string(), "512 B");
        assert_eq!(Bytes(3 << 20).to_string(), "3.0 MiB");
        assert_eq!(Bytes(3 << 39).to_string(), "1.5 TiB");
    }

    #[test]
    fn meminfo_available_is_read_in_kib() {
        let text = "MemTotal:       24684068 kB\nMemFree: 1 kB\nMemAvailable:   23913224 kB\n";
        assert_eq!(parse_meminfo(text), Some(23913224 * 1024));
        assert_eq!(parse_meminfo("MemTotal: 5 kB\n"), None);
    }

    #[test]
    fn a_small_render_fits() {
        let p = plan(160, 120, 64);
        check_limits(&p, &LAVAPIPE).unwrap();
        let e = estimate(&p);
        check_memory(&p, &LAVAPIPE, &e, 1 << 30, LimitSource::Flag).unwrap();
        // The decoded image: 32 B per pixel on the device, twice on the host.
        assert!(
            e.device
                .contains(&("decoded image", 160 * 120 * DECODED_BYTES))
        );
        assert!(e.host_bytes() >= 2 * 160 * 120 * DECODED_BYTES);
    }

    #[test]
    fn too_many_pixels_are_refused_with_a_resolution_that_fits() {
        let e = check_limits(&plan(100_000, 100_000, 64), &LAVAPIPE).unwrap_err();
        assert!(e.contains("10000000000 pixels"), "{e}");
        assert!(e.contains("reduce camera.resolution"), "{e}");
        // Addressable, but the decoded image exceeds one binding: 4 Mi pixels fit.
        let e = check_limits(&plan(4096, 4096, 64), &LAVAPIPE).unwrap_err();
        assert!(
            e.contains("at most 4194304 pixels fit (e.g. [2048, 2048])"),
            "{e}"
        );
    }

    #[test]
    fn too_many_bins_are_refused_with_the_largest_count_that_fits() {
        let e = check_limits(&plan(16, 12, 100_000_000), &LAVAPIPE).unwrap_err();
        assert!(e.contains("film.temporal_bins = 100000000"), "{e}");
        // 128 MiB / (64 pixels × 8 B) − 1 (the overflow bin).
        assert!(e.contains("use at most 262143 bins"), "{e}");
        let mut p = plan(16, 12, 262_143);
        p.tile_pixels = 64;
        check_limits(&p, &LAVAPIPE).unwrap();
        p.tile_pixels = 65;
        let e = check_limits(&p, &LAVAPIPE).unwrap_err();
        assert!(e.contains("use --tile-pixels 64 or less"), "{e}");
    }

    #[test]
    fn a_tile_of_phasors_is_sized_by_its_phasors_not_by_the_bins() {
        // 2048 bins at 65536 px would be 1 GiB of histograms; two phasors are 2 MiB.
        let mut p = plan(1024, 1024, 2048);
        p.tile_pixels = 65536;
        let e = check_limits(&p, &LAVAPIPE).unwrap_err();
        assert!(e.contains("the tile's histograms are 1.0 GiB"), "{e}");
        p.phasor_lines = 2;
        check_limits(&p, &LAVAPIPE).unwrap();
        assert!(estimate(&p).device.contains(&("phasors", 65536 * 2 * 16)));
        p.tile_pixels = 1 << 23;
        let e = check_limits(&p, &LAVAPIPE).unwrap_err();
        assert!(e.contains("the tile's phasors are 256.0 MiB"), "{e}");
    }

    #[test]
    fn a_memory_limit_refuses_with_the_estimate() {
        let p = plan(2048, 2048, 64);
        check_limits(&p, &LAVAPIPE).unwrap();
        let e = estimate(&p);
        let msg = check_memory(&p, &LAVAPIPE, &e, 64 << 20, LimitSource::Flag).unwrap_err();
        assert!(
            msg.contains("the --max-memory-mb limit of 64.0 MiB"),
            "{msg}"
        );
        assert!(msg.contains("decoded image 128.0 MiB"), "{msg}");
        assert!(msg.contains("would fit"), "{msg}");
        // Tiles smaller than the image keep their size: a limit below them asks for
        // smaller tiles.
        let mut tiled = plan(2048, 2048, 4096);
        tiled.tile_pixels = 4096;
        let e = estimate(&tiled);
        let msg = check_memory(&tiled, &LAVAPIPE, &e, 200 << 20, LimitSource::Flag).unwrap_err();
        assert!(msg.contains(", pass --tile-pixels "), "{msg}");
        // A discrete GPU's memory is not host memory.
        let gpu = DeviceLimits {
            unified_memory: false,
            ..LAVAPIPE
        };
        check_memory(&p, &gpu, &e, e.host_bytes(), LimitSource::Available).unwrap();
    }
}
