//! What a render's decoded pixels become: the validity mask, the depth EXR's channels,
//! the PNG preview and the frames EXR. Shared by `render` (pipeline.rs) and `merge`
//! (shard.rs), which both import it, so that both write the same bytes.

use std::path::{Path, PathBuf};

use anyhow::Result;
use beatnote_gpu::RenderResult;
use beatnote_gpu::layout::{DecodedPixel, FLAG_RETURN, FLAG_SATURATED, FLAG_UNWRAP_DISAGREE};
use beatnote_output::{ExrImage, PreviewOptions, write_depth_preview_png, write_exr};
use beatnote_scene::Scene;
use beatnote_sensor::model::SensorModel;

/// How many pixels a validity mask ([`validity`]) passes.
pub fn count_valid(valid: &[bool]) -> usize {
    valid.iter().filter(|&&v| v).count()
}

/// Validity mask: a decoded, unsaturated return on which every measurement agrees, whose amplitude
/// is at least `floor` times the image's largest amplitude (SPEC §6).
pub fn validity(pixels: &[DecodedPixel], floor: f64) -> Vec<bool> {
    let has = |p: &DecodedPixel| {
        p.flags & FLAG_RETURN != 0 && p.flags & (FLAG_UNWRAP_DISAGREE | FLAG_SATURATED) == 0
    };
    let max_amp = pixels
        .iter()
        .filter(|p| has(p))
        .map(|p| p.amplitude as f64)
        .fold(0.0, f64::max);
    pixels
        .iter()
        .map(|p| has(p) && p.amplitude as f64 >= floor * max_amp)
        .collect()
}

/// The EXR a render writes. Channels (all 32-bit float, row-major, top row first):
/// `Z` planar depth (m, 0 where invalid), `Z_truth` planar depth of the pixel-centre
/// ray's first hit (m, 0 where it misses), `path_m` unwrapped optical path (m),
/// `phase_rad` decoded phase with the system phase removed, `amplitude` (histogram
/// weight units, W·m⁻²·sr⁻¹), `valid` (1 or 0).
pub fn depth_image(scene: &Scene, result: &RenderResult, valid: &[bool]) -> ExrImage {
    depth_image_of(scene, result.width, result.height, &result.pixels, valid)
}

/// [`depth_image`] from the decoded pixels of a `width`×`height` image (a render or a
/// merge of shards).
pub fn depth_image_of(
    scene: &Scene,
    width: u32,
    height: u32,
    px: &[DecodedPixel],
    valid: &[bool],
) -> ExrImage {
    let masked = |f: &dyn Fn(&DecodedPixel) -> f32| -> Vec<f32> {
        px.iter()
            .zip(valid)
            .map(|(p, &v)| if v { f(p) } else { 0.0 })
            .collect()
    };
    ExrImage::new(width as usize, height as usize)
        .with_channel("Z", masked(&|p| p.depth_m))
        .with_channel(
            "Z_truth",
            px.iter().map(|p| p.truth_depth_m.max(0.0)).collect(),
        )
        .with_channel("path_m", masked(&|p| p.path_m))
        .with_channel(
            "phase_rad",
            masked(&|p| p.phase_cycles * std::f32::consts::TAU),
        )
        .with_channel("amplitude", px.iter().map(|p| p.amplitude).collect())
        .with_channel("valid", valid.iter().map(|&v| v as u8 as f32).collect())
        .with_attribute("beatnote.version", env!("CARGO_PKG_VERSION"))
        .with_attribute("beatnote.sensor", scene.sensor.describe())
        .with_attribute("beatnote.seed", scene.seed.to_string())
        .with_attribute("beatnote.spp", scene.camera.spp.to_string())
        .with_attribute(
            "beatnote.units",
            "Z, Z_truth, path_m: metres (planar depth along the camera axis; path is optical); \
             phase_rad: radians; amplitude: W m^-2 sr^-1; valid: 1 valid, 0 invalid",
        )
}

/// The files of a finished image, shared by `render` and `merge` so that both write the
/// same bytes: the depth EXR and the PNG preview, masked by `valid` ([`validity`] of the
/// whole image: its amplitude floor is relative to the image's largest amplitude).
pub fn write_depth_outputs(
    scene: &Scene,
    width: u32,
    height: u32,
    pixels: &[DecodedPixel],
    valid: &[bool],
    exr_path: &Path,
    png_path: &Path,
) -> Result<()> {
    anyhow::ensure!(
        pixels.len() == width as usize * height as usize && valid.len() == pixels.len(),
        "{} pixels and {} validity flags for a {width}x{height} image",
        pixels.len(),
        valid.len()
    );
    // The preview is drawn and encoded on its own thread while the EXR compresses (on
    // exr's pool): at 2048² each took about as long as the other.
    let preview = || {
        let depth: Vec<f32> = pixels.iter().map(|p| p.depth_m).collect();
        let valid_f: Vec<f32> = valid.iter().map(|&v| v as u8 as f32).collect();
        write_depth_preview_png(
            png_path,
            width as usize,
            height as usize,
            &depth,
            &valid_f,
            &PreviewOptions::default(),
        )
    };
    let (exr, png) = std::thread::scope(|scope| {
        let png = scope.spawn(preview);
        let exr = write_exr(
            exr_path,
            &depth_image_of(scene, width, height, pixels, valid),
        );
        (exr, png.join())
    });
    exr?;
    png.unwrap_or_else(|panic| std::panic::resume_unwind(panic))?;
    Ok(())
}

/// `<directory>/<name>_frames.exr`.
pub fn frames_exr_path(scene: &Scene) -> PathBuf {
    scene
        .output
        .directory
        .join(format!("{}_frames.exr", scene.output.name))
}

/// Every frame as a channel `m<i>.f<kk>` (measurement i in unwrapping order, coarsest
/// first; frame k in time order), in histogram weight × seconds (W·m⁻²·sr⁻¹·s).
pub fn frames_image(sensor: &SensorModel, result: &RenderResult, frames: &[f32]) -> ExrImage {
    let mut image = ExrImage::new(result.width as usize, result.height as usize);
    let mut offset = 0;
    for (i, t) in sensor.tables.iter().enumerate() {
        for k in 0..t.frames {
            let channel = frame_plane(result, frames, offset + k).collect();
            image = image.with_channel(format!("m{i}.f{k:02}"), channel);
        }
        offset += t.frames;
        image = image.with_attribute(
            format!("beatnote.m{i}.target_hz"),
            format!("{}", t.target_hz()),
        );
    }
    image.with_attribute(
        "beatnote.units",
        "frames: W m^-2 sr^-1 s (histogram weight times exposure)",
    )
}

/// Frame `f` of every pixel, in pixel order: the frames are stored pixel after pixel,
/// `result.frames_per_pixel` each, measurement after measurement (unwrapping order) and
/// in time order within one.
pub fn frame_plane<'a>(
    result: &RenderResult,
    frames: &'a [f32],
    f: usize,
) -> impl Iterator<Item = f32> + use<'a> {
    frames
        .iter()
        .skip(f)
        .step_by(result.frames_per_pixel)
        .copied()
}
