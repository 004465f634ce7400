//! The Python module `beatnote._beatnote` (re-exported as `beatnote`): a thin layer over
//! the code the `beatnote` command line runs. Scenes are parsed and validated by
//! `beatnote_scene`, renders go through `beatnote_cli::pipeline`, files are written by
//! its writers, `spectrum` and `compare` are the CLI's. Nothing of the physics, the
//! parsing or the file formats is implemented here.

mod document;
mod errors;
mod render;
mod scene;

use std::collections::BTreeMap;
use std::path::PathBuf;

use beatnote_output::{ExrImage, Tolerances, compare_images, write_diff_png};
use numpy::IntoPyArray;
use numpy::ndarray::Array2;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;

use crate::render::Render;
use crate::scene::Scene;

/// The lines of a scene's sensor that reach the detector, the target line and the
/// phase error every other line can cause (for a beat comb: its ladder and noise
/// margins at a stated return: a Lambertian surface of `albedo` at `distance_m`, default
/// the middle of the unambiguous range): the text `beatnote spectrum` prints.
#[pyfunction]
#[pyo3(signature = (scene, *, albedo = 0.5, distance_m = None))]
fn spectrum(
    py: Python<'_>,
    scene: &Bound<'_, PyAny>,
    albedo: f64,
    distance_m: Option<f64>,
) -> PyResult<String> {
    let scene = Scene::from_arg(py, scene)?;
    let resolved = scene.resolved();
    let ret = beatnote_cli::spectrum::stated_return(resolved, albedo, distance_m)
        .map_err(PyValueError::new_err)?;
    beatnote_cli::spectrum::report(&resolved.sensor, ret.as_ref())
        .map_err(|e| PyValueError::new_err(e.to_string()))
}

/// Demod offsets (Hz, one per emit element) on whole DFT bins that resolve the scene's
/// beat comb at its frame rate and frame count (`beatnote spectrum --suggest-offsets`);
/// ValueError when none do.
#[pyfunction]
fn suggest_offsets(py: Python<'_>, scene: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let scene = Scene::from_arg(py, scene)?;
    beatnote_cli::spectrum::suggest_offsets(&scene.resolved().sensor)
        .ok_or_else(|| PyValueError::new_err(beatnote_cli::spectrum::NO_OFFSETS_FIX))
}

/// The statistics of `beatnote compare A B`: B − A over one channel, pixels valid in
/// both, and the verdict against the tolerances given.
#[pyclass(module = "beatnote", name = "Comparison", frozen, get_all)]
struct Comparison {
    channel: String,
    width: usize,
    height: usize,
    /// Pixels valid in both images (the statistics are over these).
    compared: usize,
    valid_only_a: usize,
    valid_only_b: usize,
    rmse: f64,
    max_abs: f64,
    /// (x, y) of the largest |B − A|, top row 0.
    max_abs_at: Option<(usize, usize)>,
    p99_abs: f64,
    /// Mean of B − A.
    mean: f64,
    /// Pixels valid in only one image, and their fraction of all pixels.
    mask_mismatch: usize,
    mask_mismatch_fraction: f64,
    /// B − A where compared, NaN elsewhere, float32 (height, width).
    diff: Py<PyAny>,
    /// The report `beatnote compare` prints.
    report: String,
    /// One message per tolerance exceeded.
    violations: Vec<String>,
    /// True or False against the tolerances given; None when none was given (then
    /// nothing was checked).
    passed: Option<bool>,
}

#[pymethods]
impl Comparison {
    fn __repr__(&self) -> String {
        let verdict = match self.passed {
            Some(true) => "PASS",
            Some(false) => "FAIL",
            None => "nothing checked",
        };
        format!(
            "<beatnote.Comparison {}: rmse {:.3e}, max abs {:.3e}, {} compared: {verdict}>",
            self.channel, self.rmse, self.max_abs, self.compared
        )
    }
}

/// A compare operand: an EXR's path or a `Render` (its depth EXR's channels).
fn image_of(obj: &Bound<'_, PyAny>) -> PyResult<(ExrImage, String)> {
    if let Ok(r) = obj.cast::<Render>() {
        return Ok((r.borrow().depth_image(), "a render".to_owned()));
    }
    let path: PathBuf = obj.extract()?;
    let image = beatnote_output::read_exr(&path).map_err(|e| PyOSError::new_err(e.to_string()))?;
    Ok((image, path.display().to_string()))
}

/// Compares channel `channel` of B against A (EXR paths or `Render`s) as `beatnote
/// compare` does: RMSE, max and p99 |B − A| over pixels valid in both, validity
/// mismatch; passes or fails against the tolerances given; `diff` writes the signed
/// difference as a PNG (colour half-range `diff_range`, default the largest |B − A|).
#[pyfunction]
#[pyo3(signature = (
    a, b, *, channel = "Z", max_rmse = None, max_abs = None, max_p99 = None,
    max_mask_mismatch = None, diff = None, diff_range = None
))]
#[allow(clippy::too_many_arguments)]
fn compare(
    py: Python<'_>,
    a: &Bound<'_, PyAny>,
    b: &Bound<'_, PyAny>,
    channel: &str,
    max_rmse: Option<f64>,
    max_abs: Option<f64>,
    max_p99: Option<f64>,
    max_mask_mismatch: Option<f64>,
    diff: Option<PathBuf>,
    diff_range: Option<f64>,
) -> PyResult<Comparison> {
    for (name, v) in [
        ("max_rmse", max_rmse),
        ("max_abs", max_abs),
        ("max_p99", max_p99),
        ("max_mask_mismatch", max_mask_mismatch),
        ("diff_range", diff_range),
    ] {
        beatnote_cli::compare::check_limit(name, v)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
    }
    let ((ia, na), (ib, nb)) = (image_of(a)?, image_of(b)?);
    let c = compare_images(&ia, &ib, channel)
        .map_err(|e| PyValueError::new_err(format!("comparing {na} with {nb}: {e}")))?;
    if let Some(path) = &diff {
        write_diff_png(path, &c, diff_range).map_err(|e| PyOSError::new_err(e.to_string()))?;
    }
    let tolerances = Tolerances {
        max_rmse,
        max_abs,
        max_p99,
        max_mask_mismatch,
    };
    use beatnote_cli::compare::Verdict;
    let (passed, violations) = match beatnote_cli::compare::verdict(&c, &tolerances) {
        Verdict::NothingChecked => (None, Vec::new()),
        Verdict::Pass => (Some(true), Vec::new()),
        Verdict::Fail(v) => (Some(false), v),
    };
    let diff_array = Array2::from_shape_vec((c.height, c.width), c.diff.clone())
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(Comparison {
        report: c.report(),
        mask_mismatch: c.mask_mismatch(),
        mask_mismatch_fraction: c.mask_mismatch_fraction(),
        diff: diff_array.into_pyarray(py).into_any().unbind(),
        channel: c.channel,
        width: c.width,
        height: c.height,
        compared: c.compared,
        valid_only_a: c.valid_only_a,
        valid_only_b: c.valid_only_b,
        rmse: c.rmse,
        max_abs: c.max_abs,
        max_abs_at: c.max_abs_at,
        p99_abs: c.p99_abs,
        mean: c.mean,
        violations,
        passed,
    })
}

/// Every channel of an EXR file (the renderer's or any single-layer float EXR) as a
/// float32 (height, width) array, by name.
#[pyfunction]
fn read_exr(py: Python<'_>, path: PathBuf) -> PyResult<BTreeMap<String, Py<PyAny>>> {
    let image = py
        .detach(|| beatnote_output::read_exr(&path))
        .map_err(|e| PyOSError::new_err(e.to_string()))?;
    let (w, h) = (image.width, image.height);
    image
        .channels
        .into_iter()
        .map(|(name, samples)| {
            let array = Array2::from_shape_vec((h, w), samples)
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
            Ok((name, array.into_pyarray(py).into_any().unbind()))
        })
        .collect()
}

/// The text attributes of an EXR file's header (`beatnote.seed`, `beatnote.units`, …).
#[pyfunction]
fn read_exr_attributes(py: Python<'_>, path: PathBuf) -> PyResult<BTreeMap<String, String>> {
    py.detach(|| beatnote_output::read_exr(&path))
        .map(|image| image.attributes)
        .map_err(|e| PyOSError::new_err(e.to_string()))
}

/// The GPU adapters present, as `beatnote adapters` lists them: an index into this
/// list, or part of a name, selects one for `Context(adapter=...)`.
#[pyfunction]
fn adapters(py: Python<'_>) -> Vec<String> {
    py.detach(beatnote_gpu::list_adapters)
        .iter()
        .map(beatnote_gpu::context::describe_adapter)
        .collect()
}

#[pymodule]
fn _beatnote(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("SceneError", m.py().get_type::<errors::SceneError>())?;
    m.add("RenderError", m.py().get_type::<errors::RenderError>())?;
    m.add_class::<Scene>()?;
    m.add_class::<render::Context>()?;
    m.add_class::<Render>()?;
    m.add_class::<Comparison>()?;
    m.add_function(wrap_pyfunction!(render::render_for_python, m)?)?;
    m.add_function(wrap_pyfunction!(spectrum, m)?)?;
    m.add_function(wrap_pyfunction!(suggest_offsets, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(read_exr, m)?)?;
    m.add_function(wrap_pyfunction!(read_exr_attributes, m)?)?;
    m.add_function(wrap_pyfunction!(adapters, m)?)?;
    Ok(())
}
