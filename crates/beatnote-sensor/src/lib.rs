//! Sensor model of beatnote: modulation elements, their line spectra, the frames a
//! pixel records and their decode to path length, as plain f64 Rust. This is the
//! reference the GPU modulation/decode stage is tested against (SPEC §3–§6).
//!
//! - [`phase`]: exact range-reduced phase of a histogram position (shared with WGSL).
//! - [`element`]: modulating elements as Fourier series; chains multiply.
//! - [`frames`]: a measurement → the frame table the GPU evaluates.
//! - [`model`]: the resolved sensor ([`model::SensorModel`]): every capture's table, the
//!   decode steps, unwrapping and noise.
//! - [`decode`]: reference histogram → phasor → frames → decoded path length.

pub mod bessel;
pub mod config;
pub mod decode;
pub mod element;
pub mod error;
pub mod frames;
pub mod model;
pub mod noise;
pub mod perturb;
pub mod phase;
pub mod random;

pub use config::{SensorConfig, SensorConfigError, SensorKind, Waveform};
pub use num_complex::Complex64;
