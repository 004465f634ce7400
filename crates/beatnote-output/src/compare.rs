//! Comparing two renders channel by channel: the math behind `beatnote compare` and the
//! golden-image tests.
//!
//! A pixel is **valid** in an image when the image's `valid` channel is > 0.5 there (an
//! image without a `valid` channel counts every finite sample as valid). Errors are
//! measured over the pixels valid in *both* images; pixels valid in only one of them
//! are the mask mismatch. Differences are `B − A` (the second image minus the first).

use std::path::Path;

use crate::font::{self, GLYPH_H};
use crate::{ExrImage, OutputError, write_png_rgb8};

/// Name of the validity channel the renderer writes.
pub const VALID_CHANNEL: &str = "valid";

/// Why two images cannot be compared.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CompareError {
    #[error("images differ in size: {a_width}x{a_height} vs {b_width}x{b_height}")]
    SizeMismatch {
        a_width: usize,
        a_height: usize,
        b_width: usize,
        b_height: usize,
    },
    #[error("image {which} has no channel `{channel}` (it has: {available})")]
    MissingChannel {
        /// `"A"` or `"B"`.
        which: &'static str,
        channel: String,
        available: String,
    },
    #[error("image {which}: channel `{channel}` has {len} samples, expected {expected}")]
    BadChannel {
        which: &'static str,
        channel: String,
        len: usize,
        expected: usize,
    },
}

/// Statistics of `B − A` over one channel.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub channel: String,
    pub width: usize,
    pub height: usize,
    /// Pixels valid in both images (the ones the error statistics are over).
    pub compared: usize,
    /// Pixels valid in A only and in B only.
    pub valid_only_a: usize,
    pub valid_only_b: usize,
    /// Root mean square of `B − A` over the compared pixels (0 when none).
    pub rmse: f64,
    /// Largest `|B − A|` over the compared pixels (∞ when a compared value is not
    /// finite), and where it is (`(x, y)`, top row 0).
    pub max_abs: f64,
    pub max_abs_at: Option<(usize, usize)>,
    /// 99th percentile (nearest rank) of `|B − A|` over the compared pixels.
    pub p99_abs: f64,
    /// Mean of `B − A` over the compared pixels (a bias, e.g. a scale change, shows here).
    pub mean: f64,
    /// Largest `|A|` over the compared pixels: the scale relative tolerances refer to.
    pub max_abs_a: f64,
    /// Per pixel `B − A` where compared, NaN elsewhere (row-major, top row first).
    pub diff: Vec<f32>,
    /// Per pixel: 0 invalid in both, 1 valid in A only, 2 valid in B only, 3 both.
    pub mask: Vec<u8>,
}

/// Limits a [`Comparison`] must stay within; `None` is not checked.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Tolerances {
    pub max_rmse: Option<f64>,
    pub max_abs: Option<f64>,
    pub max_p99: Option<f64>,
    /// Largest fraction of *all* pixels whose validity differs between the images.
    pub max_mask_mismatch: Option<f64>,
}

impl Tolerances {
    /// The same limits, each multiplied by `scale` (the mask fraction is left alone):
    /// relative tolerances from absolute ones.
    #[must_use]
    pub fn scaled(self, scale: f64) -> Self {
        Self {
            max_rmse: self.max_rmse.map(|v| v * scale),
            max_abs: self.max_abs.map(|v| v * scale),
            max_p99: self.max_p99.map(|v| v * scale),
            max_mask_mismatch: self.max_mask_mismatch,
        }
    }
}

fn validity(
    image: &ExrImage,
    values: &[f32],
    which: &'static str,
) -> Result<Vec<bool>, CompareError> {
    match image.channel(VALID_CHANNEL) {
        Some(v) if v.len() == values.len() => Ok(v.iter().map(|&x| x > 0.5).collect()),
        Some(v) => Err(CompareError::BadChannel {
            which,
            channel: VALID_CHANNEL.into(),
            len: v.len(),
            expected: values.len(),
        }),
        None => Ok(values.iter().map(|x| x.is_finite()).collect()),
    }
}

fn channel<'a>(
    image: &'a ExrImage,
    name: &str,
    which: &'static str,
) -> Result<&'a [f32], CompareError> {
    let values = image
        .channel(name)
        .ok_or_else(|| CompareError::MissingChannel {
            which,
            channel: name.into(),
            available: image
                .channels
                .iter()
                .map(|(n, _)| n.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        })?;
    let expected = image.width * image.height;
    if values.len() != expected {
        return Err(CompareError::BadChannel {
            which,
            channel: name.into(),
            len: values.len(),
            expected,
        });
    }
    Ok(values)
}

/// Nearest-rank percentile `p` (0..=100) of `sorted` (ascending, non-empty).
fn nearest_rank(sorted: &[f64], p: f64) -> f64 {
    let last = sorted.len() - 1;
    sorted[((p / 100.0) * last as f64).round() as usize]
}

/// Compares channel `channel` of `b` against `a` (see the module docs).
///
/// # Errors
///
/// When the sizes differ or either image lacks the channel.
pub fn compare_images(
    a: &ExrImage,
    b: &ExrImage,
    channel_name: &str,
) -> Result<Comparison, CompareError> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(CompareError::SizeMismatch {
            a_width: a.width,
            a_height: a.height,
            b_width: b.width,
            b_height: b.height,
        });
    }
    let va = channel(a, channel_name, "A")?;
    let vb = channel(b, channel_name, "B")?;
    let ma = validity(a, va, "A")?;
    let mb = validity(b, vb, "B")?;
    let n = va.len();
    let mut diff = vec![f32::NAN; n];
    let mut mask = vec![0u8; n];
    let (mut only_a, mut only_b) = (0, 0);
    let mut abs = Vec::new();
    let (mut sum, mut sum_sq, mut max_abs_a) = (0.0f64, 0.0f64, 0.0f64);
    let mut max_abs = 0.0f64;
    let mut max_abs_at = None;
    for i in 0..n {
        mask[i] = ma[i] as u8 | (mb[i] as u8) << 1;
        match (ma[i], mb[i]) {
            (true, true) => {
                let d = f64::from(vb[i]) - f64::from(va[i]);
                // A non-finite value where both claim validity is an infinite error.
                let e = if d.is_finite() {
                    d.abs()
                } else {
                    f64::INFINITY
                };
                diff[i] = d as f32;
                if d.is_finite() {
                    sum += d;
                    sum_sq += d * d;
                } else {
                    sum_sq = f64::INFINITY;
                }
                if max_abs_at.is_none() || e > max_abs {
                    max_abs = e;
                    max_abs_at = Some((i % a.width, i / a.width));
                }
                max_abs_a = max_abs_a.max(f64::from(va[i]).abs());
                abs.push(e);
            }
            (true, false) => only_a += 1,
            (false, true) => only_b += 1,
            (false, false) => {}
        }
    }
    let compared = abs.len();
    abs.sort_unstable_by(f64::total_cmp);
    let (rmse, p99_abs, mean) = if compared == 0 {
        (0.0, 0.0, 0.0)
    } else {
        (
            (sum_sq / compared as f64).sqrt(),
            nearest_rank(&abs, 99.0),
            sum / compared as f64,
        )
    };
    Ok(Comparison {
        channel: channel_name.into(),
        width: a.width,
        height: a.height,
        compared,
        valid_only_a: only_a,
        valid_only_b: only_b,
        rmse,
        max_abs,
        max_abs_at,
        p99_abs,
        mean,
        max_abs_a,
        diff,
        mask,
    })
}

impl Comparison {
    /// Pixels whose validity differs between the two images.
    #[must_use]
    pub fn mask_mismatch(&self) -> usize {
        self.valid_only_a + self.valid_only_b
    }

    /// [`mask_mismatch`](Self::mask_mismatch) as a fraction of all pixels.
    #[must_use]
    pub fn mask_mismatch_fraction(&self) -> f64 {
        self.mask_mismatch() as f64 / (self.width * self.height).max(1) as f64
    }

    /// One message per tolerance exceeded (empty: the comparison passes). Also fails
    /// when the images have no valid pixel in common while either has valid pixels
    /// and a depth tolerance is given: nothing was compared.
    #[must_use]
    pub fn violations(&self, tol: &Tolerances) -> Vec<String> {
        let mut out = Vec::new();
        let mut check = |what: &str, value: f64, limit: Option<f64>| {
            if let Some(limit) = limit {
                // NaN fails too.
                if value.is_nan() || value > limit {
                    out.push(format!("{what} {value:.6e} exceeds {limit:.6e}"));
                }
            }
        };
        check("rmse", self.rmse, tol.max_rmse);
        check("max abs", self.max_abs, tol.max_abs);
        check("p99 abs", self.p99_abs, tol.max_p99);
        check(
            "mask mismatch fraction",
            self.mask_mismatch_fraction(),
            tol.max_mask_mismatch,
        );
        let depth_checked =
            tol.max_rmse.is_some() || tol.max_abs.is_some() || tol.max_p99.is_some();
        if depth_checked && self.compared == 0 && self.mask_mismatch() > 0 {
            out.push("no pixel is valid in both images".into());
        }
        out
    }

    /// A human-readable report (several lines, no trailing newline).
    #[must_use]
    pub fn report(&self) -> String {
        let total = self.width * self.height;
        let at = self
            .max_abs_at
            .map_or_else(String::new, |(x, y)| format!(" at ({x}, {y})"));
        format!(
            "channel {}: {}x{} px, {} valid in both ({:.2}%)\n\
             rmse     {:.6e}\n\
             max abs  {:.6e}{at}\n\
             p99 abs  {:.6e}\n\
             mean B-A {:+.6e}\n\
             mask mismatch {} px ({:.4}%): {} valid only in A, {} only in B",
            self.channel,
            self.width,
            self.height,
            self.compared,
            100.0 * self.compared as f64 / total.max(1) as f64,
            self.rmse,
            self.max_abs,
            self.p99_abs,
            self.mean,
            self.mask_mismatch(),
            100.0 * self.mask_mismatch_fraction(),
            self.valid_only_a,
            self.valid_only_b,
        )
    }
}

/// Reads two EXR files and compares `channel` (see [`compare_images`]).
///
/// # Errors
///
/// Unreadable files, or images that cannot be compared (the message names the files).
pub fn compare_exr_files(
    a: impl AsRef<Path>,
    b: impl AsRef<Path>,
    channel: &str,
) -> Result<Comparison, String> {
    let (a, b) = (a.as_ref(), b.as_ref());
    let ia = crate::read_exr(a).map_err(|e| e.to_string())?;
    let ib = crate::read_exr(b).map_err(|e| e.to_string())?;
    compare_images(&ia, &ib, channel)
        .map_err(|e| format!("comparing {} with {}: {e}", a.display(), b.display()))
}

/// A diverging colour map (blue – light grey – red, after Moreland's "cool to warm"):
/// `t` in `[-1, 1]`, clamped; `diverging(0.0)` is the neutral grey, NaN maps like 0.
#[must_use]
pub fn diverging(t: f32) -> [u8; 3] {
    const COLD: [f32; 3] = [59.0, 76.0, 192.0];
    const MID: [f32; 3] = [221.0, 221.0, 221.0];
    const WARM: [f32; 3] = [180.0, 4.0, 38.0];
    let t = if t.is_nan() { 0.0 } else { t.clamp(-1.0, 1.0) };
    let (end, s) = if t < 0.0 { (COLD, -t) } else { (WARM, t) };
    std::array::from_fn(|i| (MID[i] + (end[i] - MID[i]) * s).round() as u8)
}

/// Colour of pixels valid only in A (the first image) in the difference image.
pub const ONLY_A_RGB: [u8; 3] = [0, 200, 0];
/// Colour of pixels valid only in B.
pub const ONLY_B_RGB: [u8; 3] = [230, 0, 230];
/// Colour of pixels valid in neither.
pub const NEITHER_RGB: [u8; 3] = [40, 40, 40];

/// Labels of a symmetric scale ±`half` (channel units, metres for depths).
fn diff_label(v: f64) -> String {
    let a = v.abs();
    let (factor, unit) = if a == 0.0 {
        return "0".into();
    } else if a < 1e-3 {
        (1e6, "um")
    } else if a < 10.0 {
        (1e3, "mm")
    } else {
        (1.0, "m")
    };
    let x = v * factor;
    let decimals = if x.abs() >= 100.0 {
        0
    } else if x.abs() >= 10.0 {
        1
    } else if x.abs() >= 1.0 {
        2
    } else {
        3
    };
    format!("{}{:.decimals$} {unit}", if v > 0.0 { "+" } else { "" }, x)
}

/// Writes the signed difference `B − A` as a PNG: [`diverging`] colours from
/// `−range` (blue) to `+range` (red), with `range` = `range` if given and positive,
/// else the largest finite `|B − A|` (a zero range draws every compared pixel grey).
/// Pixels valid only in A are green, only in B magenta, in neither dark grey. The
/// image is enlarged (nearest neighbour) to at least 256 px wide and a colour bar with
/// the range's labels is drawn below it.
///
/// # Errors
///
/// The errors of [`write_png_rgb8`].
pub fn write_diff_png(
    path: impl AsRef<Path>,
    comparison: &Comparison,
    range: Option<f64>,
) -> Result<(), OutputError> {
    let c = comparison;
    let half = match range {
        Some(r) if r > 0.0 && r.is_finite() => r,
        _ => c
            .diff
            .iter()
            .filter(|d| d.is_finite())
            .fold(0.0f64, |m, &d| m.max(f64::from(d).abs())),
    };
    let (w, h) = (c.width.max(1), c.height.max(1));
    let scale = 256usize.div_ceil(w).max(1);
    let font_scale = 1 + (w * scale) / 640;
    let out_w = w * scale;
    let image_h = h * scale;
    let pad = 4 * font_scale;
    let bar_h = 10 * font_scale;
    let strip = pad + bar_h + 2 * font_scale + GLYPH_H * font_scale + pad;
    let out_h = image_h + strip;
    let mut rgb = [16u8, 16, 16].repeat(out_w * out_h);
    let put = |rgb: &mut [u8], x: usize, y: usize, col: [u8; 3]| {
        if x < out_w && y < out_h {
            let i = (y * out_w + x) * 3;
            rgb[i..i + 3].copy_from_slice(&col);
        }
    };
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let col = match c.mask.get(i).copied().unwrap_or(0) {
                3 => {
                    let d = f64::from(c.diff[i]);
                    if !d.is_finite() {
                        [0, 0, 0]
                    } else if half > 0.0 {
                        diverging((d / half) as f32)
                    } else {
                        diverging(0.0)
                    }
                }
                1 => ONLY_A_RGB,
                2 => ONLY_B_RGB,
                _ => NEITHER_RGB,
            };
            for yy in y * scale..(y + 1) * scale {
                for xx in x * scale..(x + 1) * scale {
                    put(&mut rgb, xx, yy, col);
                }
            }
        }
    }
    // Colour bar.
    let bar_y = image_h + pad;
    let bar_w = out_w.saturating_sub(2 * pad).max(2);
    for i in 0..bar_w {
        let t = 2.0 * i as f32 / (bar_w - 1) as f32 - 1.0;
        for y in bar_y..bar_y + bar_h {
            put(&mut rgb, pad + i, y, diverging(t));
        }
    }
    let ink = [235, 235, 235];
    let label_y = bar_y + bar_h + 2 * font_scale;
    let labels = [
        (diff_label(-half), 0usize),
        (diff_label(0.0), 1),
        (diff_label(half), 2),
    ];
    for (text, slot) in labels {
        let tw = font::text_width(&text, font_scale);
        let x = match slot {
            0 => pad,
            1 => (pad + bar_w / 2).saturating_sub(tw / 2),
            _ => (pad + bar_w).saturating_sub(tw),
        };
        font::render(&text, x, label_y, font_scale, |px, py| {
            put(&mut rgb, px, py, ink)
        });
    }
    write_png_rgb8(path, out_w, out_h, &rgb)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(z: &[f32], valid: &[f32], w: usize) -> ExrImage {
        ExrImage::new(w, z.len() / w)
            .with_channel("Z", z.to_vec())
            .with_channel("valid", valid.to_vec())
    }

    #[test]
    fn identical_images_have_zero_error() {
        let a = image(&[1.0, 2.0, 3.0, 0.0], &[1.0, 1.0, 1.0, 0.0], 2);
        let c = compare_images(&a, &a, "Z").unwrap();
        assert_eq!(c.compared, 3);
        assert_eq!((c.rmse, c.max_abs, c.p99_abs, c.mean), (0.0, 0.0, 0.0, 0.0));
        assert_eq!(c.mask_mismatch(), 0);
        let tight = Tolerances {
            max_rmse: Some(0.0),
            max_abs: Some(0.0),
            max_p99: Some(0.0),
            max_mask_mismatch: Some(0.0),
        };
        assert!(c.violations(&tight).is_empty());
    }

    #[test]
    fn statistics_are_over_pixels_valid_in_both() {
        // 10 pixels: 8 valid in both with errors 0..=7 (×0.1), one only in A, one only in B.
        let za: Vec<f32> = (0..10).map(|i| i as f32).collect();
        let zb: Vec<f32> = za
            .iter()
            .enumerate()
            .map(|(i, &z)| z + 0.1 * i as f32 * if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let mut va = vec![1.0; 10];
        let mut vb = vec![1.0; 10];
        va[9] = 0.0; // 9 valid only in B
        vb[8] = 0.0; // 8 valid only in A
        let c = compare_images(&image(&za, &va, 5), &image(&zb, &vb, 5), "Z").unwrap();
        assert_eq!(c.compared, 8);
        assert_eq!((c.valid_only_a, c.valid_only_b), (1, 1));
        assert!((c.mask_mismatch_fraction() - 0.2).abs() < 1e-12);
        let errs: Vec<f64> = (0..8).map(|i| f64::from(zb[i] - za[i])).collect();
        let rmse = (errs.iter().map(|e| e * e).sum::<f64>() / 8.0).sqrt();
        assert!((c.rmse - rmse).abs() < 1e-12);
        assert!((c.max_abs - f64::from(zb[7] - za[7]).abs()).abs() < 1e-12);
        assert_eq!(c.max_abs_at, Some((2, 1)));
        // Nearest rank of 99 % among 8 sorted values is the last (round(0.99·7) = 7).
        assert_eq!(c.p99_abs, c.max_abs);
        assert!((c.mean - errs.iter().sum::<f64>() / 8.0).abs() < 1e-12);
        assert!(c.diff[8].is_nan() && c.diff[9].is_nan());
        assert_eq!(c.mask[8], 1);
        assert_eq!(c.mask[9], 2);
    }

    #[test]
    fn p99_ignores_a_single_outlier_among_many() {
        let n = 1000;
        let za = vec![1.0f32; n];
        let mut zb = vec![1.0f32; n];
        zb[17] = 2.0;
        let v = vec![1.0; n];
        let c = compare_images(&image(&za, &v, 100), &image(&zb, &v, 100), "Z").unwrap();
        assert_eq!(c.p99_abs, 0.0);
        assert_eq!(c.max_abs, 1.0);
        assert_eq!(c.max_abs_at, Some((17, 0)));
        assert!((c.rmse - (1.0f64 / 1000.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn tolerances_flag_each_limit() {
        let v = vec![1.0; 4];
        let a = image(&[1.0, 1.0, 1.0, 1.0], &v, 2);
        let b = image(&[1.01, 1.01, 1.01, 1.01], &[1.0, 1.0, 1.0, 0.0], 2);
        let c = compare_images(&a, &b, "Z").unwrap();
        let tol = Tolerances {
            max_rmse: Some(1e-3),
            max_abs: Some(1e-3),
            max_p99: Some(1e-3),
            max_mask_mismatch: Some(0.1),
        };
        let v = c.violations(&tol);
        assert_eq!(v.len(), 4, "{v:?}");
        assert!(c.violations(&Tolerances::default()).is_empty());
        let loose = Tolerances {
            max_rmse: Some(0.02),
            max_abs: Some(0.02),
            max_p99: Some(0.02),
            max_mask_mismatch: Some(0.25),
        };
        assert!(c.violations(&loose).is_empty());
        assert_eq!(
            Tolerances {
                max_abs: Some(2.0),
                max_mask_mismatch: Some(0.5),
                ..Default::default()
            }
            .scaled(3.0),
            Tolerances {
                max_abs: Some(6.0),
                max_mask_mismatch: Some(0.5),
                ..Default::default()
            }
        );
    }

    #[test]
    fn non_finite_values_where_valid_fail() {
        let v = vec![1.0; 2];
        let a = image(&[1.0, 1.0], &v, 2);
        let b = image(&[1.0, f32::NAN], &v, 2);
        let c = compare_images(&a, &b, "Z").unwrap();
        assert!(c.max_abs.is_infinite());
        let tol = Tolerances {
            max_abs: Some(1.0),
            max_rmse: Some(1.0),
            ..Default::default()
        };
        assert_eq!(c.violations(&tol).len(), 2);
    }

    #[test]
    fn nothing_in_common_fails_depth_tolerances() {
        let a = image(&[1.0, 1.0], &[1.0, 0.0], 2);
        let b = image(&[1.0, 1.0], &[0.0, 1.0], 2);
        let c = compare_images(&a, &b, "Z").unwrap();
        assert_eq!(c.compared, 0);
        let tol = Tolerances {
            max_abs: Some(1.0),
            ..Default::default()
        };
        assert_eq!(c.violations(&tol), ["no pixel is valid in both images"]);
    }

    #[test]
    fn without_a_valid_channel_finite_samples_count() {
        let a = ExrImage::new(2, 1).with_channel("amplitude", vec![1.0, f32::NAN]);
        let b = ExrImage::new(2, 1).with_channel("amplitude", vec![1.5, 2.0]);
        let c = compare_images(&a, &b, "amplitude").unwrap();
        assert_eq!(c.compared, 1);
        assert_eq!(c.valid_only_b, 1);
        assert_eq!(c.max_abs, 0.5);
    }

    #[test]
    fn mismatched_images_are_errors() {
        let a = image(&[1.0, 1.0], &[1.0, 1.0], 2);
        let b = image(&[1.0, 1.0], &[1.0, 1.0], 1);
        assert!(matches!(
            compare_images(&a, &b, "Z"),
            Err(CompareError::SizeMismatch { .. })
        ));
        let e = compare_images(&a, &a, "depth").unwrap_err();
        assert!(e.to_string().contains("no channel `depth`"), "{e}");
        assert!(e.to_string().contains("Z, valid"), "{e}");
    }

    #[test]
    fn diverging_map_is_symmetric_and_clamped() {
        assert_eq!(diverging(0.0), [221, 221, 221]);
        assert_eq!(diverging(-1.0), [59, 76, 192]);
        assert_eq!(diverging(1.0), [180, 4, 38]);
        assert_eq!(diverging(5.0), diverging(1.0));
        assert_eq!(diverging(f32::NAN), diverging(0.0));
        assert_eq!(diff_label(2.5e-6), "+2.50 um");
        assert_eq!(diff_label(-0.0125), "-12.5 mm");
        assert_eq!(diff_label(0.0), "0");
    }

    #[test]
    fn diff_png_is_written() {
        let dir = tempfile::tempdir().unwrap();
        let a = image(&[1.0, 1.0, 1.0, 1.0], &[1.0, 1.0, 1.0, 0.0], 2);
        let b = image(&[1.0, 1.001, 0.999, 1.0], &[1.0, 1.0, 0.0, 1.0], 2);
        let c = compare_images(&a, &b, "Z").unwrap();
        let path = dir.path().join("diff.png");
        write_diff_png(&path, &c, None).unwrap();
        let png = image::open(&path).unwrap().to_rgb8();
        assert_eq!(png.width(), 256);
        // Top-left pixel: zero difference (neutral grey); top-right +max (warm end);
        // bottom-left valid only in A (green); bottom-right only in B (magenta).
        assert_eq!(png.get_pixel(0, 0).0, diverging(0.0));
        assert_eq!(png.get_pixel(255, 0).0, diverging(1.0));
        assert_eq!(png.get_pixel(0, 255).0, ONLY_A_RGB);
        assert_eq!(png.get_pixel(255, 255).0, ONLY_B_RGB);
    }
}
