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

/// The cost model of [`TransportOutput::Auto`]: per pixel the phasors cost a phase per
/// contribution and line; the histogram a binning per contribution (pending slots,
/// flushes to memory), a clear of every bin and a phase per used bin and line. With two
/// lines (DC and the fundamental) the phasors were the cheaper at every spp measured on
/// llvmpipe (docs/performance.md, "Measurements behind the code"), so a binning is taken to cost two phases: phasors when contributions × (lines − 2) ≤ bins + 1, with contributions
/// = spp × bounces × (lights + emitters), and at most
/// [`crate::trace::MAX_PHASOR_LINES`] lines.
pub fn phasors_pay(setup: &TransportSetup, sensor: &SensorModel) -> bool {
    let lines = sensor.lines() as u64;
    let lights = setup.lights.len() as u64 + setup.has_emitters() as u64;
    let contributions = setup.spp.max(1) as u64 * setup.max_bounces.max(1) as u64 * lights.max(1);
    lines <= crate::trace::MAX_PHASOR_LINES as u64
        && contributions * lines.saturating_sub(2) <= setup.bins as u64 + 1
}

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
