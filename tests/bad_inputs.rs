//! The bad-input corpus (`tests/bad_inputs/`, listed in `cases.toml`): every broken scene
//! file, OBJ, glTF and GLB there is loaded (or rendered) and must give its message — or,
//! for the cases that are warnings, render and warn — and nothing may panic. Scene-file
//! errors must name file, line, column and field; mesh errors must name the scene entry
//! and the mesh file as well.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use beatnote_cli::pipeline::{RenderRequest, render_scene};
use beatnote_gpu::GpuContext;
use beatnote_scene::{SceneError, load_scene};

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_inputs")
}

fn gpu() -> &'static GpuContext {
    static GPU: OnceLock<GpuContext> = OnceLock::new();
    GPU.get_or_init(|| {
        GpuContext::new(std::env::var("BEATNOTE_ADAPTER").ok().as_deref())
            .unwrap_or_else(|e| panic!("render cases need a Vulkan adapter: {e}"))
    })
}

#[derive(Debug)]
struct Case {
    file: String,
    generate: Option<String>,
    render: bool,
    outcome: String,
    expect: Vec<String>,
    triangles: Option<usize>,
    tile_pixels: Option<u32>,
    max_memory_mb: Option<u64>,
}

fn cases() -> Vec<Case> {
    let text = std::fs::read_to_string(corpus().join("cases.toml")).unwrap();
    let table: toml::Table = toml::from_str(&text).unwrap();
    let str_of = |v: &toml::Table, k: &str| v.get(k).and_then(|x| x.as_str()).map(str::to_owned);
    let int_of = |v: &toml::Table, k: &str| v.get(k).and_then(|x| x.as_integer());
    table["case"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let c = c.as_table().unwrap();
            for key in c.keys() {
                assert!(
                    [
                        "file",
                        "generate",
                        "stage",
                        "outcome",
                        "expect",
                        "triangles",
                        "tile_pixels",
                        "max_memory_mb"
                    ]
                    .contains(&key.as_str()),
                    "cases.toml: unknown key `{key}` in {c:?}"
                );
            }
            let stage = str_of(c, "stage").unwrap_or_else(|| "load".into());
            assert!(["load", "render"].contains(&stage.as_str()), "{c:?}");
            let outcome = str_of(c, "outcome").unwrap_or_else(|| "error".into());
            assert!(
                ["error", "warning", "ok"].contains(&outcome.as_str()),
                "{c:?}"
            );
            Case {
                file: str_of(c, "file").expect("every case has a file"),
                generate: str_of(c, "generate"),
                render: stage == "render",
                outcome,
                expect: c
                    .get("expect")
                    .and_then(|e| e.as_array())
                    .map(|a| a.iter().map(|s| s.as_str().unwrap().to_owned()).collect())
                    .unwrap_or_default(),
                triangles: int_of(c, "triangles").map(|n| n as usize),
                tile_pixels: int_of(c, "tile_pixels").map(|n| n as u32),
                max_memory_mb: int_of(c, "max_memory_mb").map(|n| n as u64),
            }
        })
        .collect()
}

// ---------------------------------------------------------------------------------------
// GLB recipes: one valid triangle, then broken on purpose.

/// A valid GLB: the unit triangle at z = −2 in the BIN chunk; `json_extra` is spliced
/// into the JSON object, `with_bin` false leaves the BIN chunk out.
fn glb(json_extra: &str, bin: Option<&[u8]>) -> Vec<u8> {
    let mut data = Vec::new();
    for p in [[0.0f32, 0.0, -2.0], [1.0, 0.0, -2.0], [0.0, 1.0, -2.0]] {
        for x in p {
            data.extend_from_slice(&x.to_le_bytes());
        }
    }
    for i in [0u16, 1, 2, 0] {
        data.extend_from_slice(&i.to_le_bytes());
    }
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"byteLength":44}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":6}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,-2],"max":[1,1,-2]}},
                     {{"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],
        "nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}],"scene":0{json_extra}}}"#
    );
    let bin = bin.unwrap_or(&data);
    glb_chunks(json.as_bytes(), Some(bin))
}

fn glb_chunks(json: &[u8], bin: Option<&[u8]>) -> Vec<u8> {
    let pad = |bytes: &[u8], with: u8| {
        let mut v = bytes.to_vec();
        while !v.len().is_multiple_of(4) {
            v.push(with);
        }
        v
    };
    let json = pad(json, b' ');
    let mut body = Vec::new();
    body.extend_from_slice(&(json.len() as u32).to_le_bytes());
    body.extend_from_slice(b"JSON");
    body.extend_from_slice(&json);
    if let Some(bin) = bin {
        let bin = pad(bin, 0);
        body.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        body.extend_from_slice(b"BIN\0");
        body.extend_from_slice(&bin);
    }
    let mut out = b"glTF".to_vec();
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(12 + body.len() as u32).to_le_bytes());
    out.extend_from_slice(&body);
    out
}

fn generate(recipe: &str) -> Vec<u8> {
    let ok = glb("", None);
    let set_u32 = |mut bytes: Vec<u8>, at: usize, v: u32| {
        bytes[at..at + 4].copy_from_slice(&v.to_le_bytes());
        bytes
    };
    let json_len = u32::from_le_bytes(ok[12..16].try_into().unwrap()) as usize;
    match recipe {
        "ok" => ok,
        "empty" => Vec::new(),
        "truncated" => ok[..ok.len() / 2].to_vec(),
        "bad_magic" => {
            let mut b = ok;
            b[..4].copy_from_slice(b"glTX");
            b
        }
        "version_1" => set_u32(ok, 4, 1),
        "length_past_end" => {
            let len = ok.len() as u32;
            set_u32(ok, 8, len + 1000)
        }
        "json_chunk_past_end" => set_u32(ok, 12, 1 << 30),
        "bin_chunk_past_end" => set_u32(ok, 20 + json_len, 1 << 30),
        "json_garbage" => glb_chunks(b"{ this is not json", Some(&[0; 44])),
        "missing_bin" => {
            let full = glb("", None);
            let json = &full[20..20 + json_len];
            glb_chunks(json, None)
        }
        "bin_too_short" => glb("", Some(&[0; 8])),
        // The primitive's Draco stream is bufferView 0: plain floats, not Draco.
        "draco" => {
            let ok = glb(
                r#","extensionsUsed":["KHR_draco_mesh_compression"],"extensionsRequired":["KHR_draco_mesh_compression"]"#,
                None,
            );
            let json_len = u32::from_le_bytes(ok[12..16].try_into().unwrap()) as usize;
            let json = String::from_utf8(ok[20..20 + json_len].to_vec()).unwrap();
            let json = json.replacen(
                r#""indices":1}"#,
                r#""indices":1,"extensions":{"KHR_draco_mesh_compression":{"bufferView":0,"attributes":{"POSITION":0}}}}"#,
                1,
            );
            let bin_at = 20 + json_len + 8;
            glb_chunks(json.trim_end().as_bytes(), Some(&ok[bin_at..]))
        }
        other => panic!("cases.toml: unknown GLB recipe `{other}`"),
    }
}

// ---------------------------------------------------------------------------------------

/// Runs one case; `Err` says how it failed its expectations.
fn run(case: &Case, work: &Path) -> Result<(), String> {
    let mesh_case = !case.file.starts_with("scene/");
    let source = match &case.generate {
        Some(recipe) => {
            let path = work.join(Path::new(&case.file).file_name().unwrap());
            std::fs::write(&path, generate(recipe)).unwrap();
            path
        }
        None => corpus().join(&case.file),
    };
    // Mesh cases: a one-mesh scene around the file (the corpus' empty scene + [[mesh]]).
    let (scene_path, wrapper_prefix) = if mesh_case {
        let base = std::fs::read_to_string(corpus().join("scene/empty_scene.toml")).unwrap();
        let text = format!(
            "{base}\n[[mesh]]\nfile = {:?}\n",
            source.display().to_string()
        );
        let line = text.lines().count();
        let stem = Path::new(&case.file).file_stem().unwrap().to_str().unwrap();
        let path = work.join(format!("{stem}.scene.toml"));
        std::fs::write(&path, &text).unwrap();
        let prefix = format!(
            "{}:{line}:8: mesh[0].file: cannot load mesh `{}`: ",
            path.display(),
            source.display()
        );
        (path, Some(prefix))
    } else {
        (source, None)
    };

    // What happened: Ok(warnings, triangles) or Err(message), or a panic.
    let outcome = catch_unwind(AssertUnwindSafe(
        || -> Result<(Vec<String>, usize), String> {
            if case.render {
                let request = RenderRequest {
                    out_dir: Some(work.join("out")),
                    tile_pixels: case.tile_pixels,
                    max_memory_mb: case.max_memory_mb,
                    ..Default::default()
                };
                match render_scene(gpu(), &scene_path, &request, &mut |_| {}) {
                    Ok(report) => Ok((report.warnings(), report.scene.geometry.triangles.len())),
                    Err(e) => Err(format!("{e:#}")),
                }
            } else {
                match load_scene(&scene_path) {
                    Ok(scene) => Ok((Vec::new(), scene.geometry.triangles.len())),
                    Err(e) => {
                        check_located(&e, &scene_path)?;
                        Err(e.to_string())
                    }
                }
            }
        },
    ))
    .map_err(|payload| {
        let what = payload
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        format!("PANICKED: {what}")
    })?;

    // `BAD_INPUTS_PRINT=1 cargo test --test bad_inputs -- --nocapture` shows what each
    // case says (for writing a new case's `expect`).
    if std::env::var_os("BAD_INPUTS_PRINT").is_some() {
        eprintln!("{}: {outcome:?}", case.file);
    }
    let missing = |text: &str| -> Vec<&String> {
        case.expect
            .iter()
            .filter(|f| !text.contains(f.as_str()))
            .collect()
    };
    match (case.outcome.as_str(), outcome) {
        ("error", Err(message)) => {
            if let Some(prefix) = &wrapper_prefix
                && !case.render
                && !message.starts_with(prefix.as_str())
            {
                return Err(format!(
                    "message does not start with `{prefix}`:\n  {message}"
                ));
            }
            let missing = missing(&message);
            if missing.is_empty() {
                Ok(())
            } else {
                Err(format!("message lacks {missing:?}:\n  {message}"))
            }
        }
        ("error", Ok((warnings, _))) => {
            Err(format!("loaded without error (warnings {warnings:?})"))
        }
        ("warning", Ok((warnings, _))) => {
            if warnings.iter().any(|w| missing(w).is_empty()) {
                Ok(())
            } else {
                Err(format!(
                    "no warning has all of {:?}: {warnings:?}",
                    case.expect
                ))
            }
        }
        ("ok", Ok((_, triangles))) => match case.triangles {
            Some(n) if n != triangles => Err(format!("{triangles} triangles, expected {n}")),
            _ => Ok(()),
        },
        (_, Err(message)) => Err(format!("failed: {message}")),
        (outcome, Ok(_)) => Err(format!("unexpected outcome {outcome}")),
    }
}

/// Every scene-file error names `file:line:col: field: ` (all but an unreadable file).
fn check_located(e: &SceneError, path: &Path) -> Result<(), String> {
    if matches!(e, SceneError::Read { .. }) {
        return Ok(());
    }
    let location = e.location().ok_or_else(|| format!("no location: {e}"))?;
    let field = e
        .field()
        .filter(|f| !f.is_empty())
        .ok_or_else(|| format!("no field: {e}"))?;
    let prefix = format!(
        "{}:{}:{}: {field}: ",
        path.display(),
        location.line,
        location.column
    );
    if e.to_string().starts_with(&prefix) {
        Ok(())
    } else {
        Err(format!("does not start with `{prefix}`: {e}"))
    }
}

#[test]
fn every_bad_input_gives_its_message_and_nothing_panics() {
    let cases = cases();
    let work = tempfile::tempdir().unwrap();
    let failures: Vec<String> = cases
        .iter()
        .filter_map(|case| {
            run(case, work.path())
                .err()
                .map(|e| format!("{}: {e}", case.file))
        })
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    // The issue asks for at least 30 distinct cases across scene TOML, glTF, GLB and OBJ.
    let count = |prefix: &str, ext: &str| {
        cases
            .iter()
            .filter(|c| c.file.starts_with(prefix) && c.file.ends_with(ext))
            .count()
    };
    assert!(count("scene/", ".toml") >= 30, "scene cases");
    assert!(count("mesh/", ".obj") >= 10, "OBJ cases");
    assert!(count("mesh/", ".gltf") >= 20, "glTF cases");
    assert!(count("glb/", ".glb") >= 10, "GLB cases");
}

#[test]
fn every_corpus_file_has_exactly_one_case() {
    let cases = cases();
    let listed: Vec<&str> = cases.iter().map(|c| c.file.as_str()).collect();
    let mut files = Vec::new();
    for dir in ["scene", "mesh"] {
        for entry in std::fs::read_dir(corpus().join(dir)).unwrap() {
            let name = entry.unwrap().file_name().into_string().unwrap();
            files.push(format!("{dir}/{name}"));
        }
    }
    for file in &files {
        let n = listed.iter().filter(|l| **l == file).count();
        assert_eq!(n, 1, "{file} is listed {n} times in cases.toml");
    }
    for c in &cases {
        assert!(
            c.generate.is_some() || files.contains(&c.file),
            "cases.toml lists {} but there is no such file",
            c.file
        );
        assert!(
            c.outcome == "ok" || !c.expect.is_empty(),
            "{}: a case with outcome {} needs `expect`",
            c.file,
            c.outcome
        );
    }
}
