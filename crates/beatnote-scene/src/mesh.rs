//! Mesh files to triangles: Wavefront OBJ (tobj) and glTF 2.0 (`.gltf` with external or
//! embedded base64 buffers, `.glb`).
//!
//! Positions are returned in f64 in the file's own frame, glTF node transforms applied,
//! and unfiltered: the scene loader applies the scene file's transform and drops
//! non-finite or degenerate triangles, so all of that happens once, in one place.
//! Draco-compressed glTF primitives are decoded (draco-core, pure Rust); meshopt and
//! remote URIs are refused before anything is read beyond the file itself: we never
//! touch the network.
//!
//! Malformed files are errors, never panics: every accessor range, stride and index type
//! is checked before the glTF reader sees it, OBJ errors are located to their line, only
//! regular files are read (not `/dev/zero` or a FIFO behind a URI or `mtllib`), and the
//! third-party parsers run under `catch_unwind` as a last line of defence.

use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};

use glam::{DMat4, DQuat, DVec3, DVec4};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::{Mode, Semantic};

/// Triangles of one mesh file, and the file's materials.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MeshData {
    /// In the file's frame (glTF: world space of its scene), possibly non-finite or degenerate.
    pub triangles: Vec<[DVec3; 3]>,
    /// Per triangle: its material, an index into `materials`; None where the glTF
    /// primitive or the OBJ group names none (or names one the `.mtl` does not have).
    pub triangle_materials: Vec<Option<u32>>,
    /// The file's materials, in file order (glTF `materials`, OBJ `newmtl`).
    pub materials: Vec<FileMaterial>,
    /// What the file has that is not rendered yet (textures, vertex normals, ...), each
    /// with what is rendered instead: warnings, never silently dropped.
    pub notes: Vec<String>,
    /// Triangles of glTF `alphaMode: MASK` primitives whose constant alpha
    /// (`baseColorFactor`'s) is under `alphaCutoff`: cut out, so not in `triangles`.
    pub cut_out_triangles: usize,
}

/// A material as the mesh file gives it, before the scene file's overrides.
#[derive(Debug, Clone, PartialEq)]
pub struct FileMaterial {
    /// The file's name for it (glTF `name`, else `material N`; OBJ `newmtl`), by which
    /// `[[mesh.materials]]` overrides it.
    pub name: String,
    /// Linear RGB base colour: glTF `baseColorFactor`, OBJ `Kd`; None when the file gives
    /// none (an OBJ material without `Kd`).
    pub base_color: Option<[f32; 3]>,
}

impl FileMaterial {
    /// The albedo its colour maps to by `mapping`, clamped to [0, 1]; None without a
    /// colour (or a non-finite one).
    pub fn albedo(&self, mapping: ColourToAlbedo) -> Option<f32> {
        let [r, g, b] = self.base_color?;
        let a = match mapping {
            ColourToAlbedo::Mean => (r + g + b) / 3.0,
            ColourToAlbedo::Luminance => 0.2126 * r + 0.7152 * g + 0.0722 * b,
            ColourToAlbedo::Red => r,
            ColourToAlbedo::Green => g,
            ColourToAlbedo::Blue => b,
            ColourToAlbedo::Max => r.max(g).max(b),
        };
        a.is_finite().then(|| a.clamp(0.0, 1.0))
    }
}

/// How a file's linear RGB base colour becomes the albedo at the sensor's (near-infrared)
/// wavelength, `[[mesh]] albedo_from`. No mapping is physically right; [`Self::Mean`] is
/// the default (docs/scene-format.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ColourToAlbedo {
    /// (R + G + B) / 3.
    #[default]
    Mean,
    /// Rec. 709 relative luminance: 0.2126 R + 0.7152 G + 0.0722 B.
    Luminance,
    /// The red channel, the nearest to the near infrared.
    Red,
    Green,
    Blue,
    /// The largest channel.
    Max,
}

impl ColourToAlbedo {
    /// Where an albedo mapped this way came from, for `beatnote materials`.
    pub fn source(self) -> &'static str {
        match self {
            Self::Mean => "the file's colour (mean of linear RGB)",
            Self::Luminance => "the file's colour (luminance of linear RGB)",
            Self::Red => "the file's colour (red channel)",
            Self::Green => "the file's colour (green channel)",
            Self::Blue => "the file's colour (blue channel)",
            Self::Max => "the file's colour (largest channel)",
        }
    }
}

/// Why a mesh file could not be loaded. Messages do not repeat the path: the scene error
/// wrapping this one names it.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("{0}")]
    Io(std::io::Error),
    #[error("unsupported mesh format {0}; use .obj, .gltf or .glb")]
    UnsupportedFormat(String),
    #[error("invalid OBJ: {0}")]
    Obj(tobj::LoadError),
    /// An OBJ error located to its line (1-based).
    #[error("invalid OBJ: line {line} (`{text}`): {message}")]
    ObjLine {
        line: usize,
        text: String,
        message: String,
    },
    #[error("{}", gltf_message(.0))]
    Gltf(gltf::Error),
    /// The GLB container (header or chunk lengths) is broken.
    #[error("invalid GLB: {0}")]
    Glb(String),
    /// A buffer could not be read or decoded.
    #[error("buffer {index} (`{uri}`): {message}")]
    Buffer {
        index: usize,
        uri: String,
        message: String,
    },
    #[error("the file uses the glTF extension `{extension}`, which is not supported: {hint}")]
    UnsupportedExtension {
        extension: String,
        hint: &'static str,
    },
    #[error(
        "the file references the remote URI `{uri}`; remote resources are never fetched: \
         download it and reference the local file"
    )]
    RemoteUri { uri: String },
    /// Well-formed but unusable content (primitive mode, attribute type, bad index, ...).
    #[error("{0}")]
    Unsupported(String),
    /// A third-party parser panicked on the file (caught): the file is malformed in a way
    /// no check above anticipated.
    #[error(
        "the {parser} parser crashed on this file ({message}); the file is malformed: \
         re-export it (and please report the file as a beatnote bug)"
    )]
    ParserPanic {
        parser: &'static str,
        message: String,
    },
}

/// Runs `f`, turning a panic inside it into [`MeshError::ParserPanic`].
fn guarded<T>(
    parser: &'static str,
    f: impl FnOnce() -> Result<T, MeshError>,
) -> Result<T, MeshError> {
    std::panic::catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|payload| {
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        Err(MeshError::ParserPanic { parser, message })
    })
}

/// Reads a whole file that must be a regular file (a device or FIFO would never end).
fn read_regular_file(path: &Path) -> Result<Vec<u8>, std::io::Error> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            if meta.is_dir() {
                "is a directory, not a mesh file"
            } else {
                "is not a regular file"
            },
        ));
    }
    std::fs::read(path)
}

fn gltf_message(error: &gltf::Error) -> String {
    match error {
        // Already says "invalid glTF: path: problem; ...".
        gltf::Error::Validation(_) => error.to_string().trim_end_matches(';').to_owned(),
        _ => format!("invalid glTF: {error}"),
    }
}

/// Loads the triangles of an `.obj`, `.gltf` or `.glb` file (by extension, any case).
pub fn load_mesh(path: &Path) -> Result<MeshData, MeshError> {
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let format = match extension.as_deref() {
        Some("obj") => MeshFormat::Obj,
        Some("gltf") => MeshFormat::Gltf,
        Some("glb") => MeshFormat::Glb,
        Some(other) => return Err(MeshError::UnsupportedFormat(format!("`.{other}`"))),
        None => return Err(MeshError::UnsupportedFormat("(no file extension)".into())),
    };
    // Read here (not by the parsers) so a missing file reports the OS error.
    let bytes = read_regular_file(path).map_err(MeshError::Io)?;
    parse_mesh(&bytes, format, path.parent().unwrap_or(Path::new("")))
}

/// How [`parse_mesh`] reads its bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFormat {
    /// Wavefront OBJ text.
    Obj,
    /// glTF 2.0 JSON (`.gltf`; a binary glTF is recognised by its magic too).
    Gltf,
    /// Binary glTF 2.0 (`.glb`): the container (header, chunk lengths) is checked first,
    /// so a truncated or foreign file says so rather than failing as JSON.
    Glb,
}

/// The triangles of a mesh file's contents; external files it names (`.mtl`, glTF
/// buffers) are resolved against `dir`. What [`load_mesh`] does after reading the file
/// (and what the fuzz targets drive).
pub fn parse_mesh(bytes: &[u8], format: MeshFormat, dir: &Path) -> Result<MeshData, MeshError> {
    match format {
        MeshFormat::Obj => guarded("OBJ (tobj)", || load_obj(bytes, dir)),
        MeshFormat::Gltf => guarded("glTF", || load_gltf(bytes, dir)),
        MeshFormat::Glb => {
            check_glb_container(bytes)?;
            guarded("glTF", || load_gltf(bytes, dir))
        }
    }
}

/// The GLB container around the JSON and BIN chunks: 12-byte header (`glTF`, version 2,
/// total length), then chunks of (length, type, data). Only the lengths and types are
/// checked here; the contents are the glTF parser's. A `.glb` that is JSON text is let
/// through (the parser reads both).
fn check_glb_container(bytes: &[u8]) -> Result<(), MeshError> {
    let bad = |message: String| Err(MeshError::Glb(message));
    if bytes.first() == Some(&b'{') {
        return Ok(());
    }
    let u32_at = |at: usize| {
        bytes
            .get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    };
    if bytes.len() < 12 {
        return bad(format!(
            "the file is {} bytes, shorter than the 12-byte GLB header (empty or truncated)",
            bytes.len()
        ));
    }
    if &bytes[..4] != b"glTF" {
        return bad(format!(
            "the file does not start with the GLB magic `glTF` (it starts with {:?}); is it \
             another format renamed to .glb?",
            String::from_utf8_lossy(&bytes[..4])
        ));
    }
    let version = u32_at(4).unwrap_or(0);
    if version != 2 {
        return bad(format!(
            "container version {version}; only GLB version 2 is read"
        ));
    }
    let declared = u32_at(8).unwrap_or(0);
    if declared != bytes.len() {
        return bad(format!(
            "the header says the file is {declared} bytes, but it is {} bytes ({})",
            bytes.len(),
            if declared > bytes.len() {
                "truncated"
            } else {
                "trailing data"
            }
        ));
    }
    let mut at = 12;
    let mut index = 0;
    while at < bytes.len() {
        let (Some(length), Some(kind)) = (u32_at(at), bytes.get(at + 4..at + 8)) else {
            return bad(format!(
                "chunk {index} at byte {at} has no complete 8-byte header"
            ));
        };
        let kind = String::from_utf8_lossy(kind)
            .trim_end_matches('\0')
            .to_owned();
        if index == 0 && kind != "JSON" {
            return bad(format!("the first chunk is `{kind}`, not `JSON`"));
        }
        let end = at + 8 + length;
        if end > bytes.len() {
            return bad(format!(
                "chunk {index} (`{kind}`) claims {length} bytes, past the end of the file \
                 ({} bytes after its header)",
                bytes.len() - at - 8
            ));
        }
        at = end;
        index += 1;
    }
    if index == 0 {
        return bad("the file has no JSON chunk".into());
    }
    Ok(())
}

fn load_obj(bytes: &[u8], dir: &Path) -> Result<MeshData, MeshError> {
    let text = String::from_utf8(bytes.to_vec()).map_err(|e| {
        let valid = e.utf8_error().valid_up_to();
        let before = &e.as_bytes()[..valid];
        let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
        let start = before
            .iter()
            .rposition(|&b| b == b'\n')
            .map_or(0, |i| i + 1);
        MeshError::ObjLine {
            line,
            text: excerpt(&String::from_utf8_lossy(&before[start..])),
            message: format!(
                "byte 0x{:02x} is not UTF-8 text (is this a binary file?)",
                e.as_bytes()[valid]
            ),
        }
    })?;
    // Texture coordinates and normals are never used: blank their lines (keeping the line
    // count) so tobj never indexes them (its unchecked `vt * 2 + 1` overflows on index 0).
    let geometry: String = text
        .split_inclusive('\n')
        .map(|line| match line.split_whitespace().next() {
            Some("vt" | "vn") => "#\n",
            _ => line,
        })
        .collect();
    let options = tobj::LoadOptions {
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    // A missing or broken .mtl only costs the default albedo: tobj keeps parsing and
    // reports it in the materials result, which we then treat as "no material".
    let (models, materials) = tobj::load_obj_buf(&mut geometry.as_bytes(), &options, |mtl| {
        let mtl = dir.join(mtl);
        if !mtl.is_file() {
            return Err(tobj::LoadError::OpenFileFailed);
        }
        tobj::load_mtl(mtl)
    })
    .map_err(|e| locate_obj_error(&text, &e).unwrap_or(MeshError::Obj(e)))?;

    // A missing or broken .mtl leaves the groups without materials (tobj's warning).
    let mut notes = Vec::new();
    let materials = materials.unwrap_or_default();
    let textured: Vec<String> = (materials.iter())
        .filter(|m| m.diffuse_texture.is_some() || m.dissolve_texture.is_some())
        .map(|m| format!("`{}`", m.name))
        .collect();
    if !textured.is_empty() {
        notes.push(format!(
            "material(s) {} have texture maps (map_Kd, map_d), which are not read yet: each \
             renders with its Kd",
            textured.join(", ")
        ));
    }
    if text
        .lines()
        .any(|l| l.split_whitespace().next() == Some("vn"))
    {
        notes.push(
            "the file has vertex normals (vn), which are not read yet: surfaces are flat-shaded"
                .to_owned(),
        );
    }
    let materials: Vec<FileMaterial> = materials
        .into_iter()
        .map(|m| FileMaterial {
            name: m.name,
            base_color: m.diffuse,
        })
        .collect();
    let mut triangles = Vec::new();
    let mut triangle_materials = Vec::new();
    for model in &models {
        let mesh = &model.mesh;
        let material = (mesh.material_id)
            .filter(|&m| m < materials.len())
            .map(|m| m as u32);
        let vertex = |i: u32| {
            let i = i as usize * 3;
            mesh.positions
                .get(i..i + 3)
                .map(|p| DVec3::new(p[0].into(), p[1].into(), p[2].into()))
                .ok_or_else(|| {
                    MeshError::Unsupported(format!(
                        "object `{}`: vertex index {} out of range",
                        model.name,
                        i / 3
                    ))
                })
        };
        for tri in mesh.indices.chunks_exact(3) {
            triangles.push([vertex(tri[0])?, vertex(tri[1])?, vertex(tri[2])?]);
            triangle_materials.push(material);
        }
    }
    Ok(MeshData {
        triangles,
        triangle_materials,
        materials,
        notes,
        cut_out_triangles: 0,
    })
}

/// At most 60 characters of an OBJ line, for messages.
fn excerpt(line: &str) -> String {
    let line = line.trim();
    match line.char_indices().nth(60) {
        Some((i, _)) => format!("{}…", &line[..i]),
        None => line.to_owned(),
    }
}

/// The line of `text` that made tobj fail with `error`, and what is wrong with it: tobj's
/// errors carry no position, so the file is scanned again with tobj's own rules.
fn locate_obj_error(text: &str, error: &tobj::LoadError) -> Option<MeshError> {
    use tobj::LoadError as E;
    let total_vertices = text
        .lines()
        .filter(|l| l.split_whitespace().next() == Some("v"))
        .count();
    let mut vertices = 0usize;
    for (number, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let at = |message: String| {
            Some(MeshError::ObjLine {
                line: number + 1,
                text: excerpt(line),
                message,
            })
        };
        match words.next() {
            Some("v") => {
                vertices += 1;
                let values: Vec<&str> = words.collect();
                let bad = values.iter().take(3).find(|w| w.parse::<f32>().is_err());
                if matches!(error, E::PositionParseError) {
                    if let Some(bad) = bad {
                        return at(format!(
                            "`{bad}` is not a number; a vertex is `v x y z` (optionally w, or r g b)"
                        ));
                    }
                    if values.len() < 3 {
                        return at(format!(
                            "a vertex needs three coordinates `v x y z`, this one has {}",
                            values.len()
                        ));
                    }
                    if values.len() == 4 && values[3].parse::<f32>().is_err() {
                        return at(format!("the weight w `{}` is not a number", values[3]));
                    }
                }
                if matches!(error, E::ScalingByZeroError)
                    && values.len() == 4
                    && values[3].parse::<f32>() == Ok(0.0)
                {
                    return at("the vertex weight w is 0 (x/w, y/w, z/w are undefined)".into());
                }
                if matches!(error, E::ColorParseError) && (values.len() == 5 || values.len() > 6) {
                    return at(format!(
                        "{} values: a vertex is `v x y z`, `v x y z w` or `v x y z r g b`",
                        values.len()
                    ));
                }
            }
            Some("f" | "l") => {
                for word in words {
                    let parts: Vec<&str> = word.split('/').collect();
                    let syntax_ok = parts.len() <= 3
                        && parts
                            .iter()
                            .all(|p| p.is_empty() || p.parse::<isize>().is_ok());
                    if !syntax_ok {
                        if matches!(error, E::FaceParseError) {
                            return at(format!(
                                "`{word}` is not a vertex reference (`v`, `v/vt`, `v//vn` or \
                                 `v/vt/vn`, 1-based indices)"
                            ));
                        }
                        continue;
                    }
                    if !matches!(error, E::FaceVertexOutOfBounds) {
                        continue;
                    }
                    let Ok(index) = parts[0].parse::<i64>() else {
                        return at(format!("`{word}` has no vertex index"));
                    };
                    let problem = if index == 0 {
                        Some(
                            ": OBJ indices start at 1 (negative ones count back from the last \
                             vertex)"
                                .to_owned(),
                        )
                    } else if index < 0 && index.unsigned_abs() > vertices as u64 {
                        Some(format!(
                            " counts back past the first vertex ({vertices} defined before this line)"
                        ))
                    } else if index > 0 && index as u64 > total_vertices as u64 {
                        Some(format!(
                            " is out of range: the file has {total_vertices} vertices"
                        ))
                    } else {
                        None
                    };
                    if let Some(problem) = problem {
                        return at(format!("vertex index {index}{problem}"));
                    }
                }
            }
            _ => {}
        }
    }
    None
}

/// Extensions whose geometry we cannot decode.
const COMPRESSION_EXTENSIONS: [&str; 2] = ["EXT_meshopt_compression", "KHR_meshopt_compression"];

/// Draco-compressed primitives: decoded ([`draco_triangles`]).
const DRACO: &str = "KHR_draco_mesh_compression";

/// Refusals checked on the raw JSON, before validation and before any buffer is read.
fn check_supported(root: &gltf::json::Root) -> Result<(), MeshError> {
    let major = |v: &str| v.split('.').next().map(str::trim).map(str::to_owned);
    let version = &root.asset.version;
    let min_version = root.asset.min_version.as_deref();
    if major(version).as_deref() != Some("2")
        || min_version.is_some_and(|v| major(v).as_deref() != Some("2"))
    {
        return Err(MeshError::Unsupported(format!(
            "asset.version is \"{version}\"{}; only glTF 2.x is read: convert the file to glTF 2.0 \
             (e.g. re-export it from Blender)",
            min_version.map_or(String::new(), |m| format!(" (minVersion \"{m}\")"))
        )));
    }
    for extension in root.extensions_required.iter().chain(&root.extensions_used) {
        if COMPRESSION_EXTENSIONS.contains(&extension.as_str()) {
            return Err(MeshError::UnsupportedExtension {
                extension: extension.clone(),
                hint: "meshopt-compressed geometry is not decoded (Draco is); re-export the \
                       file without meshopt compression",
            });
        }
    }
    for extension in &root.extensions_required {
        if extension != DRACO
            && !gltf::json::extensions::ENABLED_EXTENSIONS.contains(&extension.as_str())
        {
            return Err(MeshError::UnsupportedExtension {
                extension: extension.clone(),
                hint: "it is listed in extensionsRequired; re-export the file without it",
            });
        }
    }
    // gltf-json's own validation indexes the POSITION accessor unchecked (and panics on a
    // dangling index): check every primitive's accessor indices first.
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let attributes = primitive
                .attributes
                .values()
                .map(|i| ("attributes", i.value()));
            let indices = primitive.indices.iter().map(|i| ("indices", i.value()));
            for (what, index) in attributes.chain(indices) {
                if index >= root.accessors.len() {
                    return Err(MeshError::Unsupported(format!(
                        "meshes[{m}].primitives[{p}].{what}: accessor {index} does not exist \
                         (the file has {} accessors)",
                        root.accessors.len()
                    )));
                }
            }
        }
    }
    let uris = root.buffers.iter().filter_map(|b| b.uri.as_deref());
    let uris = uris.chain(root.images.iter().filter_map(|i| i.uri.as_deref()));
    for uri in uris {
        let lower = uri.get(..8).unwrap_or(uri).to_ascii_lowercase();
        if lower.starts_with("http://") || lower.starts_with("https://") {
            return Err(MeshError::RemoteUri {
                uri: uri.to_owned(),
            });
        }
    }
    Ok(())
}

/// A node's local transform in f64 (the quaternion is renormalised in f64).
fn local_transform(node: &gltf::Node) -> Result<DMat4, MeshError> {
    Ok(match node.transform() {
        gltf::scene::Transform::Matrix { matrix } => {
            // Column-major: the bottom row is element 3 of every column.
            let bottom = matrix.map(|column| column[3]);
            if bottom != [0.0, 0.0, 0.0, 1.0] {
                return Err(MeshError::Unsupported(format!(
                    "node {}: matrix has bottom row {bottom:?}; a glTF node matrix is an affine \
                     transform with bottom row [0, 0, 0, 1]",
                    node.index()
                )));
            }
            DMat4::from_cols_array_2d(&matrix.map(|column| column.map(f64::from)))
        }
        gltf::scene::Transform::Decomposed {
            translation,
            rotation,
            scale,
        } => {
            let rotation = DVec4::from_array(rotation.map(f64::from))
                .try_normalize()
                .map(DQuat::from_vec4)
                .ok_or_else(|| {
                    MeshError::Unsupported(format!(
                        "node {}: rotation {rotation:?} is not a valid quaternion",
                        node.index()
                    ))
                })?;
            DMat4::from_scale_rotation_translation(
                DVec3::from_array(scale.map(f64::from)),
                rotation,
                DVec3::from_array(translation.map(f64::from)),
            )
        }
    })
}

fn load_gltf(bytes: &[u8], dir: &Path) -> Result<MeshData, MeshError> {
    let gltf::Gltf { document, blob } =
        gltf::Gltf::from_slice_without_validation(bytes).map_err(MeshError::Gltf)?;
    check_supported(document.as_json())?;
    let mut json = document.into_json();
    prepare_draco(&mut json);
    let document = gltf::Document::from_json(json).map_err(MeshError::Gltf)?;
    let buffers = read_buffers(&document, Some(dir), blob)?;

    let roots: Vec<gltf::Node> = match document.default_scene() {
        Some(scene) => scene.nodes().collect(),
        None => document.scenes().flat_map(|s| s.nodes()).collect(),
    };
    // Depth-first in file order; a depth beyond the node count can only be a cycle.
    let max_depth = document.nodes().len();
    let mut stack: Vec<_> = roots
        .into_iter()
        .rev()
        .map(|n| (n, DMat4::IDENTITY, 0))
        .collect();
    let mut triangles = Vec::new();
    let mut triangle_materials = Vec::new();
    let mut cut_out_triangles = 0;
    while let Some((node, parent, depth)) = stack.pop() {
        if depth > max_depth {
            return Err(MeshError::Unsupported(format!(
                "node {}: the node hierarchy contains a cycle",
                node.index()
            )));
        }
        let world = parent * local_transform(&node)?;
        if let Some(mesh) = node.mesh() {
            let before = triangles.len();
            append_mesh(
                &document,
                &mesh,
                &world,
                &buffers,
                &mut triangles,
                &mut triangle_materials,
            )?;
            cut_out_triangles +=
                cut_out(&document, &mut triangles, &mut triangle_materials, before);
        }
        let children: Vec<_> = node.children().collect();
        stack.extend(children.into_iter().rev().map(|c| (c, world, depth + 1)));
    }

    let materials = document
        .materials()
        .map(|m| {
            let [r, g, b, _] = m.pbr_metallic_roughness().base_color_factor();
            FileMaterial {
                name: match (m.name(), m.index()) {
                    (Some(name), _) => name.to_owned(),
                    (None, Some(i)) => format!("material {i}"),
                    (None, None) => "default".to_owned(),
                },
                base_color: Some([r, g, b]),
            }
        })
        .collect();
    let has_normals =
        (document.meshes()).any(|m| m.primitives().any(|p| p.get(&Semantic::Normals).is_some()));
    Ok(MeshData {
        triangles,
        triangle_materials,
        materials,
        notes: gltf_notes(&document, has_normals),
        cut_out_triangles,
    })
}

/// Lets gltf's validation accept Draco primitives, which we decode ourselves: their
/// accessors carry no `bufferView` (the data is in the Draco stream), so each is pointed
/// at the primitive's Draco buffer view (never read through it), and the extension is
/// taken off `extensionsRequired` (gltf does not know it; [`draco_triangles`] does).
fn prepare_draco(root: &mut gltf::json::Root) {
    root.extensions_required.retain(|e| e != DRACO);
    let mut pointed = Vec::new();
    for primitive in root.meshes.iter().flat_map(|m| &m.primitives) {
        let view = (primitive.extensions.as_ref())
            .and_then(|e| e.others.get(DRACO))
            .and_then(|d| d.get("bufferView"))
            .and_then(gltf::json::Value::as_u64);
        let Some(view) = view else { continue };
        let accessors = (primitive.attributes.values())
            .chain(&primitive.indices)
            .map(|a| a.value());
        pointed.extend(accessors.map(|a| (a, view as u32)));
    }
    for (a, view) in pointed {
        if let Some(accessor) = root.accessors.get_mut(a) {
            if accessor.buffer_view.is_none() && (view as usize) < root.buffer_views.len() {
                accessor.buffer_view = Some(gltf::json::Index::new(view));
            }
        }
    }
}

/// The triangles of a `KHR_draco_mesh_compression` primitive (its `extension` object):
/// the Draco bitstream in its buffer view decoded (draco-core, pure Rust), the POSITION
/// attribute's values as stored (the file's own quantisation, if any, is its geometry),
/// placed by `world`.
fn draco_triangles(
    extension: &gltf::json::Value,
    document: &gltf::Document,
    buffers: &[gltf::buffer::Data],
    world: &DMat4,
) -> Result<Vec<[DVec3; 3]>, String> {
    let index = |v: Option<&gltf::json::Value>, what: &str| {
        v.and_then(gltf::json::Value::as_u64)
            .ok_or_else(|| format!("{DRACO}: {what} is missing or not an index"))
    };
    let view = index(extension.get("bufferView"), "bufferView")? as usize;
    let position = index(
        extension.get("attributes").and_then(|a| a.get("POSITION")),
        "attributes.POSITION",
    )?;
    let view = (document.views().nth(view))
        .ok_or_else(|| format!("{DRACO}: bufferView {view} does not exist"))?;
    let bytes = (buffers.get(view.buffer().index()))
        .and_then(|b| {
            b.0.get(view.offset()..view.offset().checked_add(view.length())?)
        })
        .ok_or_else(|| {
            format!(
                "{DRACO}: bufferView {} lies outside its buffer",
                view.index()
            )
        })?;
    let mut mesh = draco_core::Mesh::new();
    (draco_core::MeshDecoder::new())
        .decode(&mut draco_core::DecoderBuffer::new(bytes), &mut mesh)
        .map_err(|e| {
            format!("{DRACO}: the Draco data does not decode ({e}): the file is corrupt")
        })?;
    let attribute = (mesh.attribute_by_unique_id(position as u32)).ok_or_else(|| {
        format!("{DRACO}: the Draco data has no attribute {position} (attributes.POSITION)")
    })?;
    if attribute.num_components() != 3 {
        return Err(format!(
            "{DRACO}: POSITION has {} components; it must have 3",
            attribute.num_components()
        ));
    }
    let points = mesh.num_points();
    let xyz = attribute.read_f32s(points, 3);
    let vertex = |p: draco_core::PointIndex| {
        let i = p.0 as usize;
        (i < points)
            .then(|| {
                let v = DVec3::new(
                    xyz[3 * i].into(),
                    xyz[3 * i + 1].into(),
                    xyz[3 * i + 2].into(),
                );
                world.transform_point3(v)
            })
            .ok_or_else(|| format!("{DRACO}: a face names point {i} of {points}"))
    };
    (mesh.faces().iter())
        .map(|f| Ok([vertex(f[0])?, vertex(f[1])?, vertex(f[2])?]))
        .collect()
}

/// Drops the triangles from `from` on whose material is `alphaMode: MASK` with a constant
/// alpha (no base colour texture) under its cutoff: exactly what the glTF specification
/// renders for them (nothing). Returns how many were dropped.
fn cut_out(
    document: &gltf::Document,
    triangles: &mut Vec<[DVec3; 3]>,
    materials: &mut Vec<Option<u32>>,
    from: usize,
) -> usize {
    let cut: Vec<bool> = (document.materials())
        .map(|m| {
            let pbr = m.pbr_metallic_roughness();
            m.alpha_mode() == gltf::material::AlphaMode::Mask
                && pbr.base_color_texture().is_none()
                && pbr.base_color_factor()[3] < m.alpha_cutoff().unwrap_or(0.5)
        })
        .collect();
    let before = triangles.len();
    let (kept, kept_materials): (Vec<_>, Vec<_>) = (triangles.drain(from..))
        .zip(materials.drain(from..))
        .filter(|(_, m)| !m.is_some_and(|m| cut[m as usize]))
        .unzip();
    triangles.extend(kept);
    materials.extend(kept_materials);
    before - triangles.len()
}

/// What a glTF file has that is not rendered yet, and what renders instead.
fn gltf_notes(document: &gltf::Document, has_normals: bool) -> Vec<String> {
    use gltf::material::AlphaMode;
    let names = |f: &dyn Fn(&gltf::Material) -> bool| -> Vec<String> {
        (document.materials())
            .filter(|m| f(m))
            .map(|m| match (m.name(), m.index()) {
                (Some(n), _) => format!("`{n}`"),
                (None, Some(i)) => format!("`material {i}`"),
                (None, None) => "the default material".to_owned(),
            })
            .collect()
    };
    let mut notes = Vec::new();
    let mut say = |what: Vec<String>, message: &str| {
        if !what.is_empty() {
            notes.push(format!("material(s) {} {message}", what.join(", ")));
        }
    };
    say(
        names(&|m| {
            let pbr = m.pbr_metallic_roughness();
            pbr.base_color_texture().is_some()
                || pbr.metallic_roughness_texture().is_some()
                || m.normal_texture().is_some()
                || m.emissive_texture().is_some()
        }),
        "have textures, which are not read yet: each renders with its baseColorFactor \
         (give a measured albedo in [[mesh.materials]])",
    );
    say(
        names(&|m| m.pbr_metallic_roughness().metallic_factor() > 0.0),
        "are metallic (metallicFactor > 0; glTF's default is 1): the metallic-roughness BRDF \
         is not rendered yet, they render with the [[mesh]] entry's material kind",
    );
    say(
        names(&|m| m.emissive_factor().iter().any(|&e| e > 0.0)),
        "emit (emissiveFactor), which is not read: set emission_w_m2_sr in [[mesh.materials]]",
    );
    say(
        names(&|m| m.alpha_mode() == AlphaMode::Blend),
        "are alphaMode BLEND, rendered opaque",
    );
    say(
        names(&|m| {
            m.alpha_mode() == AlphaMode::Mask
                && m.pbr_metallic_roughness().base_color_texture().is_some()
        }),
        "are alphaMode MASK with a texture, which is not read yet: rendered opaque",
    );
    if has_normals {
        notes.push(
            "the file has vertex normals (NORMAL), which are not read yet: surfaces are \
             flat-shaded"
                .to_owned(),
        );
    }
    notes
}

/// `gltf::import_buffers`, one buffer at a time so an error names the buffer and its URI.
/// Buffers only: images are never needed, so they are never decoded.
fn read_buffers(
    document: &gltf::Document,
    base: Option<&Path>,
    mut blob: Option<Vec<u8>>,
) -> Result<Vec<gltf::buffer::Data>, MeshError> {
    document
        .buffers()
        .map(|buffer| {
            let error = |message: String| MeshError::Buffer {
                index: buffer.index(),
                uri: match buffer.source() {
                    gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => "data:…".into(),
                    gltf::buffer::Source::Uri(uri) => uri.to_owned(),
                    gltf::buffer::Source::Bin => "GLB BIN chunk".into(),
                },
                message,
            };
            let data = match buffer.source() {
                // External files are resolved and read here: gltf's own reader panics on
                // bad percent-encoding and would read a device or FIFO forever.
                gltf::buffer::Source::Uri(uri) if !uri.starts_with("data:") => {
                    let path = resolve_uri(base, uri).map_err(&error)?;
                    let mut bytes = read_regular_file(&path)
                        .map_err(|e| error(format!("{}: {e}", path.display())))?;
                    while !bytes.len().is_multiple_of(4) {
                        bytes.push(0);
                    }
                    gltf::buffer::Data(bytes)
                }
                source => gltf::buffer::Data::from_source_and_blob(source, base, &mut blob)
                    .map_err(|e| match e {
                        gltf::Error::Base64(e) => error(format!("the data: URI is not valid base64 ({e})")),
                        gltf::Error::MissingBlob => error(
                            "the buffer has no uri, so it is the GLB BIN chunk, but the file has none"
                                .into(),
                        ),
                        e => error(e.to_string()),
                    })?,
            };
            if data.len() < buffer.length() {
                return Err(error(format!(
                    "{} bytes, but the file declares byteLength {}",
                    data.len(),
                    buffer.length()
                )));
            }
            Ok(data)
        })
        .collect()
}

/// The file an external (non-`data:`) URI names: `file:` URIs as they are, relative
/// references percent-decoded against `base`. Other schemes are refused.
fn resolve_uri(base: Option<&Path>, uri: &str) -> Result<PathBuf, String> {
    if let Some(rest) = uri
        .strip_prefix("file://")
        .or_else(|| uri.strip_prefix("file:"))
    {
        return Ok(PathBuf::from(rest));
    }
    if uri.contains(':') {
        return Err(
            "unsupported URI scheme: only relative paths, file: and data: URIs are read".into(),
        );
    }
    let mut bytes = Vec::with_capacity(uri.len());
    let mut rest = uri.as_bytes();
    while let Some((&b, tail)) = rest.split_first() {
        let hex = |c: u8| (c as char).to_digit(16);
        match tail {
            [h, l, tail @ ..] if b == b'%' && hex(*h).is_some() && hex(*l).is_some() => {
                bytes.push((hex(*h).unwrap_or(0) * 16 + hex(*l).unwrap_or(0)) as u8);
                rest = tail;
            }
            _ => {
                bytes.push(b);
                rest = tail;
            }
        }
    }
    let decoded = String::from_utf8(bytes)
        .map_err(|_| "the percent-decoded URI is not UTF-8; fix its %xx escapes".to_owned())?;
    Ok(base.unwrap_or(Path::new("")).join(decoded))
}

/// Checks that `count` elements of `size` bytes at `offset` of `view` (every `stride`
/// bytes, default `size`) lie inside the view, and the view inside its buffer, so the
/// reader never slices out of range. `what` names the data in messages.
fn check_range(
    what: &str,
    view: &gltf::buffer::View,
    offset: usize,
    count: usize,
    size: usize,
    buffers: &[gltf::buffer::Data],
) -> Result<(), String> {
    let buffer_len = buffers.get(view.buffer().index()).map_or(0, |d| d.len());
    let view_end = view.offset().checked_add(view.length());
    if view_end.is_none_or(|end| end > buffer_len) {
        return Err(format!(
            "{what}: bufferView {} (bytes {}..+{}) runs past the end of buffer {} ({buffer_len} bytes)",
            view.index(),
            view.offset(),
            view.length(),
            view.buffer().index()
        ));
    }
    let stride = view.stride().unwrap_or(size);
    if stride < size {
        return Err(format!(
            "{what}: bufferView {} has byteStride {stride}, less than one element ({size} bytes)",
            view.index()
        ));
    }
    let need = count
        .checked_sub(1)
        .and_then(|n| n.checked_mul(stride))
        .and_then(|n| n.checked_add(size))
        .and_then(|n| n.checked_add(offset));
    match need {
        Some(need) if need <= view.length() => Ok(()),
        _ => Err(format!(
            "{what}: {count} elements of {size} bytes (stride {stride}) from byte {offset} do not fit \
             in bufferView {} ({} bytes); fix the accessor's count or byteOffset",
            view.index(),
            view.length()
        )),
    }
}

/// Every byte range `accessor` (and its sparse part) reads, checked (see [`check_range`]).
fn check_accessor(
    what: &str,
    accessor: &gltf::Accessor,
    buffers: &[gltf::buffer::Data],
) -> Result<(), String> {
    let what = format!("{what} (accessor {})", accessor.index());
    let size = accessor.size();
    if let Some(view) = accessor.view() {
        check_range(
            &what,
            &view,
            accessor.offset(),
            accessor.count(),
            size,
            buffers,
        )?;
    }
    if let Some(sparse) = accessor.sparse() {
        let count = sparse.count();
        if count == 0 || count > accessor.count() {
            return Err(format!(
                "{what}: sparse.count is {count}; it must be in 1..={}",
                accessor.count()
            ));
        }
        let indices = sparse.indices();
        check_range(
            &format!("{what} sparse indices"),
            &indices.view(),
            indices.offset(),
            count,
            indices.index_type().size(),
            buffers,
        )?;
        let values = sparse.values();
        check_range(
            &format!("{what} sparse values"),
            &values.view(),
            values.offset(),
            count,
            size,
            buffers,
        )?;
    }
    Ok(())
}

fn append_mesh(
    document: &gltf::Document,
    mesh: &gltf::Mesh,
    world: &DMat4,
    buffers: &[gltf::buffer::Data],
    triangles: &mut Vec<[DVec3; 3]>,
    triangle_materials: &mut Vec<Option<u32>>,
) -> Result<(), MeshError> {
    let mesh_name = match mesh.name() {
        Some(name) => format!("mesh {} (`{name}`)", mesh.index()),
        None => format!("mesh {}", mesh.index()),
    };
    for primitive in mesh.primitives() {
        let what = format!("{mesh_name} primitive {}", primitive.index());
        let unsupported = |message: String| MeshError::Unsupported(format!("{what}: {message}"));
        let mode = primitive.mode();
        if mode != Mode::Triangles {
            return Err(unsupported(format!(
                "primitive mode {mode:?} ({}) is not supported; only Triangles (4) is",
                mode.as_gl_enum()
            )));
        }
        if let Some(draco) = primitive.extension_value(DRACO) {
            let decoded = draco_triangles(draco, document, buffers, world).map_err(&unsupported)?;
            let material = primitive.material().index().map(|m| m as u32);
            triangle_materials.extend(std::iter::repeat_n(material, decoded.len()));
            triangles.extend(decoded);
            continue;
        }
        let Some(accessor) = primitive.get(&Semantic::Positions) else {
            return Err(unsupported("has no POSITION attribute".into()));
        };
        if accessor.data_type() != DataType::F32 || accessor.dimensions() != Dimensions::Vec3 {
            return Err(unsupported(format!(
                "POSITION is {:?} {:?}; only float VEC3 is supported (no quantized positions)",
                accessor.data_type(),
                accessor.dimensions()
            )));
        }
        if accessor.count() == 0 {
            continue;
        }
        check_accessor("POSITION", &accessor, buffers).map_err(&unsupported)?;
        if let Some(indices) = primitive.indices() {
            let unsigned = matches!(
                indices.data_type(),
                DataType::U8 | DataType::U16 | DataType::U32
            );
            if !unsigned || indices.dimensions() != Dimensions::Scalar {
                return Err(unsupported(format!(
                    "indices (accessor {}) are {:?} {:?}; indices must be unsigned integer SCALARs",
                    indices.index(),
                    indices.data_type(),
                    indices.dimensions()
                )));
            }
            if indices.count() == 0 {
                continue;
            }
            check_accessor("indices", &indices, buffers).map_err(&unsupported)?;
        }
        let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
        let positions: Vec<DVec3> = reader
            .read_positions()
            .ok_or_else(|| unsupported("POSITION has no data".into()))?
            .map(|p| world.transform_point3(DVec3::from_array(p.map(f64::from))))
            .collect();
        let indices: Vec<u32> = match reader.read_indices() {
            Some(indices) => indices.into_u32().collect(),
            None if primitive.indices().is_some() => {
                return Err(unsupported("indices have no data".into()));
            }
            None => (0..positions.len() as u32).collect(),
        };
        if !indices.len().is_multiple_of(3) {
            return Err(unsupported(format!(
                "{} indices are not a whole number of triangles",
                indices.len()
            )));
        }
        let vertex = |i: u32| {
            positions.get(i as usize).copied().ok_or_else(|| {
                unsupported(format!(
                    "index {i} is out of range ({} vertices)",
                    positions.len()
                ))
            })
        };
        let material = primitive.material().index().map(|m| m as u32);
        for tri in indices.chunks_exact(3) {
            triangles.push([vertex(tri[0])?, vertex(tri[1])?, vertex(tri[2])?]);
            triangle_materials.push(material);
        }
    }
    Ok(())
}
