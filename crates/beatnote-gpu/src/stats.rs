//! What a render cost, stage by stage ([`RenderStats`]): filled by the stages, read by
//! the CLI's summary and stage table and by the benchmarks.

use crate::strategy::Strategy;

/// What one pipeline stage cost over the whole render. A stage that did not run has
/// no entry.
#[derive(Debug, Clone, PartialEq)]
pub struct StageStats {
    pub name: &'static str,
    /// Host wall time, submission to completion.
    pub seconds: f64,
    /// Compute passes dispatched (0 for the stages that only copy: upload, readback).
    pub dispatches: u32,
    /// Device time of the stage's compute passes, from GPU timestamp queries; None
    /// where the adapter has no timestamps, or the stage runs no compute pass.
    pub gpu_seconds: Option<f64>,
    /// Bytes of the device buffers allocated for this stage (its inputs that another
    /// stage produced are billed to that stage: the histograms to trace, the frames to
    /// modulate).
    pub device_bytes: u64,
}

#[derive(Debug, Clone, Default)]
pub struct RenderStats {
    pub stages: Vec<StageStats>,
    pub tiles: u32,
    pub tile_pixels: u32,
    /// Camera paths traced (pixels × spp).
    pub paths: u64,
    /// Rays traced (counted on the device: camera, continuation and shadow rays).
    pub rays: u64,
    /// Bytes of every device buffer the trace stage allocated (scene, tile histograms,
    /// headers, accumulator states).
    pub trace_device_bytes: u64,
    /// Bytes of histogram storage on the device.
    pub histogram_bytes: u64,
    /// Triangles baked into the trace shader ([`Traversal::Auto`]); 0: the BVH.
    pub baked_triangles: u32,
    /// Of the baked triangles, those the shadow test leaves out: faces of the scene's
    /// hull with every light on its side ([`crate::hull_faces`]).
    pub shadow_free_triangles: u32,
    /// Camera rays tested candidate lists ([`Traversal::CameraLists`]): their mean
    /// candidates per packet of 8 pixels; None: the BVH (or baked triangles).
    pub camera_lists: Option<f64>,
    /// Light 0 sits at a pinhole camera ([`beatnote_transport::TransportSetup::light0_at_camera`]):
    /// no camera ray's hit traced a shadow ray toward it.
    pub light0_at_pinhole: bool,
    /// Lines whose phasors the tracer summed itself (0: it wrote histograms).
    pub phasor_lines: u32,
    /// What the cost model of `--tracer-output auto` estimated each output adds to the
    /// render (summed over the traces of a scene in motion).
    pub output_costs: Option<crate::render::OutputCosts>,
    /// The strategy the trace stage ran ([`Strategy::Auto`] resolved).
    pub strategy: Strategy,
    /// The GPU strategy's wide BVH was the device's kept one (an earlier render of the
    /// same triangles), not built and uploaded again.
    pub wide_bvh_reused: bool,
    /// Sample–light pairs that fell past the last bin.
    pub overflow_samples: u64,
    /// Traces a scene in motion took, each of the scene at one instant (0: static).
    pub motion_traces: u32,
    /// Pieces each exposure of a scene in motion was cut into.
    pub motion_pieces: u32,
    pub seconds: f64,
}

impl RenderStats {
    /// Stage `name`, if it ran (one entry a stage: [`Self::add`] merges by name).
    pub fn stage(&self, name: &str) -> Option<&StageStats> {
        self.stages.iter().find(|s| s.name == name)
    }

    /// Adds `seconds` of host time and `dispatches` compute passes to stage `name`.
    pub fn add(&mut self, name: &'static str, seconds: f64, dispatches: u32) {
        match self.stages.iter_mut().find(|s| s.name == name) {
            Some(s) => {
                s.seconds += seconds;
                s.dispatches += dispatches;
            }
            None => self.stages.push(StageStats {
                name,
                seconds,
                dispatches,
                gpu_seconds: None,
                device_bytes: 0,
            }),
        }
    }

    /// Adds another render's work to this one's (a scene in motion is several traces):
    /// stage times and passes, rays, paths and overflow; device bytes are the larger.
    pub fn absorb(&mut self, other: &RenderStats) {
        for s in &other.stages {
            self.add(s.name, s.seconds, s.dispatches);
            let mine = self
                .stages
                .iter_mut()
                .find(|m| m.name == s.name)
                .expect("added above");
            mine.device_bytes = mine.device_bytes.max(s.device_bytes);
            mine.gpu_seconds = match (mine.gpu_seconds, s.gpu_seconds) {
                (None, None) => None,
                (a, b) => Some(a.unwrap_or(0.0) + b.unwrap_or(0.0)),
            };
        }
        self.tiles += other.tiles;
        self.tile_pixels = self.tile_pixels.max(other.tile_pixels);
        self.paths += other.paths;
        self.rays += other.rays;
        self.trace_device_bytes = self.trace_device_bytes.max(other.trace_device_bytes);
        self.histogram_bytes = self.histogram_bytes.max(other.histogram_bytes);
        self.baked_triangles = self.baked_triangles.max(other.baked_triangles);
        self.shadow_free_triangles = (self.shadow_free_triangles).max(other.shadow_free_triangles);
        self.camera_lists = self.camera_lists.or(other.camera_lists);
        self.phasor_lines = self.phasor_lines.max(other.phasor_lines);
        self.output_costs = match (self.output_costs, other.output_costs) {
            (Some(a), Some(b)) => Some(crate::render::OutputCosts {
                histograms_s: a.histograms_s + b.histograms_s,
                phasors_s: a.phasors_s + b.phasors_s,
            }),
            (a, b) => a.or(b),
        };
        self.light0_at_pinhole = other.light0_at_pinhole;
        self.strategy = other.strategy;
        self.wide_bvh_reused = other.wide_bvh_reused;
        self.overflow_samples += other.overflow_samples;
    }

    /// Records the device bytes of stage `name`, if it ran.
    pub(crate) fn set_device_bytes(&mut self, name: &str, bytes: u64) {
        if let Some(s) = self.stages.iter_mut().find(|s| s.name == name) {
            s.device_bytes = bytes;
        }
    }
}
