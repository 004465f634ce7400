//! Compiled pipelines kept across processes (`beatnote_gpu::pipeline_cache`): written
//! where asked, keyed by adapter and driver, and a corrupt or truncated file is ignored
//! and rewritten, never fatal and never a different image.

mod common;

use std::ffi::OsString;
use std::path::PathBuf;

use beatnote_bvh::SceneBvh;
use beatnote_gpu::GpuContext;
use beatnote_gpu::pipeline_cache::{cache_dir_from, file_name, user_cache_subdir};
use beatnote_scene::PixelSampling;
use beatnote_transport::TransportSetup;

/// wgpu's header magic at the start of every cache file it writes.
const MAGIC: &[u8] = b"WGPUPLCH";

fn context(dir: Option<&std::path::Path>) -> GpuContext {
    GpuContext::with_cache_dir(std::env::var("BEATNOTE_ADAPTER").ok().as_deref(), dir)
        .unwrap_or_else(|e| panic!("GPU tests need a Vulkan adapter: {e}"))
}

/// Depths of a small plane render on `ctx`, bit patterns.
fn plane_depths(ctx: &GpuContext) -> Vec<u32> {
    let scene = common::plane_scene(2.0, 8, 6, 1, PixelSampling::Center);
    let bvh = SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index).unwrap();
    let model = scene.sensor.model().unwrap();
    let out = common::render_defaults(ctx, &TransportSetup::new(&scene), &bvh, &model);
    out.pixels.iter().map(|p| p.depth_m.to_bits()).collect()
}

/// Renders with a cache in `dir`, drops the context (which saves it); the file's path.
fn render_and_save(dir: &std::path::Path, expected: &[u32]) -> PathBuf {
    let ctx = context(Some(dir));
    let store = ctx
        .pipeline_cache
        .clone()
        .expect("the test adapter (Vulkan) offers an application-managed pipeline cache");
    assert_eq!(
        plane_depths(&ctx),
        expected,
        "the cache must not change the image"
    );
    let path = store.path.clone();
    drop(store);
    drop(ctx);
    path
}

#[test]
fn pipelines_are_saved_and_a_corrupt_or_truncated_cache_is_rewritten() {
    let expected = plane_depths(&context(None));
    let dir = tempfile::tempdir().unwrap();
    let nested = dir.path().join("not/yet/there");
    let path = render_and_save(&nested, &expected);
    let saved = std::fs::read(&path).expect("the cache is written on drop");
    assert!(saved.starts_with(MAGIC), "{} bytes", saved.len());
    eprintln!("{}: {} bytes", path.display(), saved.len());

    // Loaded again: the same image, and the file reads back as it was.
    let ctx = context(Some(&nested));
    assert_eq!(
        ctx.pipeline_cache.as_ref().unwrap().loaded_bytes,
        saved.len()
    );
    assert_eq!(plane_depths(&ctx), expected);
    drop(ctx);
    assert!(std::fs::read(&path).unwrap().starts_with(MAGIC));

    for (what, bad) in [
        (
            "corrupt",
            b"not a pipeline cache at all, nor its header".to_vec(),
        ),
        ("truncated", saved[..saved.len() / 2].to_vec()),
        ("bit-flipped", {
            let mut b = saved.clone();
            let last = b.len() - 1;
            b[last] ^= 0x40;
            b
        }),
        ("empty", Vec::new()),
    ] {
        std::fs::write(&path, &bad).unwrap();
        render_and_save(&nested, &expected);
        let now = std::fs::read(&path).unwrap();
        assert!(
            now.starts_with(MAGIC) && now != bad,
            "{what} cache must be rewritten ({} bytes)",
            now.len()
        );
    }
    // Nothing but the cache file is left behind (temp files are renamed away).
    let names: Vec<_> = std::fs::read_dir(&nested)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![path.file_name().unwrap().to_owned()]);
}

#[test]
fn an_unwritable_cache_directory_is_not_fatal() {
    let dir = tempfile::tempdir().unwrap();
    // A file where the directory should be: creating it fails, the render does not.
    let blocked = dir.path().join("file");
    std::fs::write(&blocked, b"x").unwrap();
    let expected = plane_depths(&context(None));
    let ctx = context(Some(&blocked.join("cache")));
    assert_eq!(plane_depths(&ctx), expected);
    assert!(ctx.pipeline_cache.as_ref().unwrap().save().is_err());
}

#[test]
fn the_cache_file_is_keyed_by_adapter_and_driver() {
    let ctx = context(None);
    let info = ctx.adapter_info.clone();
    let name = file_name(&info).expect("Vulkan has a cache key");
    for change in [
        |i: &mut wgpu::AdapterInfo| i.driver_info.push_str(" (rebuilt)"),
        |i: &mut wgpu::AdapterInfo| i.driver.push('2'),
        |i: &mut wgpu::AdapterInfo| i.device += 1,
        |i: &mut wgpu::AdapterInfo| i.vendor += 1,
    ] {
        let mut other = info.clone();
        change(&mut other);
        assert_ne!(file_name(&other).unwrap(), name);
    }
}

#[test]
fn the_cache_directory_follows_beatnote_cache_dir_then_xdg_then_home() {
    let env = |pairs: &'static [(&'static str, &'static str)]| {
        move |k: &str| {
            pairs
                .iter()
                .find(|(key, _)| *key == k)
                .map(|(_, v)| OsString::from(v))
        }
    };
    const ALL: &[(&str, &str)] = &[
        ("BEATNOTE_CACHE_DIR", "/c"),
        ("XDG_CACHE_HOME", "/x"),
        ("HOME", "/h"),
    ];
    assert_eq!(cache_dir_from(env(ALL)), Some("/c".into()));
    assert_eq!(cache_dir_from(env(&ALL[1..])), Some("/x/beatnote".into()));
    assert_eq!(
        cache_dir_from(env(&ALL[2..])),
        Some("/h/.cache/beatnote".into())
    );
    assert_eq!(
        cache_dir_from(env(&[("BEATNOTE_CACHE_DIR", "off"), ("HOME", "/h")])),
        None
    );
    // Empty values count as unset (as XDG says).
    assert_eq!(
        cache_dir_from(env(&[("XDG_CACHE_HOME", ""), ("HOME", "/h")])),
        Some("/h/.cache/beatnote".into())
    );
    assert_eq!(cache_dir_from(env(&[])), None);
    // Mesa's shader cache (what `beatnote warmup` reports) by the same XDG rule.
    let mesa = |vars: &'static [(&'static str, &'static str)]| {
        user_cache_subdir(env(vars), "mesa_shader_cache")
    };
    assert_eq!(mesa(&ALL[1..]), Some("/x/mesa_shader_cache".into()));
    assert_eq!(mesa(&ALL[2..]), Some("/h/.cache/mesa_shader_cache".into()));
}

/// A device's first render of a pipeline dispatches it once over no pixels before any
/// tile, billed to "compile" (a lazily compiling driver compiles then, not inside the
/// trace or decode pass); a second render of the same variants compiles nothing, and
/// both give the same bits.
#[test]
fn first_dispatch_compilation_is_its_own_stage_and_happens_once() {
    let ctx = context(None);
    let scene = common::plane_scene(2.0, 8, 6, 1, PixelSampling::Center);
    let bvh = SceneBvh::build(&scene.geometry.triangles, &scene.geometry.material_index).unwrap();
    let model = scene.sensor.model().unwrap();
    let setup = TransportSetup::new(&scene);
    let first = common::render_defaults(&ctx, &setup, &bvh, &model);
    let again = common::render_defaults(&ctx, &setup, &bvh, &model);
    let compile = |r: &beatnote_gpu::RenderResult| {
        r.stats.stages.iter().find(|s| s.name == "compile").cloned()
    };
    let first_compile = compile(&first).expect("a new device compiles its pipelines");
    // Trace, modulate and decode (the plane has no noise).
    assert_eq!(first_compile.dispatches, 3, "{:?}", first.stats.stages);
    assert!(first_compile.seconds > 0.0);
    assert_eq!(compile(&again), None, "{:?}", again.stats.stages);
    let bits = |r: &beatnote_gpu::RenderResult| -> Vec<u32> {
        r.pixels.iter().map(|p| p.depth_m.to_bits()).collect()
    };
    assert_eq!(bits(&first), bits(&again));
    // The stage table's order: compile between upload and trace.
    let names: Vec<&str> = first.stats.stages.iter().map(|s| s.name).collect();
    let at = |n: &str| names.iter().position(|&s| s == n).unwrap();
    assert!(
        at("upload") < at("compile") && at("compile") < at("trace"),
        "{names:?}"
    );
}
