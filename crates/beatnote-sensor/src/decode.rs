//! Reference modulation and decode, f64: histogram → phasors → frames → phase →
//! unwrapped path length → radial and planar depth (SPEC §3, §5, §6).

use num_complex::Complex64;
use serde::Deserialize;
use std::f64::consts::TAU;

use crate::frames::FrameTable;
use crate::phase::{PATH_QUANTUM_M, cycles_f64};

/// How several measurements are combined into one path length.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Unwrap {
    /// The lowest frequency fixes the window; each higher one refines
    /// (n_i = round(L̂/λ_i − φ_i/2π)).
    #[default]
    CoarseToFine,
    /// Two frequencies: the difference phase at the synthetic wavelength c/|f₁ − f₂|
    /// (paper eq. 11) gives the coarse path, the higher frequency refines it.
    Synthetic,
    /// One cascade capture with K ≥ 2 elements a side: several of its lines (signed sums
    /// of the elements' frequencies, `comb_lines`) decoded from the same frames, each by
    /// its own matched filter, and unwrapped from the longest wavelength to the shortest
    /// (SPEC §12).
    BeatComb,
}

/// One pixel's path-length histogram: bins of (Σ weight, Σ weight·(L − L_b)), the
/// last entry is the overflow bin (everything at or past L_B, moment relative to L_B).
#[derive(Debug, Clone, Copy)]
pub struct PixelHistogram<'a> {
    /// Histogram origin L₀ = origin_quanta · PATH_QUANTUM_M.
    pub origin_quanta: u32,
    pub bin_width_m: f32,
    pub bins: &'a [[f32; 2]],
}

impl PixelHistogram<'_> {
    /// Mean path length of bin b in f64 (None for an empty bin).
    pub fn bin_mean_path_m(&self, b: usize) -> Option<f64> {
        let [w, m] = self.bins[b];
        (w != 0.0).then(|| {
            self.origin_quanta as f64 * PATH_QUANTUM_M
                + b as f64 * self.bin_width_m as f64
                + (m / w) as f64
        })
    }

    pub fn total_weight(&self) -> f64 {
        self.bins.iter().map(|b| b[0] as f64).sum()
    }
}

/// H(ν) = Σ_b w_b e^{−i 2π f L̄_b / c}, the phase range-reduced in f64.
pub fn phasor(frequency_hz: f64, h: &PixelHistogram) -> Complex64 {
    (0..h.bins.len())
        .filter_map(|b| {
            h.bin_mean_path_m(b).map(|l| {
                h.bins[b][0] as f64 * Complex64::from_polar(1.0, -TAU * cycles_f64(frequency_hz, l))
            })
        })
        .sum()
}

/// Frames I_k = Σ_j Re(C_kj H(ν_j)) of one pixel.
pub fn frames(table: &FrameTable, h: &PixelHistogram) -> Vec<f64> {
    let phasors: Vec<Complex64> = table.line_hz.iter().map(|&f| phasor(f, h)).collect();
    frames_from_phasors(table, &phasors)
}

pub fn frames_from_phasors(table: &FrameTable, phasors: &[Complex64]) -> Vec<f64> {
    (0..table.frames)
        .map(|k| {
            (0..table.lines())
                .map(|j| (table.coeff(k, j) * phasors[j]).re)
                .sum()
        })
        .collect()
}

/// Decoded measurement of one pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decoded {
    /// Target-line phase after removing the system phase, cycles in [0, 1).
    pub phase_cycles: f64,
    /// Whole wavelengths added to reach the unambiguous window.
    pub wraps: i64,
    /// Unwrapped optical path length, metres.
    pub path_m: f64,
    /// |Z| / |response|: the weight of the return, in histogram weight units.
    pub amplitude: f64,
    /// A return was seen (finite, non-zero lock-in output).
    pub has_return: bool,
}

/// N-bucket lock-in decode: Z = Σ_k w_k I_k, φ = arg(Z / response), then the path
/// in [window_start, window_start + λ) (SPEC §6).
pub fn decode(table: &FrameTable, frames: &[f64]) -> Decoded {
    // Frames near the ends of f64 (|I| > 1e150 or < 1e-150) are scaled by a power of two
    // first, so the weighted sum cannot overflow to ∞ − ∞ = NaN (or flush to 0); the
    // phase does not depend on the scale and the scaling is exact. Ordinary frames are
    // not touched.
    let largest = frames.iter().fold(0.0f64, |m, f| m.max(f.abs()));
    let scale = if largest.is_finite() && largest > 0.0 && !(1e-150..=1e150).contains(&largest) {
        2f64.powi(largest.log2().floor() as i32)
    } else {
        1.0
    };
    let z: Complex64 = frames
        .iter()
        .zip(&table.decode_weight)
        .map(|(i, w)| w * (i / scale))
        .sum();
    let ratio = z / table.response;
    let amplitude = ratio.norm() * scale;
    let mut cycles = ratio.arg() / TAU;
    if !cycles.is_finite() {
        // Non-finite input: no phase to speak of (has_return is false below).
        cycles = 0.0;
    }
    if cycles < 0.0 {
        cycles += 1.0;
    }
    if cycles >= 1.0 {
        cycles -= 1.0;
    }
    let lambda = table.wavelength_m();
    let wraps = (table.window_start_m / lambda - cycles).ceil() as i64;
    let has_return = amplitude > 0.0 && amplitude.is_finite();
    Decoded {
        phase_cycles: cycles,
        wraps,
        path_m: (wraps as f64 + cycles) * lambda,
        amplitude,
        has_return,
    }
}

/// Several measurements combined into one path (SPEC §6 unwrapping).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unwrapped {
    /// Path length, metres: (wraps + phase_cycles) · λ of the finest measurement.
    pub path_m: f64,
    pub wraps: i64,
    pub phase_cycles: f64,
    /// Every refinement landed within a quarter wavelength of the coarser estimate.
    pub consistent: bool,
}

/// Unwraps decoded measurements given coarsest first (as `SensorConfig::measurements`
/// orders them). One measurement: its window. Coarse-to-fine: each finer one picks
/// the wrap nearest the coarser path. Synthetic: the difference phase of two
/// frequencies at c/|f₁ − f₂| gives the coarse path (paper eq. 11), then refine.
pub fn unwrap<T: std::borrow::Borrow<FrameTable>>(
    tables: &[T],
    decoded: &[Decoded],
    mode: Unwrap,
) -> Unwrapped {
    let tables: Vec<&FrameTable> = tables.iter().map(|t| t.borrow()).collect();
    let (mut path, mut consistent, first_refined) = match mode {
        Unwrap::Synthetic if tables.len() == 2 => {
            let lambda = crate::phase::C_M_PER_S / (tables[1].target_hz() - tables[0].target_hz());
            let c = (decoded[1].phase_cycles - decoded[0].phase_cycles).rem_euclid(1.0);
            let n = (tables[0].window_start_m / lambda - c).ceil();
            ((n + c) * lambda, true, 0)
        }
        _ => (decoded[0].path_m, true, 1),
    };
    let (mut wraps, mut cycles) = (decoded[0].wraps, decoded[0].phase_cycles);
    for m in first_refined..tables.len() {
        let lambda = tables[m].wavelength_m();
        let c = decoded[m].phase_cycles;
        let n = (path / lambda - c).round();
        let refined = (n + c) * lambda;
        consistent &= (refined - path).abs() <= lambda / 4.0;
        path = refined;
        wraps = n as i64;
        cycles = c;
    }
    Unwrapped {
        path_m: path,
        wraps,
        phase_cycles: cycles,
        consistent,
    }
}

/// Radial distance from the camera of a surface seen along unit direction d̂, given
/// the optical path L = r + |r·d̂ − ℓ| with the light at offset ℓ from the camera:
/// r = (L² − |ℓ|²) / (2 (L − d̂·ℓ)). Co-located light (ℓ = 0): r = L/2.
pub fn radial_distance_m(path_m: f64, dir_dot_light: f64, light_offset_sq_m2: f64) -> f64 {
    (path_m * path_m - light_offset_sq_m2) / (2.0 * (path_m - dir_dot_light))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phase::C_M_PER_S;
    use crate::{SensorConfig, Waveform};

    fn table(cfg: &SensorConfig) -> FrameTable {
        cfg.measurements().unwrap()[0].frame_table()
    }

    fn single_path(path_m: f64, bins: &mut Vec<[f32; 2]>) -> PixelHistogram<'_> {
        let origin_quanta = ((path_m - 0.0105) / PATH_QUANTUM_M) as u32;
        let rel = path_m - origin_quanta as f64 * PATH_QUANTUM_M;
        let width = 1e-3f32;
        let b = (rel / width as f64) as usize;
        bins.resize(33, [0.0; 2]);
        bins[b] = [0.7, (0.7 * (rel - b as f64 * width as f64)) as f32];
        PixelHistogram {
            origin_quanta,
            bin_width_m: width,
            bins,
        }
    }

    #[test]
    fn homodyne_sine_decodes_a_single_path() {
        for waveform in [Waveform::Sine, Waveform::Square] {
            let mut cfg = SensorConfig::homodyne(waveform, 30e6);
            // Square waves alias their 3rd/5th harmonics: keep H = 1 here (pure tone).
            cfg.harmonics = 1;
            let table = table(&cfg);
            for path in [0.3, 4.0, 9.99] {
                let mut bins = Vec::new();
                let h = single_path(path, &mut bins);
                let d = decode(&table, &frames(&table, &h));
                assert!(
                    (d.path_m - path).abs() < 1e-9 * path.max(1.0),
                    "{waveform:?} {path}: {}",
                    d.path_m
                );
                assert!(
                    (d.amplitude - 0.7).abs() < 1e-6,
                    "amplitude {}",
                    d.amplitude
                );
                assert!(table.image.norm() < 1e-12 * table.response.norm());
            }
        }
    }

    #[test]
    fn four_bucket_matches_paper_formula() {
        // Paper eq. (7): φ = atan2(I₃ − I₁, I₀ − I₂) for ψ = 0, 90, 180, 270° (sign by convention).
        let cfg = SensorConfig::homodyne(Waveform::Sine, 30e6);
        let table = table(&cfg);
        let mut bins = Vec::new();
        let path = 3.21;
        let h = single_path(path, &mut bins);
        let i = frames(&table, &h);
        let phi = (i[3] - i[1]).atan2(i[0] - i[2]);
        let want = TAU * cycles_f64(30e6, path);
        let diff = (phi.rem_euclid(TAU) - want).abs();
        assert!(diff.min(TAU - diff) < 1e-9, "{phi} vs {want}");
    }

    #[test]
    fn two_path_mixed_pixel_decodes_arg_of_sum() {
        // SPEC §10.3.
        let f = 30e6;
        let table = table(&SensorConfig::homodyne(Waveform::Sine, f));
        let (l1, a1, l2, a2) = (2.0, 1.0, 2.6, 0.4);
        let mut bins = vec![[0.0f32; 2]; 1001];
        let origin_quanta = (1.9 / PATH_QUANTUM_M) as u32;
        for (l, a) in [(l1, a1), (l2, a2)] {
            let rel = l - origin_quanta as f64 * PATH_QUANTUM_M;
            let b = (rel / 1e-3) as usize;
            bins[b] = [a as f32, (a * (rel - b as f64 * 1e-3f32 as f64)) as f32];
        }
        let h = PixelHistogram {
            origin_quanta,
            bin_width_m: 1e-3,
            bins: &bins,
        };
        let d = decode(&table, &frames(&table, &h));
        let w = TAU * f / C_M_PER_S;
        let sum =
            a1 * Complex64::from_polar(1.0, -w * l1) + a2 * Complex64::from_polar(1.0, -w * l2);
        let want = (-sum.arg()).rem_euclid(TAU) / TAU;
        assert!(
            (d.phase_cycles - want).abs() < 1e-7,
            "{} vs {want}",
            d.phase_cycles
        );
    }

    #[test]
    fn radial_distance_inverts_the_path() {
        let d = glam_free_dir();
        for light in [[0.0, 0.0, 0.0], [0.1, -0.05, 0.02]] {
            let r = 1.7;
            let p = [d[0] * r, d[1] * r, d[2] * r];
            let back =
                ((p[0] - light[0]).powi(2) + (p[1] - light[1]).powi(2) + (p[2] - light[2]).powi(2))
                    .sqrt();
            let path = r + back;
            let dl = d[0] * light[0] + d[1] * light[1] + d[2] * light[2];
            let l2 = light[0] * light[0] + light[1] * light[1] + light[2] * light[2];
            assert!((radial_distance_m(path, dl, l2) - r).abs() < 1e-12);
        }
    }

    fn glam_free_dir() -> [f64; 3] {
        let v = [0.3f64, -0.2, -1.0];
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        [v[0] / n, v[1] / n, v[2] / n]
    }
}
