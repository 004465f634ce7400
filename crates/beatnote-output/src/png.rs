//! Plain 8-bit RGB PNG files.

use std::io;
use std::path::Path;

use image::codecs::png::PngEncoder;
use image::{ExtendedColorType, ImageEncoder, ImageError};

use crate::OutputError;
use crate::atomic::write_atomic;

/// Writes an 8-bit sRGB image to `path` atomically (see [`write_atomic`]).
///
/// `rgb` is row-major, top row first, 3 bytes per pixel, exactly
/// `width * height * 3` bytes.
///
/// # Errors
///
/// [`OutputError::InvalidInput`] if the size is zero, does not fit PNG, or
/// does not match `rgb`; otherwise the errors of [`write_atomic`].
pub fn write_png_rgb8(
    path: impl AsRef<Path>,
    width: usize,
    height: usize,
    rgb: &[u8],
) -> Result<(), OutputError> {
    let path = path.as_ref();
    let invalid = |reason: String| OutputError::invalid(path, reason);
    let (w, h) = match (u32::try_from(width), u32::try_from(height)) {
        (Ok(w), Ok(h)) if w > 0 && h > 0 => (w, h),
        _ => {
            return Err(invalid(format!(
                "PNG size {width}x{height} is empty or too large"
            )));
        }
    };
    let expected = width
        .checked_mul(height)
        .and_then(|n| n.checked_mul(3))
        .ok_or_else(|| invalid(format!("PNG size {width}x{height} overflows")))?;
    if rgb.len() != expected {
        return Err(invalid(format!(
            "RGB buffer has {} bytes, expected {width}x{height}x3 = {expected}",
            rgb.len()
        )));
    }
    write_atomic(path, |out| {
        PngEncoder::new(out)
            .write_image(rgb, w, h, ExtendedColorType::Rgb8)
            .map_err(|e| match e {
                ImageError::IoError(e) => e,
                other => io::Error::other(other),
            })
    })
}
