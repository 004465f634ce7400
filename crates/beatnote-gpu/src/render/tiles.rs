//! Tile sizing: how many pixels one tile traces, so that its histograms (or phasors),
//! tracer state and frames stay within the memory budget and the device's limits.

use crate::layout::{HistogramBin, device_bytes};
use crate::passes::WORKGROUP;
use crate::trace::TRACE_BYTES_PER_PIXEL;
use crate::{GpuContext, GpuError};

/// Histogram memory per tile is kept under this (and under the binding limit).
const TILE_BUDGET_BYTES: u64 = 96 << 20;

/// Pixels per tile: a multiple of the workgroup that fits the budget, in as few tiles as
/// the largest such would take, of about equal size.
pub fn choose_tile_pixels(
    ctx: &GpuContext,
    total_pixels: u32,
    bins: u32,
    frames_per_pixel: u32,
) -> Result<u32, GpuError> {
    let hist_per_pixel = device_bytes::<HistogramBin>(bins as u64 + 1);
    tile_pixels_for(ctx, total_pixels, hist_per_pixel, frames_per_pixel).ok_or_else(|| {
        GpuError::TooLarge(format!(
            "{bins} temporal bins need {hist_per_pixel} bytes of histogram per pixel; not even {WORKGROUP} pixels fit \
             the {} MiB storage binding. Reduce film.temporal_bins (or widen film.bin_width_opl_m)",
            ctx.max_binding_bytes() >> 20
        ))
    })
}

/// [`choose_tile_pixels`] for `output_per_pixel` bytes of tracer output per pixel
/// (histogram or phasors); `None` when not even a workgroup fits.
pub(super) fn tile_pixels_for(
    ctx: &GpuContext,
    total_pixels: u32,
    output_per_pixel: u64,
    frames_per_pixel: u32,
) -> Option<u32> {
    let per_pixel =
        output_per_pixel + TRACE_BYTES_PER_PIXEL + device_bytes::<f32>(frames_per_pixel as u64);
    let by_binding = ctx.max_binding_bytes() / output_per_pixel;
    let by_budget = TILE_BUDGET_BYTES / per_pixel;
    let by_dispatch = ctx.limits.max_compute_workgroups_per_dimension as u64 * WORKGROUP as u64;
    let fit = by_binding.min(by_budget).min(by_dispatch);
    (fit >= WORKGROUP as u64).then(|| even_tile_pixels(total_pixels, fit as u32))
}

/// Pixels per tile for `total_pixels` when at most `fit` fit: as many tiles as tiles of
/// `fit` would take, of about equal size, in whole workgroups. A short last tile would
/// leave most of the device's cores idle while it traces (lavapipe runs one workgroup
/// per core thread at a time).
fn even_tile_pixels(total_pixels: u32, fit: u32) -> u32 {
    let fit = fit / WORKGROUP * WORKGROUP;
    let tiles = total_pixels.div_ceil(fit).max(1);
    total_pixels.div_ceil(tiles).div_ceil(WORKGROUP) * WORKGROUP
}

/// The CPU adapter's tile: at most `fit` pixels, and few enough that one trace pass
/// (at most `paths_per_dispatch` paths) takes every sample of the tile, but no fewer than
/// [`MIN_CPU_TILE_PIXELS`]. On llvmpipe a pass costs about 0.3 µs
/// per pixel besides its samples (measured: `steps` at 1024² × 64 spp, phasors, tiles of
/// 524288 px in 8 passes traced 4.3–5.1 s, in one pass 2.2 s; docs/performance.md), so
/// a smaller tile in one pass beats a larger one in several. A GPU keeps the largest tile.
pub(super) fn one_pass_tile_pixels(
    total_pixels: u32,
    fit: u32,
    spp: u32,
    paths_per_dispatch: u64,
) -> u32 {
    let one_pass = (paths_per_dispatch / spp.max(1) as u64)
        .clamp(MIN_CPU_TILE_PIXELS as u64, u32::MAX as u64) as u32;
    even_tile_pixels(total_pixels, fit.min(one_pass))
}

/// The smallest tile [`one_pass_tile_pixels`] chooses: 256 workgroups. A tile has its own
/// dispatches and readbacks, several ms on llvmpipe: `steps` at 128² × 1024 spp traced in
/// 0.466 s as one tile in 4 passes and in 0.485 s as 4 tiles of one pass (fastest of 5
/// alternating), so below this more passes cost less than more tiles.
const MIN_CPU_TILE_PIXELS: u32 = 256 * WORKGROUP;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_are_of_about_equal_size_and_never_more_than_fit() {
        for total in [1u32, 63, 64, 65, 1000, 16384, 65536, 100_003] {
            for fit in [64u32, 100, 1472, 1536, 6080, 1 << 20] {
                let tile = even_tile_pixels(total, fit);
                assert_eq!(tile % WORKGROUP, 0);
                assert!(
                    tile <= fit.max(WORKGROUP),
                    "{total} px, fit {fit}: tile {tile}"
                );
                // No more tiles than the largest fitting tile would take.
                let largest = fit / WORKGROUP * WORKGROUP;
                assert_eq!(
                    total.div_ceil(tile),
                    total.div_ceil(largest),
                    "{total} px, fit {fit}"
                );
                // The last tile is at least the others' size less a workgroup a tile.
                let tiles = total.div_ceil(tile);
                let last = total - (tiles - 1) * tile;
                assert!(
                    last + tiles * WORKGROUP > tile,
                    "{total} px, fit {fit}: last {last} of {tile}"
                );
            }
        }
        // Scene (b) (8192 bins): 12 tiles of 1472 px left 192 px to the last; now 1408.
        assert_eq!(even_tile_pixels(16384, 1472), 1408);
    }

    #[test]
    fn a_cpu_tile_takes_its_samples_in_one_pass() {
        let paths = 1u64 << 22;
        // steps at 1024² × 64 spp with phasors: 65536 px, one pass of 64 samples.
        assert_eq!(one_pass_tile_pixels(1 << 20, 524288, 64, paths), 65536);
        // The fitting tile is smaller: it stays.
        assert_eq!(one_pass_tile_pixels(1 << 20, 6080, 64, paths), 6080);
        // 512² × 1024 spp: one pass would take 4096 px; tiles stay at 16384 px (4 passes).
        assert_eq!(
            one_pass_tile_pixels(1 << 18, 1 << 18, 1024, paths),
            MIN_CPU_TILE_PIXELS
        );
        // 128² × 1024 spp: one tile of 16384 px.
        assert_eq!(one_pass_tile_pixels(16384, 16384, 1024, paths), 16384);
        // Fewer pixels than the smallest tile: one tile.
        assert_eq!(one_pass_tile_pixels(100, 16384, 1 << 20, paths), 128);
        for (total, fit, spp) in [
            (1u32 << 20, 524288u32, 64u32),
            (16384, 5504, 1024),
            (100_003, 6080, 7),
        ] {
            let tile = one_pass_tile_pixels(total, fit, spp, paths);
            assert!(
                tile <= fit
                    && tile as u64 * spp as u64
                        <= paths.max(MIN_CPU_TILE_PIXELS as u64 * spp as u64)
            );
        }
    }
}
