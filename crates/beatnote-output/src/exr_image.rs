//! Multi-channel 32-bit float OpenEXR files.

use std::collections::BTreeMap;
use std::path::Path;

use exr::image::{AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer};
use exr::meta::attribute::{AttributeValue, Text};
use exr::meta::header::LayerAttributes;
use exr::prelude::{ReadChannels, ReadLayers, SmallVec, WritableImage};

use crate::OutputError;
use crate::atomic::{exr_to_io, write_atomic};

/// A single-layer image of named `f32` channels.
///
/// Samples are row-major, top row first: sample `(x, y)` of a channel is at
/// index `y * width + x`, and every channel holds `width * height` samples.
///
/// The renderer's channels are `Z` (planar depth, metres), `amplitude`,
/// `valid` (1.0 / 0.0), `Z_truth` (metres), `path_m` and `phase_rad`; this
/// crate treats all names alike.
///
/// **Channel order.** OpenEXR stores channels sorted by name (byte-wise,
/// so upper case before lower case), and [`write_exr`] sorts them so. The
/// order of [`channels`](Self::channels) therefore does not survive a round
/// trip: [`read_exr`] returns the file's sorted order. Look channels up by name
/// with [`channel`](Self::channel).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ExrImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `(name, samples)` pairs; names must be unique and non-empty.
    pub channels: Vec<(String, Vec<f32>)>,
    /// Custom text attributes stored in the header, e.g. `beatnote.scene`,
    /// `beatnote.units`. Keys and values must be Latin-1 (in practice: ASCII);
    /// use namespaced keys so they cannot collide with standard EXR attributes
    /// such as `owner` or `comments`, which are not round-tripped here.
    pub attributes: BTreeMap<String, String>,
}

impl ExrImage {
    /// An image with no channels and no attributes yet.
    pub fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            ..Self::default()
        }
    }

    /// Appends a channel (builder style).
    #[must_use]
    pub fn with_channel(mut self, name: impl Into<String>, samples: Vec<f32>) -> Self {
        self.channels.push((name.into(), samples));
        self
    }

    /// Sets a text attribute (builder style).
    #[must_use]
    pub fn with_attribute(mut self, key: impl Into<String>, value: impl Into<String>) -> Self {
        self.attributes.insert(key.into(), value.into());
        self
    }

    /// The samples of the channel called `name`, if present.
    #[must_use]
    pub fn channel(&self, name: &str) -> Option<&[f32]> {
        self.channels
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, samples)| samples.as_slice())
    }

    /// The text attribute `key`, if present.
    #[must_use]
    pub fn attribute(&self, key: &str) -> Option<&str> {
        self.attributes.get(key).map(String::as_str)
    }

    /// Checks the invariants [`write_exr`] relies on.
    fn validate(&self) -> Result<(), String> {
        if self.width == 0 || self.height == 0 {
            return Err(format!(
                "image size {}x{} is empty",
                self.width, self.height
            ));
        }
        if self.channels.is_empty() {
            return Err("image has no channels".into());
        }
        let expected = self
            .width
            .checked_mul(self.height)
            .ok_or_else(|| format!("image size {}x{} overflows", self.width, self.height))?;
        for (i, (name, samples)) in self.channels.iter().enumerate() {
            if name.is_empty() {
                return Err(format!("channel #{i} has an empty name"));
            }
            if self.channels[..i].iter().any(|(other, _)| other == name) {
                return Err(format!("channel `{name}` appears more than once"));
            }
            if samples.len() != expected {
                return Err(format!(
                    "channel `{name}` has {} samples, expected {}x{} = {expected}",
                    samples.len(),
                    self.width,
                    self.height
                ));
            }
        }
        Ok(())
    }
}

/// Converts to an EXR [`Text`], which only holds Latin-1 characters.
fn text(what: &str, s: &str) -> Result<Text, String> {
    Text::new_or_none(s)
        .ok_or_else(|| format!("{what} `{s}` contains characters EXR text cannot hold"))
}

/// Writes `image` to `path` atomically (see [`write_atomic`]).
///
/// One layer, every channel as 32-bit `FLOAT` (never half), scan lines in
/// increasing order, **ZIP** compression (`ZIP_COMPRESSION`, 16 lines per
/// block) — lossless, so every bit pattern including NaN payloads survives,
/// and readable by OpenEXR's own tools (`exrheader`, `exrdisplay`).
/// [`ExrImage::attributes`] become text attributes of the header.
///
/// # Errors
///
/// [`OutputError::InvalidInput`] (before touching the disk) if the image is
/// empty, has no channels, a channel of the wrong length, a duplicate or empty
/// name, or text EXR cannot hold; otherwise the errors of [`write_atomic`].
/// Header attribute that carries all of [`ExrImage::attributes`].
pub const PACKED_ATTRIBUTE: &str = "beatnote";

pub fn write_exr(path: impl AsRef<Path>, image: &ExrImage) -> Result<(), OutputError> {
    write_exr_blocks(path.as_ref(), image, true)
}

/// [`write_exr`], compressing the blocks on exr's thread pool (`parallel`) or one after
/// the other: the same bytes either way (tested below).
fn write_exr_blocks(path: &Path, image: &ExrImage, parallel: bool) -> Result<(), OutputError> {
    let invalid = |reason| OutputError::invalid(path, reason);
    image.validate().map_err(invalid)?;

    let mut channels = SmallVec::new();
    for (name, samples) in &image.channels {
        let name = text("channel name", name).map_err(invalid)?;
        channels.push(AnyChannel::new(name, FlatSamples::F32(samples.clone())));
    }
    // exr keeps custom attributes in a HashMap and writes them in its (random)
    // order, so several attributes would make the same image give different bytes.
    // They travel as one sorted `key=value` line list in the attribute `beatnote`.
    let mut attributes = LayerAttributes::default();
    if !image.attributes.is_empty() {
        let mut packed = String::new();
        for (key, value) in &image.attributes {
            if key.contains(['=', '\n']) || value.contains('\n') {
                return Err(invalid(format!(
                    "attribute `{key}`: keys may not contain `=` or newlines, values no newlines"
                )));
            }
            packed.push_str(&format!("{key}={value}\n"));
        }
        let value = text("attribute value", &packed).map_err(invalid)?;
        attributes
            .other
            .insert(Text::from(PACKED_ATTRIBUTE), AttributeValue::Text(value));
    }

    let layer = Layer::new(
        (image.width, image.height),
        attributes,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels),
    );
    let exr_image = Image::from_layer(layer);
    write_atomic(path, |w| {
        // Parallel compression finishes blocks in any order, but SMALL_LOSSLESS's line
        // order is Increasing, for which exr writes them sorted: the same image gives the
        // same bytes whatever the thread count (ZIP itself is deterministic).
        let writer = exr_image.write();
        if parallel {
            writer.to_buffered(w)
        } else {
            writer.non_parallel().to_buffered(w)
        }
        .map_err(exr_to_io)
    })
}

/// Reads the first layer of the EXR file at `path`.
///
/// Channels come back in the file's order, i.e. sorted by name. Any sample
/// type is accepted and converted to `f32`: `FLOAT` exactly, `HALF`
/// exactly, `UINT` rounded to the nearest `f32`. Only text attributes of the
/// layer header are returned in [`ExrImage::attributes`]. Deep images and
/// additional layers or mip levels are not supported (extra layers and levels
/// are ignored; deep data is an error).
///
/// # Errors
///
/// [`OutputError::ExrRead`] if the file cannot be opened or decoded.
pub fn read_exr(path: impl AsRef<Path>) -> Result<ExrImage, OutputError> {
    let path = path.as_ref();
    let image = exr::image::read::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|source| OutputError::ExrRead {
            path: path.to_path_buf(),
            source,
        })?;

    let layer = image.layer_data;
    let channels = layer
        .channel_data
        .list
        .into_iter()
        .map(|channel| {
            let samples = match channel.sample_data {
                FlatSamples::F32(samples) => samples,
                other => other.values_as_f32().collect(),
            };
            (channel.name.to_string(), samples)
        })
        .collect();
    let attributes = layer
        .attributes
        .other
        .into_iter()
        .filter_map(|(key, value)| match value {
            AttributeValue::Text(value) => Some((key.to_string(), value.to_string())),
            _ => None,
        })
        .flat_map(|(key, value)| {
            if key == PACKED_ATTRIBUTE {
                value
                    .lines()
                    .filter_map(|l| {
                        l.split_once('=')
                            .map(|(k, v)| (k.to_string(), v.to_string()))
                    })
                    .collect::<Vec<_>>()
            } else {
                vec![(key, value)]
            }
        })
        .collect();

    Ok(ExrImage {
        width: layer.size.width(),
        height: layer.size.height(),
        channels,
        attributes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parallel_compression_writes_the_same_bytes_as_sequential() {
        // 600 rows = 38 ZIP16 blocks per channel, noisy enough not to compress away.
        let (w, h) = (333, 600);
        let noise = |seed: u32| -> Vec<f32> {
            (0..w * h)
                .map(|i| {
                    let x = (i as u32 ^ seed).wrapping_mul(0x9e37_79b9).rotate_left(13);
                    x as f32 / u32::MAX as f32 + (i % w) as f32 * 1e-3
                })
                .collect()
        };
        let image = ExrImage::new(w, h)
            .with_channel("Z", noise(1))
            .with_channel("amplitude", noise(2))
            .with_channel("valid", noise(3))
            .with_attribute("scene", "test");
        let dir = tempfile::tempdir().unwrap();
        let bytes = |parallel: bool, n: usize| {
            let path = dir.path().join(format!("{parallel}_{n}.exr"));
            write_exr_blocks(&path, &image, parallel).unwrap();
            std::fs::read(path).unwrap()
        };
        let sequential = bytes(false, 0);
        for n in 0..3 {
            assert!(bytes(true, n) == sequential, "parallel write {n} differs");
        }
        assert_eq!(read_exr(dir.path().join("true_0.exr")).unwrap(), image);
    }
}
