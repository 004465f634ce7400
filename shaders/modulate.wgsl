// Stage 2 — modulation: each pixel's histogram → phasors H(ν_j) at the emitted lines
// that reach the detector → frames I_k = Σ_j Re(C_kj H(ν_j)) (SPEC §5), every
// measurement's in one dispatch.
// CPU twin: beatnote_sensor::decode::{phasor, frames} (f64; tests/cascade_gpu.rs and
// tests/analytic_plane.rs hold the GPU's frames to it), and beatnote_sensor::phase for
// the fixed-point phase and cos_sin_cycles.
// Prepended: shared/phase.wgsl, shared/pixel.wgsl.

// Host twin: beatnote_gpu::layout::ModulateParams.
struct ModulateParams {
    tile_pixels: u32,
    bins: u32,
    // Lines of every measurement, measurement after measurement.
    lines: u32,
    frames_per_pixel: u32,
}

@group(0) @binding(0) var<uniform> params: ModulateParams;
@group(0) @binding(1) var<storage, read> lines: array<Line>;
// C_kj, (re, im): line after line, a line's frames in order (Line.coeff_first).
@group(0) @binding(2) var<storage, read> coeff: array<vec2<f32>>;
@group(0) @binding(3) var<storage, read> histogram: array<vec2<f32>>;
@group(0) @binding(4) var<storage, read> headers: array<PixelHeader>;
@group(0) @binding(5) var<storage, read_write> frames: array<f32>;
// Per pixel, the bins that may hold weight: (0xffffffff − lowest, highest + 1), (0, 0)
// for none (written by the tracer; see bin_ranges in trace.wgsl). Bins outside hold
// nothing, so skipping them changes no bit: the loop starts at the lowest bin's exact
// fixed-point phase and steps as before.
@group(0) @binding(6) var<storage, read> bin_ranges: array<vec2<u32>>;
// FROM_PHASORS: the tracer summed every line's phasor itself (trace.wgsl, PHASOR_LINES):
// per pixel and line (re, im, Kahan compensation); no histogram is read.
@group(0) @binding(7) var<storage, read> phasors: array<vec4<f32>>;
override FROM_PHASORS: bool = false;

// Lines whose phasors one pass over the histogram accumulates (1–4; the host sets it
// to the sensor's line count, every measurement's together, at most 4). On lavapipe a
// storage load runs lane by lane, and reading each bin once per line was most of this
// stage's time (docs/performance.md, "Measurements behind the code").
override LINE_GROUP: u32 = 1u;

// Adds Re(C_kj H_j) to the frames of `line` (h: its phasor).
fn add_line(pixel_base: u32, line: Line, h: vec2<f32>) {
    for (var k = 0u; k < line.frame_count; k++) {
        let c = coeff[line.coeff_first + k];
        frames[pixel_base + line.frame_offset + k] += c.x * h.x - c.y * h.y;
    }
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let local = gid.x;
    if local >= params.tile_pixels {
        return;
    }
    let out_base = local * params.frames_per_pixel;
    for (var k = 0u; k < params.frames_per_pixel; k++) {
        frames[out_base + k] = 0.0;
    }
    let origin = headers[local].origin_quanta;
    if origin == 0xffffffffu {
        return;
    }
    if FROM_PHASORS {
        for (var j = 0u; j < params.lines; j++) {
            let acc = phasors[local * params.lines + j];
            add_line(out_base, lines[j], acc.xy - acc.zw);
        }
        return;
    }
    let base = local * (params.bins + 1u);
    let range = bin_ranges[local];
    let first_bin = ~range.x;
    let end_bin = min(range.y, params.bins + 1u);
    if end_bin == 0u {
        return;
    }
    let last = params.lines - 1u;
    for (var j = 0u; j < params.lines; j += LINE_GROUP) {
        // Past the last line a slot repeats it, and its sum is dropped.
        let line0 = lines[j];
        let line1 = lines[min(j + 1u, last)];
        let line2 = lines[min(j + 2u, last)];
        let line3 = lines[min(j + 3u, last)];
        var h0 = vec2<f32>(0.0);
        var h1 = vec2<f32>(0.0);
        var h2 = vec2<f32>(0.0);
        var h3 = vec2<f32>(0.0);
        // Bin b's fixed-point phase per slot, stepped by per_bin (exact: integer sums).
        var f0 = bin_phase_fixed(line0, origin, first_bin);
        var f1 = bin_phase_fixed(line1, origin, first_bin);
        var f2 = bin_phase_fixed(line2, origin, first_bin);
        var f3 = bin_phase_fixed(line3, origin, first_bin);
        for (var b = first_bin; b < end_bin; b++) {
            let wm = histogram[base + b];
            if wm.x != 0.0 {
                let residual_m = wm.y / wm.x;
                // e^{-iφ}, one line per slot.
                let cs0 = cos_sin_cycles(phase_of_fixed(f0, line0.per_metre, residual_m));
                h0 += wm.x * vec2<f32>(cs0.x, -cs0.y);
                if LINE_GROUP > 1u {
                    let cs = cos_sin_cycles(phase_of_fixed(f1, line1.per_metre, residual_m));
                    h1 += wm.x * vec2<f32>(cs.x, -cs.y);
                }
                if LINE_GROUP > 2u {
                    let cs = cos_sin_cycles(phase_of_fixed(f2, line2.per_metre, residual_m));
                    h2 += wm.x * vec2<f32>(cs.x, -cs.y);
                }
                if LINE_GROUP > 3u {
                    let cs = cos_sin_cycles(phase_of_fixed(f3, line3.per_metre, residual_m));
                    h3 += wm.x * vec2<f32>(cs.x, -cs.y);
                }
            }
            f0 = add_fixed(f0, line0.per_bin);
            if LINE_GROUP > 1u {
                f1 = add_fixed(f1, line1.per_bin);
            }
            if LINE_GROUP > 2u {
                f2 = add_fixed(f2, line2.per_bin);
            }
            if LINE_GROUP > 3u {
                f3 = add_fixed(f3, line3.per_bin);
            }
        }
        // In line order, as one line at a time would add them (a frame's lines are
        // consecutive: its measurement's).
        add_line(out_base, line0, h0);
        if LINE_GROUP > 1u && j + 1u < params.lines {
            add_line(out_base, line1, h1);
        }
        if LINE_GROUP > 2u && j + 2u < params.lines {
            add_line(out_base, line2, h2);
        }
        if LINE_GROUP > 3u && j + 3u < params.lines {
            add_line(out_base, line3, h3);
        }
    }
}
