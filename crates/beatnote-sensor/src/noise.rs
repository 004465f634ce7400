//! Sensor noise (SPEC §7), applied to the frames of each pixel: photon budget →
//! expected electrons, ambient and dark offsets, Poisson shot noise, Gaussian read
//! noise, ADC quantisation with gain and full-well saturation. Plain-Rust twin of
//! shaders/noise.wgsl: the same f32 arithmetic and the same counter-based streams
//! keyed by (seed, pixel, frame), so results do not depend on tiling.

use crate::random::{pcg4d, to_unit};

/// Planck constant × speed of light, J·m.
pub const HC_J_M: f64 = 6.626_070_15e-34 * 299_792_458.0;

/// Distinguishes noise streams from the tracer's (pixel, sample, dimension) streams.
pub const NOISE_STREAM: u32 = 0x6e6f_6973;

/// Per-frame constants of the noise stage, as beatnote-gpu uploads them
/// (`beatnote_gpu::layout::NoiseParams`, `NoiseParams` in shaders/noise.wgsl).
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseModel {
    /// Electrons per frame unit (W·m⁻²·sr⁻¹·s of histogram weight × exposure).
    pub electrons_per_unit: f64,
    /// Extra electrons of frame k: ambient light and dark current.
    pub offset_e: Vec<f64>,
    pub shot: bool,
    pub read_noise_e: f64,
    /// ADC: (bits, gain e⁻/DN); None = ideal electron counting.
    pub adc: Option<(u32, f64)>,
    /// Full-well capacity, electrons (None = unlimited).
    pub full_well_e: Option<f64>,
}

/// One noisy frame in frame units, or None when the pixel saturated.
pub fn noisy_frame(
    model: &NoiseModel,
    seed: [u32; 2],
    pixel: u32,
    frame: u32,
    k: usize,
    value: f32,
) -> Option<f32> {
    let scale = model.electrons_per_unit as f32;
    let mut e = value * scale + model.offset_e[k] as f32;
    let draw = |dim: u32| {
        let h = pcg4d([pixel, frame, dim ^ NOISE_STREAM ^ seed[1], seed[0]]);
        [to_unit(h[0]), to_unit(h[1]), to_unit(h[2]), to_unit(h[3])]
    };
    if model.shot {
        let mut dim = 0u32;
        e = poisson(e.max(0.0), &mut || {
            dim += 1;
            draw(dim - 1)
        });
    }
    if model.read_noise_e > 0.0 {
        // Stream 100+: never the shot-noise draws of the same frame.
        let u = draw(100);
        e += model.read_noise_e as f32 * gaussian(u[0], u[1]);
    }
    if let Some(well) = model.full_well_e
        && e >= well as f32
    {
        return None;
    }
    if let Some((bits, gain)) = model.adc {
        let max_dn = ((1u64 << bits) - 1) as f32;
        let dn = (e / gain as f32).round().clamp(0.0, max_dn);
        if dn >= max_dn {
            return None;
        }
        e = dn * gain as f32;
    }
    Some((e - model.offset_e[k] as f32) / scale)
}

/// Standard normal from two uniforms (Box–Muller).
pub fn gaussian(u1: f32, u2: f32) -> f32 {
    let r = (-2.0 * (1.0 - u1).ln()).sqrt();
    let (c, _) = crate::phase::cos_sin_cycles(u2);
    r * c
}

/// ln k! for k ≥ 0: exact sum below 16, Stirling series above.
pub fn ln_factorial(k: f32) -> f32 {
    if k < 16.0 {
        let mut s = 0.0f32;
        let mut i = 2.0f32;
        while i <= k {
            s += i.ln();
            i += 1.0;
        }
        s
    } else {
        let x = k + 1.0;
        (x - 0.5) * x.ln() - x + 0.918_938_5 + 1.0 / (12.0 * x) - 1.0 / (360.0 * x * x * x)
    }
}

/// Poisson variate of mean `mean`: inversion below 12 (exact), Hörmann's PTRS
/// transformed rejection up to 2²⁴ (exact in distribution), and above that a
/// normal approximation (skewness < 2.5e-4, below f32's count resolution anyway).
pub fn poisson(mean: f32, uniform: &mut impl FnMut() -> [f32; 4]) -> f32 {
    if mean <= 0.0 {
        return 0.0;
    }
    if mean < 12.0 {
        let u = uniform()[0];
        let mut k = 0.0f32;
        let mut p = (-mean).exp();
        let mut cdf = p;
        while u > cdf && k < 200.0 {
            k += 1.0;
            p *= mean / k;
            cdf += p;
        }
        return k;
    }
    if mean < 16_777_216.0 {
        let slam = mean.sqrt();
        let b = 0.931 + 2.53 * slam;
        let a = -0.059 + 0.024_83 * b;
        let inv_alpha = 1.1239 + 1.1328 / (b - 3.4);
        let vr = 0.9277 - 3.6224 / (b - 2.0);
        for _ in 0..64 {
            let r = uniform();
            for (u0, v) in [(r[0], r[1]), (r[2], r[3])] {
                let u = u0 - 0.5;
                let us = 0.5 - u.abs();
                let k = ((2.0 * a / us + b) * u + mean + 0.43).floor();
                if us >= 0.07 && v <= vr {
                    return k;
                }
                if k < 0.0 || (us < 0.013 && v > us) {
                    continue;
                }
                // ln p(k) − ln p at the mean, stable in f32: with δ = k − λ,
                // k ln λ − λ − ln k! ≈ −k·ln(1 + δ/λ) + δ − ½ ln(2πk) − 1/(12k) …
                let lhs = (v * inv_alpha / (a / (us * us) + b)).ln();
                if lhs <= log_poisson_pmf(k, mean) {
                    return k;
                }
            }
        }
        return mean.round();
    }
    let r = uniform();
    (mean + mean.sqrt() * gaussian(r[0], r[1])).round().max(0.0)
}

/// ln P(k; λ) = k ln λ − λ − ln k!, written to avoid cancelling λ-sized terms in f32.
pub fn log_poisson_pmf(k: f32, mean: f32) -> f32 {
    if k < 16.0 {
        return k * mean.ln() - mean - ln_factorial(k);
    }
    let x = (k - mean) / mean;
    let log1p = if x.abs() < 0.1 {
        x * (1.0 - x * (0.5 - x * (1.0 / 3.0 - x * (0.25 - x * (0.2 - x / 6.0)))))
    } else {
        (1.0 + x).ln()
    };
    // Stirling: ln k! = (k + ½) ln k − k + ½ ln 2π + 1/(12k) − …; so
    // k ln λ − λ − ln k! = −k ln(k/λ) + (k − λ) − ½ ln(2πk) − 1/(12k) + 1/(360k³).
    -k * log1p + (k - mean) - 0.5 * (std::f32::consts::TAU * k).ln() - 1.0 / (12.0 * k)
        + 1.0 / (360.0 * k * k * k)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stream(seed: u32) -> impl FnMut() -> [f32; 4] {
        let mut n = 0u32;
        move || {
            n += 1;
            let h = pcg4d([n, seed, 7, 11]);
            [to_unit(h[0]), to_unit(h[1]), to_unit(h[2]), to_unit(h[3])]
        }
    }

    #[test]
    fn poisson_mean_and_variance_from_1e_minus_4_to_1e9() {
        for &mean in &[1e-4f32, 0.3, 5.0, 11.9, 12.0, 40.0, 1e3, 1e5, 1.6e7, 1e9] {
            let n = 40_000;
            let mut u = stream(mean.to_bits());
            let xs: Vec<f64> = (0..n).map(|_| poisson(mean, &mut u) as f64).collect();
            let m = xs.iter().sum::<f64>() / n as f64;
            let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1) as f64;
            let mean = mean as f64;
            // Standard errors of the sample mean and variance (Poisson: μ₄ = λ + 3λ²).
            let se_m = (mean / n as f64).sqrt();
            let se_v = ((mean + 2.0 * mean * mean) / n as f64).sqrt();
            assert!(
                (m - mean).abs() < 5.0 * se_m + 1e-6 * mean,
                "λ = {mean}: mean {m}"
            );
            assert!(
                (v - mean).abs() < 5.0 * se_v + 1e-6 * mean,
                "λ = {mean}: variance {v}"
            );
            assert!(
                xs.iter()
                    .all(|x| x.is_finite() && *x >= 0.0 && x.fract() == 0.0)
            );
        }
    }

    #[test]
    fn poisson_pmf_is_right_in_the_transformed_rejection_range() {
        // χ² of the sampled histogram against the exact pmf at λ = 30 (PTRS branch).
        let mean = 30.0f32;
        let n = 200_000;
        let mut u = stream(3);
        let mut hist = vec![0usize; 80];
        for _ in 0..n {
            let k = poisson(mean, &mut u) as usize;
            hist[k.min(79)] += 1;
        }
        let mut chi2 = 0.0;
        let mut dof = 0;
        for (k, &o) in hist.iter().enumerate().take(60).skip(12) {
            let ln_p = k as f64 * (mean as f64).ln()
                - mean as f64
                - (1..=k).map(|i| (i as f64).ln()).sum::<f64>();
            let e = n as f64 * ln_p.exp();
            chi2 += (o as f64 - e).powi(2) / e;
            dof += 1;
        }
        // 99.9 % quantile of χ² with 48 dof ≈ 84.0.
        assert!(chi2 < 84.0, "χ² = {chi2} over {dof} bins");
    }

    #[test]
    fn stable_log_pmf_matches_f64() {
        for &(k, mean) in &[(20.0f32, 25.0f32), (1000.0, 1010.0), (1e6 + 800.0, 1e6)] {
            let exact = k as f64 * (mean as f64).ln() - mean as f64 - {
                let x = k as f64 + 1.0;
                (x - 0.5) * x.ln() - x + 0.5 * (std::f64::consts::TAU).ln() + 1.0 / (12.0 * x)
            };
            assert!(
                (log_poisson_pmf(k, mean) as f64 - exact).abs() < 2e-3,
                "{k} {mean}"
            );
        }
    }

    #[test]
    fn saturation_and_adc() {
        let model = NoiseModel {
            electrons_per_unit: 1.0,
            offset_e: vec![0.0],
            shot: false,
            read_noise_e: 0.0,
            adc: Some((10, 2.0)),
            full_well_e: Some(1500.0),
        };
        assert_eq!(noisy_frame(&model, [1, 2], 0, 0, 0, 101.0), Some(102.0));
        assert_eq!(
            noisy_frame(&model, [1, 2], 0, 0, 0, 1600.0),
            None,
            "full well"
        );
        let adc_only = NoiseModel {
            full_well_e: None,
            ..model
        };
        assert_eq!(
            noisy_frame(&adc_only, [1, 2], 0, 0, 0, 5000.0),
            None,
            "ADC clips"
        );
    }
}
