//! `--save-transient`: the per-pixel path-length histograms as NumPy arrays, streamed
//! tile by tile while the render runs (memory stays bounded whatever the size), or kept
//! in memory ([`TransientArrays`], for the Python module) and written later as the same
//! bytes ([`write_transient_npy`]).
//!
//! - `<name>_transient.npy`: float32, shape (height, width, temporal_bins + 1, 2), C order,
//!   rows top to bottom. `[y, x, b, 0]` = Σw, `[y, x, b, 1]` = Σw·(L − L_b), with
//!   L_b = origin + b·bin_width_opl_m (metres of optical path); w in W·m⁻²·sr⁻¹ (radiance
//!   toward the camera, already divided by spp). The last bin (b = temporal_bins) is the
//!   overflow: everything past the last bin, its moment taken from L_b of that index.
//! - `<name>_transient_origin.npy`: float64, shape (height, width): each pixel's origin
//!   L₀ in metres of optical path (exact: a multiple of 2⁻²⁰ m); NaN where nothing
//!   reached the pixel.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use anyhow::Result;
use beatnote_gpu::TransientSink;
use beatnote_output::{NpyWriter, write_npy_f64};
use beatnote_scene::Scene;
use beatnote_transport::{NO_ORIGIN, quanta_to_m};

/// Where the histogram values go as the tiles arrive.
enum Histograms {
    File(Option<NpyWriter>),
    Memory(Vec<f32>),
}

impl Histograms {
    fn append(&mut self, data: &[f32]) -> Result<(), String> {
        match self {
            Histograms::File(writer) => writer
                .as_mut()
                .ok_or_else(|| "transient writer already closed".to_string())?
                .write(data)
                .map_err(|e| e.to_string()),
            Histograms::Memory(values) => {
                values.extend_from_slice(data);
                Ok(())
            }
        }
    }
}

struct State {
    histograms: Histograms,
    origin_m: Vec<f64>,
}

/// The arrays' shapes for `scene`: (height, width, bins + 1).
fn shape(scene: &Scene) -> (usize, usize, usize) {
    (
        scene.camera.height_px as usize,
        scene.camera.width_px as usize,
        scene.film.temporal_bins as usize + 1,
    )
}

/// A sink that hands each tile's histogram to `state` and records its pixels' origins
/// (tiles arrive in pixel order).
fn sink_into(state: &Arc<Mutex<State>>) -> TransientSink {
    let state = Arc::clone(state);
    TransientSink::new(move |tile, _steady| {
        let mut s = state
            .lock()
            .map_err(|_| "transient writer poisoned".to_string())?;
        for (i, h) in tile.headers.iter().enumerate() {
            if h.origin_quanta != NO_ORIGIN {
                s.origin_m[tile.first_pixel as usize + i] = quanta_to_m(h.origin_quanta) as f64;
            }
        }
        s.histograms.append(bytemuck::cast_slice(&tile.histogram))
    })
}

fn new_state(scene: &Scene, histograms: Histograms) -> Arc<Mutex<State>> {
    let (height, width, _) = shape(scene);
    Arc::new(Mutex::new(State {
        histograms,
        origin_m: vec![f64::NAN; width * height],
    }))
}

/// The two files of one render, open while it runs.
pub struct TransientFiles {
    state: Arc<Mutex<State>>,
    pub histogram_path: PathBuf,
    pub origin_path: PathBuf,
    width: usize,
    height: usize,
}

pub fn transient_paths(scene: &Scene) -> (PathBuf, PathBuf) {
    let dir = &scene.output.directory;
    let name = &scene.output.name;
    (
        dir.join(format!("{name}_transient.npy")),
        dir.join(format!("{name}_transient_origin.npy")),
    )
}

impl TransientFiles {
    pub fn create(scene: &Scene) -> Result<Self> {
        let (histogram_path, origin_path) = transient_paths(scene);
        let (height, width, bins) = shape(scene);
        let writer = NpyWriter::create(&histogram_path, &[height, width, bins, 2])?;
        Ok(Self {
            state: new_state(scene, Histograms::File(Some(writer))),
            histogram_path,
            origin_path,
            width,
            height,
        })
    }

    /// The render's sink: appends each tile (tiles arrive in pixel order).
    pub fn sink(&self) -> TransientSink {
        sink_into(&self.state)
    }

    /// Commits both files (the histogram must be complete).
    pub fn finish(self) -> Result<()> {
        let mut s = self
            .state
            .lock()
            .map_err(|_| anyhow::anyhow!("transient writer poisoned"))?;
        if let Histograms::File(writer) = &mut s.histograms
            && let Some(w) = writer.take()
        {
            w.finish()?;
        }
        write_npy_f64(&self.origin_path, &[self.height, self.width], &s.origin_m)?;
        Ok(())
    }
}

/// A render's transient kept in memory: the arrays the two files hold.
#[derive(Debug, Clone, PartialEq)]
pub struct TransientData {
    /// (height, width, bins + 1, 2), C order.
    pub histogram: Vec<f32>,
    /// (height, width), metres; NaN where nothing reached the pixel.
    pub origin_m: Vec<f64>,
    pub height: usize,
    pub width: usize,
    /// Bins per pixel, the overflow bin included (temporal_bins + 1).
    pub bins: usize,
}

/// Collects a render's transient in memory (the same tiles [`TransientFiles`] streams).
pub struct TransientArrays {
    state: Arc<Mutex<State>>,
    shape: (usize, usize, usize),
}

impl TransientArrays {
    pub fn new(scene: &Scene) -> Self {
        let (height, width, bins) = shape(scene);
        Self {
            state: new_state(
                scene,
                Histograms::Memory(Vec::with_capacity(height * width * bins * 2)),
            ),
            shape: (height, width, bins),
        }
    }

    pub fn sink(&self) -> TransientSink {
        sink_into(&self.state)
    }

    /// The arrays; an error if the render did not deliver every pixel.
    pub fn finish(self) -> Result<TransientData> {
        let (height, width, bins) = self.shape;
        let mut s = self
            .state
            .lock()
            .map_err(|_| anyhow::anyhow!("transient collector poisoned"))?;
        let Histograms::Memory(histogram) = &mut s.histograms else {
            unreachable!("TransientArrays collects in memory");
        };
        let histogram = std::mem::take(histogram);
        anyhow::ensure!(
            histogram.len() == height * width * bins * 2,
            "the transient holds {} values, not {height}×{width}×{bins}×2",
            histogram.len()
        );
        Ok(TransientData {
            histogram,
            origin_m: std::mem::take(&mut s.origin_m),
            height,
            width,
            bins,
        })
    }
}

/// Writes a transient kept in memory to `scene`'s two files: the bytes `--save-transient`
/// streams.
pub fn write_transient_npy(scene: &Scene, histogram: &[f32], origin_m: &[f64]) -> Result<()> {
    let (histogram_path, origin_path) = transient_paths(scene);
    let (height, width, bins) = shape(scene);
    let mut writer = NpyWriter::create(&histogram_path, &[height, width, bins, 2])?;
    // In slices of 1 Mi values: the writer converts each to bytes.
    for chunk in histogram.chunks(1 << 20) {
        writer.write(chunk)?;
    }
    writer.finish()?;
    write_npy_f64(&origin_path, &[height, width], origin_m)?;
    Ok(())
}
