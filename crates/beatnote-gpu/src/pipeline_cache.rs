//! Compiled pipelines that survive the process: wgpu's [`wgpu::PipelineCache`] (a
//! VkPipelineCache), loaded from and saved to the user's cache directory.
//!
//! Where: `$BEATNOTE_CACHE_DIR`, else `$XDG_CACHE_HOME/beatnote`, else
//! `$HOME/.cache/beatnote`; `BEATNOTE_CACHE_DIR=off` turns it off. One file per adapter
//! class and driver build: wgpu's [`wgpu::util::pipeline_cache_key`] (backend, vendor,
//! device) plus a hash of the driver's name and version string, so another driver never
//! reads this one's file. Inside, wgpu's header (driver's pipelineCacheUUID, size, hash)
//! and the driver's own keys (shader code, specialisation constants) make sure a changed
//! driver, shader or constant set never reuses a stale entry. A file that is unreadable,
//! truncated or corrupt is ignored (the cache starts empty, `fallback`) and rewritten
//! when the context is dropped; saving is atomic (temp file + rename) and its failure is
//! never fatal, a render does not depend on the cache.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// The cache of one device, and where it lives on disk.
pub struct PipelineStore {
    pub cache: wgpu::PipelineCache,
    /// The cache file.
    pub path: PathBuf,
    /// Bytes read from the file at start (0: none, or it was unusable).
    pub loaded_bytes: usize,
    /// A pipeline was created with the cache since it was loaded (worth saving).
    dirty: AtomicBool,
}

/// The directory caches live in, or `None` when turned off or nowhere is known.
pub fn cache_dir() -> Option<PathBuf> {
    cache_dir_from(|k| std::env::var_os(k))
}

/// [`cache_dir`] with the environment read through `var`.
pub fn cache_dir_from(var: impl Fn(&str) -> Option<OsString>) -> Option<PathBuf> {
    let var = |k: &str| var(k).filter(|v| !v.is_empty());
    if let Some(dir) = var("BEATNOTE_CACHE_DIR") {
        return (dir != "off").then(|| PathBuf::from(dir));
    }
    user_cache_subdir(var, "beatnote")
}

/// `name` in the user's cache directory: `$XDG_CACHE_HOME/name`, else
/// `$HOME/.cache/name` (empty variables count as unset), with the environment read
/// through `var`. Mesa's shader cache follows the same rule (`beatnote warmup` reports it).
pub fn user_cache_subdir(var: impl Fn(&str) -> Option<OsString>, name: &str) -> Option<PathBuf> {
    let var = |k: &str| var(k).filter(|v| !v.is_empty());
    if let Some(xdg) = var("XDG_CACHE_HOME") {
        return Some(PathBuf::from(xdg).join(name));
    }
    var("HOME").map(|home| PathBuf::from(home).join(".cache").join(name))
}

/// The cache file's name for this adapter and driver, `None` where wgpu has no
/// application-managed cache for the backend.
pub fn file_name(info: &wgpu::AdapterInfo) -> Option<String> {
    let key = wgpu::util::pipeline_cache_key(info)?;
    // FNV-1a of what identifies the driver build (wgpu's key has only vendor/device).
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in format!("{}\n{}\n{}", info.driver, info.driver_info, info.name).bytes() {
        h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
    }
    Some(format!("{key}_{h:016x}.bin"))
}

impl PipelineStore {
    /// Opens the cache in `dir` for `device` (which must have
    /// [`wgpu::Features::PIPELINE_CACHE`]). Never fails: bad data starts an empty cache.
    pub fn open(device: &wgpu::Device, info: &wgpu::AdapterInfo, dir: &Path) -> Option<Self> {
        let path = dir.join(file_name(info)?);
        let data = std::fs::read(&path).ok();
        // SAFETY: the data is what a previous `get_data` wrote for this adapter class
        // and driver (the file name says so); wgpu checks its header, size and hash
        // before the driver sees it, and `fallback` starts an empty cache instead.
        let cache = unsafe {
            device.create_pipeline_cache(&wgpu::PipelineCacheDescriptor {
                label: Some("beatnote pipelines"),
                data: data.as_deref(),
                fallback: true,
            })
        };
        Some(Self {
            cache,
            path,
            loaded_bytes: data.map_or(0, |d| d.len()),
            dirty: AtomicBool::new(false),
        })
    }

    pub(crate) fn mark_used(&self) {
        self.dirty.store(true, Ordering::Relaxed);
    }

    /// Writes the cache back (atomically) if a pipeline was created since it was loaded
    /// and the driver returned something new. Returns the bytes written.
    pub fn save(&self) -> std::io::Result<usize> {
        if !self.dirty.swap(false, Ordering::Relaxed) {
            return Ok(0);
        }
        let Some(data) = self.cache.get_data() else {
            return Ok(0);
        };
        if std::fs::read(&self.path).is_ok_and(|old| old == data) {
            return Ok(0);
        }
        let dir = self.path.parent().unwrap_or(Path::new("."));
        std::fs::create_dir_all(dir)?;
        // Unique per process and per save: several contexts (threads) may save at once.
        static SAVES: AtomicU64 = AtomicU64::new(0);
        let tmp = dir.join(format!(
            ".{}.{}.{}.tmp",
            self.path.file_name().unwrap_or_default().to_string_lossy(),
            std::process::id(),
            SAVES.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::write(&tmp, &data)?;
        std::fs::rename(&tmp, &self.path).inspect_err(|_| {
            let _ = std::fs::remove_file(&tmp);
        })?;
        Ok(data.len())
    }
}

impl Drop for PipelineStore {
    fn drop(&mut self) {
        // Best effort: a read-only or full disk costs the next run its warm start only.
        let _ = self.save();
    }
}
