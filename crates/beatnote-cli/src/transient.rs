//! `--save-transient`: the per-pixel path-length histograms as NumPy arrays, taken tile by
//! tile while the render runs: streamed to the files ([`TransientFiles`]: memory stays
//! bounded whatever the size), or kept in memory ([`TransientArrays`], for the Python
//! module) and written later as the same bytes by the same writer
//! ([`write_transient_npy`]).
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
use std::sync::{Arc, Mutex, MutexGuard};

use anyhow::Result;
use beatnote_gpu::TransientSink;
use beatnote_output::{NpyWriter, write_npy_f64};
use beatnote_scene::Scene;
use beatnote_transport::{NO_ORIGIN, quanta_to_m};

/// Where a render's transient goes while it runs: opened by the pipeline
/// (`pipeline::render_loaded`) once it has accepted the render, finished by its
/// caller. [`TransientFiles`] streams it to the two files (the CLI), [`TransientArrays`]
/// keeps it (the Python module).
pub trait TransientOut: Sized {
    fn open(scene: &Scene) -> Result<Self>;
    /// The render's sink (tiles arrive in pixel order).
    fn sink(&self) -> TransientSink;
}

/// Where the histogram values go as the tiles arrive.
trait Histograms: Send + 'static {
    fn append(&mut self, data: &[f32]) -> Result<(), String>;
}

/// A file; None once committed.
impl Histograms for Option<NpyWriter> {
    fn append(&mut self, data: &[f32]) -> Result<(), String> {
        self.as_mut()
            .ok_or_else(|| "transient writer already closed".to_string())?
            .write(data)
            .map_err(|e| e.to_string())
    }
}

impl Histograms for Vec<f32> {
    fn append(&mut self, data: &[f32]) -> Result<(), String> {
        self.extend_from_slice(data);
        Ok(())
    }
}

/// What has arrived: the histograms and each pixel's origin.
struct Arrived<H> {
    histograms: H,
    origin_m: Vec<f64>,
}

/// What has arrived, shared by the render's sink and the [`TransientOut`] that
/// finishes it.
type Shared<H> = Arc<Mutex<Arrived<H>>>;

impl<H: Histograms> Arrived<H> {
    /// Nothing yet: `histograms` empty, every origin NaN.
    fn shared(scene: &Scene, histograms: H) -> Shared<H> {
        let (height, width, _) = shape(scene);
        Arc::new(Mutex::new(Arrived {
            histograms,
            origin_m: vec![f64::NAN; width * height],
        }))
    }
}

fn lock<H>(state: &Shared<H>) -> Result<MutexGuard<'_, Arrived<H>>> {
    state
        .lock()
        .map_err(|_| anyhow::anyhow!("transient writer poisoned"))
}

/// A sink that hands each tile's histogram on and records its pixels' origins.
fn sink<H: Histograms>(state: &Shared<H>) -> TransientSink {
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

/// The arrays' shapes for `scene`: (height, width, bins + 1).
fn shape(scene: &Scene) -> (usize, usize, usize) {
    (
        scene.camera.height_px as usize,
        scene.camera.width_px as usize,
        scene.film.temporal_bins as usize + 1,
    )
}

/// The two files of one render, open while it runs.
pub struct TransientFiles {
    state: Shared<Option<NpyWriter>>,
    origin_path: PathBuf,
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

impl TransientOut for TransientFiles {
    fn open(scene: &Scene) -> Result<Self> {
        let (writer, origin_path) = create_histogram_file(scene)?;
        let (height, width, _) = shape(scene);
        Ok(Self {
            state: Arrived::shared(scene, Some(writer)),
            origin_path,
            width,
            height,
        })
    }

    fn sink(&self) -> TransientSink {
        sink(&self.state)
    }
}

impl TransientFiles {
    /// Commits both files (the histogram must be complete).
    pub fn finish(self) -> Result<()> {
        let mut s = lock(&self.state)?;
        let shape = [self.height, self.width];
        commit(s.histograms.take(), &self.origin_path, shape, &s.origin_m)
    }
}

/// The histogram file's writer (shape from `scene`) and the origin file's path.
fn create_histogram_file(scene: &Scene) -> Result<(NpyWriter, PathBuf)> {
    let (histogram_path, origin_path) = transient_paths(scene);
    let (height, width, bins) = shape(scene);
    let writer = NpyWriter::create(&histogram_path, &[height, width, bins, 2])?;
    Ok((writer, origin_path))
}

/// Commits the histogram file, then writes `origin_m` ((height, width)) to `origin_path`.
fn commit(
    histograms: Option<NpyWriter>,
    origin_path: &std::path::Path,
    shape: [usize; 2],
    origin_m: &[f64],
) -> Result<()> {
    if let Some(w) = histograms {
        w.finish()?;
    }
    write_npy_f64(origin_path, &shape, origin_m)?;
    Ok(())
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
    state: Shared<Vec<f32>>,
    shape: (usize, usize, usize),
}

impl TransientOut for TransientArrays {
    fn open(scene: &Scene) -> Result<Self> {
        let (height, width, bins) = shape(scene);
        Ok(Self {
            state: Arrived::shared(scene, Vec::with_capacity(height * width * bins * 2)),
            shape: (height, width, bins),
        })
    }

    fn sink(&self) -> TransientSink {
        sink(&self.state)
    }
}

impl TransientArrays {
    /// The arrays; an error if the render did not deliver every pixel.
    pub fn finish(self) -> Result<TransientData> {
        let (height, width, bins) = self.shape;
        let mut s = lock(&self.state)?;
        let histogram = std::mem::take(&mut s.histograms);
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

/// Writes a transient kept in memory to `scene`'s two files with [`TransientFiles`]'s
/// writer: the bytes `--save-transient` streams.
pub fn write_transient_npy(scene: &Scene, histogram: &[f32], origin_m: &[f64]) -> Result<()> {
    let (mut writer, origin_path) = create_histogram_file(scene)?;
    // In slices of 1 Mi values: the writer converts each to bytes.
    for chunk in histogram.chunks(1 << 20) {
        writer.write(chunk)?;
    }
    let (height, width, _) = shape(scene);
    commit(Some(writer), &origin_path, [height, width], origin_m)
}
