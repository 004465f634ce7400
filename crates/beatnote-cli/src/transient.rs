//! `--save-transient`: the per-pixel path-length histograms as NumPy arrays, streamed
//! tile by tile while the render runs (memory stays bounded whatever the size).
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

struct State {
    writer: Option<NpyWriter>,
    origin_m: Vec<f64>,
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
        let (width, height) = (
            scene.camera.width_px as usize,
            scene.camera.height_px as usize,
        );
        let bins = scene.film.temporal_bins as usize + 1;
        let writer = NpyWriter::create(&histogram_path, &[height, width, bins, 2])?;
        Ok(Self {
            state: Arc::new(Mutex::new(State {
                writer: Some(writer),
                origin_m: vec![f64::NAN; width * height],
            })),
            histogram_path,
            origin_path,
            width,
            height,
        })
    }

    /// The render's sink: appends each tile (tiles arrive in pixel order).
    pub fn sink(&self) -> TransientSink {
        let state = Arc::clone(&self.state);
        TransientSink::new(move |tile, _steady| {
            let mut s = state
                .lock()
                .map_err(|_| "transient writer poisoned".to_string())?;
            for (i, h) in tile.headers.iter().enumerate() {
                if h.origin_quanta != NO_ORIGIN {
                    s.origin_m[tile.first_pixel as usize + i] = quanta_to_m(h.origin_quanta) as f64;
                }
            }
            let data: &[f32] = bytemuck::cast_slice(&tile.histogram);
            s.writer
                .as_mut()
                .ok_or_else(|| "transient writer already closed".to_string())?
                .write(data)
                .map_err(|e| e.to_string())
        })
    }

    /// Commits both files (the histogram must be complete).
    pub fn finish(self) -> Result<()> {
        let mut s = self
            .state
            .lock()
            .map_err(|_| anyhow::anyhow!("transient writer poisoned"))?;
        if let Some(w) = s.writer.take() {
            w.finish()?;
        }
        write_npy_f64(&self.origin_path, &[self.height, self.width], &s.origin_m)?;
        Ok(())
    }
}
