// Where a contribution goes (part of trace.wgsl's stage): two Kahan-summed pending bins
// in registers, flushed to the histogram when a contribution lands elsewhere, or (with
// PHASOR_LINES > 0) straight into each line's phasor.

// Writes pending slot k to its bin.
fn flush_slot(k: u32) {
    if st.pending_bin[k] != NO_BIN {
        let i = hist_base + st.pending_bin[k];
        histogram[i] += vec2<f32>(st.pending_w[k] - st.pending_c[k], st.pending_m[k]);
        bin_range = max(bin_range, vec2<u32>(~st.pending_bin[k], st.pending_bin[k] + 1u));
    }
    st.pending_bin[k] = NO_BIN;
    st.pending_w[k] = 0.0;
    st.pending_c[k] = 0.0;
    st.pending_m[k] = 0.0;
}

fn flush() {
    flush_slot(0u);
    flush_slot(1u);
}

// Adds w·e^{−iφ_j} to every line's phasor for a contribution `rel` beyond the origin:
// whole bins by the exact fixed-point step, the rest as the residual (as the
// modulation stage splits a bin's mean path). Paths past the last bin are kept: the
// phasors have no overflow.
fn add_phasors(rel: f32, weight: f32) {
    var bin = 0u;
    if rel > 0.0 {
        bin = u32(floor(rel / params.bin_width_m));
    }
    let residual_m = rel - f32(bin) * params.bin_width_m;
    for (var j = 0u; j < PHASOR_LINES; j++) {
        // Counted like every loop of the tracer (lavapipe's loop limit, iteration_budget).
        loop_iterations += 1u;
        let line = lines_cache[j];
        let cs = cos_sin_cycles(phase_of_fixed(bin_phase_fixed(line, hdr.origin_quanta, bin), line.per_metre, residual_m));
        let v = weight * vec2<f32>(cs.x, -cs.y);
        // Kahan, as the bins (see TraceParams::kahan_one).
        let acc = phasor_acc[j];
        let y = v - acc.zw;
        let t = acc.xy + y;
        phasor_acc[j] = vec4<f32>(t, (t * params.kahan_one - acc.xy) - y);
    }
}

// Adds `weight` at path length t0 + tail + last, relative to the pixel's origin.
fn contribute(t0: f32, tail: f32, last: f32, weight: f32) {
    if hdr.origin_quanta == NO_ORIGIN {
        hdr.origin_quanta = origin_quanta_below((t0 + last) + tail - 2.0 * params.bin_width_m);
    }
    let origin_m = f32(hdr.origin_quanta) / PATH_QUANTA_PER_M;
    let rel = ((t0 + last) - origin_m) + tail;
    // The steady-state total (Kahan, see TraceParams::kahan_one) and the count, either output.
    let ys = weight - st.steady_c;
    let ts = st.steady_w + ys;
    st.steady_c = (ts * params.kahan_one - st.steady_w) - ys;
    st.steady_w = ts;
    hdr.lit_samples += 1u;
    if PHASOR_LINES > 0u {
        add_phasors(rel, weight);
        return;
    }
    var bin = 0u;
    if rel > 0.0 {
        bin = u32(min(floor(rel / params.bin_width_m), f32(params.bins)));
    }
    let moment = rel - f32(bin) * params.bin_width_m;
    let k = bin & 1u;
    if bin != st.pending_bin[k] {
        flush_slot(k);
        st.pending_bin[k] = bin;
    }
    // Kahan sums (see TraceParams::kahan_one).
    let y = weight - st.pending_c[k];
    let t = st.pending_w[k] + y;
    st.pending_c[k] = (t * params.kahan_one - st.pending_w[k]) - y;
    st.pending_w[k] = t;
    st.pending_m[k] += weight * moment;
    if bin == params.bins {
        hdr.overflow_samples += 1u;
    }
}
