//! Mesh files to triangles: Wavefront OBJ (tobj) and glTF 2.0 (`.gltf` with external or
//! embedded base64 buffers, `.glb`).
//!
//! Positions are returned in f64 in the file's own frame, glTF node transforms applied,
//! and unfiltered: the scene loader applies the scene file's transform and drops
//! non-finite or degenerate triangles, so all of that happens once, in one place.
//! Compressed glTF (Draco, meshopt) and remote URIs are refused before anything is read
//! beyond the file itself: we never decode lossy geometry or touch the network.

use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use glam::{DMat4, DQuat, DVec3, DVec4};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::{Mode, Semantic};

/// Triangles of one mesh file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MeshData {
    /// In the file's frame (glTF: world space of its scene), possibly non-finite or degenerate.
    pub triangles: Vec<[DVec3; 3]>,
    /// Albedo suggested by the file's first material (mean of glTF `baseColorFactor` RGB
    /// or OBJ `Kd`), clamped to [0, 1]; `None` when the file has no such material.
    pub albedo: Option<f32>,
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
    #[error("{}", gltf_message(.0))]
    Gltf(gltf::Error),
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
    match extension.as_deref() {
        Some("obj") => load_obj(path),
        Some("gltf" | "glb") => load_gltf(path),
        Some(other) => Err(MeshError::UnsupportedFormat(format!("`.{other}`"))),
        None => Err(MeshError::UnsupportedFormat("(no file extension)".into())),
    }
}

fn mean_rgb(rgb: [f32; 3]) -> Option<f32> {
    let mean = (rgb[0] + rgb[1] + rgb[2]) / 3.0;
    mean.is_finite().then(|| mean.clamp(0.0, 1.0))
}

fn load_obj(path: &Path) -> Result<MeshData, MeshError> {
    // Opened here (not by tobj) so a missing file reports the OS error, not "open failed".
    let file = File::open(path).map_err(MeshError::Io)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let options = tobj::LoadOptions {
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    // A missing or broken .mtl only costs the default albedo: tobj keeps parsing and
    // reports it in the materials result, which we then treat as "no material".
    let (models, materials) = tobj::load_obj_buf(&mut BufReader::new(file), &options, |mtl| {
        tobj::load_mtl(dir.join(mtl))
    })
    .map_err(MeshError::Obj)?;

    let mut triangles = Vec::new();
    for model in &models {
        let mesh = &model.mesh;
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
        }
    }
    let albedo = materials
        .ok()
        .and_then(|m| m.first().and_then(|m| m.diffuse))
        .and_then(mean_rgb);
    Ok(MeshData { triangles, albedo })
}

/// Extensions whose geometry we cannot decode.
const COMPRESSION_EXTENSIONS: [&str; 3] = [
    "KHR_draco_mesh_compression",
    "EXT_meshopt_compression",
    "KHR_meshopt_compression",
];

/// Refusals checked on the raw JSON, before validation and before any buffer is read.
fn check_supported(root: &gltf::json::Root) -> Result<(), MeshError> {
    for extension in root.extensions_required.iter().chain(&root.extensions_used) {
        if COMPRESSION_EXTENSIONS.contains(&extension.as_str()) {
            return Err(MeshError::UnsupportedExtension {
                extension: extension.clone(),
                hint: "compressed geometry is not decoded; re-export the file without mesh \
                       compression",
            });
        }
    }
    for extension in &root.extensions_required {
        if !gltf::json::extensions::ENABLED_EXTENSIONS.contains(&extension.as_str()) {
            return Err(MeshError::UnsupportedExtension {
                extension: extension.clone(),
                hint: "it is listed in extensionsRequired; re-export the file without it",
            });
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

fn load_gltf(path: &Path) -> Result<MeshData, MeshError> {
    let bytes = std::fs::read(path).map_err(MeshError::Io)?;
    let gltf::Gltf { document, blob } =
        gltf::Gltf::from_slice_without_validation(&bytes).map_err(MeshError::Gltf)?;
    check_supported(document.as_json())?;
    let document = gltf::Document::from_json(document.into_json()).map_err(MeshError::Gltf)?;
    let buffers = read_buffers(&document, path.parent(), blob)?;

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
    while let Some((node, parent, depth)) = stack.pop() {
        if depth > max_depth {
            return Err(MeshError::Unsupported(format!(
                "node {}: the node hierarchy contains a cycle",
                node.index()
            )));
        }
        let world = parent * local_transform(&node)?;
        if let Some(mesh) = node.mesh() {
            append_mesh(&mesh, &world, &buffers, &mut triangles)?;
        }
        let children: Vec<_> = node.children().collect();
        stack.extend(children.into_iter().rev().map(|c| (c, world, depth + 1)));
    }

    let albedo = document.materials().next().and_then(|m| {
        let [r, g, b, _] = m.pbr_metallic_roughness().base_color_factor();
        mean_rgb([r, g, b])
    });
    Ok(MeshData { triangles, albedo })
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
            let data = gltf::buffer::Data::from_source_and_blob(buffer.source(), base, &mut blob)
                .map_err(|e| error(e.to_string()))?;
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

fn append_mesh(
    mesh: &gltf::Mesh,
    world: &DMat4,
    buffers: &[gltf::buffer::Data],
    triangles: &mut Vec<[DVec3; 3]>,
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
        for tri in indices.chunks_exact(3) {
            triangles.push([vertex(tri[0])?, vertex(tri[1])?, vertex(tri[2])?]);
        }
    }
    Ok(())
}
