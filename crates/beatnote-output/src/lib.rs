//! Output files of the beatnote renderer.
//!
//! This crate owns every file the renderer writes, so that all of them are
//! written the same careful way:
//!
//! * [`write_atomic`]: the primitive under everything else — a temporary
//!   sibling file, `fsync`, rename over the target; on error the target is
//!   untouched and no temporary file is left behind.
//! * [`write_exr`] / [`read_exr`]: single-layer, multi-channel OpenEXR
//!   images ([`ExrImage`]) with every channel stored as 32-bit float, ZIP
//!   compressed (lossless), plus custom text attributes.
//! * [`write_depth_preview_png`]: a Turbo false-colour PNG of a depth map,
//!   enlarged for small images, with a labelled scale bar drawn in a built-in
//!   bitmap font ([`PreviewOptions`]).
//! * [`write_png_rgb8`]: any other 8-bit RGB PNG.
//! * [`NpyWriter`] / [`write_npy_f64`]: NumPy `.npy` arrays (the transient histograms of
//!   `--save-transient`), streamed and still atomic ([`AtomicFile`]).
//! * [`compare_images`] / [`write_diff_png`]: RMSE, max and p99 error and validity
//!   mismatch between two renders, and a signed difference image (`beatnote compare`,
//!   the golden-image tests).
//!
//! Errors are [`OutputError`]s whose messages name the operation and the path.

mod atomic;
mod compare;
mod error;
mod exr_image;
mod font;
mod npy;
mod png;
mod preview;
mod turbo;

pub use atomic::{AtomicFile, write_atomic};
pub use compare::{
    CompareError, Comparison, NEITHER_RGB, ONLY_A_RGB, ONLY_B_RGB, Tolerances, VALID_CHANNEL,
    compare_exr_files, compare_images, diverging, write_diff_png,
};
pub use error::OutputError;
pub use exr_image::{ExrImage, read_exr, write_exr};
pub use npy::{NpyWriter, npy_header, write_npy_f64};
pub use png::write_png_rgb8;
pub use preview::{PreviewOptions, write_depth_preview_png};
pub use turbo::turbo;
