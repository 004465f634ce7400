//! The module's exceptions and how the renderer's errors become them: a scene that does
//! not validate raises `SceneError` with the parser's own message (`file:line:col:
//! field: what is wrong and the fix`) and its `field`; a render that fails raises
//! `RenderError` with the CLI's message.

use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

create_exception!(
    beatnote,
    SceneError,
    PyValueError,
    "A scene that is not valid: the message is the scene parser's (`file:line:col: field: \
     what is wrong and the fix`); `field` is the dotted path it is about (`camera.fov_deg`, \
     `mesh[0].albedo`) or None, `location` the `file:line:col` or None."
);

create_exception!(
    beatnote,
    RenderError,
    PyRuntimeError,
    "A render (or the GPU device for it) failed; the message says why and what to try, as \
     the command line does."
);

/// A `SceneError` carrying the parser's message, field and location.
pub fn scene_error(py: Python<'_>, e: &beatnote_scene::SceneError) -> PyErr {
    let err = SceneError::new_err(e.to_string());
    let value = err.value(py);
    let field = e.field().map(str::to_owned);
    let location = e.location().map(ToString::to_string);
    // Setting attributes on a fresh exception instance cannot fail short of memory.
    let _ = value.setattr("field", field);
    let _ = value.setattr("location", location);
    err
}

/// A `RenderError` with the whole chain of an error (`rendering x: the GPU refused …`).
pub fn render_error(e: &anyhow::Error) -> PyErr {
    RenderError::new_err(format!("{e:#}"))
}
