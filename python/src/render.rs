//! `beatnote.render`, `beatnote.Context` and `beatnote.Render`: a scene rendered through
//! the CLI's own pipeline (`beatnote_cli::pipeline::render_loaded`: budget check, BVH,
//! fault watch, GPU render) with the GIL released, and its results as the arrays of
//! the EXR the CLI writes (built by the CLI's `depth_image` and `frame_plane`).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use beatnote_cli::faults::Interrupted;
use beatnote_cli::pipeline::{
    RenderReport, RenderRequest, depth_image, frame_plane, render_loaded, write_report,
};
use beatnote_cli::transient::{TransientArrays, TransientData};
use beatnote_gpu::{GpuContext, RenderResult};
use numpy::ndarray::{Array, ShapeBuilder};
use numpy::{Element, IntoPyArray, PyArray, PyArray2, PyArray4, PyArrayMethods};
use pyo3::exceptions::{PyKeyboardInterrupt, PyOSError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::errors::{RenderError, render_error};
use crate::scene::Scene;

/// A device, its queue and the pipelines built on it; one render at a time.
pub struct Gpu {
    pub ctx: GpuContext,
    busy: Mutex<()>,
}

impl Gpu {
    fn open(py: Python<'_>, selector: Option<String>) -> PyResult<Arc<Self>> {
        // As the CLI's --adapter, whose default is $BEATNOTE_ADAPTER.
        let selector = selector.or_else(|| std::env::var("BEATNOTE_ADAPTER").ok());
        let ctx = py
            .detach(|| GpuContext::new(selector.as_deref()))
            .map_err(|e| RenderError::new_err(e.to_string()))?;
        Ok(Arc::new(Self {
            ctx,
            busy: Mutex::new(()),
        }))
    }

    fn lock(&self) -> MutexGuard<'_, ()> {
        self.busy.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// The device `render` uses when given no context: opened once, on first use.
static DEFAULT: Mutex<Option<Arc<Gpu>>> = Mutex::new(None);

fn default_gpu(py: Python<'_>) -> PyResult<Arc<Gpu>> {
    let slot = || DEFAULT.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(gpu) = slot().as_ref() {
        return Ok(Arc::clone(gpu));
    }
    // Opened without the lock held: opening releases the GIL, and a thread holding the
    // GIL must never wait on a lock whose holder waits for the GIL. Two threads racing
    // here open two devices; the first stored is kept.
    let gpu = Gpu::open(py, None)?;
    Ok(Arc::clone(slot().get_or_insert(gpu)))
}

/// A GPU device, kept across renders with the pipelines it built (its `GpuContext`
/// keeps the most recently used ones). `adapter`: an index from
/// `beatnote.adapters()` or part of an adapter's name (default: $BEATNOTE_ADAPTER, else
/// the best present). Renders on one context run one at a time; `render` without a
/// context uses one shared default context.
#[pyclass(module = "beatnote", name = "Context", frozen)]
pub struct Context {
    gpu: Arc<Gpu>,
}

#[pymethods]
impl Context {
    #[new]
    #[pyo3(signature = (adapter = None))]
    fn new(py: Python<'_>, adapter: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let selector = adapter
            .map(|a| a.str().map(|s| s.to_string()))
            .transpose()?;
        Ok(Self {
            gpu: Gpu::open(py, selector)?,
        })
    }

    /// The adapter: "llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu)".
    #[getter]
    fn adapter(&self) -> String {
        self.gpu.ctx.describe()
    }

    fn __repr__(&self) -> String {
        format!("<beatnote.Context {}>", self.gpu.ctx.describe())
    }
}

/// How often a render looks for Ctrl-C (and calls `progress`) between GPU dispatches.
const POLL: Duration = Duration::from_millis(50);

/// Renders a scene (a `Scene` or a scene file's path) as `beatnote render` does.
/// `spp` and `seed` override the scene's as `--spp` and `--seed` do (validated as the
/// file's `camera.spp` and `seed`); `save_frames` and `save_transient` keep the frames
/// and the path-length histograms. The GIL is released while the GPU works; Ctrl-C
/// stops the render after the current GPU dispatch (KeyboardInterrupt). `progress` is
/// called with the fraction done (first at once, then at most every 50 ms, and at the
/// end); an exception it raises stops the render and propagates.
// `beatnote.render` in Python; the Rust name says which of the workspace's renders it is.
#[pyfunction]
#[pyo3(name = "render", signature = (
    scene, *, spp = None, seed = None, save_frames = false, save_transient = false,
    context = None, tile_pixels = None, progress = None
))]
#[allow(clippy::too_many_arguments)]
pub fn render_for_python(
    py: Python<'_>,
    scene: &Bound<'_, PyAny>,
    spp: Option<Bound<'_, PyAny>>,
    seed: Option<Bound<'_, PyAny>>,
    save_frames: bool,
    save_transient: bool,
    context: Option<PyRef<'_, Context>>,
    tile_pixels: Option<u32>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Render> {
    let scene =
        Scene::from_arg(py, scene)?.with_values(py, &[("camera.spp", spp), ("seed", seed)])?;
    let gpu = match &context {
        Some(c) => Arc::clone(&c.gpu),
        None => default_gpu(py)?,
    };
    let request = RenderRequest {
        tile_pixels,
        save_frames,
        save_transient,
        ..Default::default()
    };
    let resolved = scene.shared();
    // Why the render stopped early: the KeyboardInterrupt of Ctrl-C, or what `progress` raised.
    let stopped: Mutex<Option<PyErr>> = Mutex::new(None);
    let outcome = py.detach(|| {
        let _one_at_a_time = gpu.lock();
        let mut last_poll: Option<Instant> = None;
        let mut poll = |fraction: f64| {
            if last_poll.is_some_and(|t| t.elapsed() < POLL) && fraction < 1.0 {
                return;
            }
            last_poll = Some(Instant::now());
            let error = Python::attach(|py| {
                py.check_signals().err().or_else(|| {
                    progress
                        .as_ref()
                        .and_then(|f| f.call1(py, (fraction,)).err())
                })
            });
            if let Some(e) = error {
                *stopped.lock().unwrap_or_else(|p| p.into_inner()) = Some(e);
                // As the CLI's Ctrl-C: unwind out of the render between two dispatches;
                // every destructor runs, nothing is written.
                std::panic::resume_unwind(Box::new(Interrupted));
            }
        };
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let (report, transient) = render_loaded(&gpu.ctx, resolved, &request, &mut poll)?;
            anyhow::Ok((report, transient.map(TransientArrays::finish).transpose()?))
        }))
    });
    let (report, transient) = match outcome {
        Ok(Ok(rendered)) => rendered,
        Ok(Err(e)) => return Err(render_error(&e)),
        Err(payload) if payload.is::<Interrupted>() => {
            let why = stopped.lock().unwrap_or_else(|p| p.into_inner()).take();
            return Err(why.unwrap_or_else(|| PyKeyboardInterrupt::new_err("render interrupted")));
        }
        Err(payload) => std::panic::resume_unwind(payload),
    };
    Render::new(py, report, transient, gpu.ctx.describe(), scene)
}

/// The result of `beatnote.render`: the depth EXR's channels as read-only float32 arrays
/// of shape (height, width), rows top to bottom as in the EXR (`valid` as bool), the
/// frames and transient when asked for, the stage timings, and `write` for the files.
// What it holds for Python is read from its fields (`#[pyo3(get)]`, their doc comments
// the properties' docstrings); what is computed from the report has a `#[getter]`.
#[pyclass(module = "beatnote", name = "Render")]
pub struct Render {
    report: RenderReport,
    adapter: String,
    /// Planar depth along the camera axis, metres; 0 where not valid.
    #[pyo3(get, name = "Z")]
    z: Py<PyArray2<f32>>,
    /// Planar depth of the pixel-centre ray's first hit, metres; 0 where it misses.
    #[pyo3(get, name = "Z_truth")]
    z_truth: Py<PyArray2<f32>>,
    /// Unwrapped optical path, metres; 0 where not valid.
    #[pyo3(get)]
    path_m: Py<PyArray2<f32>>,
    /// Decoded phase with the system phase removed, radians; 0 where not valid.
    #[pyo3(get)]
    phase_rad: Py<PyArray2<f32>>,
    /// Decoded amplitude, W·m⁻²·sr⁻¹.
    #[pyo3(get)]
    amplitude: Py<PyArray2<f32>>,
    /// Pixels with a decoded, unsaturated return on which every measurement agrees,
    /// above the amplitude floor (bool).
    #[pyo3(get)]
    valid: Py<PyArray2<bool>>,
    /// With `save_frames`: every frame, W·m⁻²·sr⁻¹·s, (measurements, frames, height,
    /// width) in unwrapping order (coarsest first); a tuple of (frames, height, width)
    /// arrays when the measurements record different numbers of frames. Else None.
    #[pyo3(get)]
    frames: Option<Py<PyAny>>,
    /// The target frequency of each measurement, Hz, in the order of `frames`.
    #[pyo3(get)]
    frame_target_hz: Vec<f64>,
    /// With `save_transient`: the path-length histograms, float32 (height, width,
    /// bins + 1, 2) = (Σw, Σw·(L − L_b)) with L_b = origin + b·bin_width_opl_m (the last
    /// bin is the overflow). Else None.
    #[pyo3(get)]
    transient: Option<Py<PyArray4<f32>>>,
    /// With `save_transient`: each pixel's histogram origin, metres of optical path,
    /// float64 (height, width); NaN where nothing reached the pixel. Else None.
    #[pyo3(get)]
    transient_origin: Option<Py<PyArray2<f64>>>,
    /// The scene as rendered (the `spp` and `seed` overrides applied); the report's
    /// scene is the same, not a copy.
    #[pyo3(get)]
    scene: Scene,
    /// The depth EXR's header attributes (`beatnote.version`, `beatnote.seed`, …).
    #[pyo3(get)]
    attributes: BTreeMap<String, String>,
}

/// `data` as a numpy array of `shape`, marked read-only: it is the render's record, and
/// `write` writes from it.
fn read_only_array<'py, T: Element, Sh: ShapeBuilder>(
    py: Python<'py>,
    shape: Sh,
    data: Vec<T>,
) -> PyResult<Bound<'py, PyArray<T, Sh::Dim>>> {
    let array = Array::from_shape_vec(shape, data)
        .map_err(|e| RenderError::new_err(format!("a render's array has the wrong size: {e}")))?;
    let array = array.into_pyarray(py);
    let kwargs = PyDict::new(py);
    kwargs.set_item("write", false)?;
    array.call_method("setflags", (), Some(&kwargs))?;
    Ok(array)
}

impl Render {
    fn new(
        py: Python<'_>,
        report: RenderReport,
        transient: Option<TransientData>,
        adapter: String,
        scene: Scene,
    ) -> PyResult<Self> {
        let (w, h) = (report.result.width as usize, report.result.height as usize);
        let image = depth_image(&report.scene, &report.result, &report.valid);
        let mut channels: BTreeMap<String, Vec<f32>> = image.channels.into_iter().collect();
        let mut plane = |name: &str| -> PyResult<Py<PyArray2<f32>>> {
            let samples = channels.remove(name).ok_or_else(|| {
                RenderError::new_err(format!("the depth EXR has no channel {name}"))
            })?;
            Ok(read_only_array(py, (h, w), samples)?.unbind())
        };
        let (z, z_truth, path_m) = (plane("Z")?, plane("Z_truth")?, plane("path_m")?);
        let (phase_rad, amplitude) = (plane("phase_rad")?, plane("amplitude")?);
        let valid = read_only_array(py, (h, w), report.valid.clone())?.unbind();
        let tables = &report.sensor.tables;
        let frame_target_hz = tables.iter().map(|t| t.target_hz()).collect();
        let frames = match &report.result.frames {
            Some(frames) => {
                let counts: Vec<usize> = tables.iter().map(|t| t.frames).collect();
                Some(frames_array(py, &report.result, frames, &counts)?)
            }
            None => None,
        };
        let (transient, transient_origin) = match transient {
            Some(t) => {
                let histogram = read_only_array(py, (t.height, t.width, t.bins, 2), t.histogram)?;
                let origin = read_only_array(py, (t.height, t.width), t.origin_m)?;
                (Some(histogram.unbind()), Some(origin.unbind()))
            }
            None => (None, None),
        };
        Ok(Self {
            report,
            adapter,
            z,
            z_truth,
            path_m,
            phase_rad,
            amplitude,
            valid,
            frames,
            frame_target_hz,
            transient,
            transient_origin,
            scene,
            attributes: image.attributes,
        })
    }

    /// The depth EXR of this render, as `write` would write it.
    pub fn depth_image(&self) -> beatnote_output::ExrImage {
        depth_image(&self.report.scene, &self.report.result, &self.report.valid)
    }
}

/// The frames (`counts[i]` of measurement i, measurement-major: the frames EXR's
/// channels `m<i>.f<kk>`, taken by the same [`frame_plane`] and copied once) as one
/// array (measurements, frames, height, width), or a tuple of (frames, height, width)
/// arrays where the measurements record different numbers of frames.
fn frames_array(
    py: Python<'_>,
    result: &RenderResult,
    frames: &[f32],
    counts: &[usize],
) -> PyResult<Py<PyAny>> {
    let (h, w) = (result.height as usize, result.width as usize);
    // Frames `first..first + n` of every pixel, plane after plane.
    let planes = |first: usize, n: usize| {
        let mut data = Vec::with_capacity(n * h * w);
        for f in first..first + n {
            data.extend(frame_plane(result, frames, f));
        }
        data
    };
    if counts.windows(2).all(|c| c[0] == c[1]) {
        let k = counts.first().copied().unwrap_or(0);
        let array = read_only_array(py, (counts.len(), k, h, w), planes(0, counts.len() * k))?;
        return Ok(array.into_any().unbind());
    }
    let mut arrays = Vec::new();
    let mut first = 0;
    for &k in counts {
        arrays.push(read_only_array(py, (k, h, w), planes(first, k))?.into_any());
        first += k;
    }
    Ok(PyTuple::new(py, arrays)?.into_any().unbind())
}

#[pymethods]
impl Render {
    #[getter]
    fn width(&self) -> u32 {
        self.report.result.width
    }

    #[getter]
    fn height(&self) -> u32 {
        self.report.result.height
    }

    /// What each stage cost, as the CLI's stage table: `stages` maps a stage to its
    /// `dispatches`, `host_s`, `gpu_s` (None without GPU timestamps) and `device_mib`
    /// (None for the host's stages; `write` is the last `write()`, 0 before one); then
    /// the render's totals.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &self.report.result.stats;
        let stages = PyDict::new(py);
        for row in self.report.stage_rows() {
            let d = PyDict::new(py);
            d.set_item("dispatches", row.dispatches)?;
            d.set_item("host_s", row.host_seconds)?;
            d.set_item("gpu_s", row.gpu_seconds)?;
            d.set_item("device_mib", row.device_mib)?;
            stages.set_item(row.name, d)?;
        }
        let d = PyDict::new(py);
        d.set_item("stages", stages)?;
        d.set_item("seconds", self.report.seconds)?;
        d.set_item("paths", s.paths)?;
        d.set_item("rays", s.rays)?;
        d.set_item("tiles", s.tiles)?;
        d.set_item("tile_pixels", s.tile_pixels)?;
        d.set_item("strategy", s.strategy.name())?;
        d.set_item("phasor_lines", s.phasor_lines)?;
        d.set_item("baked_triangles", s.baked_triangles)?;
        d.set_item("overflow_samples", s.overflow_samples)?;
        d.set_item("valid_pixels", self.report.valid_pixels())?;
        d.set_item("adapter", &self.adapter)?;
        Ok(d)
    }

    /// The CLI's stage table, as `beatnote render` prints it.
    #[getter]
    fn stage_table(&self) -> String {
        self.report.stage_table()
    }

    /// What the CLI would warn about (empty meshes, no valid pixel, overflowing bins).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.report.warnings()
    }

    /// Writes exactly the files `beatnote render --out DIRECTORY` writes for this render
    /// (`<name>.exr`, `<name>.png`, and with the frames or transient kept
    /// `<name>_frames.exr`, `<name>_transient.npy`, `<name>_transient_origin.npy`), each
    /// atomically; returns their paths.
    fn write(&mut self, py: Python<'_>, directory: PathBuf) -> PyResult<Vec<PathBuf>> {
        let transient = match (&self.transient, &self.transient_origin) {
            (Some(h), Some(o)) => Some((h.bind(py).readonly(), o.bind(py).readonly())),
            _ => None,
        };
        let slices = match &transient {
            Some((h, o)) => Some((
                h.as_slice()
                    .map_err(|e| RenderError::new_err(e.to_string()))?,
                o.as_slice()
                    .map_err(|e| RenderError::new_err(e.to_string()))?,
            )),
            None => None,
        };
        let report = &mut self.report;
        let adapter = &self.adapter;
        py.detach(|| -> anyhow::Result<Vec<PathBuf>> {
            // The first write copies the scene: `self.scene` stays the scene as rendered.
            Arc::make_mut(&mut report.scene).output.directory = directory;
            write_report(report, adapter)?;
            let mut written = vec![report.exr_path.clone(), report.png_path.clone()];
            if report.result.frames.is_some() {
                written.push(beatnote_cli::pipeline::frames_exr_path(&report.scene));
            }
            if let Some((histogram, origin)) = slices {
                beatnote_cli::transient::write_transient_npy(&report.scene, histogram, origin)?;
                let (h, o) = beatnote_cli::transient::transient_paths(&report.scene);
                written.extend([h, o]);
            }
            Ok(written)
        })
        .map_err(|e| PyOSError::new_err(format!("{e:#}")))
    }

    fn __repr__(&self) -> String {
        format!(
            "<beatnote.Render {}x{} px, {} spp, {}/{} valid>",
            self.report.result.width,
            self.report.result.height,
            self.report.scene.camera.spp,
            self.report.valid_pixels(),
            self.report.valid.len()
        )
    }
}
