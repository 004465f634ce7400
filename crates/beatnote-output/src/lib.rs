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
//!
//! Errors are [`OutputError`]s whose messages name the operation and the path.

mod atomic;
mod error;
mod exr_image;
mod font;
mod png;
mod preview;
mod turbo;

pub use atomic::write_atomic;
pub use error::OutputError;
pub use exr_image::{ExrImage, read_exr, write_exr};
pub use png::write_png_rgb8;
pub use preview::{PreviewOptions, write_depth_preview_png};
pub use turbo::turbo;
