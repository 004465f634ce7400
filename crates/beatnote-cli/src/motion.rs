//! Rendering a scene in motion (SPEC §13): every frame sees the scene over its own
//! exposure.
//!
//! Each exposure is cut into `substeps` equal pieces. Piece j of frame k is traced with
//! the scene placed where it is at the piece's middle ([`Scene::at_time`]) and with its
//! own run of each pixel's samples (samples are stratified over the pieces, so every
//! frame still sees all `spp` sub-pixel positions), and is modulated with that frame's
//! frame-table row integrated over the piece alone
//! ([`Measurement::exposed_window`]). The frames of all pieces are summed in f64 and
//! decoded once, with the camera where it is at the middle of the whole schedule.
//!
//! Accuracy: for a path that changes linearly within a piece the phase of every piece is
//! exact (the piece's midpoint), and its amplitude is off by a factor common to all
//! pieces, sinc((Δ − δ)h/2) / sinc(Δh/2) with δ the Doppler shift and h the piece's
//! length, so the pieces add no phase bias of their own (motion's own biases, the
//! dimming across taps and the beat's slip, remain: docs/motion.md). The automatic piece count keeps every
//! path's phase change within a piece under [`MAX_PHASE_STEP_RAD`] at the sensor's
//! highest line and every surface's movement under half a pixel, which bounds the
//! rest (curved paths, blur quantised to the pieces).
//!
//! Cost: pieces × frames traces, each of `spp / pieces` samples (at least 1) modulating
//! the one frame it records: about `frames` times a static render's transport, plus a
//! BVH build per piece. Path-traced pieces take the BVH: baked triangles would compile a
//! trace shader per piece.

use std::time::Instant;

use anyhow::{Context, Result, bail};
use beatnote_bvh::SceneBvh;
use beatnote_gpu::{GpuContext, RenderOptions, RenderResult, RenderStats, Traversal};
use beatnote_scene::Scene;
use beatnote_sensor::frames::Measurement;
use beatnote_sensor::model::SensorModel;
use beatnote_sensor::phase::C_M_PER_S;
use beatnote_transport::{PixelHeader, TransportSetup};
use glam::DVec3;

/// Largest phase change of any path within one piece of an exposure, radians, at the
/// sensor's highest line (the automatic piece count keeps under it).
pub const MAX_PHASE_STEP_RAD: f64 = 0.1;
/// Largest movement of a surface within one piece, in pixels where it is seen.
pub const MAX_PIXEL_STEP: f64 = 0.5;
/// The automatic piece count stops here (set `[motion] substeps` for more).
pub const MAX_AUTO_SUBSTEPS: u32 = 64;

/// One trace of a scene in motion: piece [`start_s`, `start_s` + `exposure_s`] of frame
/// `frame` of capture `capture`, traced with samples `first_sample ..` `+ samples`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionStep {
    pub capture: usize,
    pub frame: usize,
    pub start_s: f64,
    pub exposure_s: f64,
    pub first_sample: u32,
    pub samples: u32,
}

impl MotionStep {
    /// The instant the scene is placed at: the piece's middle.
    pub fn time_s(&self) -> f64 {
        self.start_s + self.exposure_s / 2.0
    }
}

/// Pieces per exposure: `[motion] substeps`, else the fewest that keep every path's
/// phase step under [`MAX_PHASE_STEP_RAD`] and every surface's step under
/// [`MAX_PIXEL_STEP`] pixels (at most [`MAX_AUTO_SUBSTEPS`]).
pub fn substeps(scene: &Scene, measurements: &[Measurement]) -> u32 {
    let Some(motion) = &scene.motion else {
        return 1;
    };
    if let Some(n) = motion.substeps {
        return n;
    }
    let exposure_s = measurements
        .iter()
        .flat_map(|m| &m.frames)
        .map(|f| f.exposure_s)
        .fold(0.0, f64::max);
    let highest_hz = measurements
        .iter()
        .map(|m| m.frame_table().line_hz.iter().copied().fold(0.0, f64::max))
        .fold(0.0, f64::max);
    let cam = scene.camera.position_m;
    // Every world triangle with the entry (material) it belongs to.
    let triangles: Vec<_> = scene
        .geometry
        .world_triangles()
        .zip(&scene.geometry.material_index)
        .map(|(t, &m)| (m, t))
        .collect();
    // Pixel pitch at unit distance.
    let pitch_per_m =
        2.0 * (scene.camera.fov_deg.to_radians() / 2.0).tan() / scene.camera.width_px as f64;
    let mut speed_m_s = 0.0f64;
    let mut pixel_rate_per_s = 0.0f64;
    let mut consider = |speed: f64, nearest_m: f64| {
        speed_m_s = speed_m_s.max(speed);
        pixel_rate_per_s = pixel_rate_per_s.max(speed / (pitch_per_m * nearest_m.max(1e-6)));
    };
    // The farthest point of a triangle from a pivot is a vertex; the nearest to the
    // camera need not be (a large quad seen face on is nearest at its middle).
    let reach_from = |pivot: DVec3, of: &mut dyn Iterator<Item = &[DVec3; 3]>| {
        of.flat_map(|t| t.iter().map(move |p| (*p - pivot).length()))
            .fold(0.0, f64::max)
    };
    let nearest_to_camera = |of: &mut dyn Iterator<Item = &[DVec3; 3]>| {
        of.map(|t| distance_to_triangle(cam, t))
            .fold(f64::INFINITY, f64::min)
    };
    for (i, trajectory) in motion.meshes.iter().enumerate() {
        let Some(t) = trajectory else { continue };
        let mine = || {
            triangles
                .iter()
                .filter(|(m, _)| *m as usize == i)
                .map(|(_, t)| t)
        };
        let reach = reach_from(t.pivot_m, &mut mine());
        consider(t.max_speed_m_s(reach), nearest_to_camera(&mut mine()));
    }
    if let Some(t) = &motion.camera {
        let all = || triangles.iter().map(|(_, t)| t);
        let reach = reach_from(cam, &mut all());
        consider(t.max_speed_m_s(reach), nearest_to_camera(&mut all()));
    }
    // A path has two legs (out and back), each changing at most at `speed`.
    let phase_step =
        2.0 * std::f64::consts::PI * highest_hz * 2.0 * speed_m_s * exposure_s / C_M_PER_S;
    let pixel_step = pixel_rate_per_s * exposure_s;
    let need = (phase_step / MAX_PHASE_STEP_RAD).max(pixel_step / MAX_PIXEL_STEP);
    (need.ceil() as u32).clamp(1, MAX_AUTO_SUBSTEPS)
}

/// Distance from `p` to the nearest point of triangle `t` (Ericson, Real-Time Collision
/// Detection 5.1.5: the Voronoi regions of the vertices, edges and face).
fn distance_to_triangle(p: DVec3, [a, b, c]: &[DVec3; 3]) -> f64 {
    let (ab, ac, ap) = (*b - *a, *c - *a, p - *a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return ap.length();
    }
    let bp = p - *b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return bp.length();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return (p - (*a + ab * (d1 / (d1 - d3)))).length();
    }
    let cp = p - *c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return cp.length();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return (p - (*a + ac * (d2 / (d2 - d6)))).length();
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (p - (*b + (*c - *b) * w)).length();
    }
    let denom = va + vb + vc;
    if denom.abs() < f64::MIN_POSITIVE {
        // Degenerate (all three on a line): the nearest vertex is close enough.
        return ap.length().min(bp.length()).min(cp.length());
    }
    let (v, w) = (vb / denom, vc / denom);
    (p - (*a + ab * v + ac * w)).length()
}

/// Every trace of the render, in time order within each capture: `substeps` pieces of
/// every frame. With `spp` ≥ `substeps` the pieces share the pixel's samples out in
/// runs; with fewer samples than pieces every piece traces all of them.
pub fn plan(measurements: &[Measurement], substeps: u32, spp: u32) -> Vec<MotionStep> {
    let n = substeps.max(1);
    let mut steps = Vec::new();
    for (capture, m) in measurements.iter().enumerate() {
        for (frame, f) in m.frames.iter().enumerate() {
            let piece_s = f.exposure_s / n as f64;
            for j in 0..n {
                let (first_sample, samples) = if spp >= n {
                    let a = (j as u64 * spp as u64 / n as u64) as u32;
                    let b = ((j as u64 + 1) * spp as u64 / n as u64) as u32;
                    (a, b - a)
                } else {
                    (0, spp)
                };
                steps.push(MotionStep {
                    capture,
                    frame,
                    start_s: f.start_s + j as f64 * piece_s,
                    exposure_s: piece_s,
                    first_sample,
                    samples,
                });
            }
        }
    }
    steps
}

/// The sensor as one piece records it: one frame, the piece of its frame's row, no noise
/// (noise is drawn once, on the summed frames). The render stops at the frames
/// ([`RenderOptions::frames_only`]), so this model is never decoded; the piece's frame
/// goes to [`SensorModel::frame_offset`]`(capture) + frame` of the full record.
pub fn step_model(full: &SensorModel, recorded: &[Measurement], step: &MotionStep) -> SensorModel {
    let piece = recorded[step.capture].exposed_window(step.frame, step.start_s, step.exposure_s);
    let table = full.tables[step.capture].with_actual_frames(&piece.frame_table());
    SensorModel {
        tables: vec![table.only_frame(step.frame)],
        unwrap: full.unwrap,
        noise: None,
        steps: Vec::new(),
    }
}

/// The middle of the whole schedule: where the decode places the camera and the truth.
pub fn mid_time_s(measurements: &[Measurement]) -> f64 {
    let frames = measurements.iter().flat_map(|m| &m.frames);
    let first = frames
        .clone()
        .map(|f| f.start_s)
        .fold(f64::INFINITY, f64::min);
    let last = frames
        .map(|f| f.start_s + f.exposure_s)
        .fold(f64::NEG_INFINITY, f64::max);
    (first + last) / 2.0
}

/// What a render in motion returns besides the image: BVH build time, summed.
pub struct MotionRender {
    pub result: RenderResult,
    pub bvh_seconds: f64,
}

/// Renders a scene in motion (see the module's text): traces every piece of every
/// exposure with the scene at that piece's instant, sums the pieces' frames, traces the
/// truth at the middle of the schedule and decodes the sum once. `options` as for a
/// static render, except that no transient can be kept (it would differ from piece to
/// piece).
pub fn render_in_motion(
    ctx: &GpuContext,
    scene: &Scene,
    sensor: &SensorModel,
    options: &RenderOptions,
    progress: &mut dyn FnMut(f64),
) -> Result<MotionRender> {
    let start = Instant::now();
    refuse_transient(scene, options)?;
    let recorded = scene
        .sensor
        .recorded_measurements(0)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let pieces = substeps(scene, &recorded);
    let steps = plan(&recorded, pieces, scene.camera.spp);
    let per_pixel = sensor.frames_per_pixel();
    let mut stats = RenderStats::default();
    // The truth and the decode's camera: the scene at the middle of the schedule (one
    // sample: the truth is the pixel-centre ray's first hit).
    let mid = scene.at_time(mid_time_s(&recorded));
    let mut mid_setup = TransportSetup::new(&mid);
    mid_setup.spp = 1;
    let mut tracer = PieceTracer {
        ctx,
        name: &scene.output.name,
        options: piece_options(options, &mid_setup),
        bvh_seconds: 0.0,
    };
    let mut sums = PieceSums::default();
    let traces = steps.len() as f64 + 1.0;
    for (i, step) in steps.iter().enumerate() {
        let r = tracer.trace_piece(scene, sensor, &recorded, step, &mut |f| {
            progress((i as f64 + f) / traces)
        })?;
        sums.add(sensor, step, &r, per_pixel);
        stats.absorb(&r.stats);
    }
    let truth = tracer.trace(
        &mid,
        &mid_setup,
        // Only its headers are read: the one frame this trace makes is not.
        &step_model(sensor, &recorded, &steps[0]),
        &mut |f| progress((steps.len() as f64 + f) / traces),
    )?;
    stats.absorb(&truth.stats);
    let headers = sums.headers(
        truth.headers.as_ref().expect("kept"),
        repeats(&steps, scene.camera.spp),
    );
    let frames: Vec<f32> = sums.frames.iter().map(|&f| f as f32).collect();
    let first_pixel = options.pixel_range.as_ref().map_or(0, |r| r.start);
    let t = Instant::now();
    let (pixels, frames) = beatnote_gpu::decode_frames(
        ctx,
        // Its camera, lights and seed: what the decode reads.
        &mid_setup,
        sensor,
        &headers,
        first_pixel,
        &frames,
    )
    .with_context(|| format!("decoding {}", scene.output.name))?;
    stats.add("decode", t.elapsed().as_secs_f64(), 1);
    debug_assert_eq!(frames.len(), pixels.len() * per_pixel);
    stats.motion_traces = steps.len() as u32 + 1;
    stats.motion_pieces = pieces;
    stats.overflow_samples = pixels.iter().map(|p| p.overflow_samples as u64).sum();
    stats.seconds = start.elapsed().as_secs_f64();
    progress(1.0);
    Ok(MotionRender {
        result: RenderResult {
            width: scene.camera.width_px,
            height: scene.camera.height_px,
            pixels,
            transient: None,
            steady: None,
            frames: options.keep_frames.then_some(frames),
            headers: None,
            frames_per_pixel: per_pixel,
            stats,
        },
        bvh_seconds: tracer.bvh_seconds,
    })
}

/// A transient cannot be kept in motion: each frame sees other path lengths.
fn refuse_transient(scene: &Scene, options: &RenderOptions) -> Result<()> {
    if options.keep_transient || options.transient_sink.is_some() {
        bail!(
            "{}: the scene moves, so each frame sees other path lengths; a transient \
             (--save-transient) is only written for a static scene",
            scene.output.name
        );
    }
    Ok(())
}

/// The options every piece is traced with: the caller's, keeping the frames and
/// headers and stopping at the frames (each piece's frames are summed and decoded
/// once), without a transient, and through the BVH where the caller left the choice
/// to the renderer and the scene is path traced.
fn piece_options(options: &RenderOptions, mid_setup: &TransportSetup) -> RenderOptions {
    // Baked triangles are constants of the trace shader, and a piece's triangles differ
    // from the last piece's whenever anything moves (a moving camera re-anchors the
    // device frame, so every vertex changes): every piece would compile a shader of its
    // own. Path-traced pieces take the BVH (direct light never bakes, and keeps its
    // camera lists).
    let traversal = match options.traversal {
        Traversal::Auto if mid_setup.path_traces() => Traversal::Bvh,
        chosen => chosen,
    };
    RenderOptions {
        traversal,
        keep_frames: true,
        keep_headers: true,
        // Each piece's frames are summed and decoded once, by the caller.
        frames_only: true,
        keep_transient: false,
        transient_sink: None,
        ..options.clone()
    }
}

/// How many times the pieces trace each of a pixel's samples: once per frame, or once
/// per piece with fewer samples than pieces.
fn repeats(steps: &[MotionStep], spp: u32) -> u32 {
    let traced_samples: u64 = steps.iter().map(|s| s.samples as u64).sum();
    (traced_samples / spp.max(1) as u64).max(1) as u32
}

/// Traces the scene at one instant (its own BVH) with the pieces' options, adding up
/// the BVH build times.
struct PieceTracer<'a> {
    ctx: &'a GpuContext,
    /// The scene's output name, for the errors.
    name: &'a str,
    options: RenderOptions,
    bvh_seconds: f64,
}

impl PieceTracer<'_> {
    fn trace(
        &mut self,
        at: &Scene,
        setup: &TransportSetup,
        model: &SensorModel,
        progress: &mut dyn FnMut(f64),
    ) -> Result<RenderResult> {
        let t = Instant::now();
        let bvh = SceneBvh::build(&at.geometry.triangles, &at.geometry.material_index)
            .map_err(|e| anyhow::anyhow!("{}: {e}", self.name))?;
        self.bvh_seconds += t.elapsed().as_secs_f64();
        beatnote_gpu::run_stages(self.ctx, setup, &bvh, model, &self.options, progress)
            .with_context(|| format!("rendering {}", self.name))
    }

    /// One piece: the scene at the piece's middle, its run of samples, the sensor as the
    /// piece records it ([`step_model`]).
    fn trace_piece(
        &mut self,
        scene: &Scene,
        sensor: &SensorModel,
        recorded: &[Measurement],
        step: &MotionStep,
        progress: &mut dyn FnMut(f64),
    ) -> Result<RenderResult> {
        let at = scene.at_time(step.time_s());
        let mut setup = TransportSetup::new(&at);
        setup.first_sample = step.first_sample;
        setup.spp = step.samples;
        let model = step_model(sensor, recorded, step);
        self.trace(&at, &setup, &model, progress)
    }
}

/// What the pieces add up to: every pixel's full record of frames (f64), and its lit
/// and overflowing samples over all pieces. Empty until the first piece.
#[derive(Default)]
struct PieceSums {
    frames: Vec<f64>,
    lit: Vec<u32>,
    overflow: Vec<u32>,
}

impl PieceSums {
    /// Adds one piece's trace: its one frame a pixel goes to that frame's place in the
    /// record ([`SensorModel::frame_offset`]).
    fn add(&mut self, sensor: &SensorModel, step: &MotionStep, r: &RenderResult, per_pixel: usize) {
        let frames = r.frames.as_ref().expect("kept");
        let headers = r.headers.as_ref().expect("kept");
        if self.frames.is_empty() {
            self.frames = vec![0.0; headers.len() * per_pixel];
            self.lit = vec![0u32; headers.len()];
            self.overflow = vec![0u32; headers.len()];
        }
        // One frame a pixel: this piece's.
        let at = sensor.frame_offset(step.capture) + step.frame;
        for (record, &f) in self.frames.chunks_exact_mut(per_pixel).zip(frames) {
            record[at] += f as f64;
        }
        for (j, h) in headers.iter().enumerate() {
            self.lit[j] = self.lit[j].saturating_add(h.lit_samples);
            self.overflow[j] = self.overflow[j].saturating_add(h.overflow_samples);
        }
    }

    /// The headers the decode reads: the truth trace's, with the pieces' lit and
    /// overflowing samples. A static render counts each pixel's lit and overflowing
    /// contributions over its samples once; the pieces trace every sample `repeats`
    /// times, so their sums are divided back (rounded up: a pixel lit once stays lit).
    fn headers(&self, truth: &[PixelHeader], repeats: u32) -> Vec<PixelHeader> {
        truth
            .iter()
            .zip(self.lit.iter().zip(&self.overflow))
            .map(|(h, (&lit, &overflow))| PixelHeader {
                lit_samples: lit.div_ceil(repeats),
                overflow_samples: overflow.div_ceil(repeats),
                ..*h
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against a brute-force search over a fine grid of the triangle's points, from points
    /// nearest to its face, each edge and each vertex.
    #[test]
    fn distance_to_a_triangle_is_to_its_nearest_point() {
        let t = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(2.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
        ];
        let brute = |p: DVec3| {
            let n = 400;
            let mut best = f64::INFINITY;
            for i in 0..=n {
                for j in 0..=(n - i) {
                    let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                    let q = t[0] + (t[1] - t[0]) * u + (t[2] - t[0]) * v;
                    best = best.min((p - q).length());
                }
            }
            best
        };
        for p in [
            DVec3::new(0.5, 0.25, 3.0),  // above the face
            DVec3::new(1.0, -1.0, 0.5),  // beside edge ab
            DVec3::new(-1.0, 0.5, -0.2), // beside edge ac
            DVec3::new(1.5, 1.5, 0.0),   // beside edge bc
            DVec3::new(-1.0, -1.0, 1.0), // beyond a
            DVec3::new(3.0, -0.5, 0.0),  // beyond b
            DVec3::new(-0.2, 2.0, 0.3),  // beyond c
        ] {
            let (d, b) = (distance_to_triangle(p, &t), brute(p));
            assert!(
                (d - b).abs() < 1e-2 && d <= b + 1e-12,
                "{p}: {d} against {b}"
            );
        }
    }
}
