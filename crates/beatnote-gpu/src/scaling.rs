//! Scaling exponents for the transport benchmark (`benches/transport.rs`): how time
//! grows with triangles, pixels, samples or bins, as the least-squares power law
//! `log t = a + k·log x`. Plain arithmetic, no device; here so that it is unit-tested
//! (a bench binary's own tests do not run).

/// `y ≈ prefactor · x^exponent`, fitted by least squares in log–log space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerLaw {
    /// k: the slope of log y against log x.
    pub exponent: f64,
    /// e^a: y at x = 1.
    pub prefactor: f64,
    /// Coefficient of determination of the fit in log space (1: the points lie on the
    /// line; 1 also when every y is the same and the fit is flat).
    pub r_squared: f64,
    /// Points the fit used (those with x and y positive and finite).
    pub points: usize,
}

impl PowerLaw {
    /// Fits `points` (x, y). Points whose x or y is not positive and finite cannot be
    /// logged and are left out. `None` with fewer than two usable points or when every
    /// usable x is the same (no slope to fit).
    pub fn fit(points: &[(f64, f64)]) -> Option<Self> {
        let logs: Vec<(f64, f64)> = points
            .iter()
            .filter(|(x, y)| x.is_finite() && y.is_finite() && *x > 0.0 && *y > 0.0)
            .map(|(x, y)| (x.ln(), y.ln()))
            .collect();
        let n = logs.len();
        if n < 2 {
            return None;
        }
        let mean_x = logs.iter().map(|p| p.0).sum::<f64>() / n as f64;
        let mean_y = logs.iter().map(|p| p.1).sum::<f64>() / n as f64;
        let sxx: f64 = logs.iter().map(|p| (p.0 - mean_x).powi(2)).sum();
        let sxy: f64 = logs.iter().map(|p| (p.0 - mean_x) * (p.1 - mean_y)).sum();
        if sxx <= 1e-12 * n as f64 {
            return None;
        }
        let k = sxy / sxx;
        let a = mean_y - k * mean_x;
        let ss_res: f64 = logs.iter().map(|p| (p.1 - (a + k * p.0)).powi(2)).sum();
        let ss_tot: f64 = logs.iter().map(|p| (p.1 - mean_y).powi(2)).sum();
        let r_squared = if ss_tot > 0.0 {
            1.0 - ss_res / ss_tot
        } else {
            1.0
        };
        Some(Self {
            exponent: k,
            prefactor: a.exp(),
            r_squared,
            points: n,
        })
    }

    /// The fitted y at `x`.
    pub fn at(&self, x: f64) -> f64 {
        self.prefactor * x.powf(self.exponent)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_exponent_exactly() {
        for &(k, c) in &[(1.0, 2.5e-7), (0.5, 3.0), (-1.5, 40.0), (0.0, 0.7)] {
            let pts: Vec<(f64, f64)> = [1e3, 1e4, 1e5, 1e6]
                .iter()
                .map(|&x: &f64| (x, c * x.powf(k)))
                .collect();
            let fit = PowerLaw::fit(&pts).unwrap();
            assert!((fit.exponent - k).abs() < 1e-9, "{fit:?}");
            assert!((fit.prefactor / c - 1.0).abs() < 1e-6, "{fit:?}");
            assert!((fit.r_squared - 1.0).abs() < 1e-9, "{fit:?}");
            assert_eq!(fit.points, 4);
            assert!((fit.at(2e4) / (c * 2e4f64.powf(k)) - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn noisy_data_gives_the_exponent_within_its_noise_and_r2_below_one() {
        // y = 0.01 · x^0.8 times a deterministic ±10 % wobble.
        let pts: Vec<(f64, f64)> = (0..12)
            .map(|i| {
                let x = 2f64.powi(i + 4);
                let wobble = 1.0 + 0.1 * ((i * 7 % 5) as f64 - 2.0) / 2.0;
                (x, 0.01 * x.powf(0.8) * wobble)
            })
            .collect();
        let fit = PowerLaw::fit(&pts).unwrap();
        assert!((fit.exponent - 0.8).abs() < 0.02, "{fit:?}");
        assert!(fit.r_squared > 0.99 && fit.r_squared < 1.0, "{fit:?}");
    }

    #[test]
    fn a_logarithmic_law_has_a_small_exponent() {
        // t = 0.3 + 0.02 · ln n, as BVH traversal grows: far below linear.
        let pts: Vec<(f64, f64)> = [1e3, 1e4, 1e5, 1e6]
            .iter()
            .map(|&n: &f64| (n, 0.3 + 0.02 * n.ln()))
            .collect();
        let fit = PowerLaw::fit(&pts).unwrap();
        assert!(fit.exponent > 0.0 && fit.exponent < 0.1, "{fit:?}");
    }

    #[test]
    fn unusable_points_are_left_out_and_too_few_give_none() {
        let fit =
            PowerLaw::fit(&[(0.0, 1.0), (10.0, 100.0), (f64::NAN, 3.0), (100.0, 1e4)]).unwrap();
        assert_eq!(fit.points, 2);
        assert!((fit.exponent - 2.0).abs() < 1e-12);
        assert_eq!(PowerLaw::fit(&[(10.0, 1.0)]), None);
        assert_eq!(PowerLaw::fit(&[(10.0, 1.0), (10.0, 2.0)]), None);
        assert_eq!(PowerLaw::fit(&[]), None);
    }
}
