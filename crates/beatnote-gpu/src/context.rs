//! Device setup: Vulkan only (wgpu's GL fallback lacks what we need), the adapter's
//! full limits (lavapipe allows 128 MiB storage bindings; wgpu's defaults are far
//! lower), and a message that names the fix when there is no adapter.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::GpuError;
use crate::pipeline_cache::{PipelineStore, cache_dir};
use crate::shaders::Lanes;

/// A device and queue, plus what the adapter is.
pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter_info: wgpu::AdapterInfo,
    pub limits: wgpu::Limits,
    /// GPU timestamps available (per-stage timing).
    pub timestamps: bool,
    /// Lane operations the packet-tracing stages are built with: subgroups when the
    /// adapter has them with at least 8 lanes.
    pub lanes: Lanes,
    /// Compiled pipelines kept across processes ([`crate::pipeline_cache`]); `None`
    /// where the adapter has no application-managed cache or caching is off.
    pub pipeline_cache: Option<Arc<PipelineStore>>,
    /// Stages reach the driver with their constants applied and the branches those rule
    /// out removed ([`crate::specialize`]); `false` hands wgpu the whole module and the
    /// constants (tests check that both give the same bits).
    pub specialize: bool,
    /// Pipelines this device already built, by stage, source and constants: a second
    /// render of the same variants in the process builds nothing (on lavapipe creating
    /// the trace pipeline costs more than tracing a small render).
    pub(crate) built: Arc<std::sync::Mutex<PipelineMemo>>,
    /// The GPU strategy's last wide BVH, kept across renders of the same triangles.
    pub(crate) wide_built: Arc<std::sync::Mutex<crate::wide::WideMemo>>,
}

/// The most recently used pipelines of a device, at most [`PipelineMemo::CAPACITY`]:
/// bounded, because baked triangles make a pipeline per scene (an animation would
/// otherwise keep one per frame). Each remembers whether it has run on the device yet
/// ([`PipelineMemo::first_run`]).
#[derive(Default)]
pub(crate) struct PipelineMemo {
    /// Oldest first: key, pipeline, dispatched before.
    entries: std::collections::VecDeque<(String, wgpu::ComputePipeline, bool)>,
}

impl PipelineMemo {
    const CAPACITY: usize = 32;

    pub(crate) fn get(&mut self, key: &str) -> Option<wgpu::ComputePipeline> {
        let i = self.entries.iter().position(|(k, _, _)| k == key)?;
        let entry = self.entries.remove(i)?;
        let pipeline = entry.1.clone();
        self.entries.push_back(entry);
        Some(pipeline)
    }

    pub(crate) fn insert(&mut self, key: String, pipeline: wgpu::ComputePipeline) {
        self.entries.push_back((key, pipeline, false));
        while self.entries.len() > Self::CAPACITY {
            self.entries.pop_front();
        }
    }

    /// True the first time it is asked of `pipeline` (built by this device and never
    /// dispatched): the dispatch that follows is the one a driver that compiles lazily
    /// (llvmpipe) compiles in. False after, and for a pipeline the memo no longer holds.
    pub(crate) fn first_run(&mut self, pipeline: &wgpu::ComputePipeline) -> bool {
        match self.entries.iter_mut().find(|(_, p, _)| p == pipeline) {
            Some((_, _, ran)) => !std::mem::replace(ran, true),
            None => false,
        }
    }
}

/// The fix to print when no adapter exists.
pub const NO_ADAPTER_FIX: &str = "no GPU adapter found (Vulkan, Metal or DX12). On Debian/Ubuntu \
install the software Vulkan driver with `sudo apt-get install mesa-vulkan-drivers` (lavapipe), or \
install your GPU's Vulkan driver; `vulkaninfo --summary` (package vulkan-tools) lists what Vulkan \
sees";

impl GpuContext {
    /// Opens the first adapter matching `selector` (an index into [`list_adapters`] or a
    /// case-insensitive substring of the adapter name), or the best one present
    /// ([`best_adapter_rank`]: discrete GPU, then integrated, then virtual, then CPU), on
    /// the backends of [`backends`] (`BEATNOTE_BACKEND`).
    pub fn new(selector: Option<&str>) -> Result<Self, GpuError> {
        pollster::block_on(Self::new_async(selector, cache_dir()))
    }

    /// The same, keeping compiled pipelines in `cache_dir` (`None`: no cache) instead of
    /// the user's cache directory.
    pub fn with_cache_dir(
        selector: Option<&str>,
        cache_dir: Option<&Path>,
    ) -> Result<Self, GpuError> {
        pollster::block_on(Self::new_async(selector, cache_dir.map(Path::to_path_buf)))
    }

    async fn new_async(
        selector: Option<&str>,
        cache_dir: Option<PathBuf>,
    ) -> Result<Self, GpuError> {
        let backends = backends().map_err(GpuError::NoAdapter)?;
        let instance = instance(backends);
        let adapters = instance.enumerate_adapters(backends).await;
        if adapters.is_empty() {
            return Err(GpuError::NoAdapter(format!(
                "{NO_ADAPTER_FIX} (backends tried: {backends:?})"
            )));
        }
        let adapter = match selector {
            None => adapters
                .into_iter()
                .enumerate()
                .min_by_key(|(i, a)| (best_adapter_rank(&a.get_info()), *i))
                .map(|(_, a)| a)
                .expect("at least one adapter"),
            Some(sel) => {
                let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
                let pick = match sel.parse::<usize>() {
                    Ok(i) => adapters.into_iter().nth(i),
                    Err(_) => {
                        let s = sel.to_lowercase();
                        adapters
                            .into_iter()
                            .find(|a| a.get_info().name.to_lowercase().contains(&s))
                    }
                };
                pick.ok_or_else(|| {
                    GpuError::NoAdapter(format!(
                        "no adapter matches `{sel}`; available: {}",
                        names.join(", ")
                    ))
                })?
            }
        };
        let adapter_info = adapter.get_info();
        let limits = adapter.limits();
        // The tracer always binds the 64 KiB uniform form of the BVH records.
        let uniform_bytes =
            crate::layout::device_bytes::<[u32; 4]>(crate::geometry::UNIFORM_TEXELS as u64);
        if limits.max_uniform_buffer_binding_size < uniform_bytes {
            return Err(GpuError::Device(format!(
                "{}: uniform buffers of at most {} bytes; beatnote needs {uniform_bytes} \
                 (pick another adapter with --adapter)",
                adapter_info.name, limits.max_uniform_buffer_binding_size
            )));
        }
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let mut required_features = if timestamps {
            wgpu::Features::TIMESTAMP_QUERY
        } else {
            wgpu::Features::empty()
        };
        // BEATNOTE_NO_SUBGROUPS: the one-lane build anyway (to compare timings; tests
        // compare the two builds with `with_lanes`).
        let lanes = if adapter.features().contains(wgpu::Features::SUBGROUP)
            && adapter_info.subgroup_min_size >= 8
            && std::env::var_os("BEATNOTE_NO_SUBGROUPS").is_none()
        {
            required_features |= wgpu::Features::SUBGROUP;
            Lanes::Subgroup {
                eight: adapter_info.subgroup_max_size == 8,
            }
        } else {
            Lanes::Single
        };
        let cache_dir = cache_dir.filter(|_| {
            adapter.features().contains(wgpu::Features::PIPELINE_CACHE)
                && wgpu::util::pipeline_cache_key(&adapter_info).is_some()
        });
        if cache_dir.is_some() {
            required_features |= wgpu::Features::PIPELINE_CACHE;
        }
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("beatnote"),
                required_features,
                required_limits: limits.clone(),
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await
            .map_err(|e| GpuError::Device(format!("{}: {e}", adapter_info.name)))?;
        let pipeline_cache = cache_dir
            .and_then(|dir| PipelineStore::open(&device, &adapter_info, &dir))
            .map(Arc::new);
        Ok(Self {
            device,
            queue,
            adapter_info,
            limits,
            timestamps,
            lanes,
            pipeline_cache,
            specialize: true,
            built: Default::default(),
            wide_built: Default::default(),
        })
    }

    /// The same device building its packet-tracing stages with `lanes` (tests check that
    /// the one-lane build gives the same bits). `lanes` must not need subgroups the
    /// device lacks.
    pub fn with_lanes(&self, lanes: Lanes) -> Self {
        assert!(
            lanes == Lanes::Single || self.device.features().contains(wgpu::Features::SUBGROUP),
            "the device has no subgroups"
        );
        Self {
            device: self.device.clone(),
            queue: self.queue.clone(),
            adapter_info: self.adapter_info.clone(),
            limits: self.limits.clone(),
            timestamps: self.timestamps,
            lanes,
            pipeline_cache: self.pipeline_cache.clone(),
            specialize: self.specialize,
            // Another lane build: other pipelines (the key holds the lanes anyway).
            built: self.built.clone(),
            wide_built: self.wide_built.clone(),
        }
    }

    /// The same device handing the driver whole stages and their constants, unspecialised
    /// ([`GpuContext::specialize`]).
    pub fn unspecialised(&self) -> Self {
        Self {
            specialize: false,
            ..self.with_lanes(self.lanes)
        }
    }

    /// "llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu)" ([`describe_adapter`]).
    pub fn describe(&self) -> String {
        describe_adapter(&self.adapter_info)
    }

    /// Largest storage buffer binding this device accepts, bytes.
    pub fn max_binding_bytes(&self) -> u64 {
        self.limits
            .max_storage_buffer_binding_size
            .min(self.limits.max_buffer_size)
    }
}

/// Keeps Mesa's device-select layer quiet where no display session exists: without
/// `XDG_RUNTIME_DIR` it asks Wayland for the default GPU, and libwayland prints two
/// "XDG_RUNTIME_DIR is invalid" lines to stderr, harmless but alarming (headless
/// servers, CI, containers). The layer only reorders adapters, which beatnote chooses
/// itself (`--adapter`), so it is turned off there (`NODEVICE_SELECT=1`) unless the user
/// set that variable. Changes the environment: call it at the start of `main`, before
/// any other thread exists.
pub fn quiet_headless_vulkan() {
    let headless = std::env::var_os("XDG_RUNTIME_DIR").is_none_or(|d| d.is_empty());
    if headless && std::env::var_os("NODEVICE_SELECT").is_none() {
        // SAFETY: documented precondition: no other thread reads or writes the
        // environment yet (the start of `main`).
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
}

fn instance(backends: wgpu::Backends) -> wgpu::Instance {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = backends;
    wgpu::Instance::new(desc)
}

/// The backends adapters are looked for on: `BEATNOTE_BACKEND` (`vulkan`, `metal`,
/// `dx12`, comma-separated), else all three (whichever the platform has). OpenGL is not
/// offered: it lacks what the stages need (no subgroups, storage-buffer limits), and a
/// silent fallback to it would be wrong. An unknown name is an error that lists these.
pub fn backends() -> Result<wgpu::Backends, String> {
    parse_backends(std::env::var("BEATNOTE_BACKEND").ok().as_deref())
}

/// [`backends`] for the value `spec` (`None` or empty: every supported backend).
pub fn parse_backends(spec: Option<&str>) -> Result<wgpu::Backends, String> {
    let all = wgpu::Backends::VULKAN | wgpu::Backends::METAL | wgpu::Backends::DX12;
    let Some(spec) = spec.map(str::trim).filter(|s| !s.is_empty()) else {
        return Ok(all);
    };
    let mut backends = wgpu::Backends::empty();
    for name in spec.split(',').map(|n| n.trim().to_ascii_lowercase()) {
        backends |= match name.as_str() {
            "vulkan" | "vk" => wgpu::Backends::VULKAN,
            "metal" | "mtl" => wgpu::Backends::METAL,
            "dx12" | "d3d12" => wgpu::Backends::DX12,
            "all" => all,
            other => {
                return Err(format!(
                    "BEATNOTE_BACKEND / --backend: unknown backend `{other}`; use vulkan, \
                     metal, dx12 (comma-separated) or all"
                ));
            }
        };
    }
    Ok(backends)
}

/// Sort key of the default adapter, lowest first: discrete GPU, integrated, virtual,
/// CPU (lavapipe), other; on a tie Vulkan, then Metal, then DX12.
pub fn best_adapter_rank(info: &wgpu::AdapterInfo) -> (u8, u8) {
    adapter_rank(info.device_type, info.backend)
}

fn adapter_rank(device_type: wgpu::DeviceType, backend: wgpu::Backend) -> (u8, u8) {
    let kind = match device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    };
    let backend = match backend {
        wgpu::Backend::Vulkan => 0,
        wgpu::Backend::Metal => 1,
        wgpu::Backend::Dx12 => 2,
        _ => 3,
    };
    (kind, backend)
}

/// Every adapter on [`backends`], in the order `--adapter INDEX` counts them (none when
/// `BEATNOTE_BACKEND` names no known backend).
pub fn list_adapters() -> Vec<wgpu::AdapterInfo> {
    let Ok(backends) = backends() else {
        return Vec::new();
    };
    pollster::block_on(instance(backends).enumerate_adapters(backends))
        .iter()
        .map(|a| a.get_info())
        .collect()
}

/// An adapter as [`GpuContext::describe`] names it: "llvmpipe (LLVM 15.0.6, 256 bits)
/// (Vulkan, Cpu)".
pub fn describe_adapter(info: &wgpu::AdapterInfo) -> String {
    format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type)
}

/// Returns memory the process has freed to the operating system. A software adapter
/// (lavapipe) compiles shaders with LLVM on the host, and glibc keeps the tens of MiB
/// that compile frees for reuse, so they would sit under the render's buffers and count
/// in its peak memory. Elsewhere a no-op.
pub fn release_freed_heap() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        unsafe extern "C" {
            fn malloc_trim(pad: usize) -> i32;
        }
        // SAFETY: malloc_trim only returns free heap pages to the kernel; it is safe to
        // call at any time from any thread.
        unsafe {
            malloc_trim(0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backends_parse_names_lists_and_refuse_the_unknown() {
        let all = wgpu::Backends::VULKAN | wgpu::Backends::METAL | wgpu::Backends::DX12;
        assert_eq!(parse_backends(None), Ok(all));
        assert_eq!(parse_backends(Some(" ")), Ok(all));
        assert_eq!(parse_backends(Some("Vulkan")), Ok(wgpu::Backends::VULKAN));
        assert_eq!(
            parse_backends(Some("metal, dx12")),
            Ok(wgpu::Backends::METAL | wgpu::Backends::DX12)
        );
        let err = parse_backends(Some("gl")).unwrap_err();
        assert!(
            err.contains("unknown backend `gl`") && err.contains("vulkan"),
            "{err}"
        );
    }

    #[test]
    fn the_default_adapter_is_a_discrete_gpu_before_an_integrated_one_before_the_cpu() {
        use wgpu::{Backend, DeviceType};
        let mut adapters = [
            (DeviceType::Cpu, Backend::Vulkan),
            (DeviceType::IntegratedGpu, Backend::Dx12),
            (DeviceType::DiscreteGpu, Backend::Dx12),
            (DeviceType::DiscreteGpu, Backend::Vulkan),
            (DeviceType::VirtualGpu, Backend::Metal),
        ];
        adapters.sort_by_key(|&(t, b)| adapter_rank(t, b));
        assert_eq!(
            adapters,
            [
                (DeviceType::DiscreteGpu, Backend::Vulkan),
                (DeviceType::DiscreteGpu, Backend::Dx12),
                (DeviceType::IntegratedGpu, Backend::Dx12),
                (DeviceType::VirtualGpu, Backend::Metal),
                (DeviceType::Cpu, Backend::Vulkan),
            ]
        );
    }
}
