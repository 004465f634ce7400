//! The trace stage's shape for the adapter it runs on: the CPU-adapter strategy
//! (packets, camera lists, baked triangles) or the GPU one (one ray per invocation, the
//! wide BVH).

use crate::{GpuContext, GpuError};

/// How the trace stage is shaped for the adapter it runs on. Both strategies give the
/// same bits (tests compare them with each other and with the CPU twin on lavapipe).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Strategy {
    /// `BEATNOTE_STRATEGY` when set (`cpu-adapter` or `gpu`), else by the adapter's type:
    /// [`Strategy::CpuAdapter`] on a CPU adapter (lavapipe, WARP), [`Strategy::Gpu`] on
    /// every other.
    #[default]
    Auto,
    /// Shaped for llvmpipe, a GPU emulated on CPU cores with SIMD batches of 8 lanes:
    /// packets of 8 rays that share every node fetch (subgroups), the BVH2 records in a
    /// 64 KiB uniform buffer or a texture (storage loads go lane by lane there), small
    /// path-traced enclosures baked into the shader ([`Traversal`]), lights and
    /// materials in uniform tables, and loop budgets against llvmpipe's limit of 65535
    /// loop iterations per dispatch.
    CpuAdapter,
    /// Shaped for GPUs: one ray per invocation through a compressed wide BVH
    /// ([`crate::wide`]) in storage buffers, no subgroup operations (any subgroup size),
    /// no baked triangles, storage-buffer tables; dispatches of at most
    /// `PATHS_PER_DISPATCH` camera paths, so that a dispatch's length is bounded (against
    /// desktop drivers' watchdogs; not yet timed on a discrete GPU). Forced onto
    /// llvmpipe (tests), it keeps the loop budget the driver needs.
    Gpu,
}

impl Strategy {
    /// `auto`, `cpu-adapter` or `gpu`.
    pub fn parse(name: &str) -> Result<Self, String> {
        match name.trim().to_ascii_lowercase().as_str() {
            "auto" | "" => Ok(Self::Auto),
            "cpu-adapter" | "cpu" => Ok(Self::CpuAdapter),
            "gpu" => Ok(Self::Gpu),
            other => Err(format!(
                "unknown trace strategy `{other}`; use auto, cpu-adapter or gpu"
            )),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::CpuAdapter => "cpu-adapter",
            Self::Gpu => "gpu",
        }
    }

    /// The strategy a render on `ctx` runs ([`Strategy::Auto`] resolved).
    pub fn resolve(self, ctx: &GpuContext) -> Result<Self, GpuError> {
        if self != Self::Auto {
            return Ok(self);
        }
        if let Ok(name) = std::env::var("BEATNOTE_STRATEGY") {
            let s = Self::parse(&name)
                .map_err(|e| GpuError::InvalidOptions(format!("BEATNOTE_STRATEGY: {e}")))?;
            if s != Self::Auto {
                return Ok(s);
            }
        }
        Ok(if ctx.adapter_info.device_type == wgpu::DeviceType::Cpu {
            Self::CpuAdapter
        } else {
            Self::Gpu
        })
    }
}
