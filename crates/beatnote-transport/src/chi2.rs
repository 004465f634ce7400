//! Pearson χ² goodness-of-fit test for direction samplers (after pbrt's): sampled
//! directions are binned on a (θ, φ) grid of the upper hemisphere, the expected count of
//! every cell is the sampler's pdf integrated over it (adaptive Simpson, f64), cells with
//! small expectations are pooled, and rejected samples (None or below the horizon) form
//! one more cell whose expectation is the pdf's missing mass. Used by the CPU tests of
//! `sampling` and by the GPU test of shaders/shared/sampling.wgsl.

use std::f64::consts::{FRAC_PI_2, TAU};

use glam::Vec3;

/// Per-test significance level (≈ 1 % over the dozen tests, Šidák-corrected).
pub const SIGNIFICANCE: f64 = 1e-3;

/// Cells expecting fewer samples than this are pooled.
const MIN_EXPECTED: f64 = 5.0;

#[derive(Debug, Clone, Copy)]
pub struct Chi2Test {
    pub theta_bins: usize,
    pub phi_bins: usize,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chi2Result {
    pub chi2: f64,
    pub dof: usize,
    pub p_value: f64,
    /// Samples that fell where the pdf is zero.
    pub impossible: usize,
}

impl Chi2Test {
    /// θ ∈ [0, π/2] in `theta_bins`, φ ∈ [0, 2π) in `phi_bins`.
    pub fn hemisphere(theta_bins: usize, phi_bins: usize) -> Self {
        Self {
            theta_bins,
            phi_bins,
        }
    }

    fn cell(&self, w: Vec3) -> Option<usize> {
        let w = w.as_dvec3().normalize();
        if w.z.is_nan() || w.z < 0.0 {
            return None;
        }
        let theta = w.z.clamp(-1.0, 1.0).acos();
        let phi = w.y.atan2(w.x).rem_euclid(TAU);
        let i = ((theta / FRAC_PI_2 * self.theta_bins as f64) as usize).min(self.theta_bins - 1);
        let j = ((phi / TAU * self.phi_bins as f64) as usize).min(self.phi_bins - 1);
        Some(i * self.phi_bins + j)
    }

    /// Expected fraction of samples per cell (last entry: outside the hemisphere).
    pub fn expected(&self, pdf: impl Fn(Vec3) -> f64) -> Vec<f64> {
        let dt = FRAC_PI_2 / self.theta_bins as f64;
        let dp = TAU / self.phi_bins as f64;
        let f = |theta: f64, phi: f64| {
            let (st, ct) = theta.sin_cos();
            let w = Vec3::new((st * phi.cos()) as f32, (st * phi.sin()) as f32, ct as f32);
            pdf(w) * st
        };
        let mut out = Vec::with_capacity(self.theta_bins * self.phi_bins + 1);
        for i in 0..self.theta_bins {
            for j in 0..self.phi_bins {
                let (t0, p0) = (i as f64 * dt, j as f64 * dp);
                out.push(adaptive_simpson(
                    &|t| adaptive_simpson(&|p| f(t, p), p0, p0 + dp, 1e-7, 5),
                    t0,
                    t0 + dt,
                    1e-7,
                    5,
                ));
            }
        }
        let inside: f64 = out.iter().sum();
        out.push((1.0 - inside).max(0.0));
        out
    }

    /// Tests `samples` (None: the sampler rejected the sample) against `pdf`.
    pub fn run(&self, samples: &[Option<Vec3>], pdf: impl Fn(Vec3) -> f64) -> Chi2Result {
        let cells = self.theta_bins * self.phi_bins;
        let mut observed = vec![0.0f64; cells + 1];
        for s in samples {
            match s.and_then(|w| self.cell(w)) {
                Some(c) => observed[c] += 1.0,
                None => observed[cells] += 1.0,
            }
        }
        let n = samples.len() as f64;
        let expected: Vec<f64> = self.expected(pdf).iter().map(|e| e * n).collect();
        chi2_pooled(&observed, &expected)
    }
}

/// χ² of observed against expected counts, pooling cells expecting < 5 samples.
pub fn chi2_pooled(observed: &[f64], expected: &[f64]) -> Chi2Result {
    let n: f64 = observed.iter().sum();
    let mut order: Vec<usize> = (0..observed.len()).collect();
    order.sort_by(|&a, &b| expected[a].total_cmp(&expected[b]));
    let mut chi2 = 0.0;
    let mut dof = 0usize;
    let mut impossible = 0usize;
    let (mut pooled_o, mut pooled_e) = (0.0, 0.0);
    for &c in &order {
        let (o, e) = (observed[c], expected[c]);
        if e <= 0.0 {
            // Nothing may land where the pdf is zero (beyond f32 rounding at its edge).
            if o > n * 1e-5 {
                impossible += o as usize;
            }
            continue;
        }
        if e < MIN_EXPECTED {
            pooled_o += o;
            pooled_e += e;
            if pooled_e >= MIN_EXPECTED {
                chi2 += (pooled_o - pooled_e).powi(2) / pooled_e;
                dof += 1;
                pooled_o = 0.0;
                pooled_e = 0.0;
            }
            continue;
        }
        chi2 += (o - e).powi(2) / e;
        dof += 1;
    }
    if pooled_e > 0.0 {
        chi2 += (pooled_o - pooled_e).powi(2) / pooled_e;
        dof += 1;
    }
    let dof = dof.saturating_sub(1).max(1);
    let p_value = if impossible > 0 {
        0.0
    } else {
        1.0 - gamma_p(dof as f64 / 2.0, chi2 / 2.0)
    };
    Chi2Result {
        chi2,
        dof,
        p_value,
        impossible,
    }
}

/// Adaptive Simpson quadrature with Richardson extrapolation (Lyness 1969).
pub fn adaptive_simpson(f: &dyn Fn(f64) -> f64, x0: f64, x1: f64, eps: f64, depth: u32) -> f64 {
    #[allow(clippy::too_many_arguments)]
    fn step(
        f: &dyn Fn(f64) -> f64,
        a: f64,
        b: f64,
        c: f64,
        fa: f64,
        fb: f64,
        fc: f64,
        whole: f64,
        eps: f64,
        depth: u32,
    ) -> f64 {
        let (d, e) = (0.5 * (a + b), 0.5 * (b + c));
        let (fd, fe) = (f(d), f(e));
        let h = c - a;
        let left = h / 12.0 * (fa + 4.0 * fd + fb);
        let right = h / 12.0 * (fb + 4.0 * fe + fc);
        let both = left + right;
        if depth == 0 || (both - whole).abs() < 15.0 * eps {
            return both + (both - whole) / 15.0;
        }
        step(f, a, d, b, fa, fd, fb, left, eps / 2.0, depth - 1)
            + step(f, b, e, c, fb, fe, fc, right, eps / 2.0, depth - 1)
    }
    let (a, b, c) = (x0, 0.5 * (x0 + x1), x1);
    let (fa, fb, fc) = (f(a), f(b), f(c));
    let whole = (c - a) / 6.0 * (fa + 4.0 * fb + fc);
    step(f, a, b, c, fa, fb, fc, whole, eps, depth)
}

/// ln Γ(x), Lanczos (g = 7, n = 9), x > 0.
fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    0.5 * TAU.ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised lower incomplete gamma P(a, x) (series / continued fraction).
pub fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let prefix = (-x + a * x.ln() - ln_gamma(a)).exp();
    if x < a + 1.0 {
        let (mut ap, mut del) = (a, 1.0 / a);
        let mut sum = del;
        for _ in 0..10_000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        (sum * prefix).min(1.0)
    } else {
        // Lentz's continued fraction for Q(a, x).
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (1.0 - prefix * h).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn incomplete_gamma_matches_known_values() {
        // P(1, x) = 1 − e^{−x}; χ² with 2 dof at 5.991 has p = 0.05; with 10 dof at 23.209, p = 0.01.
        assert!((gamma_p(1.0, 2.0) - (1.0 - (-2.0f64).exp())).abs() < 1e-12);
        assert!((1.0 - gamma_p(1.0, 5.991 / 2.0) - 0.05).abs() < 1e-4);
        assert!((1.0 - gamma_p(5.0, 23.209 / 2.0) - 0.01).abs() < 1e-4);
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
    }

    #[test]
    fn simpson_integrates_a_hemisphere() {
        let t = Chi2Test::hemisphere(6, 8);
        let e = t.expected(|_| 1.0 / TAU);
        let inside: f64 = e[..48].iter().sum();
        assert!((inside - 1.0).abs() < 1e-9, "{inside}");
    }
}
