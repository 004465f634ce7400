//! The only crate that talks to wgpu: device setup, the WGSL stages (trace →
//! modulate → decode), buffers, tiling and readback. Every stage has a plain-Rust
//! twin elsewhere (`beatnote_transport::reference`, `beatnote_sensor::decode`) that
//! the tests compare against.

pub mod camera_lists;
pub mod context;
pub mod geometry;
pub mod hull_faces;
pub mod layout;
pub mod noise;
mod passes;
pub mod pipeline_cache;
pub mod render;
pub mod sampling;
pub mod scaling;
pub mod shaders;
pub mod specialize;
pub mod stats;
pub mod strategy;
mod timing;
pub mod trace;
pub mod traverse;
pub mod wide;

pub use context::{GpuContext, list_adapters};
pub use render::{
    RenderOptions, RenderResult, RenderStats, StageStats, Strategy, TransientSink, TransportOutput,
    Traversal, decode_frames, modulate_and_decode, run_stages,
};

/// Everything that can go wrong on the device side, with what to do about it.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("GPU: {0}")]
    NoAdapter(String),
    #[error("GPU device: {0}")]
    Device(String),
    #[error("shader {0}")]
    Shader(String),
    #[error("GPU validation error (a bug in beatnote, please report it): {0}")]
    Validation(String),
    #[error("render too large: {0}")]
    TooLarge(String),
    #[error("reading results back from the GPU: {0}")]
    Readback(String),
    /// The transient sink (`--save-transient`) failed: its message.
    #[error("{0}")]
    Sink(String),
    #[error("invalid render options: {0}")]
    InvalidOptions(String),
}
