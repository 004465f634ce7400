//! Modulating elements as truncated Fourier series, and chains of them (SPEC §4).

use num_complex::Complex64;
use std::f64::consts::PI;

use crate::bessel::bessel_j;

/// The waveform of one element. g(t) is a transmission in [0, 1].
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// g = ½(1 + m·cos x): G₀ = ½, G±₁ = m/4.
    Sine { depth: f64 },
    /// g = 1 on |x| < π·duty (mod 2π), else 0: G₀ = duty, G_h = sin(hπ·duty)/(πh).
    Square { duty: f64 },
    /// Symmetric triangle from 0 (at x = π) to 1 (at x = 0): G₀ = ½, G_h = 2/(π²h²), h odd.
    Triangle,
    /// Trapezoid of unit height: `duty` is the fraction of the period at or above half
    /// height, `rise` the fraction each edge takes. A rectangle of width `duty`
    /// convolved with a unit-area box of width `rise`: G_h = duty·sinc(πh·duty)·sinc(πh·rise).
    Trapezoid { duty: f64, rise: f64 },
    /// Mach–Zehnder modulator, g = ½[1 + cos(φ_b + η cos x)] (SPEC §4, Jacobi–Anger).
    MachZehnder { depth_rad: f64, bias_rad: f64 },
    /// Any periodic waveform, sampled at N equally spaced points of one period starting
    /// at x = 0: G_h is the DFT coefficient (1/N) Σ_n s_n e^{−i2πhn/N}.
    Samples(std::sync::Arc<[f64]>),
}

fn sinc_pi(x: f64) -> f64 {
    if x.abs() < 1e-12 {
        1.0
    } else {
        (PI * x).sin() / (PI * x)
    }
}

/// A periodic element g(t) = Σ_h G_h e^{ih(2πf t + θ)}.
#[derive(Debug, Clone, PartialEq)]
pub struct Element {
    pub shape: Shape,
    pub frequency_hz: f64,
    pub phase_rad: f64,
}

/// One spectral line: g contains coeff · e^{i 2π frequency_hz t}.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    /// Signed frequency in Hz.
    pub frequency_hz: f64,
    pub coeff: Complex64,
}

impl Shape {
    /// Fourier coefficient G_h (without the element's phase).
    pub fn coefficient(&self, h: i32) -> Complex64 {
        match self {
            Shape::Sine { depth } => match h.abs() {
                0 => 0.5.into(),
                1 => (depth / 4.0).into(),
                _ => 0.0.into(),
            },
            Shape::Square { duty } => {
                if h == 0 {
                    (*duty).into()
                } else {
                    ((h as f64 * PI * duty).sin() / (PI * h as f64)).into()
                }
            }
            Shape::Triangle => Shape::Trapezoid {
                duty: 0.5,
                rise: 0.5,
            }
            .coefficient(h),
            Shape::Trapezoid { duty, rise } => {
                (duty * sinc_pi(h as f64 * duty) * sinc_pi(h as f64 * rise)).into()
            }
            Shape::MachZehnder {
                depth_rad,
                bias_rad,
            } => {
                let j = bessel_j(h, *depth_rad);
                let i_h = Complex64::i().powi(h);
                if h == 0 {
                    (0.5 * (1.0 + j * bias_rad.cos())).into()
                } else if h % 2 == 0 {
                    0.5 * i_h * j * bias_rad.cos()
                } else {
                    0.5 * i_h * j * Complex64::i() * bias_rad.sin()
                }
            }
            Shape::Samples(s) => {
                let n = s.len() as f64;
                s.iter()
                    .enumerate()
                    .map(|(k, &v)| {
                        v * Complex64::from_polar(1.0, -2.0 * PI * h as f64 * k as f64 / n)
                    })
                    .sum::<Complex64>()
                    / n
            }
        }
    }

    /// Transmission at phase x (radians): the waveform itself, for tests.
    pub fn value(&self, x: f64) -> f64 {
        let x = x.rem_euclid(2.0 * PI);
        let d = x.min(2.0 * PI - x); // distance from 0 on the circle
        match self {
            Shape::Sine { depth } => 0.5 * (1.0 + depth * x.cos()),
            Shape::Square { duty } => (d < PI * duty) as u8 as f64,
            Shape::Triangle => 1.0 - d / PI,
            Shape::Trapezoid { duty, rise } => {
                let (half, edge) = (PI * duty, PI * rise);
                ((half + edge - d) / (2.0 * edge)).clamp(0.0, 1.0)
            }
            Shape::MachZehnder {
                depth_rad,
                bias_rad,
            } => 0.5 * (1.0 + (bias_rad + depth_rad * x.cos()).cos()),
            Shape::Samples(s) => s[((x / (2.0 * PI)) * s.len() as f64) as usize % s.len()],
        }
    }
}

impl Element {
    /// Lines h = −H..H (zero coefficients dropped), each carrying e^{ihθ}.
    pub fn lines(&self, max_harmonic: u32) -> Vec<Line> {
        let h_max = max_harmonic as i32;
        (-h_max..=h_max)
            .filter_map(|h| {
                let g = self.shape.coefficient(h);
                (g.norm() > 1e-15).then(|| Line {
                    frequency_hz: h as f64 * self.frequency_hz,
                    coeff: g * Complex64::from_polar(1.0, h as f64 * self.phase_rad),
                })
            })
            .collect()
    }
}

/// Lines closer than this are one line: no exposure shorter than ~10⁴ s resolves them.
pub const LINE_MERGE_HZ: f64 = 1e-4;

/// Spectrum of a chain of elements in series (their product), equal lines merged,
/// sorted by frequency.
pub fn chain_lines(chain: &[Element], max_harmonic: u32) -> Vec<Line> {
    let mut lines = vec![Line {
        frequency_hz: 0.0,
        coeff: 1.0.into(),
    }];
    for element in chain {
        let own = element.lines(max_harmonic);
        let mut next = Vec::with_capacity(lines.len() * own.len());
        for a in &lines {
            for b in &own {
                next.push(Line {
                    frequency_hz: a.frequency_hz + b.frequency_hz,
                    coeff: a.coeff * b.coeff,
                });
            }
        }
        lines = merge_lines(next);
    }
    lines
}

fn merge_lines(mut lines: Vec<Line>) -> Vec<Line> {
    lines.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    let mut merged: Vec<Line> = Vec::with_capacity(lines.len());
    for line in lines {
        match merged.last_mut() {
            Some(last) if (line.frequency_hz - last.frequency_hz).abs() <= LINE_MERGE_HZ => {
                last.coeff += line.coeff
            }
            _ => merged.push(line),
        }
    }
    merged.retain(|l| l.coeff.norm() > 1e-15);
    merged
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Evaluates the truncated series at time t.
    fn eval(lines: &[Line], t: f64) -> f64 {
        lines
            .iter()
            .map(|l| (l.coeff * Complex64::from_polar(1.0, 2.0 * PI * l.frequency_hz * t)).re)
            .sum()
    }

    #[test]
    fn sine_series_is_exact() {
        let e = Element {
            shape: Shape::Sine { depth: 0.8 },
            frequency_hz: 3.0,
            phase_rad: 0.4,
        };
        let lines = e.lines(5);
        assert_eq!(lines.len(), 3);
        for t in [0.0, 0.1, 0.37] {
            let want = 0.5 * (1.0 + 0.8 * (2.0 * PI * 3.0 * t + 0.4).cos());
            assert!((eval(&lines, t) - want).abs() < 1e-14);
        }
    }

    #[test]
    fn square_coefficients() {
        let s = Shape::Square { duty: 0.5 };
        assert!((s.coefficient(0).re - 0.5).abs() < 1e-15);
        assert!((s.coefficient(1).re - 1.0 / PI).abs() < 1e-15);
        assert!(s.coefficient(2).norm() < 1e-15);
        assert!((s.coefficient(3).re + 1.0 / (3.0 * PI)).abs() < 1e-15);
        // The series converges to the square wave away from its edges.
        let e = Element {
            shape: s,
            frequency_hz: 1.0,
            phase_rad: 0.0,
        };
        let lines = e.lines(601);
        assert!((eval(&lines, 0.1) - 1.0).abs() < 3e-3);
        assert!(eval(&lines, 0.4).abs() < 3e-3);
    }

    #[test]
    fn chain_of_two_multiplies() {
        let a = Element {
            shape: Shape::Sine { depth: 1.0 },
            frequency_hz: 5.0,
            phase_rad: 0.0,
        };
        let b = Element {
            shape: Shape::Sine { depth: 0.5 },
            frequency_hz: 7.0,
            phase_rad: 1.0,
        };
        let lines = chain_lines(&[a.clone(), b.clone()], 3);
        assert_eq!(lines.len(), 9); // 0, ±2, ±5, ±7, ±12
        let ea = a.lines(3);
        let eb = b.lines(3);
        for t in [0.01, 0.2] {
            assert!((eval(&lines, t) - eval(&ea, t) * eval(&eb, t)).abs() < 1e-14);
        }
    }
}
