//! The resolved sensor: every capture's frame table, the decode steps that read them,
//! how the steps unwrap into one path, and the noise of each capture. What the GPU
//! stages upload, and the f64 reference they are tested against (SPEC §5, §6, §12).
//! Imports run one way: `model` → `frames`, `decode`.

use num_complex::Complex64;
use std::f64::consts::PI;

use crate::decode::Unwrap;
use crate::frames::FrameTable;
use crate::phase::C_M_PER_S;

/// The complementary error function, relative error below 1.2e-7 (Numerical Recipes'
/// Chebyshev fit of erfc).
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t
        * (-z * z - 1.26551223
            + t * (1.00002368
                + t * (0.37409196
                    + t * (0.09678418
                        + t * (-0.18628806
                            + t * (0.27886807
                                + t * (-1.13520398
                                    + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277)))))))))
            .exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

/// Everything the modulation and decode stages need for one sensor: its frame
/// tables (one per capture, coarsest first: what the modulation and noise stages
/// make), the decode steps, and how to unwrap them.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorModel {
    pub tables: Vec<FrameTable>,
    pub unwrap: Unwrap,
    /// One per table when the scene asks for noise; None: the noise stage is skipped.
    pub noise: Option<Vec<crate::noise::NoiseModel>>,
    /// What the decode unwraps, coarsest first: one step per table, or (beat comb)
    /// several lines of one capture, each a table of that capture's frames with its
    /// own matched filter.
    pub steps: Vec<DecodeStep>,
}

/// One decode step: a table whose frames are capture `capture`'s.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodeStep {
    pub capture: usize,
    pub table: FrameTable,
    /// The comb line's signs (`"+-"`), or empty for a capture's own target.
    pub label: String,
}

impl SensorModel {
    /// A model decoding each table at its own target, in order.
    pub fn from_tables(
        tables: Vec<FrameTable>,
        unwrap: Unwrap,
        noise: Option<Vec<crate::noise::NoiseModel>>,
    ) -> Self {
        let steps = tables
            .iter()
            .enumerate()
            .map(|(capture, table)| DecodeStep {
                capture,
                table: table.clone(),
                label: String::new(),
            })
            .collect();
        Self {
            tables,
            unwrap,
            noise,
            steps,
        }
    }

    /// The noise-free frames of every capture (frame units) for a pixel that sees one
    /// return of histogram weight `weight` at path `path_m`.
    pub fn single_return_frames(&self, weight: f64, path_m: f64) -> Vec<Vec<f64>> {
        self.tables
            .iter()
            .map(|t| {
                let phasors: Vec<Complex64> = t
                    .line_hz
                    .iter()
                    .map(|&f| {
                        weight
                            * Complex64::from_polar(
                                1.0,
                                -2.0 * PI * crate::phase::cycles_f64(f, path_m),
                            )
                    })
                    .collect();
                crate::decode::frames_from_phasors(t, &phasors)
            })
            .collect()
    }

    /// The predicted path noise σ_L (m) of every decode step for a pixel that sees one
    /// return of histogram weight `return_weight` at path `path_m`, from the noise model
    /// (SPEC §7 with each line's own amplitude, §12): σ_φ = √(2(B + σ_r²)/N) / A, B the
    /// mean electrons of the step's capture's frames (offsets included) and A the
    /// amplitude of the step's line in them, σ_L = σ_φ λ / 2π. None without noise.
    pub fn path_sigmas_m(&self, return_weight: f64, path_m: f64) -> Option<Vec<f64>> {
        let noise = self.noise.as_ref()?;
        let electrons: Vec<Vec<f64>> = self
            .single_return_frames(return_weight, path_m)
            .iter()
            .zip(noise)
            .map(|(frames, n)| {
                frames
                    .iter()
                    .zip(&n.offset_e)
                    .map(|(f, o)| f * n.electrons_per_unit + o)
                    .collect()
            })
            .collect();
        Some(
            self.steps
                .iter()
                .map(|step| {
                    let e = &electrons[step.capture];
                    let n = e.len() as f64;
                    let read = noise[step.capture].read_noise_e;
                    let b = e.iter().sum::<f64>() / n;
                    let z: Complex64 = e
                        .iter()
                        .zip(&step.table.decode_weight)
                        .map(|(x, w)| w * x)
                        .sum();
                    let a = 2.0 * z.norm() / n;
                    let sigma_phi = (2.0 * (b + read * read) / n).sqrt() / a;
                    sigma_phi * step.table.wavelength_m() / (2.0 * PI)
                })
                .collect(),
        )
    }

    /// For path noises `sigmas_m` (one per step, [`Self::path_sigmas_m`]), the chance
    /// that step i picks the wrong wrap given a correct step i − 1: the difference of
    /// their errors (σ² = σ_{i−1}² + σ_i², Gaussian) passes half of step i's wavelength,
    /// erfc(λ_i / (2√2 σ)) (SPEC §12). Entry 0 (the coarsest, nothing to unwrap) is 0.
    pub fn unwrap_failure_probabilities(&self, sigmas_m: &[f64]) -> Vec<f64> {
        (0..self.steps.len())
            .map(|i| {
                if i == 0 {
                    return 0.0;
                }
                let sigma = (sigmas_m[i - 1].powi(2) + sigmas_m[i].powi(2)).sqrt();
                erfc(self.steps[i].table.wavelength_m() / (2.0 * std::f64::consts::SQRT_2 * sigma))
            })
            .collect()
    }

    /// Where capture `i`'s frames start in a pixel's frame record.
    pub fn frame_offset(&self, capture: usize) -> usize {
        self.tables[..capture].iter().map(|t| t.frames).sum()
    }

    /// Decodes one pixel's frame record (every capture's frames, in order) step by step
    /// and unwraps: the CPU twin of the decode stage.
    pub fn decode_pixel(
        &self,
        frames: &[f64],
    ) -> (Vec<crate::decode::Decoded>, crate::decode::Unwrapped) {
        let decoded: Vec<_> = self
            .steps
            .iter()
            .map(|s| {
                let at = self.frame_offset(s.capture);
                crate::decode::decode(&s.table, &frames[at..at + s.table.frames])
            })
            .collect();
        let tables: Vec<&FrameTable> = self.steps.iter().map(|s| &s.table).collect();
        let unwrapped = crate::decode::unwrap(&tables, &decoded, self.unwrap);
        (decoded, unwrapped)
    }

    pub fn frames_per_pixel(&self) -> usize {
        self.tables.iter().map(|t| t.frames).sum()
    }
    /// Spectral lines of every measurement together (what the modulation sums).
    pub fn lines(&self) -> usize {
        self.tables.iter().map(|t| t.lines()).sum()
    }
    /// The finest decode step: its phase and wraps are what the decode reports.
    pub fn finest(&self) -> &FrameTable {
        &self
            .steps
            .last()
            .expect("a sensor has at least one measurement")
            .table
    }
    /// Synthetic wavelength c/|f₁ − f₀| when unwrapping synthetically.
    pub fn synthetic_wavelength_m(&self) -> Option<f64> {
        (self.unwrap == Unwrap::Synthetic && self.tables.len() == 2)
            .then(|| C_M_PER_S / (self.tables[1].target_hz() - self.tables[0].target_hz()).abs())
    }
}
