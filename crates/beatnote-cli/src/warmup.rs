//! `beatnote warmup PATH…`: every pipeline variant a set of scenes needs, compiled ahead
//! of time. Each scene file is rendered once in memory (nothing is written), so the
//! driver compiles exactly the variants a real render of it uses, into the two caches a
//! later process starts warm from: beatnote's pipeline cache
//! ([`beatnote_gpu::pipeline_cache::cache_dir`]) and the driver's own shader cache
//! (Mesa's: [`mesa_shader_cache_dir`]). A CI job that restores both directories before
//! its renders and saves them after starts warm (docs/performance.md).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use beatnote_gpu::{GpuContext, RenderOptions};

use crate::pipeline::render_in_memory;

/// What warming one scene cost.
#[derive(Debug, Clone)]
pub struct Warmed {
    pub scene: PathBuf,
    /// Pipelines compiled for it (0: every one was built before in this process).
    pub pipelines: u32,
    /// Seconds of the render's "compile" stage.
    pub compile_s: f64,
    /// Seconds of the whole in-memory render.
    pub render_s: f64,
}

/// The scene files `paths` name: a file as given, a directory's `*.toml` files at any
/// depth, sorted (a directory's order is the file system's).
pub fn scene_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for path in paths {
        if path.is_dir() {
            let before = files.len();
            toml_files(path, &mut files)?;
            if files.len() == before {
                bail!(
                    "{}: no scene files (*.toml) in this directory or below it",
                    path.display()
                );
            }
        } else if path.is_file() {
            files.push(path.clone());
        } else {
            bail!(
                "{}: no such scene file or directory; give scene files (.toml) or directories holding them",
                path.display()
            );
        }
    }
    Ok(files)
}

fn toml_files(dir: &Path, out: &mut Vec<PathBuf>) -> Result<()> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot list the directory", dir.display()))?
        .map(|e| e.map(|e| e.path()))
        .collect::<std::io::Result<_>>()
        .with_context(|| format!("{}: cannot list the directory", dir.display()))?;
    entries.sort();
    for path in entries {
        if path.is_dir() {
            toml_files(&path, out)?;
        } else if path.extension().is_some_and(|e| e == "toml") {
            out.push(path);
        }
    }
    Ok(())
}

/// Renders `scene` once in memory on `ctx`: what it compiled and how long it took.
pub fn warm(ctx: &GpuContext, scene: &Path) -> Result<Warmed> {
    let loaded = beatnote_scene::load_scene(scene)?;
    let start = Instant::now();
    let rendered = render_in_memory(ctx, &loaded, &RenderOptions::default())
        .with_context(|| format!("{}: warming up", scene.display()))?;
    let compile = rendered.result.stats.stage("compile");
    Ok(Warmed {
        scene: scene.to_path_buf(),
        pipelines: compile.map_or(0, |s| s.dispatches),
        compile_s: compile.map_or(0.0, |s| s.seconds),
        render_s: start.elapsed().as_secs_f64(),
    })
}

/// Where Mesa's drivers (lavapipe among them) keep compiled shaders:
/// `$MESA_SHADER_CACHE_DIR`, else `$XDG_CACHE_HOME/mesa_shader_cache`, else
/// `~/.cache/mesa_shader_cache` (Mesa 22's rule; `MESA_SHADER_CACHE_DISABLE=true`
/// turns it off).
pub fn mesa_shader_cache_dir() -> Option<PathBuf> {
    let var = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty());
    if var("MESA_SHADER_CACHE_DISABLE").is_some_and(|v| v == "true" || v == "1") {
        return None;
    }
    if let Some(dir) = var("MESA_SHADER_CACHE_DIR") {
        return Some(PathBuf::from(dir));
    }
    beatnote_gpu::pipeline_cache::user_cache_subdir(|k| std::env::var_os(k), "mesa_shader_cache")
}
