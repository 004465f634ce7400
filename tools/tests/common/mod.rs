//! Shared by the tools' integration tests.
#![allow(dead_code)]

use beatnote_gpu::GpuContext;

/// The test GPU (`BEATNOTE_ADAPTER` picks one). Fails loudly when there is no Vulkan
/// adapter: GPU tests are never skipped.
pub fn gpu() -> GpuContext {
    GpuContext::new(std::env::var("BEATNOTE_ADAPTER").ok().as_deref())
        .unwrap_or_else(|e| panic!("GPU tests need a Vulkan adapter: {e}"))
}
