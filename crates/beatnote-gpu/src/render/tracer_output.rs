//! What the tracer hands the modulation stage (histograms or phasors), the cost model
//! that chooses for [`TransportOutput::Auto`], and the options it refuses.

use beatnote_sensor::model::SensorModel;
use beatnote_transport::TransportSetup;

use super::RenderOptions;
use crate::GpuError;

/// What the tracer writes per pixel for the modulation stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TransportOutput {
    /// Phasors where [`phasors_pay`] says they cost less and nothing needs the
    /// histograms (no transient kept), else histograms.
    #[default]
    Auto,
    /// The path-length histogram (SPEC §3), modulated bin by bin.
    Histograms,
    /// The phasor of every line that reaches the detector, summed by the tracer at each
    /// contribution's exact path (no histogram; at most
    /// [`crate::trace::MAX_PHASOR_LINES`] lines, no transient).
    Phasors,
}

impl TransportOutput {
    /// As `--tracer-output` spells it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::Histograms => "histograms",
            Self::Phasors => "phasors",
        }
    }

    /// What a render that summed `phasor_lines` phasors (0: none) handed the modulation.
    pub fn of_lines(phasor_lines: u32) -> Self {
        if phasor_lines > 0 {
            Self::Phasors
        } else {
            Self::Histograms
        }
    }
}

/// Device bytes per pixel of what the tracer writes: `phasor_lines` phasors, or (0) the
/// histogram of `bins` bins and its overflow bin.
pub fn tracer_output_bytes(bins: u32, phasor_lines: u32) -> u64 {
    match phasor_lines {
        0 => crate::layout::device_bytes::<crate::layout::HistogramBin>(bins as u64 + 1),
        lines => lines as u64 * crate::trace::PHASOR_BYTES,
    }
}

/// What each tracer output adds to a render beyond the tracing both share, in seconds,
/// as the cost model of [`TransportOutput::Auto`] estimates it for `pixels` pixels.
///
/// Per pixel, with C = spp × bounces × (lights + emitters) contributions and L lines:
/// the phasors cost a phase per contribution and line but the DC one
/// ([`PHASE_LINE_S`]); the histograms a binning per contribution ([`BIN_S`]), a clear of
/// every bin ([`CLEAR_BIN_S`]), a modulation of every used bin and line
/// ([`MODULATE_BIN_LINE_S`]; every bin once light bounces, two for direct light, whose
/// paths fall in the bins of one surface), and, once light bounces, writes that scatter
/// over the histogram and miss the cache ([`SCATTER_BIN_S`] per contribution and 4096
/// bins, up to 8192). The constants are llvmpipe's (2-core AMD EPYC, 256-bit), fitted to
/// 32 cases by tools/profile/cost_model.py (docs/performance.md has them); a GPU is
/// assumed to keep their ratios.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputCosts {
    pub histograms_s: f64,
    pub phasors_s: f64,
}

/// Seconds per contribution and phasor line (the DC line is a sum).
pub const PHASE_LINE_S: f64 = 4.5e-9;
/// Seconds per contribution binned.
pub const BIN_S: f64 = 3.0e-9;
/// Seconds per histogram bin cleared (each pixel's whole histogram).
pub const CLEAR_BIN_S: f64 = 2.0e-10;
/// Seconds per bin and line the modulation reads.
pub const MODULATE_BIN_LINE_S: f64 = 5.0e-10;
/// Seconds per contribution binned into 4096 bins when contributions scatter over them
/// (light that bounces), in proportion to the bins up to 8192.
pub const SCATTER_BIN_S: f64 = 2.5e-8;

impl OutputCosts {
    pub fn estimate(setup: &TransportSetup, sensor: &SensorModel, pixels: u64) -> Self {
        let lines = sensor.lines() as f64;
        let lights = setup.lights.len() as f64 + setup.has_emitters() as u64 as f64;
        let contributions =
            setup.spp.max(1) as f64 * setup.max_bounces.max(1) as f64 * lights.max(1.0);
        let bins = setup.bins as f64 + 1.0;
        let bounces = setup.max_bounces > 1;
        let used_bins = if bounces { bins } else { 2.0f64.min(bins) };
        let scatter = if bounces {
            SCATTER_BIN_S * bins.min(8192.0) / 4096.0
        } else {
            0.0
        };
        let pixels = pixels as f64;
        Self {
            histograms_s: pixels
                * (contributions * (BIN_S + scatter)
                    + bins * CLEAR_BIN_S
                    + used_bins * lines * MODULATE_BIN_LINE_S),
            phasors_s: pixels * contributions * (lines - 1.0).max(0.0) * PHASE_LINE_S,
        }
    }
}

/// Whether [`TransportOutput::Auto`] sums phasors: at most
/// [`crate::trace::MAX_PHASOR_LINES`] lines, unless [`OutputCosts`] puts the histograms
/// under [`HISTOGRAM_MARGIN`] of the phasors' cost (per pixel: the choice does not depend
/// on the image's size).
pub fn phasors_pay(setup: &TransportSetup, sensor: &SensorModel) -> bool {
    let costs = OutputCosts::estimate(setup, sensor, 1);
    sensor.lines() <= crate::trace::MAX_PHASOR_LINES
        && costs.histograms_s >= HISTOGRAM_MARGIN * costs.phasors_s
}

/// The histograms are chosen only where the model says they cost at most this fraction
/// of the phasors: they take (bins + 1) × 8 B of device memory a pixel where the phasors
/// take 16 B a line, and the model misses by 10–20 % on the box it was fitted on. On
/// `steps` at 128² × 1024 spp (2048 bins, two lines) the two measured alike (0.505 s
/// each), and the phasors keep the render at 92 MiB instead of 153 MiB; none of the 32
/// fitting cases changes its pick.
pub const HISTOGRAM_MARGIN: f64 = 0.75;

/// The phasor lines the tracer sums for this render (0: histograms), or why the options
/// ask for the impossible.
pub(super) fn phasor_lines(
    options: &RenderOptions,
    setup: &TransportSetup,
    sensor: &SensorModel,
) -> Result<u32, GpuError> {
    let lines = sensor.lines();
    let needs_histograms = options.keep_transient || options.transient_sink.is_some();
    match options.transport_output {
        TransportOutput::Histograms => Ok(0),
        TransportOutput::Auto => Ok(if !needs_histograms && phasors_pay(setup, sensor) {
            lines as u32
        } else {
            0
        }),
        TransportOutput::Phasors if needs_histograms => Err(GpuError::InvalidOptions(
            "phasor output (--tracer-output phasors, TransportOutput::Phasors) keeps no \
             histogram, so no transient can be kept or saved (--save-transient); use \
             histograms or auto"
                .into(),
        )),
        TransportOutput::Phasors if lines > crate::trace::MAX_PHASOR_LINES => {
            Err(GpuError::InvalidOptions(format!(
                "phasor output (--tracer-output phasors, TransportOutput::Phasors): the sensor \
                 has {lines} lines and the tracer sums at most {}; use histograms or auto",
                crate::trace::MAX_PHASOR_LINES
            )))
        }
        TransportOutput::Phasors => Ok(lines as u32),
    }
}
