//! `beatnote.Scene`: the scene file's TOML document, where its relative paths start, and
//! the scene the renderer resolved from it. Every edit goes to a copy of the document,
//! which the scene parser (`beatnote_scene::parse_scene_str`, the one the CLI loads files
//! with) must accept before the edit is kept: the rules and messages are the file's.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use pyo3::IntoPyObjectExt;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyMapping, PyTuple};
use toml_edit::DocumentMut;

use crate::document;
use crate::errors::scene_error;

/// A scene: load one with `Scene.load(path)` or `Scene.from_toml(text)`, edit it with
/// `scene["camera.fov_deg"] = 40` (any field of the file, by the dotted path its error
/// messages use) or a property (`scene.spp = 16`), render it with `beatnote.render`.
///
/// An edit that makes the scene invalid raises `beatnote.SceneError` with the scene
/// file's message and leaves the scene as it was. `to_toml()` gives the document back
/// with its comments and layout.
#[pyclass(module = "beatnote", name = "Scene")]
#[derive(Clone)]
pub struct Scene {
    doc: DocumentMut,
    /// Where the document's relative paths (meshes, output) start; absolute.
    base_dir: PathBuf,
    /// How messages name the document (the path as given, or `name`).
    display: String,
    /// The file it was loaded from, as given.
    source: Option<PathBuf>,
    resolved: Arc<beatnote_scene::Scene>,
}

impl Scene {
    /// The resolved scene the renderer takes.
    pub fn resolved(&self) -> &beatnote_scene::Scene {
        &self.resolved
    }

    /// The same, shared (a render keeps it without copying it).
    pub fn shared(&self) -> Arc<beatnote_scene::Scene> {
        Arc::clone(&self.resolved)
    }

    /// Loads `path` (a scene file) or takes a `Scene` as it is.
    pub fn from_arg(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<Self> {
        match obj.cast::<Scene>() {
            Ok(scene) => Ok(scene.borrow().clone()),
            Err(_) => {
                let path: PathBuf = obj.extract().map_err(|_| {
                    pyo3::exceptions::PyTypeError::new_err(format!(
                        "expected a beatnote.Scene or the path of a scene file, not a {}",
                        obj.get_type()
                            .name()
                            .map_or_else(|_| "?".into(), |n| n.to_string())
                    ))
                })?;
                Self::load_path(py, &path)
            }
        }
    }

    /// Reads the file once and resolves it against its folder, made absolute (as every
    /// later edit is).
    fn load_path(py: Python<'_>, path: &Path) -> PyResult<Self> {
        let display = path.display().to_string();
        // Unreadable or not UTF-8: the CLI's message.
        let text = beatnote_scene::read_scene_text(path).map_err(|e| scene_error(py, &e))?;
        let parent = path.parent().filter(|p| !p.as_os_str().is_empty());
        let base_dir = std::path::absolute(parent.unwrap_or(Path::new(".")))
            .map_err(|e| PyOSError::new_err(format!("{display}: {e}")))?;
        Self::from_text(py, &text, base_dir, display, Some(path.to_owned()))
    }

    /// This scene with `edit` applied to a copy of its document, if the parser accepts it.
    fn edited(
        &self,
        py: Python<'_>,
        edit: impl FnOnce(&mut DocumentMut) -> PyResult<()>,
    ) -> PyResult<Self> {
        let mut doc = self.doc.clone();
        edit(&mut doc)?;
        let text = doc.to_string();
        let resolved = resolve(py, &text, &self.base_dir, &self.display, &self.source)?;
        Ok(Self {
            doc,
            resolved: Arc::new(resolved),
            ..self.clone()
        })
    }

    /// Sets one dotted path and re-validates. `value`: what Python gave (`scene[path] =
    /// value`), or what a typed property's setter extracted it as (`fov_deg` takes a
    /// float, so that 40 is written 40.0).
    pub fn set_path<'py>(
        &mut self,
        py: Python<'py>,
        path: &str,
        value: impl IntoPyObject<'py>,
    ) -> PyResult<()> {
        let value = value.into_bound_py_any(py)?;
        *self = self.edited(py, |doc| document::set(doc, path, &value))?;
        Ok(())
    }

    /// A copy with every `(path, value)` set, validated once (None values are skipped).
    pub fn with_values(
        &self,
        py: Python<'_>,
        edits: &[(&str, Option<Bound<'_, PyAny>>)],
    ) -> PyResult<Self> {
        if edits.iter().all(|(_, v)| v.is_none()) {
            return Ok(self.clone());
        }
        self.edited(py, |doc| {
            for (path, value) in edits {
                if let Some(v) = value {
                    document::set(doc, path, v)?;
                }
            }
            Ok(())
        })
    }
}

fn parse_document(text: &str, display: &str) -> PyResult<DocumentMut> {
    text.parse::<DocumentMut>()
        .map_err(|e| PyValueError::new_err(format!("{display}: {e}")))
}

/// The scene parser's verdict on `text`.
fn resolve(
    py: Python<'_>,
    text: &str,
    base_dir: &Path,
    display: &str,
    source: &Option<PathBuf>,
) -> PyResult<beatnote_scene::Scene> {
    let mut scene = py
        .detach(|| beatnote_scene::parse_scene_str(text, base_dir, display))
        .map_err(|e| scene_error(py, &e))?;
    scene.source = source.clone();
    Ok(scene)
}

fn tuple3([x, y, z]: [f64; 3]) -> (f64, f64, f64) {
    (x, y, z)
}

#[pymethods]
impl Scene {
    /// Loads a scene file; meshes and the output directory are relative to its folder.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        Self::load_path(py, &path)
    }

    /// A scene from the text of a scene file. `base_dir`: where its relative paths
    /// start (default: the current directory); `name`: how messages name the text and,
    /// through its stem, the default output name.
    #[staticmethod]
    #[pyo3(signature = (text, base_dir = None, name = "scene.toml"))]
    fn from_toml(
        py: Python<'_>,
        text: &str,
        base_dir: Option<PathBuf>,
        name: &str,
    ) -> PyResult<Self> {
        let base_dir = std::path::absolute(base_dir.unwrap_or_else(|| PathBuf::from(".")))
            .map_err(|e| PyOSError::new_err(e.to_string()))?;
        Self::from_text(py, text, base_dir, name.to_owned(), None)
    }

    /// The document as TOML text: the file as loaded, with the edits made since.
    fn to_toml(&self) -> String {
        self.doc.to_string()
    }

    /// The value at a dotted path of the document (`"camera.resolution"`,
    /// `"mesh[0].albedo"`); tables are dicts, arrays lists. KeyError where the file
    /// sets nothing (a default applies: see the typed properties for resolved values).
    fn __getitem__(&self, py: Python<'_>, path: &str) -> PyResult<Py<PyAny>> {
        document::get(py, &self.doc, path)
    }

    /// Sets a dotted path (missing tables are created; an index one past the end of
    /// an array appends; None removes the key) and validates the scene.
    fn __setitem__(
        &mut self,
        py: Python<'_>,
        path: &str,
        value: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        self.set_path(py, path, value)
    }

    /// Removes a dotted path (its default applies again) and validates the scene.
    fn __delitem__(&mut self, py: Python<'_>, path: &str) -> PyResult<()> {
        *self = self.edited(py, |doc| document::remove(doc, path))?;
        Ok(())
    }

    fn __contains__(&self, py: Python<'_>, path: &str) -> PyResult<bool> {
        match document::get(py, &self.doc, path) {
            Ok(_) => Ok(true),
            Err(e) if e.is_instance_of::<pyo3::exceptions::PyKeyError>(py) => Ok(false),
            Err(e) => Err(e),
        }
    }

    /// Sets several dotted paths at once, validated together (for fields that must
    /// change together: `{"camera.sampling": "jittered", "camera.spp": 16}`).
    fn update(&mut self, py: Python<'_>, edits: &Bound<'_, PyMapping>) -> PyResult<()> {
        let items: Vec<(String, Bound<'_, PyAny>)> = edits
            .items()?
            .iter()
            .map(|item| item.extract())
            .collect::<PyResult<_>>()?;
        *self = self.edited(py, |doc| {
            for (path, value) in &items {
                document::set(doc, path, value)?;
            }
            Ok(())
        })?;
        Ok(())
    }

    /// An independent copy (edits to one do not reach the other).
    fn copy(&self) -> Self {
        self.clone()
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }

    /// Pickles as its document and folders (meshes are loaded again on unpickling).
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let s = slf.borrow();
        let restore = slf.get_type().getattr("_restore")?;
        let args = (
            s.doc.to_string(),
            s.base_dir.clone(),
            s.display.clone(),
            s.source.clone(),
        )
            .into_pyobject(slf.py())?;
        Ok((restore, args))
    }

    /// The scene of `text` (also how a pickled scene is restored): the scene parser
    /// first, so that invalid TOML gets its located message.
    #[staticmethod]
    #[pyo3(name = "_restore")]
    fn from_text(
        py: Python<'_>,
        text: &str,
        base_dir: PathBuf,
        display: String,
        source: Option<PathBuf>,
    ) -> PyResult<Self> {
        let resolved = resolve(py, text, &base_dir, &display, &source)?;
        Ok(Self {
            doc: parse_document(text, &display)?,
            base_dir,
            display,
            source,
            resolved: Arc::new(resolved),
        })
    }

    fn __repr__(&self) -> String {
        let c = &self.resolved.camera;
        format!(
            "<beatnote.Scene {}: {}x{} px, {} spp, {} triangles, {} light(s)>",
            self.display,
            c.width_px,
            c.height_px,
            c.spp,
            self.resolved.geometry.triangles.len(),
            self.resolved.lights.len()
        )
    }

    /// Where the document's relative paths start.
    #[getter]
    fn base_dir(&self) -> PathBuf {
        self.base_dir.clone()
    }

    /// The file this scene was loaded from (None for `from_toml`).
    #[getter]
    fn source(&self) -> Option<PathBuf> {
        self.source.clone()
    }

    /// `seed`: the seed of every random stream of the render.
    #[getter]
    fn get_seed(&self) -> u64 {
        self.resolved.seed
    }

    #[setter]
    fn set_seed(&mut self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_path(py, "seed", value)
    }

    /// `camera.spp`: samples per pixel.
    #[getter]
    fn get_spp(&self) -> u32 {
        self.resolved.camera.spp
    }

    #[setter]
    fn set_spp(&mut self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_path(py, "camera.spp", value)
    }

    /// `camera.resolution`: (width, height) in pixels.
    #[getter]
    fn get_resolution(&self) -> (u32, u32) {
        (self.width(), self.height())
    }

    #[setter]
    fn set_resolution(&mut self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_path(py, "camera.resolution", value)
    }

    /// Image width in pixels (`camera.resolution[0]`).
    #[getter]
    fn width(&self) -> u32 {
        self.resolved.camera.width_px
    }

    /// Image height in pixels (`camera.resolution[1]`).
    #[getter]
    fn height(&self) -> u32 {
        self.resolved.camera.height_px
    }

    /// `camera.fov_deg`: the horizontal field of view, degrees.
    #[getter]
    fn get_fov_deg(&self) -> f64 {
        self.resolved.camera.fov_deg
    }

    #[setter]
    fn set_fov_deg(&mut self, py: Python<'_>, value: f64) -> PyResult<()> {
        self.set_path(py, "camera.fov_deg", value)
    }

    /// `camera.position_m`: the camera's position, metres.
    #[getter]
    fn get_position_m(&self) -> (f64, f64, f64) {
        tuple3(self.resolved.camera.position_m.to_array())
    }

    #[setter]
    fn set_position_m(&mut self, py: Python<'_>, value: [f64; 3]) -> PyResult<()> {
        self.set_path(py, "camera.position_m", value)
    }

    /// `camera.look_at_m`: the point the camera looks at, metres.
    #[getter]
    fn get_look_at_m(&self) -> (f64, f64, f64) {
        tuple3(self.resolved.camera.look_at_m.to_array())
    }

    #[setter]
    fn set_look_at_m(&mut self, py: Python<'_>, value: [f64; 3]) -> PyResult<()> {
        self.set_path(py, "camera.look_at_m", value)
    }

    /// `camera.up`: the camera's up direction.
    #[getter]
    fn get_up(&self) -> (f64, f64, f64) {
        tuple3(self.resolved.camera.up.to_array())
    }

    #[setter]
    fn set_up(&mut self, py: Python<'_>, value: [f64; 3]) -> PyResult<()> {
        self.set_path(py, "camera.up", value)
    }

    /// `camera.sampling`: "center" (one ray through each pixel centre) or "jittered".
    #[getter]
    fn get_sampling(&self) -> &'static str {
        match self.resolved.camera.sampling {
            beatnote_scene::PixelSampling::Center => "center",
            beatnote_scene::PixelSampling::Jittered => "jittered",
        }
    }

    #[setter]
    fn set_sampling(&mut self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_path(py, "camera.sampling", value)
    }

    /// `integrator.max_bounces`: the longest path, in reflections.
    #[getter]
    fn get_max_bounces(&self) -> u32 {
        self.resolved.integrator.max_bounces
    }

    #[setter]
    fn set_max_bounces(&mut self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_path(py, "integrator.max_bounces", value)
    }

    /// `output.name`: the stem of the files `Render.write` writes.
    #[getter]
    fn get_output_name(&self) -> String {
        self.resolved.output.name.clone()
    }

    #[setter]
    fn set_output_name(&mut self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_path(py, "output.name", value)
    }

    /// Triangles loaded from the meshes (after dropping degenerate ones).
    #[getter]
    fn triangles(&self) -> usize {
        self.resolved.geometry.triangles.len()
    }
}
