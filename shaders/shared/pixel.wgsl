// What the per-pixel stages (trace, modulate, noise, decode) share: the tracer's
// per-pixel record and the frame value that marks saturation. Defined here once; the
// host's twins (beatnote_transport::PixelHeader, beatnote_gpu::noise::SATURATED_FRAME)
// are checked against this file by beatnote_gpu::layout's tests.

struct PixelHeader {
    // Histogram origin in path quanta (2^-20 m); 0xffffffff until a sample hits.
    origin_quanta: u32,
    // Planar depth of the pixel-centre ray's first hit (m), or -1 when it misses.
    truth_depth_m: f32,
    // Contributions that landed in the overflow bin.
    overflow_samples: u32,
    // Contributions (light samples and emitter hits) that reached the histogram.
    lit_samples: u32,
}

// Frame value the noise stage writes for a saturated frame; the decode flags it.
const SATURATED_FRAME: f32 = -3.0e38;
