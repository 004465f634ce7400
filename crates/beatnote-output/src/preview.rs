//! False-colour depth previews with a labelled scale bar.

use std::path::Path;

use crate::font::{self, ADVANCE, GLYPH_H};
use crate::{OutputError, turbo, write_png_rgb8};

/// How [`write_depth_preview_png`] draws a depth map.
#[derive(Debug, Clone, PartialEq)]
pub struct PreviewOptions {
    /// Depths (metres) mapped to the two ends of the colour ramp. `None`
    /// derives them from [`percentiles`](Self::percentiles) of the valid
    /// depths. Must satisfy `lo < hi` when given.
    pub range_m: Option<(f32, f32)>,
    /// Low and high percentile (0..=100, nearest rank) of the valid depths
    /// used as the range when [`range_m`](Self::range_m) is `None`. Default
    /// `(1.0, 99.0)`, so a few outliers do not flatten the colours.
    pub percentiles: (f32, f32),
    /// The image is enlarged (nearest neighbour) by the smallest integer
    /// factor that makes it at least this many pixels wide. Default 256.
    pub min_width: usize,
    /// Append the colour ramp with tick labels below the image. Default true.
    pub scale_bar: bool,
    /// Colour of invalid pixels. Default dark grey `[64, 64, 64]`.
    pub invalid_rgb: [u8; 3],
    /// Background of the scale-bar strip. Default `[16, 16, 16]`.
    pub background_rgb: [u8; 3],
    /// Colour of tick marks and labels. Default `[235, 235, 235]`.
    pub text_rgb: [u8; 3],
}

impl Default for PreviewOptions {
    fn default() -> Self {
        Self {
            range_m: None,
            percentiles: (1.0, 99.0),
            min_width: 256,
            scale_bar: true,
            invalid_rgb: [64, 64, 64],
            background_rgb: [16, 16, 16],
            text_rgb: [235, 235, 235],
        }
    }
}

/// Writes a false-colour preview of a depth map to `path` as PNG, atomically.
///
/// `depth_m` and `valid` are row-major, top row first, `width * height`
/// values each. A pixel is drawn in colour when `valid > 0.5` and its depth
/// is finite; all others are drawn in [`PreviewOptions::invalid_rgb`]. Depths
/// are mapped linearly onto [`turbo`] between the range's low end (`turbo(0)`)
/// and high end (`turbo(1)`), clamping outside it. A range of zero width
/// (e.g. a flat wall) is widened by ±0.5 mm so it shows as the ramp's middle.
///
/// The image is enlarged by an integer factor (see
/// [`PreviewOptions::min_width`]). Below it, if enabled, comes a strip with
/// the colour ramp and 2 to 5 tick labels such as `1998.50 mm`: units are µm
/// (written `um`) below 1 mm, mm below 10 m and m above, with just enough
/// decimals to tell neighbouring ticks apart. If no pixel is valid, the ramp
/// is drawn without labels.
///
/// # Errors
///
/// [`OutputError::InvalidInput`] if the size is zero or too large, the buffer
/// lengths do not match it, or `opts` holds an invalid range or percentiles;
/// otherwise the errors of [`write_atomic`](crate::write_atomic).
pub fn write_depth_preview_png(
    path: impl AsRef<Path>,
    width: usize,
    height: usize,
    depth_m: &[f32],
    valid: &[f32],
    opts: &PreviewOptions,
) -> Result<(), OutputError> {
    let path = path.as_ref();
    let canvas = render(width, height, depth_m, valid, opts)
        .map_err(|reason| OutputError::invalid(path, reason))?;
    write_png_rgb8(path, canvas.width, canvas.height, &canvas.rgb)
}

/// An RGB8 raster with clipped drawing.
struct Canvas {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

impl Canvas {
    fn new(width: usize, height: usize, fill: [u8; 3]) -> Self {
        Self {
            width,
            height,
            rgb: fill.repeat(width * height),
        }
    }

    fn set(&mut self, x: usize, y: usize, c: [u8; 3]) {
        if x < self.width && y < self.height {
            let i = (y * self.width + x) * 3;
            self.rgb[i..i + 3].copy_from_slice(&c);
        }
    }

    fn fill_rect(&mut self, x: usize, y: usize, w: usize, h: usize, c: [u8; 3]) {
        for yy in y..(y + h).min(self.height) {
            for xx in x..(x + w).min(self.width) {
                self.set(xx, yy, c);
            }
        }
    }
}

/// Rasterises the preview; errors describe invalid input.
fn render(
    width: usize,
    height: usize,
    depth: &[f32],
    valid: &[f32],
    opts: &PreviewOptions,
) -> Result<Canvas, String> {
    if width == 0 || height == 0 {
        return Err(format!("depth map size {width}x{height} is empty"));
    }
    let n = width
        .checked_mul(height)
        .ok_or_else(|| format!("depth map size {width}x{height} overflows"))?;
    if depth.len() != n || valid.len() != n {
        return Err(format!(
            "depth map is {width}x{height} = {n} pixels, but got {} depths and {} validity values",
            depth.len(),
            valid.len()
        ));
    }
    let is_valid = |i: usize| valid[i] > 0.5 && depth[i].is_finite();
    let range = match opts.range_m {
        Some((lo, hi)) => {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(format!(
                    "preview range {lo}..{hi} m is not finite and increasing"
                ));
            }
            Some((f64::from(lo), f64::from(hi)))
        }
        None => {
            let (p_lo, p_hi) = opts.percentiles;
            if !((0.0..=100.0).contains(&p_lo) && (0.0..=100.0).contains(&p_hi) && p_lo <= p_hi) {
                return Err(format!(
                    "preview percentiles {p_lo}..{p_hi} are not within 0..=100 and increasing"
                ));
            }
            let values: Vec<f32> = (0..n).filter(|&i| is_valid(i)).map(|i| depth[i]).collect();
            percentile_range(values, p_lo, p_hi).map(widen_flat)
        }
    };

    let scale = opts.min_width.div_ceil(width).max(1);
    let too_large = || format!("preview of {width}x{height} scaled {scale}x is too large");
    let out_w = width.checked_mul(scale).ok_or_else(too_large)?;
    let image_h = height.checked_mul(scale).ok_or_else(too_large)?;
    let layout = opts.scale_bar.then(|| Legend::layout(out_w));
    let out_h = image_h
        .checked_add(layout.as_ref().map_or(0, |l| l.height))
        .ok_or_else(too_large)?;
    out_w
        .checked_mul(out_h)
        .and_then(|p| p.checked_mul(3))
        .filter(|&bytes| {
            u32::try_from(out_w).is_ok()
                && u32::try_from(out_h).is_ok()
                && bytes <= isize::MAX as usize
        })
        .ok_or_else(too_large)?;

    let mut canvas = Canvas::new(out_w, out_h, opts.background_rgb);
    for y in 0..height {
        for x in 0..width {
            let i = y * width + x;
            let colour = match range {
                Some((lo, hi)) if is_valid(i) => {
                    turbo(((f64::from(depth[i]) - lo) / (hi - lo)) as f32)
                }
                _ => opts.invalid_rgb,
            };
            canvas.fill_rect(x * scale, y * scale, scale, scale, colour);
        }
    }
    if let Some(legend) = layout {
        legend.draw(&mut canvas, image_h, range, opts.text_rgb);
    }
    Ok(canvas)
}

/// Nearest-rank percentiles of `values` (finite), or `None` if empty.
fn percentile_range(mut values: Vec<f32>, p_lo: f32, p_hi: f32) -> Option<(f64, f64)> {
    if values.is_empty() {
        return None;
    }
    values.sort_unstable_by(f32::total_cmp);
    let last = values.len() - 1;
    // p is within 0..=100, so the rounded rank is within 0..=last.
    let at = |p: f32| f64::from(values[(f64::from(p) / 100.0 * last as f64).round() as usize]);
    Some((at(p_lo), at(p_hi)))
}

/// Gives a zero-width range a width of 1 mm around its value.
fn widen_flat((lo, hi): (f64, f64)) -> (f64, f64) {
    if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5e-3, hi + 0.5e-3)
    }
}

/// Geometry of the scale-bar strip, in output pixels.
struct Legend {
    /// Font scale (pixels per font pixel).
    font: usize,
    pad: usize,
    bar_h: usize,
    tick_h: usize,
    gap: usize,
    height: usize,
}

impl Legend {
    fn layout(image_w: usize) -> Self {
        let font = (1 + image_w / 640).min(4);
        let (pad, bar_h, tick_h, gap) = (4 * font, 10 * font, 3 * font, 2 * font);
        Self {
            font,
            pad,
            bar_h,
            tick_h,
            gap,
            height: pad + bar_h + tick_h + gap + GLYPH_H * font + pad,
        }
    }

    fn draw(&self, canvas: &mut Canvas, top: usize, range: Option<(f64, f64)>, ink: [u8; 3]) {
        let x0 = self.pad;
        let bar_w = canvas.width.saturating_sub(2 * self.pad);
        if bar_w < 2 {
            return;
        }
        let bar_y = top + self.pad;
        for i in 0..bar_w {
            let colour = turbo(i as f32 / (bar_w - 1) as f32);
            canvas.fill_rect(x0 + i, bar_y, 1, self.bar_h, colour);
        }
        let Some((lo, hi)) = range else { return };

        let tick_y = bar_y + self.bar_h;
        let label_y = tick_y + self.tick_h + self.gap;
        let placed = (2..=5)
            .rev()
            .map(|n| self.place(x0, bar_w, tick_labels(lo, hi, n)))
            .find(|p| p.fits)
            .unwrap_or_else(|| self.place(x0, bar_w, tick_labels(lo, hi, 2)));
        for (tick_x, left, label) in placed.labels {
            let tick_left = tick_x
                .saturating_sub(self.font / 2)
                .min(x0 + bar_w - self.font);
            canvas.fill_rect(tick_left, tick_y, self.font, self.tick_h, ink);
            font::render(&label, left, label_y, self.font, |x, y| {
                canvas.set(x, y, ink)
            });
        }
    }

    /// Positions labels under evenly spaced ticks: the first left-aligned, the
    /// last right-aligned, the others centred.
    fn place(&self, x0: usize, bar_w: usize, labels: Vec<String>) -> Placement {
        let n = labels.len();
        let min_gap = 2 * ADVANCE * self.font;
        let mut fits = true;
        let mut prev_right: Option<usize> = None;
        let mut out = Vec::with_capacity(n);
        for (i, label) in labels.into_iter().enumerate() {
            let w = font::text_width(&label, self.font);
            let tick_x = x0 + (i * (bar_w - 1) + (n - 1) / 2) / (n - 1);
            let left = if i == 0 {
                tick_x
            } else if i == n - 1 {
                (tick_x + 1).saturating_sub(w)
            } else {
                tick_x.saturating_sub(w / 2)
            };
            if prev_right.is_some_and(|r| left < r + min_gap) || left + w > x0 + bar_w {
                fits = false;
            }
            prev_right = Some(left + w);
            out.push((tick_x, left, label));
        }
        Placement { fits, labels: out }
    }
}

struct Placement {
    fits: bool,
    /// `(tick x, label left x, text)`.
    labels: Vec<(usize, usize, String)>,
}

/// Labels for `n >= 2` evenly spaced values from `lo` to `hi` (metres).
fn tick_labels(lo: f64, hi: f64, n: usize) -> Vec<String> {
    let magnitude = lo.abs().max(hi.abs());
    let (factor, unit) = if magnitude < 1e-3 {
        (1e6, "um")
    } else if magnitude < 10.0 {
        (1e3, "mm")
    } else {
        (1.0, "m")
    };
    let step = (hi - lo) / (n - 1) as f64 * factor;
    // One digit finer than the step, so labels are within a tenth of a step.
    let decimals = if step > 0.0 {
        // The epsilon keeps steps like 0.999999 (rounding noise) at 1.
        (1.0 - (step.log10() + 1e-6).floor()).clamp(0.0, 6.0) as usize
    } else {
        2
    };
    (0..n)
        .map(|i| {
            let v = (lo + (hi - lo) * i as f64 / (n - 1) as f64) * factor;
            let s = format!("{v:.decimals$}");
            // Avoid "-0.00".
            let s = match s.strip_prefix('-') {
                Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_string(),
                _ => s,
            };
            format!("{s} {unit}")
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_pick_short_units() {
        assert_eq!(
            tick_labels(1.9985, 2.0005, 5),
            [
                "1998.50 mm",
                "1999.00 mm",
                "1999.50 mm",
                "2000.00 mm",
                "2000.50 mm"
            ]
        );
        assert_eq!(
            tick_labels(1.9985, 2.0005, 3),
            ["1998.5 mm", "1999.5 mm", "2000.5 mm"]
        );
        assert_eq!(
            tick_labels(0.5, 4.5, 5),
            ["500 mm", "1500 mm", "2500 mm", "3500 mm", "4500 mm"]
        );
        assert_eq!(tick_labels(2.0, 22.0, 3), ["2 m", "12 m", "22 m"]);
        assert_eq!(tick_labels(0.0001, 0.0005, 2), ["100 um", "500 um"]);
        assert_eq!(tick_labels(-0.0000001, 0.4, 2), ["0 mm", "400 mm"]);
    }

    #[test]
    fn percentiles_use_nearest_rank() {
        let v: Vec<f32> = (0..=100).map(|i| i as f32).collect();
        assert_eq!(percentile_range(v.clone(), 1.0, 99.0), Some((1.0, 99.0)));
        assert_eq!(percentile_range(v, 0.0, 100.0), Some((0.0, 100.0)));
        assert_eq!(percentile_range(vec![], 1.0, 99.0), None);
        assert_eq!(widen_flat((2.0, 2.0)), (1.9995, 2.0005));
    }

    #[test]
    fn labels_fit_small_and_large_previews() {
        for w in [256, 300, 640, 1920] {
            let legend = Legend::layout(w);
            let bar_w = w - 2 * legend.pad;
            let p = (2..=5)
                .rev()
                .map(|n| legend.place(legend.pad, bar_w, tick_labels(1.9985, 2.0005, n)))
                .find(|p| p.fits)
                .expect("some label count fits");
            assert!(
                p.labels.len() >= 3,
                "width {w}: only {} labels",
                p.labels.len()
            );
        }
    }

    #[test]
    fn rejects_bad_input() {
        let opts = PreviewOptions::default();
        assert!(render(2, 2, &[1.0; 3], &[1.0; 4], &opts).is_err());
        assert!(render(0, 2, &[], &[], &opts).is_err());
        let bad_range = PreviewOptions {
            range_m: Some((2.0, 1.0)),
            ..opts.clone()
        };
        assert!(render(1, 1, &[1.0], &[1.0], &bad_range).is_err());
        let bad_p = PreviewOptions {
            percentiles: (5.0, 101.0),
            ..opts
        };
        assert!(render(1, 1, &[1.0], &[1.0], &bad_p).is_err());
    }
}
